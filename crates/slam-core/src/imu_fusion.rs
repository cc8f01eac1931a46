//! IMU fusion (report 5.3): the rotation of a prediction comes from the IMU, as the circular mean
//! of the readings taken during the move, instead of from the command.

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
}

impl Default for ImuFusionConfig {
    fn default() -> Self {
        Self { enabled: true, yaw_sigma_rad: 0.002 }
    }
}

/// Turns IMU readings into the rotation of a step. Remembers the last absolute yaw, since an
/// absolute reading says how far the robot turned only relative to the one before.
#[derive(Debug, Clone)]
pub struct ImuFusion {
    config: ImuFusionConfig,
    last_absolute_yaw_rad: Option<f64>,
}

impl ImuFusion {
    /// A fusion stage with no reading seen yet.
    pub fn new(config: &ImuFusionConfig) -> Self {
        Self { config: config.clone(), last_absolute_yaw_rad: None }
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
    /// else absolute readings against the previous step's.
    pub fn rotation(&mut self, readings: &[ImuReading]) -> Option<(f64, f64)> {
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
        Some((wrap_angle_rad(dyaw), self.config.yaw_sigma_rad))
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

    #[test]
    fn disabled_fusion_keeps_tracking_the_reference() {
        let mut f = ImuFusion::new(&ImuFusionConfig { enabled: false, ..ImuFusionConfig::default() });
        assert_eq!(f.rotation(&[abs(10.0)]), None);
        assert_eq!(f.rotation(&[abs(20.0)]), None);
        assert!((f.last_absolute_yaw_rad.unwrap() - 20f64.to_radians()).abs() < 1e-12);
    }
}
