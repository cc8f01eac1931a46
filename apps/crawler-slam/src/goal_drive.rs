//! A drive to a point (`sim --goal X,Y`, the viewer's go-to click): the seed's PID on the first
//! filter's estimate, straight at the goal without planning, behind the explorer's sonar stop so
//! that a wall in the way ends the drive instead of the robot running into it.

use explore::ExploreConfig;
use explore::pid::{HeadingPid, Steer};
use explore::sonar_stop::SonarStop;
use slam_core::{MotionCommand, Pose2, SonarMount, SonarReading};

/// The stop reason of a drive whose estimate reached the goal.
pub(crate) const GOAL_ARRIVED: &str = "arrived: the estimate is within tolerance of the goal";

/// The stop reason of a drive that the sonar stop ended.
pub(crate) const GOAL_BLOCKED: &str =
    "blocked: two readings in a row put an echo within the sonar stop distance of the next step to the goal";

/// A drive to `goal_m` with the explorer's PID and sonar stop (`[explore]`: `pid`,
/// `sonar_stop_m`).
#[derive(Debug, Clone)]
pub(crate) struct GoalDrive {
    /// The goal, metres in the map frame.
    pub goal_m: (f64, f64),
    pid: HeadingPid,
    stop: SonarStop,
    /// The last step was refused: the drive stood still to listen again.
    refused: bool,
}

impl GoalDrive {
    /// A drive to `goal_m` that has not moved yet, with `config`'s PID and sonar stop.
    pub fn new(goal_m: (f64, f64), config: &ExploreConfig) -> Self {
        Self {
            goal_m,
            pid: HeadingPid::new(config.pid.clone()),
            stop: SonarStop::new(config.sonar_stop_m),
            refused: false,
        }
    }

    /// The next command from the estimated `pose` and the readings taken there, or why the drive
    /// is over ([`GOAL_ARRIVED`], [`GOAL_BLOCKED`]). A step the sonar stop refuses becomes a
    /// standstill (the sonars listen again: one random echo does not end the drive); refused again
    /// on the next readings, the drive ends.
    pub fn next_command(
        &mut self,
        pose: &Pose2,
        mounts: &[SonarMount],
        readings: &[SonarReading],
    ) -> Result<MotionCommand, &'static str> {
        self.stop.sense(mounts, readings);
        match self.pid.step(pose, self.goal_m) {
            Steer::Arrived => Err(GOAL_ARRIVED),
            Steer::Move(cmd) if !self.stop.allows(&cmd) => {
                if std::mem::replace(&mut self.refused, true) {
                    Err(GOAL_BLOCKED)
                } else {
                    Ok(MotionCommand::new(0.0, 0.0, 0.0))
                }
            }
            Steer::Move(cmd) => {
                self.refused = false;
                Ok(cmd)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::CrawlerGeometry;

    #[test]
    fn a_drive_ends_on_arrival_or_on_an_echo_in_the_way() {
        let mounts = CrawlerGeometry::default().sonars;
        let clear = [SonarReading::NoEcho; 4];
        let mut wall_ahead = clear;
        wall_ahead[0] = SonarReading::Echo { range_m: 0.06 };
        // Facing the goal 1 m ahead: a step, unless the front sonar hears a wall 6 cm off: then it
        // stands still once, and ends on the second reading in a row.
        let mut drive = GoalDrive::new((1.0, 0.0), &ExploreConfig::default());
        let cmd = drive.next_command(&Pose2::default(), &mounts, &clear).unwrap();
        assert!(cmd.dx_m > 0.0, "{cmd:?}");
        let still = MotionCommand::new(0.0, 0.0, 0.0);
        assert_eq!(drive.next_command(&Pose2::default(), &mounts, &wall_ahead), Ok(still));
        assert_eq!(drive.next_command(&Pose2::default(), &mounts, &wall_ahead), Err(GOAL_BLOCKED));
        // A single stray echo: one standstill, then on.
        let mut drive = GoalDrive::new((1.0, 0.0), &ExploreConfig::default());
        assert_eq!(drive.next_command(&Pose2::default(), &mounts, &wall_ahead), Ok(still));
        assert!(drive.next_command(&Pose2::default(), &mounts, &clear).unwrap().dx_m > 0.0);
        assert_eq!(drive.next_command(&Pose2::default(), &mounts, &wall_ahead), Ok(still));
        // An echo behind does not stop it; at the goal it has arrived.
        let mut behind = clear;
        behind[2] = SonarReading::Echo { range_m: 0.02 };
        assert!(drive.next_command(&Pose2::default(), &mounts, &behind).is_ok());
        assert_eq!(drive.next_command(&Pose2::new(1.0, 0.0, 0.0), &mounts, &clear), Err(GOAL_ARRIVED));
    }
}
