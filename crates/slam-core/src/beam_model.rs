//! The beam range-finder model (Probabilistic Robotics Table 6.1; report 5.2) for a sonar cone.
//!
//! The expected range `z*` is the minimum over `rays` rays spread evenly across the cone, each cast
//! through the particle's own map. The likelihood of a reading `z` is the mixture
//! `z_hit p_hit + z_short p_short + z_max p_max + z_rand p_rand` with the textbook normalizers:
//! `p_hit` is a Gaussian around `z*` truncated to `[0, z_max]` and renormalized, `p_short` an
//! exponential truncated to `[0, z*]` and renormalized. A no-echo reading is the max-range reading
//! `z = z_max` (so `p_max = 1` for it). The mixture weights are normalized to sum to one.

use crate::occupancy_grid::OccupancyGrid;
use crate::pose::Pose2;
use crate::raycast::cast_ray;
use crate::sensors::{SonarMount, SonarReading};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, SQRT_2};

/// Parameters of the beam model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BeamModelConfig {
    /// Weight of the measurement-noise Gaussian (default 0.75).
    pub z_hit: f64,
    /// Weight of unexpected short readings (default 0.1).
    pub z_short: f64,
    /// Weight of max-range (no-echo) readings (default 0.1).
    pub z_max: f64,
    /// Weight of uniform random readings (default 0.05).
    pub z_rand: f64,
    /// Standard deviation of the hit Gaussian in metres (default 0.05).
    pub sigma_hit_m: f64,
    /// Rate of the exponential for short readings, per metre (default 1.0).
    pub lambda_short_per_m: f64,
    /// Rays cast across the cone to find the expected range (default 5).
    pub rays: usize,
    /// Angle between the outermost rays in degrees; `None` spans the sensor's full opening. The
    /// seed used 3 rays over 5 degrees (-2.5, 0, +2.5).
    pub ray_spread_deg: Option<f64>,
}

impl Default for BeamModelConfig {
    fn default() -> Self {
        Self {
            z_hit: 0.75,
            z_short: 0.1,
            z_max: 0.1,
            z_rand: 0.05,
            sigma_hit_m: 0.05,
            lambda_short_per_m: 1.0,
            rays: 5,
            ray_spread_deg: None,
        }
    }
}

/// The beam model with normalized weights.
#[derive(Debug, Clone)]
pub struct BeamModel {
    z_hit: f64,
    z_short: f64,
    z_max: f64,
    z_rand: f64,
    sigma_hit_m: f64,
    lambda_short_per_m: f64,
    rays: usize,
    ray_spread_rad: Option<f64>,
}

/// Standard normal cumulative distribution.
fn normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + libm::erf(x / SQRT_2))
}

impl BeamModel {
    /// Builds the model; mixture weights are rescaled to sum to one.
    pub fn new(config: &BeamModelConfig) -> Self {
        let sum = config.z_hit + config.z_short + config.z_max + config.z_rand;
        Self {
            z_hit: config.z_hit / sum,
            z_short: config.z_short / sum,
            z_max: config.z_max / sum,
            z_rand: config.z_rand / sum,
            sigma_hit_m: config.sigma_hit_m,
            lambda_short_per_m: config.lambda_short_per_m,
            rays: config.rays.max(1),
            ray_spread_rad: config.ray_spread_deg.map(f64::to_radians),
        }
    }

    /// The expected range of a sensor at `world_from_sensor`: the minimum over the cone's rays.
    pub fn expected_range_m(&self, grid: &OccupancyGrid, world_from_sensor: &Pose2, mount: &SonarMount) -> f64 {
        let spread = self.ray_spread_rad.unwrap_or(mount.opening_rad);
        let mut best = mount.max_range_m;
        for k in 0..self.rays {
            let offset = if self.rays == 1 { 0.0 } else { -0.5 * spread + spread * k as f64 / (self.rays - 1) as f64 };
            let angle = world_from_sensor.yaw_rad + offset;
            let r = cast_ray(grid, world_from_sensor.x_m, world_from_sensor.y_m, angle, best);
            best = best.min(r);
        }
        best
    }

    /// The likelihood `p(z | z*)` of a measured range given the expected range (both in metres).
    pub fn likelihood(&self, z_m: f64, expected_m: f64, max_range_m: f64) -> f64 {
        let z = z_m.clamp(0.0, max_range_m);
        let in_range = (0.0..=max_range_m).contains(&z_m);
        // p_hit: Gaussian truncated to [0, z_max], renormalized by eta = 1 / (Phi(b) - Phi(a)).
        let p_hit = if in_range {
            let s = self.sigma_hit_m;
            let mass = normal_cdf((max_range_m - expected_m) / s) - normal_cdf(-expected_m / s);
            let density = (-0.5 * ((z - expected_m) / s).powi(2)).exp() / (s * (2.0 * PI).sqrt());
            if mass > 1e-12 { density / mass } else { 0.0 }
        } else {
            0.0
        };
        // p_short: exponential on [0, z*], renormalized by eta = 1 / (1 - exp(-lambda z*)).
        let p_short = if z <= expected_m && expected_m > 0.0 {
            let l = self.lambda_short_per_m;
            l * (-l * z).exp() / (1.0 - (-l * expected_m).exp())
        } else {
            0.0
        };
        let p_max = if z_m >= max_range_m { 1.0 } else { 0.0 };
        let p_rand = if in_range { 1.0 / max_range_m } else { 0.0 };
        self.z_hit * p_hit + self.z_short * p_short + self.z_max * p_max + self.z_rand * p_rand
    }

    /// Log-likelihood of one reading of a sensor at `world_from_sensor` in `grid`.
    pub fn log_likelihood(
        &self,
        grid: &OccupancyGrid,
        world_from_sensor: &Pose2,
        mount: &SonarMount,
        reading: SonarReading,
    ) -> f64 {
        let z = reading.range_m().unwrap_or(mount.max_range_m).min(mount.max_range_m);
        let expected = self.expected_range_m(grid, world_from_sensor, mount);
        self.likelihood(z, expected, mount.max_range_m).max(f64::MIN_POSITIVE).ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::Cell;
    use crate::occupancy_grid::GridConfig;
    use crate::tile::TilePool;

    fn model() -> BeamModel {
        BeamModel::new(&BeamModelConfig {
            z_hit: 0.7,
            z_short: 0.1,
            z_max: 0.1,
            z_rand: 0.1,
            sigma_hit_m: 0.1,
            lambda_short_per_m: 1.0,
            rays: 5,
            ray_spread_deg: None,
        })
    }

    /// z = z* = 1 m, sigma 0.1, z_max 4: the truncation mass is Phi(30) - Phi(-10) = 1, so
    /// p_hit = 1 / (0.1 sqrt(2 pi)) = 3.989423; p_short = e^-1 / (1 - e^-1) = 0.581977;
    /// p_rand = 0.25. p = 0.7 * 3.989423 + 0.1 * 0.581977 + 0.1 * 0.25 = 2.875794.
    #[test]
    fn likelihood_by_hand_at_the_expected_range() {
        let p = model().likelihood(1.0, 1.0, 4.0);
        assert!((p - 2.875794).abs() < 1e-5, "{p}");
    }

    /// A reading beyond the expected range gets no p_short: z = 1.2, z* = 1:
    /// p_hit = 3.989423 * exp(-2) = 0.539910; p = 0.7 * 0.539910 + 0.1 * 0.25 = 0.402937.
    #[test]
    fn likelihood_by_hand_beyond_expected() {
        let p = model().likelihood(1.2, 1.0, 4.0);
        assert!((p - 0.402937).abs() < 1e-5, "{p}");
    }

    /// The truncation normalizer matters near zero: z* = 0, the Gaussian keeps half its mass, so
    /// p_hit(0) = 2 * 3.989423; p_short = 0 (z* = 0). p = 0.7 * 7.978846 + 0.025 = 5.610192.
    #[test]
    fn hit_normalizer_near_zero_range() {
        let p = model().likelihood(0.0, 0.0, 4.0);
        assert!((p - 5.610192).abs() < 1e-5, "{p}");
    }

    /// A max-range reading: p_max = 1 and p_rand = 1/4; with z* = 4 also p_hit = 0.5 * 3.989 / 0.5
    /// renormalized (half the Gaussian is cut): 3.989423 / 0.5 = 7.978846, and p_short(4 | 4) =
    /// e^-4 / (1 - e^-4) = 0.018657.
    /// p = 0.7 * 7.978846 + 0.1 * 0.018657 + 0.1 + 0.025 = 5.712058.
    #[test]
    fn max_range_reading() {
        let p = model().likelihood(4.0, 4.0, 4.0);
        assert!((p - 5.712058).abs() < 1e-5, "{p}");
    }

    #[test]
    fn density_integrates_to_one_over_the_range() {
        // The continuous part integrates to z_hit + z_short + z_rand; the point mass adds z_max.
        let m = model();
        let n = 40_000;
        let dz = 4.0 / n as f64;
        let integral: f64 = (0..n).map(|i| m.likelihood((i as f64 + 0.5) * dz, 1.5, 4.0) * dz).sum();
        assert!((integral - 0.9).abs() < 1e-3, "{integral}");
    }

    #[test]
    fn expected_range_is_min_over_the_cone() {
        let pool = TilePool::new(16);
        let mut g = OccupancyGrid::new(&GridConfig { resolution_m: 0.1, ..GridConfig::default() });
        // A wall at x = 2.0 and a small post at 1.0 m, 10 degrees off axis (y = tan(10) * 1 = 0.176).
        for iy in -20..20 {
            g.set_log_odds(Cell::new(20, iy), 3.0, &pool);
        }
        g.set_log_odds(Cell::new(10, 1), 3.0, &pool);
        let mount = SonarMount { opening_rad: 30f64.to_radians(), ..SonarMount::default() };
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let wide = model();
        assert!((wide.expected_range_m(&g, &pose, &mount) - 1.0 / 7.5f64.to_radians().cos()).abs() < 1e-9);
        // The seed's narrow 3-ray cone misses the post and sees the wall.
        let narrow =
            BeamModel::new(&BeamModelConfig { rays: 3, ray_spread_deg: Some(5.0), ..BeamModelConfig::default() });
        assert!((narrow.expected_range_m(&g, &pose, &mount) - 2.0).abs() < 1e-2);
    }
}
