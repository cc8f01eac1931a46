//! The simulated crawler's noise and drift parameters.

use serde::{Deserialize, Serialize};

/// Noise, drift and sensor imperfections of [`crate::SimCrawler`]. Every field has a documented
/// default; a TOML file may override any subset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimCrawlerConfig {
    /// Standard deviation of each translation component's error per metre of commanded
    /// translation (m/m). Default 0.05.
    pub translation_sigma_per_m: f64,
    /// Standard deviation of the rotation error per radian of commanded rotation (rad/rad).
    /// Default 0.05.
    pub rotation_sigma_per_rad: f64,
    /// Standard deviation of the rotation error per metre of commanded translation (rad/m).
    /// Default 0.02.
    pub rotation_sigma_per_m: f64,
    /// Systematic extra yaw per metre of forward (body x) motion, in rad/m; positive veers left,
    /// as the seed's crawler did (report 6.3). Default 2 degrees per metre.
    pub drift_yaw_rad_per_m: f64,
    /// Systematic sideways slip per metre of forward motion (m/m, positive = left). Default 0.02.
    pub drift_lateral_per_m: f64,
    /// Factor on noise and drift when walking backwards (report 6.3: backward steps drift much
    /// more). Default 2.0.
    pub backward_drift_factor: f64,
    /// Constant part of the sonar range noise's standard deviation, in metres. Default 0.01.
    pub sonar_sigma_m: f64,
    /// Range-proportional part of the sonar noise's standard deviation (m/m). Default 0.01.
    pub sonar_sigma_per_m: f64,
    /// Probability that a sonar misses its echo and reads no echo. Default 0.02.
    pub sonar_dropout_probability: f64,
    /// Probability that a sonar reads a random range, uniform in its [min, max]. Default 0.01.
    pub sonar_random_probability: f64,
    /// Standard deviation of the IMU's yaw noise, in radians. Default 0.5 degrees.
    pub imu_yaw_sigma_rad: f64,
    /// Deterministic growth of the IMU's yaw bias per executed move, in radians. Default 1e-4
    /// (about 5 degrees over 900 steps).
    pub imu_bias_drift_rad_per_step: f64,
    /// Standard deviation of the IMU bias's random walk per executed move, in radians. Default 2e-4.
    pub imu_bias_walk_sigma_rad: f64,
    /// Yaw of the IMU's own frame relative to the map (its zero is arbitrary), in radians.
    /// Default 0.
    pub imu_yaw_offset_rad: f64,
    /// Longest translation sub-step of the collision check, in metres (also capped at a quarter
    /// cell). Default 0.005.
    pub collision_substep_m: f64,
}

impl Default for SimCrawlerConfig {
    fn default() -> Self {
        Self {
            translation_sigma_per_m: 0.05,
            rotation_sigma_per_rad: 0.05,
            rotation_sigma_per_m: 0.02,
            drift_yaw_rad_per_m: 2f64.to_radians(),
            drift_lateral_per_m: 0.02,
            backward_drift_factor: 2.0,
            sonar_sigma_m: 0.01,
            sonar_sigma_per_m: 0.01,
            sonar_dropout_probability: 0.02,
            sonar_random_probability: 0.01,
            imu_yaw_sigma_rad: 0.5f64.to_radians(),
            imu_bias_drift_rad_per_step: 1e-4,
            imu_bias_walk_sigma_rad: 2e-4,
            imu_yaw_offset_rad: 0.0,
            collision_substep_m: 0.005,
        }
    }
}

impl SimCrawlerConfig {
    /// A perfect crawler: no noise, drift, dropouts or bias (for ground truth and tests).
    pub fn noise_free() -> Self {
        Self {
            translation_sigma_per_m: 0.0,
            rotation_sigma_per_rad: 0.0,
            rotation_sigma_per_m: 0.0,
            drift_yaw_rad_per_m: 0.0,
            drift_lateral_per_m: 0.0,
            backward_drift_factor: 1.0,
            sonar_sigma_m: 0.0,
            sonar_sigma_per_m: 0.0,
            sonar_dropout_probability: 0.0,
            sonar_random_probability: 0.0,
            imu_yaw_sigma_rad: 0.0,
            imu_bias_drift_rad_per_step: 0.0,
            imu_bias_walk_sigma_rad: 0.0,
            imu_yaw_offset_rad: 0.0,
            ..Self::default()
        }
    }
}
