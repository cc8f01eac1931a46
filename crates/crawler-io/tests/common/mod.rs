//! A small deterministic robot for the integration tests.
#![allow(dead_code)]

use crawler_io::EmulatedRobot;
use slam_core::{MotionCommand, Pose2, SonarReading};

/// Walks freely in a 1 m corridor: a move that would leave |y| < 0.5 m is stopped at the wall.
#[derive(Debug, Default)]
pub struct Corridor {
    pub pose: Pose2,
    pub last_dyaw: f64,
    pub moves: usize,
}

impl EmulatedRobot for Corridor {
    fn execute(&mut self, cmd: MotionCommand) -> (MotionCommand, bool) {
        self.moves += 1;
        let next = cmd.apply(&self.pose);
        if next.y_m.abs() > 0.5 {
            let stopped = MotionCommand::new(0.0, 0.0, 0.0);
            self.last_dyaw = 0.0;
            return (stopped, true);
        }
        self.pose = next;
        self.last_dyaw = cmd.dyaw_rad;
        (cmd, false)
    }
    fn sonars(&mut self) -> Vec<SonarReading> {
        vec![
            SonarReading::NoEcho,
            SonarReading::Echo { range_m: 0.5 - self.pose.y_m },
            SonarReading::Echo { range_m: 1.25 },
            SonarReading::Echo { range_m: 0.5 + self.pose.y_m },
        ]
    }
    fn imu_absolute(&mut self) -> f64 {
        self.pose.yaw_rad
    }
    fn imu_delta(&mut self) -> f64 {
        self.last_dyaw
    }
    fn battery_mv(&mut self) -> Option<u32> {
        Some(7400)
    }
}
