//! The motion command in the body frame and the seed's system model (report 5.1).

use crate::pose::Pose2;
use serde::{Deserialize, Serialize};

/// A motion command in the robot's body frame: translate by (dx, dy), then rotate by dyaw.
///
/// This is the input `u_k` of the system model in report 5.1; the crawler is omnidirectional, so
/// `dy_m` is a real sideways step. With `dy_m == 0` it is a differential drive.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotionCommand {
    /// Forward translation in metres (body x).
    pub dx_m: f64,
    /// Leftward translation in metres (body y).
    pub dy_m: f64,
    /// Counter-clockwise rotation in radians, applied after the translation.
    pub dyaw_rad: f64,
}

impl MotionCommand {
    /// A command from its three components.
    pub fn new(dx_m: f64, dy_m: f64, dyaw_rad: f64) -> Self {
        Self { dx_m, dy_m, dyaw_rad }
    }

    /// The length of the translation in metres.
    pub fn translation_m(&self) -> f64 {
        self.dx_m.hypot(self.dy_m)
    }

    /// The noise-free system model: `x_{k+1} = x_k + R(theta_k) [dx, dy] ; theta_{k+1} = theta_k + dyaw`.
    pub fn apply(&self, pose: &Pose2) -> Pose2 {
        let (x, y) = pose.transform_point(self.dx_m, self.dy_m);
        Pose2::new(x, y, pose.yaw_rad + self.dyaw_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn translation_first_then_rotation() {
        // Facing +y, a forward step of 1 m moves +y; the rotation does not affect that step.
        let p = MotionCommand::new(1.0, 0.0, FRAC_PI_2).apply(&Pose2::new(0.0, 0.0, FRAC_PI_2));
        assert!(p.x_m.abs() < 1e-12 && (p.y_m - 1.0).abs() < 1e-12);
        assert!((p.yaw_rad.abs() - std::f64::consts::PI).abs() < 1e-12);
        // A sideways step to the left while facing +x moves +y.
        let p = MotionCommand::new(0.0, 0.5, 0.0).apply(&Pose2::default());
        assert!((p.y_m - 0.5).abs() < 1e-12);
    }
}
