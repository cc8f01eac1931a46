//! The sampling motion model: the seed's system model (report 5.1) with zero-mean Gaussian noise
//! whose spread grows with the commanded motion.

use crate::motion::MotionCommand;
use crate::pose::Pose2;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Noise of the motion model. Standard deviations per step:
/// `sigma_trans = translation_sigma_per_m * |t| + translation_sigma_floor_m` (for dx and dy each),
/// `sigma_yaw = yaw_sigma_per_rad * |dyaw| + yaw_sigma_per_m * |t| + yaw_sigma_floor_rad`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionNoiseConfig {
    /// Translation noise per metre travelled (default 0.1 m/m).
    pub translation_sigma_per_m: f64,
    /// Translation noise of every step, moving or not, in metres (default 0.002).
    pub translation_sigma_floor_m: f64,
    /// Rotation noise per radian turned (default 0.1 rad/rad).
    pub yaw_sigma_per_rad: f64,
    /// Rotation noise per metre travelled (default 0.1 rad/m): covers the crawler's veer.
    pub yaw_sigma_per_m: f64,
    /// Rotation noise of every step in radians (default 0.003).
    pub yaw_sigma_floor_rad: f64,
}

impl Default for MotionNoiseConfig {
    fn default() -> Self {
        Self {
            translation_sigma_per_m: 0.1,
            translation_sigma_floor_m: 0.002,
            yaw_sigma_per_rad: 0.1,
            yaw_sigma_per_m: 0.1,
            yaw_sigma_floor_rad: 0.003,
        }
    }
}

/// Samples successor poses.
#[derive(Debug, Clone)]
pub struct MotionModel {
    config: MotionNoiseConfig,
}

impl MotionModel {
    /// The model for a noise configuration.
    pub fn new(config: &MotionNoiseConfig) -> Self {
        Self { config: config.clone() }
    }

    /// Draws `x_{k+1}` given `x_k` and the command. When `rotation` is given (IMU fusion) it is
    /// `(dyaw_rad, sigma_rad)` and replaces the command's rotation and its noise.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        pose: &Pose2,
        command: &MotionCommand,
        rotation: Option<(f64, f64)>,
        rng: &mut R,
    ) -> Pose2 {
        let c = &self.config;
        let t = command.translation_m();
        let sigma_t = c.translation_sigma_per_m * t + c.translation_sigma_floor_m;
        let (dyaw, sigma_yaw) = rotation.unwrap_or((
            command.dyaw_rad,
            c.yaw_sigma_per_rad * command.dyaw_rad.abs() + c.yaw_sigma_per_m * t + c.yaw_sigma_floor_rad,
        ));
        let n = |rng: &mut R| -> f64 { StandardNormal.sample(rng) };
        let noisy = MotionCommand::new(
            command.dx_m + sigma_t * n(rng),
            command.dy_m + sigma_t * n(rng),
            dyaw + sigma_yaw * n(rng),
        );
        noisy.apply(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream_rng;

    #[test]
    fn samples_centre_on_the_command_and_spread_with_it() {
        let model = MotionModel::new(&MotionNoiseConfig::default());
        let cmd = MotionCommand::new(1.0, 0.0, 0.0);
        let mut rng = stream_rng(7, 0, 0);
        let n = 20_000;
        let xs: Vec<Pose2> = (0..n).map(|_| model.sample(&Pose2::default(), &cmd, None, &mut rng)).collect();
        let mean_x = xs.iter().map(|p| p.x_m).sum::<f64>() / n as f64;
        let var_y = xs.iter().map(|p| p.y_m * p.y_m).sum::<f64>() / n as f64;
        assert!((mean_x - 1.0).abs() < 0.005, "{mean_x}");
        // sigma_trans = 0.1 * 1 + 0.002 = 0.102 (plus tiny yaw effects, none before translation).
        assert!((var_y.sqrt() - 0.102).abs() < 0.005, "{}", var_y.sqrt());
        let var_yaw = xs.iter().map(|p| p.yaw_rad * p.yaw_rad).sum::<f64>() / n as f64;
        assert!((var_yaw.sqrt() - 0.103).abs() < 0.005);
    }

    #[test]
    fn imu_rotation_replaces_the_commanded_one() {
        let model = MotionModel::new(&MotionNoiseConfig::default());
        let cmd = MotionCommand::new(0.0, 0.0, 1.0);
        let mut rng = stream_rng(7, 0, 0);
        let p = model.sample(&Pose2::default(), &cmd, Some((0.5, 0.0)), &mut rng);
        assert!((p.yaw_rad - 0.5).abs() < 1e-12);
    }
}
