//! IMU fusion (report 5.3): the rotation of a prediction comes from the IMU, as the circular mean
//! of the readings taken during the move, instead of from the command.
//!
//! A gyro's heading drifts at its bias rate, and a filter that takes every rotation from it drifts
//! with it: the map, built from the drifting estimate, turns along, and only walls seen again
//! pull the estimate back. [`ImuFusion`] can therefore also estimate the bias, as a constant rate
//! per step (`bias_gain`, off by default): after each step it compares the filter's yaw with the
//! yaw it predicted from the corrected IMU rotation, and moves the bias estimate by `bias_gain`
//! times that correction, against its sign.
//! This is the integral term of a PI loop whose proportional term is the filter itself: the bias
//! estimate settles where the sensor model no longer has to correct the IMU on average. It starts
//! from `initial_bias_rad_per_step`, a calibration (0 by default).

use crate::angle::{angle_diff_rad, wrap_angle_rad};
use crate::sensors::ImuReading;
use serde::{Deserialize, Serialize};

/// How the filter uses the IMU.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuFusionConfig {
    /// Use the IMU's yaw for the rotation of each prediction (default true).
    pub enabled: bool,
    /// Standard deviation of the IMU-derived rotation per step, in radians (default 0.002). It models
    /// how fast the IMU's heading error can grow (bias drift), not its reading noise: the changes of
    /// absolute readings telescope, so reading noise does not accumulate over steps. With delta
    /// readings, whose errors do accumulate, set it to the reading noise.
    pub yaw_sigma_rad: f64,
    /// Gain of the IMU bias estimate (the module doc): the share of each step's yaw correction by
    /// the sensor model that is taken as bias; about 1 / gain steps is its time constant when the
    /// sensor model holds the yaw. 0 (the default) turns the estimate off; 5e-4 is the value
    /// measured in docs/experiments.md.
    pub bias_gain: f64,
    /// The bias the estimate starts from, radians per step (default 0): a calibration, such as
    /// one made from earlier runs' final estimates (`imu_bias_rad_per_step` in the report; one
    /// run's scatters). With `bias_gain = 0` it is taken off every rotation as a constant.
    pub initial_bias_rad_per_step: f64,
}

impl Default for ImuFusionConfig {
    fn default() -> Self {
        Self { enabled: true, yaw_sigma_rad: 0.002, bias_gain: 0.0, initial_bias_rad_per_step: 0.0 }
    }
}

impl ImuFusionConfig {
    /// The largest bias the estimate may reach, radians per step: [`BIAS_LIMIT_SIGMAS`] times
    /// `yaw_sigma_rad` (a sigma below 0 or NaN counts as 0).
    pub fn bias_bound_rad_per_step(&self) -> f64 {
        BIAS_LIMIT_SIGMAS * self.yaw_sigma_rad.max(0.0)
    }
}

/// The largest yaw correction of one step that the bias estimate takes in, as a multiple of
/// `yaw_sigma_rad`: a relocalization's jump says nothing about the bias rate, and would swamp it.
pub const BIAS_CORRECTION_LIMIT_SIGMAS: f64 = 5.0;

/// The largest bias estimate, as a multiple of `yaw_sigma_rad` per step: `yaw_sigma_rad` bounds how
/// fast the heading error may grow, so a larger bias says the loop has run away.
pub const BIAS_LIMIT_SIGMAS: f64 = 1.0;

/// Turns IMU readings into the rotation of a step, less the estimated bias. Remembers the last
/// absolute yaw, since an absolute reading says how far the robot turned only relative to the one
/// before, and the filter's last yaw, against which the next step's correction is measured.
#[derive(Debug, Clone)]
pub struct ImuFusion {
    config: ImuFusionConfig,
    last_absolute_yaw_rad: Option<f64>,
    /// The estimated bias, radians per step (what the IMU adds to each step's true rotation).
    bias_rad_per_step: f64,
    /// The filter's yaw after the previous step.
    last_estimate_yaw_rad: Option<f64>,
    /// The bias-corrected rotation handed out for the current step, until the estimate comes back.
    pending_rotation_rad: Option<f64>,
}

impl ImuFusion {
    /// A fusion stage with no reading seen yet.
    pub fn new(config: &ImuFusionConfig) -> Self {
        Self {
            config: config.clone(),
            last_absolute_yaw_rad: None,
            bias_rad_per_step: config.initial_bias_rad_per_step,
            last_estimate_yaw_rad: None,
            pending_rotation_rad: None,
        }
    }

    /// The estimated IMU bias, radians per step (`initial_bias_rad_per_step` while nothing is
    /// estimated: `bias_gain = 0` or the IMU fusion disabled).
    pub fn bias_rad_per_step(&self) -> f64 {
        self.bias_rad_per_step
    }

    /// Remembers an absolute reading taken before the first move (sets the reference yaw).
    pub fn observe_reference(&mut self, readings: &[ImuReading]) {
        if let Some(yaw) = mean_of(readings, true) {
            self.last_absolute_yaw_rad = Some(yaw);
        }
    }

    /// The rotation `(dyaw_rad, sigma_rad)` of this step according to the IMU, or `None` when the
    /// IMU is disabled or the readings do not determine it (no reading; or absolute readings with no
    /// earlier reference, which become the reference). Delta readings are used when there are any;
    /// else absolute readings against the previous step's. The estimated bias is taken off.
    pub fn rotation(&mut self, readings: &[ImuReading]) -> Option<(f64, f64)> {
        self.pending_rotation_rad = None;
        let absolute = mean_of(readings, true);
        let previous = self.last_absolute_yaw_rad;
        if absolute.is_some() {
            self.last_absolute_yaw_rad = absolute;
        }
        if !self.config.enabled {
            return None;
        }
        let dyaw = match (mean_of(readings, false), absolute, previous) {
            (Some(delta), _, _) => delta,
            (None, Some(now), Some(before)) => angle_diff_rad(now, before),
            _ => return None,
        };
        let corrected = wrap_angle_rad(dyaw - self.bias_rad_per_step);
        self.pending_rotation_rad = Some(corrected);
        Some((corrected, self.config.yaw_sigma_rad))
    }

    /// Takes in the filter's yaw after the step whose rotation [`ImuFusion::rotation`] gave: the
    /// sensor model's correction (this yaw against the previous one plus that rotation, bounded
    /// by [`BIAS_CORRECTION_LIMIT_SIGMAS`]) moves the bias estimate by `bias_gain` times it,
    /// against its sign (the sensor model turning the estimate back means the IMU turned too
    /// far). A step without an IMU rotation only sets the reference.
    pub fn observe_estimate(&mut self, yaw_rad: f64) {
        let gain = if self.config.enabled { self.config.bias_gain } else { 0.0 };
        if let (Some(before), Some(rotation)) = (self.last_estimate_yaw_rad, self.pending_rotation_rad.take())
            && gain > 0.0
            && yaw_rad.is_finite()
        {
            // Not validated here (the filter's config is): a sigma below 0 or NaN counts as 0.
            let sigma = self.config.yaw_sigma_rad.max(0.0);
            let limit = BIAS_CORRECTION_LIMIT_SIGMAS * sigma;
            let correction = angle_diff_rad(yaw_rad, before + rotation).clamp(-limit, limit);
            let bound = self.config.bias_bound_rad_per_step();
            self.bias_rad_per_step = (self.bias_rad_per_step - gain * correction).clamp(-bound, bound);
        }
        if yaw_rad.is_finite() {
            self.last_estimate_yaw_rad = Some(yaw_rad);
        }
    }
}

/// Circular mean `atan2(mean sin, mean cos)` of the absolute (or delta) readings; no allocation.
fn mean_of(readings: &[ImuReading], absolute: bool) -> Option<f64> {
    let (mut s, mut c, mut n) = (0.0, 0.0, 0);
    for r in readings {
        let a = match (*r, absolute) {
            (ImuReading::AbsoluteYaw { yaw_rad }, true) => yaw_rad,
            (ImuReading::DeltaYaw { dyaw_rad }, false) => dyaw_rad,
            _ => continue,
        };
        s += a.sin();
        c += a.cos();
        n += 1;
    }
    (n > 0 && s.hypot(c) > 1e-12).then(|| s.atan2(c))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn abs(deg: f64) -> ImuReading {
        ImuReading::AbsoluteYaw { yaw_rad: deg.to_radians() }
    }

    #[test]
    fn absolute_readings_give_the_change_of_their_circular_mean() {
        let mut f = ImuFusion::new(&ImuFusionConfig::default());
        assert_eq!(f.rotation(&[abs(179.0), abs(-179.0)]), None); // first: reference only
        // The reference is 180 (mean of 179 and -179); the next mean is -170, a turn of +10 degrees.
        let (d, _) = f.rotation(&[abs(-171.0), abs(-169.0)]).unwrap();
        assert!((d - 10f64.to_radians()).abs() < 1e-9, "{}", d.to_degrees());
    }

    #[test]
    fn delta_readings_are_averaged() {
        let mut f = ImuFusion::new(&ImuFusionConfig::default());
        let r = [ImuReading::DeltaYaw { dyaw_rad: 0.1 }, ImuReading::DeltaYaw { dyaw_rad: 0.3 }];
        let (d, s) = f.rotation(&r).unwrap();
        assert!((d - 0.2).abs() < 1e-3 && s == 0.002);
    }

    fn delta(rad: f64) -> ImuReading {
        ImuReading::DeltaYaw { dyaw_rad: rad }
    }

    #[test]
    fn the_bias_estimate_moves_against_each_correction_and_is_taken_off_the_rotation() {
        let config = ImuFusionConfig { bias_gain: 0.1, ..ImuFusionConfig::default() };
        let mut f = ImuFusion::new(&config);
        f.observe_estimate(0.0);
        let (d, sigma) = f.rotation(&[delta(0.01)]).unwrap();
        assert!((d - 0.01).abs() < 1e-15 && sigma == 0.002, "{d}");
        // The sensor model turned the estimate back to 0.008: a correction of -0.002, so the bias
        // is 0 - 0.1 * -0.002 = 2e-4 per step, and the next rotation of 0.01 becomes 0.0098.
        f.observe_estimate(0.008);
        assert!((f.bias_rad_per_step() - 2e-4).abs() < 1e-15, "{}", f.bias_rad_per_step());
        let (d, _) = f.rotation(&[delta(0.01)]).unwrap();
        assert!((d - 0.0098).abs() < 1e-15, "{d}");
        // A jump (a relocalization) counts as at most 5 sigmas, 0.01: the bias goes to
        // 2e-4 - 0.1 * 0.01 = -8e-4.
        f.observe_estimate(0.008 + 0.0098 + 0.5);
        assert!((f.bias_rad_per_step() + 8e-4).abs() < 1e-15, "{}", f.bias_rad_per_step());
        // The estimate is bounded by one sigma per step.
        for _ in 0..10 {
            let _ = f.rotation(&[delta(0.0)]);
            f.observe_estimate(f.last_estimate_yaw_rad.unwrap() + 1.0);
        }
        assert_eq!(f.bias_rad_per_step(), -0.002);
        // A step without a reading sets the reference only.
        let bias = f.bias_rad_per_step();
        assert_eq!(f.rotation(&[]), None);
        f.observe_estimate(3.0);
        assert_eq!((f.bias_rad_per_step(), f.last_estimate_yaw_rad), (bias, Some(3.0)));
    }

    #[test]
    fn with_a_sensor_that_holds_the_true_yaw_the_bias_estimate_settles_on_the_bias() {
        // The robot stands still, the IMU turns 1e-4 rad per step, and the sensor model keeps the
        // estimate at 0: each correction is -(1e-4 - b), so b_k = 1e-4 (1 - (1 - g)^k); after
        // 6000 steps at g = 5e-4, (1 - g)^6000 = 0.049750.
        let mut f = ImuFusion::new(&ImuFusionConfig { bias_gain: 5e-4, ..ImuFusionConfig::default() });
        f.observe_estimate(0.0);
        for _ in 0..6000 {
            let _ = f.rotation(&[delta(1e-4)]);
            f.observe_estimate(0.0);
        }
        let expected = 1e-4 * (1.0 - (1.0f64 - 5e-4).powi(6000));
        assert!((f.bias_rad_per_step() - expected).abs() < 1e-12, "{} {expected}", f.bias_rad_per_step());
        assert!((expected - 0.950250e-4).abs() < 1e-10, "{expected}");
        // Without the gain (the default) nothing is learnt.
        let mut f = ImuFusion::new(&ImuFusionConfig::default());
        f.observe_estimate(0.0);
        for _ in 0..100 {
            let (d, _) = f.rotation(&[delta(1e-4)]).unwrap();
            assert!((d - 1e-4).abs() < 1e-15, "{d}");
            f.observe_estimate(0.0);
        }
        assert_eq!(f.bias_rad_per_step(), 0.0);
    }

    #[test]
    fn a_calibrated_bias_is_taken_off_from_the_first_step() {
        // Without the gain the calibration is a constant: 0.01 - 1e-4 on every step.
        let config = ImuFusionConfig { initial_bias_rad_per_step: 1e-4, ..ImuFusionConfig::default() };
        let mut f = ImuFusion::new(&config);
        f.observe_estimate(0.0);
        for k in 0..3 {
            let (d, _) = f.rotation(&[delta(0.01)]).unwrap();
            assert!((d - 0.0099).abs() < 1e-15, "{d}");
            f.observe_estimate(0.5 * k as f64);
        }
        assert_eq!(f.bias_rad_per_step(), 1e-4);
        // With the gain the estimate starts there: a correction of -0.001 (the estimate came back
        // at 0.0089 instead of 0.0099) moves it to 1e-4 + 0.1 * 0.001 = 2e-4.
        let mut f = ImuFusion::new(&ImuFusionConfig { bias_gain: 0.1, ..config });
        f.observe_estimate(0.0);
        let (d, _) = f.rotation(&[delta(0.01)]).unwrap();
        assert!((d - 0.0099).abs() < 1e-15, "{d}");
        f.observe_estimate(0.0089);
        assert!((f.bias_rad_per_step() - 2e-4).abs() < 1e-15, "{}", f.bias_rad_per_step());
    }

    #[test]
    fn disabled_fusion_keeps_tracking_the_reference() {
        let mut f = ImuFusion::new(&ImuFusionConfig { enabled: false, ..ImuFusionConfig::default() });
        assert_eq!(f.rotation(&[abs(10.0)]), None);
        assert_eq!(f.rotation(&[abs(20.0)]), None);
        assert!((f.last_absolute_yaw_rad.unwrap() - 20f64.to_radians()).abs() < 1e-12);
    }
}
