//! The planar pose of the robot and rigid transforms between frames (REP-103: x forward, y left,
//! yaw counter-clockwise).

use crate::angle::wrap_angle_rad;
use serde::{Deserialize, Serialize};

/// A pose in the plane: position in metres and heading in radians.
///
/// Read `world_from_robot: Pose2` as the transform that maps points in the robot frame into the world
/// frame. `yaw_rad` is kept wrapped to [-pi, pi) by the constructors and compositions.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x position in metres.
    pub x_m: f64,
    /// y position in metres.
    pub y_m: f64,
    /// Heading in radians, counter-clockwise from the x axis.
    pub yaw_rad: f64,
}

impl Pose2 {
    /// A pose from x, y in metres and yaw in radians (wrapped).
    pub fn new(x_m: f64, y_m: f64, yaw_rad: f64) -> Self {
        Self { x_m, y_m, yaw_rad: wrap_angle_rad(yaw_rad) }
    }

    /// Maps a point given in this pose's frame into the parent frame.
    pub fn transform_point(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let (s, c) = self.yaw_rad.sin_cos();
        (self.x_m + c * x_m - s * y_m, self.y_m + s * x_m + c * y_m)
    }

    /// Composition `self * other`: `other` is expressed in this pose's frame.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (x, y) = self.transform_point(other.x_m, other.y_m);
        Pose2::new(x, y, self.yaw_rad + other.yaw_rad)
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.yaw_rad.sin_cos();
        Pose2::new(-(c * self.x_m + s * self.y_m), s * self.x_m - c * self.y_m, -self.yaw_rad)
    }

    /// Euclidean distance between the positions of two poses, in metres.
    pub fn distance_m(&self, other: &Pose2) -> f64 {
        (self.x_m - other.x_m).hypot(self.y_m - other.y_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn transform_point_by_hand() {
        let p = Pose2::new(1.0, 2.0, FRAC_PI_2);
        let (x, y) = p.transform_point(1.0, 0.0);
        assert!((x - 1.0).abs() < 1e-12 && (y - 3.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn compose_with_inverse_is_identity(x in -50.0f64..50.0, y in -50.0f64..50.0, t in -4.0f64..4.0) {
            let p = Pose2::new(x, y, t);
            let id = p.compose(&p.inverse());
            prop_assert!(id.x_m.abs() < 1e-9 && id.y_m.abs() < 1e-9 && id.yaw_rad.abs() < 1e-9);
        }

        #[test]
        fn compose_is_associative(a in -3.0f64..3.0, b in -3.0f64..3.0, c in -3.0f64..3.0, x in -5.0f64..5.0) {
            let p = Pose2::new(x, 1.0, a);
            let q = Pose2::new(-x, 2.0, b);
            let r = Pose2::new(0.5, x, c);
            let l = p.compose(&q).compose(&r);
            let rr = p.compose(&q.compose(&r));
            prop_assert!(l.distance_m(&rr) < 1e-9);
            prop_assert!(crate::angle::angle_diff_rad(l.yaw_rad, rr.yaw_rad).abs() < 1e-9);
        }
    }
}
