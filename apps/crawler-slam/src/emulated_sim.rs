//! The simulator behind the firmware emulator: `crawler-slam emulate` answers the line protocol
//! as the crawler's microcontroller would, with the simulated crawler's drift and sonar noise.

use crawler_io::EmulatedRobot;
use sim::SimCrawler;
use slam_core::{ImuReading, MotionCommand, SonarReading};

/// A simulated crawler driven through the protocol.
pub struct EmulatedSim(pub SimCrawler);

impl EmulatedRobot for EmulatedSim {
    fn execute(&mut self, cmd: MotionCommand) -> (MotionCommand, bool) {
        let outcome = self.0.execute(cmd);
        (outcome.executed, outcome.collided)
    }

    fn sonars(&mut self) -> Vec<SonarReading> {
        self.0.read_sonars()
    }

    fn imu_absolute(&mut self) -> f64 {
        match self.0.read_imu() {
            ImuReading::AbsoluteYaw { yaw_rad } => yaw_rad,
            ImuReading::DeltaYaw { dyaw_rad } => dyaw_rad,
        }
    }

    fn imu_delta(&mut self) -> f64 {
        match self.0.read_imu_delta() {
            ImuReading::DeltaYaw { dyaw_rad } | ImuReading::AbsoluteYaw { yaw_rad: dyaw_rad } => dyaw_rad,
        }
    }
}
