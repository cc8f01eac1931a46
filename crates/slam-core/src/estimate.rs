//! The filter's estimate: weighted mean position, circular mean heading (report 5.5) and the 3x3
//! covariance of (x, y, yaw).

use crate::angle::angle_diff_rad;
use crate::pose::Pose2;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Mean and covariance of the particle set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseEstimate {
    /// Weighted mean x, y and circular mean yaw.
    pub mean: Pose2,
    /// Covariance of (x, y, yaw) in m^2, m rad and rad^2; yaw deviations are wrapped around the
    /// circular mean.
    pub covariance: Matrix3<f64>,
}

/// The weighted estimate of poses with normalized weights. No allocation.
pub fn estimate_pose<'a>(poses: impl Iterator<Item = &'a Pose2> + Clone, weights: &[f64]) -> PoseEstimate {
    let (mut x, mut y, mut s, mut c) = (0.0, 0.0, 0.0, 0.0);
    for (p, w) in poses.clone().zip(weights) {
        x += w * p.x_m;
        y += w * p.y_m;
        s += w * p.yaw_rad.sin();
        c += w * p.yaw_rad.cos();
    }
    let mean = Pose2::new(x, y, s.atan2(c));
    let mut covariance = Matrix3::zeros();
    for (p, w) in poses.zip(weights) {
        let d = Vector3::new(p.x_m - mean.x_m, p.y_m - mean.y_m, angle_diff_rad(p.yaw_rad, mean.yaw_rad));
        covariance += *w * d * d.transpose();
    }
    PoseEstimate { mean, covariance }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_covariance_by_hand() {
        let poses = [Pose2::new(0.0, 0.0, 3.1), Pose2::new(2.0, 1.0, -3.1)];
        let e = estimate_pose(poses.iter(), &[0.5, 0.5]);
        assert!((e.mean.x_m - 1.0).abs() < 1e-12 && (e.mean.y_m - 0.5).abs() < 1e-12);
        // Headings on either side of the seam average to pi, not 0.
        assert!((e.mean.yaw_rad.abs() - std::f64::consts::PI).abs() < 1e-9);
        assert!((e.covariance[(0, 0)] - 1.0).abs() < 1e-12);
        assert!((e.covariance[(1, 1)] - 0.25).abs() < 1e-12);
        assert!((e.covariance[(0, 1)] - 0.5).abs() < 1e-12);
        let dyaw = std::f64::consts::PI - 3.1;
        assert!((e.covariance[(2, 2)] - dyaw * dyaw).abs() < 1e-9);
    }
}
