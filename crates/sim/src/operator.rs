//! The simulated operator: steers the crawler along a trajectory's reference path by watching its
//! true pose, as a person walking beside the robot would.
//!
//! An open-loop list of commands cannot take a drifting robot twice around a building: a 2 deg/m
//! veer puts it into a wall within one corridor. The operator integrates the trajectory noise-free
//! into a reference path and, at every step, sends the command that would bring the true pose onto
//! the next reference pose. The commands sent (the odometry the filters see) therefore include the
//! operator's corrections, while the robot's real motion differs from them by its noise and drift:
//! dead reckoning drifts exactly as it would on the real crawler, and the crawler stays in the
//! corridors.

use crate::trajectory::Trajectory;
use slam_core::{MotionCommand, Pose2};

/// Follows the reference path of a trajectory.
#[derive(Debug, Clone)]
pub struct Operator {
    reference: Vec<Pose2>,
    next: usize,
    max_correction_m: f64,
    max_correction_rad: f64,
}

impl Operator {
    /// An operator for `steps` commands of `trajectory` (repeated if shorter) from `start`.
    /// Corrections beyond the planned command are limited to `max_correction_m` of translation and
    /// `max_correction_rad` of rotation per step, so commands stay like the trajectory's own.
    pub fn new(
        trajectory: &Trajectory,
        start: Pose2,
        steps: usize,
        max_correction_m: f64,
        max_correction_rad: f64,
    ) -> Self {
        let mut pose = start;
        let reference = trajectory
            .cycle(steps)
            .map(|cmd| {
                pose = cmd.apply(&pose);
                pose
            })
            .collect();
        Self { reference, next: 0, max_correction_m, max_correction_rad }
    }

    /// The reference pose the next command aims at, if any is left.
    pub fn target(&self) -> Option<Pose2> {
        self.reference.get(self.next).copied()
    }

    /// The command that takes `truth` to the next reference pose (translation first, then
    /// rotation, in the body frame), with the correction limited; `None` at the end.
    pub fn next_command(&mut self, truth: &Pose2, planned: &MotionCommand) -> Option<MotionCommand> {
        let target = self.target()?;
        self.next += 1;
        let (s, c) = truth.yaw_rad.sin_cos();
        let (wx, wy) = (target.x_m - truth.x_m, target.y_m - truth.y_m);
        let (bx, by) = (c * wx + s * wy, -s * wx + c * wy);
        let dyaw = slam_core::angle::angle_diff_rad(target.yaw_rad, truth.yaw_rad);
        let clamp = |v: f64, planned: f64, limit: f64| planned + (v - planned).clamp(-limit, limit);
        Some(MotionCommand::new(
            clamp(bx, planned.dx_m, self.max_correction_m),
            clamp(by, planned.dy_m, self.max_correction_m),
            clamp(dyaw, planned.dyaw_rad, self.max_correction_rad),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corrects_towards_the_reference() {
        let traj = Trajectory { commands: vec![MotionCommand::new(0.1, 0.0, 0.0); 3] };
        let mut op = Operator::new(&traj, Pose2::default(), 3, 0.05, 0.1);
        // On track: the planned command.
        let cmd = op.next_command(&Pose2::default(), &traj.commands[0]).unwrap();
        assert!((cmd.dx_m - 0.1).abs() < 1e-12 && cmd.dy_m.abs() < 1e-12 && cmd.dyaw_rad.abs() < 1e-12);
        // 2 cm to the left and turned 0.05 rad left: step right and turn back.
        let off = Pose2::new(0.1, 0.02, 0.05);
        let cmd = op.next_command(&off, &traj.commands[1]).unwrap();
        assert!(cmd.dy_m < -0.015 && (cmd.dyaw_rad + 0.05).abs() < 1e-12, "{cmd:?}");
        // Far off: the correction is limited.
        let cmd = op.next_command(&Pose2::new(0.0, 1.0, 0.0), &traj.commands[2]).unwrap();
        assert!((cmd.dy_m + 0.05).abs() < 1e-12);
        assert!(op.next_command(&Pose2::default(), &traj.commands[2]).is_none());
    }
}
