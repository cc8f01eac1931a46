//! The grid-based Rao-Blackwellized particle filter: every particle carries a pose and its own map.

use crate::beam_model::{BeamModel, BeamModelConfig};
use crate::estimate::{PoseEstimate, estimate_pose};
use crate::imu_fusion::{ImuFusion, ImuFusionConfig};
use crate::inverse_sonar::{InverseSonarConfig, InverseSonarModel};
use crate::likelihood_field::{LikelihoodField, LikelihoodFieldConfig};
use crate::motion::MotionCommand;
use crate::motion_model::{MotionModel, MotionNoiseConfig};
use crate::occupancy_grid::{GridConfig, OccupancyGrid};
use crate::pose::Pose2;
use crate::resampling::{ResamplingConfig, effective_sample_size, resample};
use crate::rng::{RESAMPLING_STREAM, stream_rng};
use crate::sensor_model::{SensorModel, SensorModelKind};
use crate::sensors::{CrawlerGeometry, ImuReading, SonarMount, SonarReading};
use crate::tile::{TilePool, log_odds_to_steps};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Everything that defines a filter. TOML sections mirror the fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterConfig {
    /// Number of particles (default 100).
    pub particles: usize,
    /// Measurement model (default likelihood field).
    pub model: SensorModelKind,
    /// Beam model parameters.
    pub beam: BeamModelConfig,
    /// Likelihood-field parameters.
    pub likelihood_field: LikelihoodFieldConfig,
    /// Inverse sonar model for the map updates.
    pub inverse_sonar: InverseSonarConfig,
    /// Each particle's grid.
    pub grid: GridConfig,
    /// Motion noise of the prediction.
    pub motion: MotionNoiseConfig,
    /// IMU fusion.
    pub imu: ImuFusionConfig,
    /// Resampling.
    pub resampling: ResamplingConfig,
    /// How often the maps take in the readings.
    pub map_update: MapUpdateConfig,
}

/// When the particles' maps take in a step's readings. The readings of every step weight the
/// particles; the maps integrate them once the robot has moved `min_travel_m` or turned
/// `min_rotation_rad` (by the commanded motion) since the last map update, as GMapping's
/// `linearUpdate` and `angularUpdate` gate its scans. A limit of 0 is no trigger; with both at 0
/// (the defaults) the maps take in every step. The map update is most of a step's cost
/// (docs/performance.md), but updating less often cost the likelihood field accuracy there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapUpdateConfig {
    /// Distance in metres the robot must travel between map updates (default 0: no travel trigger).
    pub min_travel_m: f64,
    /// Rotation in radians that triggers a map update on its own (default 0: no rotation trigger).
    pub min_rotation_rad: f64,
}

impl Default for MapUpdateConfig {
    fn default() -> Self {
        Self { min_travel_m: 0.0, min_rotation_rad: 0.0 }
    }
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            particles: 100,
            model: SensorModelKind::LikelihoodField,
            beam: BeamModelConfig::default(),
            likelihood_field: LikelihoodFieldConfig::default(),
            inverse_sonar: InverseSonarConfig::default(),
            grid: GridConfig::default(),
            motion: MotionNoiseConfig::default(),
            imu: ImuFusionConfig::default(),
            resampling: ResamplingConfig::default(),
            map_update: MapUpdateConfig::default(),
        }
    }
}

/// A filter configuration that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A parameter is outside its valid range.
    #[error("invalid filter parameter `{name}` = {value}: {reason}")]
    Invalid {
        /// Dotted name of the parameter, as in the TOML file.
        name: &'static str,
        /// The offending value.
        value: String,
        /// What it must be.
        reason: &'static str,
    },
}

impl FilterConfig {
    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(ok: bool, name: &'static str, value: impl ToString, reason: &'static str) -> Result<(), ConfigError> {
            if ok { Ok(()) } else { Err(ConfigError::Invalid { name, value: value.to_string(), reason }) }
        }
        let pos = |x: f64| x > 0.0 && x.is_finite();
        let nonneg = |x: f64| x >= 0.0 && x.is_finite();
        check(self.particles >= 1, "particles", self.particles, "must be at least 1")?;
        check(self.particles <= 1_000_000, "particles", self.particles, "must be at most 1000000")?;
        let g = &self.grid;
        check(pos(g.resolution_m), "grid.resolution_m", g.resolution_m, "must be positive")?;
        check(
            0.0 < g.free_probability && g.free_probability <= 0.5,
            "grid.free_probability",
            g.free_probability,
            "must be in (0, 0.5]",
        )?;
        check(
            0.5 <= g.occupied_probability && g.occupied_probability < 1.0,
            "grid.occupied_probability",
            g.occupied_probability,
            "must be in [0.5, 1)",
        )?;
        check(g.min_log_odds < 0.0, "grid.min_log_odds", g.min_log_odds, "must be negative")?;
        check(g.max_log_odds > 0.0, "grid.max_log_odds", g.max_log_odds, "must be positive")?;
        // Cells hold log-odds in 16-bit steps of 1/1024 (crate::tile).
        check(g.min_log_odds >= -31.0, "grid.min_log_odds", g.min_log_odds, "must be at least -31")?;
        check(g.max_log_odds <= 31.0, "grid.max_log_odds", g.max_log_odds, "must be at most 31")?;
        let b = &self.beam;
        for (n, v) in
            [("beam.z_hit", b.z_hit), ("beam.z_short", b.z_short), ("beam.z_max", b.z_max), ("beam.z_rand", b.z_rand)]
        {
            check(nonneg(v), n, v, "must be non-negative")?;
        }
        check(
            b.z_hit + b.z_short + b.z_max + b.z_rand > 0.0,
            "beam.z_hit",
            b.z_hit,
            "mixture weights must not all be zero",
        )?;
        check(b.z_rand > 0.0 || b.z_hit > 0.0, "beam.z_rand", b.z_rand, "z_hit or z_rand must be positive")?;
        check(pos(b.sigma_hit_m), "beam.sigma_hit_m", b.sigma_hit_m, "must be positive")?;
        check(pos(b.lambda_short_per_m), "beam.lambda_short_per_m", b.lambda_short_per_m, "must be positive")?;
        check(b.rays >= 1 && b.rays <= 64, "beam.rays", b.rays, "must be 1..=64")?;
        let l = &self.likelihood_field;
        check(nonneg(l.z_hit) && nonneg(l.z_rand), "likelihood_field.z_hit", l.z_hit, "weights must be non-negative")?;
        check(l.z_rand > 0.0, "likelihood_field.z_rand", l.z_rand, "must be positive (else log-likelihoods are -inf)")?;
        check(pos(l.sigma_hit_m), "likelihood_field.sigma_hit_m", l.sigma_hit_m, "must be positive")?;
        check(pos(l.search_radius_m), "likelihood_field.search_radius_m", l.search_radius_m, "must be positive")?;
        check(
            l.search_radius_m / g.resolution_m <= 64.0,
            "likelihood_field.search_radius_m",
            l.search_radius_m,
            "must be at most 64 cells",
        )?;
        check(l.arc_points >= 1 && l.arc_points <= 16, "likelihood_field.arc_points", l.arc_points, "must be 1..=16")?;
        let s = &self.inverse_sonar;
        check(s.occupied_log_odds > 0.0, "inverse_sonar.occupied_log_odds", s.occupied_log_odds, "must be positive")?;
        check(s.free_log_odds < 0.0, "inverse_sonar.free_log_odds", s.free_log_odds, "must be negative")?;
        check(pos(s.obstacle_depth_m), "inverse_sonar.obstacle_depth_m", s.obstacle_depth_m, "must be positive")?;
        check(
            (0.0..=s.obstacle_depth_m).contains(&s.arc_before_range_m),
            "inverse_sonar.arc_before_range_m",
            s.arc_before_range_m,
            "must be in [0, obstacle_depth_m] (the band holds the measured range)",
        )?;
        for (n, v) in [
            ("inverse_sonar.free_cone_fraction", s.free_cone_fraction),
            ("inverse_sonar.known_free_arc_factor", s.known_free_arc_factor),
            ("inverse_sonar.known_occupied_free_factor", s.known_occupied_free_factor),
        ] {
            check((0.0..=1.0).contains(&v), n, v, "must be in [0, 1]")?;
        }
        check(nonneg(s.no_echo_clear_m), "inverse_sonar.no_echo_clear_m", s.no_echo_clear_m, "must be non-negative")?;
        if let Some(v) = s.confirmed_no_echo_clear_m {
            check(nonneg(v), "inverse_sonar.confirmed_no_echo_clear_m", v, "must be non-negative and finite")?;
        }
        check(
            s.known_free_log_odds < 0.0 && s.known_free_log_odds > g.min_log_odds,
            "inverse_sonar.known_free_log_odds",
            s.known_free_log_odds,
            "must be negative and above grid.min_log_odds (no cell could fall below it)",
        )?;
        check(
            s.known_occupied_log_odds > 0.0 && s.known_occupied_log_odds < g.max_log_odds,
            "inverse_sonar.known_occupied_log_odds",
            s.known_occupied_log_odds,
            "must be positive and below grid.max_log_odds (no cell could rise above it)",
        )?;
        if let Some(v) = s.shadow_log_odds {
            // In the grid's fixed-point steps: a value that rounds to the top step lets no cell
            // rise above it.
            let (steps, max_steps) = (log_odds_to_steps(v as f32), log_odds_to_steps(g.max_log_odds as f32));
            check(
                v > 0.0 && steps < max_steps,
                "inverse_sonar.shadow_log_odds",
                v,
                "must be positive and below grid.max_log_odds by more than a fixed-point step (1/1024), else no cell could shield",
            )?;
        }
        let m = &self.motion;
        for (n, v) in [
            ("motion.translation_sigma_per_m", m.translation_sigma_per_m),
            ("motion.translation_sigma_floor_m", m.translation_sigma_floor_m),
            ("motion.yaw_sigma_per_rad", m.yaw_sigma_per_rad),
            ("motion.yaw_sigma_per_m", m.yaw_sigma_per_m),
            ("motion.yaw_sigma_floor_rad", m.yaw_sigma_floor_rad),
        ] {
            check(nonneg(v), n, v, "must be non-negative")?;
        }
        check(nonneg(self.imu.yaw_sigma_rad), "imu.yaw_sigma_rad", self.imu.yaw_sigma_rad, "must be non-negative")?;
        let gain = self.imu.bias_gain;
        check((0.0..=1.0).contains(&gain), "imu.bias_gain", gain, "must lie in 0..=1")?;
        let b0 = self.imu.initial_bias_rad_per_step;
        let bound = self.imu.bias_bound_rad_per_step();
        check(b0.is_finite(), "imu.initial_bias_rad_per_step", b0, "must be finite")?;
        check(
            gain == 0.0 || b0.abs() <= bound,
            "imu.initial_bias_rad_per_step",
            b0,
            "must not exceed the estimate's bound (imu_fusion::BIAS_LIMIT_SIGMAS x imu.yaw_sigma_rad) while the bias is estimated",
        )?;
        let u = &self.map_update;
        check(nonneg(u.min_travel_m), "map_update.min_travel_m", u.min_travel_m, "must be non-negative")?;
        check(nonneg(u.min_rotation_rad), "map_update.min_rotation_rad", u.min_rotation_rad, "must be non-negative")?;
        let r = self.resampling.neff_threshold_fraction;
        check((0.0..=1.0).contains(&r), "resampling.neff_threshold_fraction", r, "must be in [0, 1]")?;
        Ok(())
    }
}

/// One hypothesis: a pose, its (log) weight and its own map.
#[derive(Clone)]
pub struct Particle {
    /// The hypothesised pose, `world_from_robot`.
    pub pose: Pose2,
    /// Normalized log weight (the weights of all particles sum to one).
    pub log_weight: f64,
    /// This particle's occupancy grid.
    pub map: OccupancyGrid,
}

impl Particle {
    /// Integrates one reading per sonar, taken at this particle's pose, into its map;
    /// `no_echo_before[i]` tells whether sonar `i` heard no echo on the step before.
    fn integrate(
        &mut self,
        model: &InverseSonarModel,
        mounts: &[SonarMount],
        sonar: &[SonarReading],
        no_echo_before: &[bool],
        pool: &TilePool,
    ) {
        for ((mount, &reading), &before) in mounts.iter().zip(sonar).zip(no_echo_before) {
            let world_from_sensor = self.pose.compose(&mount.robot_from_sensor);
            model.integrate_after(&mut self.map, &world_from_sensor, mount, reading, before, pool);
        }
    }
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSummary {
    /// The estimate after weighting (before resampling).
    pub estimate: PoseEstimate,
    /// The effective sample size after weighting.
    pub n_eff: f64,
    /// Whether the step resampled.
    pub resampled: bool,
    /// Whether the maps took in this step's readings (see [`MapUpdateConfig`]).
    pub map_updated: bool,
    /// Index of the particle with the highest weight (after resampling: its first copy; particle 0
    /// when multinomial resampling drew no copy of it).
    pub best_index: usize,
}

/// The particle filter. See [`ParticleFilter::step`].
pub struct ParticleFilter {
    config: FilterConfig,
    geometry: CrawlerGeometry,
    seed: u64,
    step: u64,
    particles: Vec<Particle>,
    /// The other half of the resampling double buffer; its maps are kept empty between steps.
    spare: Vec<Particle>,
    weights: Vec<f64>,
    cumulative: Vec<f64>,
    indices: Vec<usize>,
    /// Per new particle: whether it is the first copy of its parent (it takes the parent's map).
    first_copy: Vec<bool>,
    /// Per old particle: whether a new particle took its map already (scratch of the resampling).
    taken: Vec<bool>,
    pool: TilePool,
    motion: MotionModel,
    imu: ImuFusion,
    sensor_model: SensorModel,
    inverse_sonar: InverseSonarModel,
    /// Commanded travel and rotation since the maps last took in readings.
    since_map_update: (f64, f64),
    /// Per sonar: whether its reading of the step before was no echo (for
    /// `inverse_sonar.confirmed_no_echo_clear_m`; false before the first scan).
    no_echo_before: Vec<bool>,
    last: Option<StepSummary>,
}

/// A copy that continues exactly as the original would: the same particles, weights, step counter,
/// IMU reference and random streams, so that stepping both on the same data gives bit-identical
/// results. The particles' maps share every tile with the original (copy-on-write: the first write
/// on either side copies just that tile), so a clone costs the particle vectors, not the cells. The
/// clone starts with an empty tile pool of the same capacity (the pool only saves allocations).
impl Clone for ParticleFilter {
    fn clone(&self) -> Self {
        Self {
            config: self.config.clone(),
            geometry: self.geometry.clone(),
            seed: self.seed,
            step: self.step,
            particles: self.particles.clone(),
            spare: self.spare.clone(),
            weights: self.weights.clone(),
            // With the capacity of the original's (a `clone` of a vector that is still empty has
            // none, and the clone's first resampling would allocate).
            cumulative: with_capacity_of(&self.cumulative, self.particles.len()),
            indices: with_capacity_of(&self.indices, self.particles.len()),
            first_copy: self.first_copy.clone(),
            taken: self.taken.clone(),
            pool: TilePool::new(self.pool.capacity()),
            motion: self.motion.clone(),
            imu: self.imu.clone(),
            sensor_model: self.sensor_model.clone(),
            inverse_sonar: self.inverse_sonar.clone(),
            since_map_update: self.since_map_update,
            no_echo_before: self.no_echo_before.clone(),
            last: self.last,
        }
    }
}

/// A copy of `v` with room for at least `capacity` elements.
fn with_capacity_of<T: Clone>(v: &[T], capacity: usize) -> Vec<T> {
    let mut copy = Vec::with_capacity(capacity.max(v.len()));
    copy.extend_from_slice(v);
    copy
}

impl ParticleFilter {
    /// A filter with all particles at `start` (the true start pose, by convention: the map frame is
    /// where the robot starts), empty maps, and equal weights.
    pub fn new(config: FilterConfig, geometry: CrawlerGeometry, start: Pose2, seed: u64) -> Result<Self, ConfigError> {
        config.validate()?;
        let n = config.particles;
        let max_range_m = geometry.sonars.iter().map(|s| s.max_range_m).fold(0.0, f64::max).max(1e-3);
        let sensor_model = match config.model {
            SensorModelKind::LikelihoodField => SensorModel::LikelihoodField(
                LikelihoodField::new(&config.likelihood_field, config.grid.resolution_m, max_range_m)
                    .with_endpoint_offset_m(config.inverse_sonar.band_centre_beyond_range_m()),
            ),
            SensorModelKind::Beam => SensorModel::Beam(BeamModel::new(&config.beam)),
        };
        let particle = Particle { pose: start, log_weight: -(n as f64).ln(), map: OccupancyGrid::new(&config.grid) };
        let mut imu = ImuFusion::new(&config.imu);
        imu.observe_estimate(start.yaw_rad);
        let no_echo_before = vec![false; geometry.sonars.len()];
        Ok(Self {
            motion: MotionModel::new(&config.motion),
            imu,
            inverse_sonar: InverseSonarModel::new(&config.inverse_sonar),
            sensor_model,
            particles: vec![particle.clone(); n],
            spare: vec![particle; n],
            weights: vec![1.0 / n as f64; n],
            cumulative: Vec::with_capacity(n),
            indices: Vec::with_capacity(n),
            first_copy: vec![false; n],
            taken: vec![false; n],
            // Room for the tiles that resampling frees and copy-on-write needs right after.
            pool: TilePool::new(64 * n + 4096),
            config,
            geometry,
            seed,
            step: 0,
            since_map_update: (0.0, 0.0),
            no_echo_before,
            last: None,
        })
    }

    /// One filter step (report 2.5): predict with the motion model (rotation from the IMU when fused),
    /// weight with the sensor model, update every particle's map (at every step by default; see
    /// [`MapUpdateConfig`]), then resample when N_eff is low.
    ///
    /// The maps take the reading before resampling, in the same pass over the particles as the
    /// weighting. That is the textbook order (weight, update, resample) and gives the same maps as
    /// updating after it: a copy has its parent's pose and map, so updating the parent and then
    /// copying it equals copying it and then updating every copy. The work is the same (one
    /// update per particle either way); done in one pass, each particle's map is written while
    /// the tiles its weighting just read are still in cache.
    pub fn step(&mut self, motion: &MotionCommand, imu: &[ImuReading], sonar: &[SonarReading]) -> StepSummary {
        self.step += 1;
        let rotation = self.imu.rotation(imu);
        self.predict(motion, rotation);
        let map_updated = self.map_update_due(motion);
        self.weight_and_update(sonar, map_updated);
        self.remember_no_echoes(sonar);
        let (estimate, n_eff, best) = self.summarize();
        self.imu.observe_estimate(estimate.mean.yaw_rad);
        let resampled = self.resample_if_needed(n_eff);
        let best_index = if resampled { self.indices.iter().position(|&i| i == best).unwrap_or(0) } else { best };
        let summary = StepSummary { estimate, n_eff, resampled, best_index, map_updated };
        self.last = Some(summary);
        summary
    }

    /// Integrates the scan taken at the start pose, before the first move, into every map, and
    /// takes the IMU's reference yaw.
    pub fn integrate_first_scan(&mut self, imu: &[ImuReading], sonar: &[SonarReading]) {
        self.imu.observe_reference(imu);
        self.update_maps(sonar);
        self.remember_no_echoes(sonar);
    }

    /// Adds the step's commanded motion to the travel since the last map update, and tells (and
    /// restarts the count) when the maps are to take in this step's readings.
    fn map_update_due(&mut self, motion: &MotionCommand) -> bool {
        let (travel_m, rotation_rad) = &mut self.since_map_update;
        *travel_m += motion.translation_m();
        *rotation_rad += motion.dyaw_rad.abs();
        let (min_travel_m, min_rotation_rad) =
            (self.config.map_update.min_travel_m, self.config.map_update.min_rotation_rad);
        let every_step = min_travel_m == 0.0 && min_rotation_rad == 0.0;
        let due = every_step
            || (min_travel_m > 0.0 && *travel_m >= min_travel_m)
            || (min_rotation_rad > 0.0 && *rotation_rad >= min_rotation_rad);
        if due {
            self.since_map_update = (0.0, 0.0);
        }
        due
    }

    fn predict(&mut self, motion: &MotionCommand, rotation: Option<(f64, f64)>) {
        let (model, seed, step) = (&self.motion, self.seed, self.step);
        self.particles.par_iter_mut().enumerate().for_each(|(i, p)| {
            let mut rng = stream_rng(seed, i as u64, step);
            p.pose = model.sample(&p.pose, motion, rotation, &mut rng);
        });
    }

    /// Weights every particle by the readings and, when `update_maps`, then integrates them into
    /// its map (the map as it was before the readings is what weights them).
    fn weight_and_update(&mut self, sonar: &[SonarReading], update_maps: bool) {
        let (model, mounts) = (&self.sensor_model, &self.geometry.sonars);
        let (inverse_sonar, pool, before) = (&self.inverse_sonar, &self.pool, &self.no_echo_before);
        self.particles.par_iter_mut().for_each(|p| {
            p.log_weight += model.scan_log_likelihood(&p.map, &p.pose, mounts, sonar);
            if update_maps {
                p.integrate(inverse_sonar, mounts, sonar, before, pool);
            }
        });
        // Normalize with log-sum-exp, serially and in index order (deterministic).
        let max = self.particles.iter().map(|p| p.log_weight).fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = self.particles.iter().map(|p| (p.log_weight - max).exp()).sum();
        let log_norm = max + sum.ln();
        for (p, w) in self.particles.iter_mut().zip(&mut self.weights) {
            p.log_weight -= log_norm;
            *w = p.log_weight.exp();
        }
    }

    fn summarize(&self) -> (PoseEstimate, f64, usize) {
        let estimate = estimate_pose(self.particles.iter().map(|p| &p.pose), &self.weights);
        let best = self
            .weights
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |acc, (i, &w)| if w > acc.1 { (i, w) } else { acc })
            .0;
        (estimate, effective_sample_size(&self.weights), best)
    }

    fn resample_if_needed(&mut self, n_eff: f64) -> bool {
        let n = self.particles.len();
        if n_eff >= self.config.resampling.neff_threshold_fraction * n as f64 {
            return false;
        }
        let mut rng = stream_rng(self.seed, RESAMPLING_STREAM, self.step);
        resample(self.config.resampling.scheme, &self.weights, &mut self.cumulative, &mut self.indices, &mut rng);
        // The first copy of each parent takes the parent's map; only the further copies share its
        // tiles. Sharing costs a reference-count increment per tile now and, when the old
        // generation lets go, a decrement, on counters that the copies of other particles
        // share too (most tiles are common to all particles): with two threads the cores fight
        // over those cache lines, and resampling was the part of the beam model's step that
        // did not speed up with the second core (docs/performance.md). The maps are the same.
        self.taken.fill(false);
        for (first, &src) in self.first_copy.iter_mut().zip(&self.indices) {
            *first = !std::mem::replace(&mut self.taken[src], true);
        }
        let (old, pool, log_w) = (&self.particles, &self.pool, -(n as f64).ln());
        let copies = self.spare.par_iter_mut().zip(self.indices.par_iter()).zip(self.first_copy.par_iter());
        copies.for_each(|((dst, &src), &first)| {
            dst.pose = old[src].pose;
            dst.log_weight = log_w;
            if !first {
                dst.map.assign_from(&old[src].map, pool);
            }
        });
        // Every further copy is made: the first copies can take their parents' maps (the spare
        // maps they leave behind are empty).
        for ((dst, &src), _) in self.spare.iter_mut().zip(&self.indices).zip(&self.first_copy).filter(|(_, f)| **f) {
            std::mem::swap(&mut dst.map, &mut self.particles[src].map);
        }
        std::mem::swap(&mut self.particles, &mut self.spare);
        // The old generation's maps let go of their tiles, so that the survivors' tiles are unique
        // again wherever no sibling shares them.
        self.spare.par_iter_mut().for_each(|p| p.map.release(pool));
        self.weights.fill(1.0 / n as f64);
        true
    }

    fn update_maps(&mut self, sonar: &[SonarReading]) {
        let (model, mounts, pool) = (&self.inverse_sonar, &self.geometry.sonars, &self.pool);
        let before = &self.no_echo_before;
        self.particles.par_iter_mut().for_each(|p| p.integrate(model, mounts, sonar, before, pool));
    }

    /// Remembers which sonars heard no echo this step, for the next step's map update. Every
    /// step counts, also one whose readings the maps skip (`map_update`): the flag is about the
    /// sonar, not the map.
    fn remember_no_echoes(&mut self, sonar: &[SonarReading]) {
        for ((before, mount), i) in self.no_echo_before.iter_mut().zip(&self.geometry.sonars).zip(0..) {
            *before = sonar.get(i).is_some_and(|r| r.is_no_echo(mount.max_range_m));
        }
    }

    /// The IMU bias the filter has estimated so far, radians per step ([`ImuFusion`]).
    pub fn imu_bias_rad_per_step(&self) -> f64 {
        self.imu.bias_rad_per_step()
    }

    /// The particles.
    pub fn particles(&self) -> &[Particle] {
        &self.particles
    }

    /// Normalized weights, one per particle.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The summary of the last step, if any.
    pub fn last_step(&self) -> Option<&StepSummary> {
        self.last.as_ref()
    }

    /// The current estimate (equal to the last step's; the start pose before the first step).
    pub fn estimate(&self) -> PoseEstimate {
        estimate_pose(self.particles.iter().map(|p| &p.pose), &self.weights)
    }

    /// The particle with the highest weight (the last step's best), for its map.
    pub fn best_particle(&self) -> &Particle {
        &self.particles[self.last.map_or(0, |s| s.best_index)]
    }

    /// The configuration.
    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// The robot geometry the filter assumes.
    pub fn geometry(&self) -> &CrawlerGeometry {
        &self.geometry
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Tops the recycling pool up to `spare_tiles` spare tiles (as far as its capacity allows), so that
    /// copy-on-write in the coming steps takes tiles from the pool instead of the allocator. Without
    /// it the pool fills by itself from the tiles that resampling frees, reaching its high-water mark
    /// after a while.
    pub fn reserve_tiles(&mut self, spare_tiles: usize) {
        while self.pool.len() < spare_tiles
            && self.pool.try_add(crate::tile::SharedTile::new(crate::tile::Tile::unknown()))
        {}
    }

    /// Spare tiles in the recycling pool right now.
    pub fn spare_tiles(&self) -> usize {
        self.pool.len()
    }

    /// Distinct tiles held by all particles, and the tiles they would hold without sharing: how
    /// much copy-on-write saves.
    pub fn tile_sharing(&self) -> (usize, usize) {
        let mut ptrs: Vec<*const crate::tile::Tile> = self.particles.iter().flat_map(|p| p.map.tile_ptrs()).collect();
        let total = ptrs.len();
        ptrs.sort_unstable();
        ptrs.dedup();
        (ptrs.len(), total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Cell;
    use crate::resampling::ResamplingScheme;

    /// Every cell of `a` and `b` over both maps' written bounds, bit for bit.
    fn same_cells(a: &OccupancyGrid, b: &OccupancyGrid) -> bool {
        let (Some((a0, a1)), Some((b0, b1))) = (a.written_bounds(), b.written_bounds()) else {
            return false;
        };
        let (x0, y0, x1, y1) = (a0.ix.min(b0.ix), a0.iy.min(b0.iy), a1.ix.max(b1.ix), a1.iy.max(b1.iy));
        (y0..=y1).all(|iy| {
            (x0..=x1).all(|ix| a.log_odds(Cell::new(ix, iy)).to_bits() == b.log_odds(Cell::new(ix, iy)).to_bits())
        })
    }

    /// Every cell of `map` over `bounds`, as values (holding no tile).
    fn cells_of(map: &OccupancyGrid, bounds: (Cell, Cell)) -> Vec<u32> {
        let (lo, hi) = bounds;
        (lo.iy..=hi.iy)
            .flat_map(|iy| (lo.ix..=hi.ix).map(move |ix| map.log_odds(Cell::new(ix, iy)).to_bits()))
            .collect()
    }

    /// The known-cell rules' parameters are checked, thresholds against the grid's clamp range
    /// (default -2 and 3.5): a threshold no cell can pass is refused, not silently idle.
    #[test]
    fn known_cell_thresholds_must_lie_inside_the_clamp_range() {
        let invalid = |edit: fn(&mut FilterConfig)| {
            let mut c = FilterConfig::default();
            edit(&mut c);
            match c.validate() {
                Err(ConfigError::Invalid { name, .. }) => name,
                other => panic!("accepted: {other:?}"),
            }
        };
        assert!(FilterConfig::default().validate().is_ok());
        assert_eq!(invalid(|c| c.inverse_sonar.known_free_log_odds = -2.0), "inverse_sonar.known_free_log_odds");
        assert_eq!(invalid(|c| c.inverse_sonar.known_free_log_odds = 0.0), "inverse_sonar.known_free_log_odds");
        assert_eq!(invalid(|c| c.inverse_sonar.known_occupied_log_odds = 3.5), "inverse_sonar.known_occupied_log_odds");
        assert_eq!(invalid(|c| c.inverse_sonar.shadow_log_odds = Some(3.5)), "inverse_sonar.shadow_log_odds");
        assert_eq!(invalid(|c| c.inverse_sonar.shadow_log_odds = Some(3.4997)), "inverse_sonar.shadow_log_odds");
        assert_eq!(invalid(|c| c.inverse_sonar.shadow_log_odds = Some(0.0)), "inverse_sonar.shadow_log_odds");
        assert_eq!(invalid(|c| c.inverse_sonar.shadow_log_odds = Some(f64::NAN)), "inverse_sonar.shadow_log_odds");
        assert_eq!(invalid(|c| c.inverse_sonar.known_free_arc_factor = 1.5), "inverse_sonar.known_free_arc_factor");
        assert_eq!(invalid(|c| c.inverse_sonar.arc_before_range_m = -0.01), "inverse_sonar.arc_before_range_m");
        assert_eq!(invalid(|c| c.inverse_sonar.arc_before_range_m = 0.09), "inverse_sonar.arc_before_range_m");
        assert_eq!(
            invalid(|c| c.inverse_sonar.known_occupied_free_factor = -0.1),
            "inverse_sonar.known_occupied_free_factor"
        );
        assert_eq!(
            invalid(|c| c.inverse_sonar.confirmed_no_echo_clear_m = Some(f64::NAN)),
            "inverse_sonar.confirmed_no_echo_clear_m"
        );
        assert_eq!(
            invalid(|c| c.inverse_sonar.confirmed_no_echo_clear_m = Some(-1.0)),
            "inverse_sonar.confirmed_no_echo_clear_m"
        );
    }

    /// A calibrated IMU bias must be finite, and within the estimate's bound (one
    /// `imu.yaw_sigma_rad`, default 0.002, per step) while the bias is estimated.
    #[test]
    fn the_initial_imu_bias_is_checked() {
        let with = |gain: f64, bias: f64| {
            let mut c = FilterConfig::default();
            (c.imu.bias_gain, c.imu.initial_bias_rad_per_step) = (gain, bias);
            c.validate().map_err(|e| e.to_string())
        };
        assert!(with(5e-4, 0.002).is_ok() && with(5e-4, -1e-4).is_ok() && with(0.0, 0.01).is_ok());
        for (gain, bias) in [(5e-4, 0.0021), (5e-4, -0.003), (0.0, f64::NAN), (0.0, f64::INFINITY)] {
            let err = with(gain, bias).expect_err("accepted");
            assert!(err.contains("imu.initial_bias_rad_per_step"), "{err}");
        }
    }

    /// The likelihood field takes its endpoints at the centre of the band the inverse sonar model
    /// maps: 0.04 m beyond the range by default (band `[z, z + 0.08]`), 0 for the centred band.
    #[test]
    fn the_likelihood_field_scores_at_the_band_centre() {
        let offset = |before: f64| {
            let mut config = FilterConfig { particles: 1, ..FilterConfig::default() };
            config.inverse_sonar.arc_before_range_m = before;
            let filter = ParticleFilter::new(config, CrawlerGeometry::default(), Pose2::default(), 1).unwrap();
            match &filter.sensor_model {
                SensorModel::LikelihoodField(lf) => lf.endpoint_offset_m(),
                SensorModel::Beam(_) => panic!("the default model is the likelihood field"),
            }
        };
        assert_eq!(offset(0.0), 0.04);
        assert_eq!(offset(0.04), 0.0);
        assert!((offset(0.06) + 0.02).abs() < 1e-15);
    }

    /// One step in the order the filter used before 2026-12-21: weight, resample, and only then
    /// update the maps of the new particles.
    fn step_updating_after_resampling(
        f: &mut ParticleFilter,
        motion: &MotionCommand,
        sonar: &[SonarReading],
    ) -> StepSummary {
        f.step += 1;
        let rotation = f.imu.rotation(&[]);
        f.predict(motion, rotation);
        f.weight_and_update(sonar, false);
        let (estimate, n_eff, best) = f.summarize();
        let resampled = f.resample_if_needed(n_eff);
        let best_index = if resampled { f.indices.iter().position(|&i| i == best).unwrap_or(0) } else { best };
        let map_updated = f.map_update_due(motion);
        if map_updated {
            f.update_maps(sonar);
        }
        // After the update: it takes the flags of the step before, as the filter's own pass does.
        f.remember_no_echoes(sonar);
        let summary = StepSummary { estimate, n_eff, resampled, best_index, map_updated };
        f.last = Some(summary);
        summary
    }

    /// Updating the maps before resampling, in the weighting's pass, leaves every pose, weight and
    /// map as updating the resampled particles after it did, for both sensor models and both
    /// resampling schemes, with map updates at every step or gated by travel (0.1 m: every third
    /// step or so), resampling at nearly every step and parents drawn several times; and each
    /// particle is weighted by its map as it was before the step's readings (weighting the
    /// updated map would change the weights and so the draws).
    #[test]
    fn updating_before_resampling_gives_the_same_filter() {
        let variants = [
            (SensorModelKind::LikelihoodField, ResamplingScheme::LowVariance, 0.0),
            (SensorModelKind::Beam, ResamplingScheme::LowVariance, 0.0),
            (SensorModelKind::LikelihoodField, ResamplingScheme::Multinomial, 0.1),
            (SensorModelKind::Beam, ResamplingScheme::Multinomial, 0.1),
        ];
        for (model, scheme, min_travel_m) in variants {
            let mut config = FilterConfig { particles: 24, model, ..FilterConfig::default() };
            config.resampling.neff_threshold_fraction = 1.0;
            config.resampling.scheme = scheme;
            config.map_update.min_travel_m = min_travel_m;
            let mut fused = ParticleFilter::new(config, CrawlerGeometry::default(), Pose2::default(), 11).unwrap();
            fused.integrate_first_scan(&[], &[SonarReading::Echo { range_m: 0.9 }; 4]);
            let mut reference = fused.clone();
            let mut skipped_updates = 0;
            let (mut resamplings, mut repeated_parents) = (0, 0);
            for k in 0..40 {
                let motion = MotionCommand::new(0.04, 0.01, if k % 10 < 5 { 0.05 } else { -0.03 });
                let sonar: Vec<SonarReading> = (0..4)
                    .map(|i| match (k + i) % 9 {
                        8 => SonarReading::NoEcho,
                        m => SonarReading::Echo { range_m: 0.5 + 0.15 * m as f64 + 0.1 * i as f64 },
                    })
                    .collect();
                let a = fused.step(&motion, &[], &sonar);
                let b = step_updating_after_resampling(&mut reference, &motion, &sonar);
                assert_eq!(a, b, "{model:?} step {k}");
                skipped_updates += usize::from(!a.map_updated);
                if a.resampled {
                    resamplings += 1;
                    let mut drawn = fused.indices.clone();
                    drawn.sort_unstable();
                    repeated_parents += usize::from(drawn.windows(2).any(|w| w[0] == w[1]));
                }
                for (i, (p, q)) in fused.particles.iter().zip(&reference.particles).enumerate() {
                    assert_eq!((p.pose, p.log_weight), (q.pose, q.log_weight), "{model:?} step {k} particle {i}");
                    assert!(same_cells(&p.map, &q.map), "{model:?} step {k}: particle {i}'s map differs");
                }
            }
            assert!(resamplings >= 30 && repeated_parents >= 30, "{model:?}: {resamplings} resamplings");
            assert_eq!(skipped_updates > 20, min_travel_m > 0.0, "{model:?}: {skipped_updates} steps without update");
        }
    }

    /// With the bias estimate on and readings that correct nothing (no echo anywhere, so the
    /// weights stay equal), the filter turns with the IMU and learns no bias from a real turn;
    /// a step's correction is measured against the rotation it was given, not against none.
    #[test]
    fn a_turn_the_sensors_do_not_dispute_is_no_imu_bias() {
        let mut config = FilterConfig { particles: 100, ..FilterConfig::default() };
        config.imu.bias_gain = 5e-3;
        let mut f = ParticleFilter::new(config, CrawlerGeometry::default(), Pose2::default(), 5).unwrap();
        let turn = [ImuReading::DeltaYaw { dyaw_rad: 0.01 }];
        let mut estimate = Pose2::default();
        for _ in 0..200 {
            estimate = f.step(&MotionCommand::new(0.0, 0.0, 0.01), &turn, &[SonarReading::NoEcho; 4]).estimate.mean;
        }
        // Each correction is the mean of 100 rotation noises (sigma 0.002 / 10 = 2e-4): the bias
        // estimate stays within a few 1e-5 of 0. Measured against the previous yaw alone, each
        // turn of 0.01 would count as a correction, and the estimate would run to its bound.
        assert!(f.imu_bias_rad_per_step().abs() < 5e-5, "{}", f.imu_bias_rad_per_step());
        assert!((estimate.yaw_rad - 2.0).abs() < 0.02, "{}", estimate.yaw_rad);
    }

    /// A no-echo reading clears `no_echo_clear_m` alone and `confirmed_no_echo_clear_m` when the
    /// same sonar heard nothing on the step before too; an echo in between starts the count again,
    /// and so does the first scan's echo.
    #[test]
    fn a_second_no_echo_in_a_row_clears_farther() {
        let mut config = FilterConfig { particles: 1, ..FilterConfig::default() };
        config.inverse_sonar.no_echo_clear_m = 1.0;
        config.inverse_sonar.confirmed_no_echo_clear_m = Some(3.0);
        let front = SonarMount::default();
        let geometry = CrawlerGeometry { radius_m: 0.08, sonars: vec![front] };
        let mut f = ParticleFilter::new(config, geometry, Pose2::default(), 3).unwrap();
        let stand = MotionCommand::new(0.0, 0.0, 0.0);
        // Cells on the axis (the pose moves by the motion floor's millimetres only).
        let at = |f: &ParticleFilter, x_m: f64| {
            let map = &f.particles[0].map;
            map.log_odds(map.geometry().cell_of(x_m, 0.0))
        };
        f.integrate_first_scan(&[], &[SonarReading::Echo { range_m: 0.5 }]);
        f.step(&stand, &[], &[SonarReading::NoEcho]);
        assert!(at(&f, 0.9) < 0.0);
        assert_eq!(at(&f, 1.5), 0.0, "a lone no-echo after an echo clears 1 m");
        f.step(&stand, &[], &[SonarReading::NoEcho]);
        assert!(at(&f, 1.5) < 0.0 && at(&f, 2.9) < 0.0, "the second in a row clears 3 m");
        assert_eq!(at(&f, 3.2), 0.0);
        // An echo at the sonar's range counts as none: the next no-echo is the third in a row.
        f.step(&stand, &[], &[SonarReading::Echo { range_m: 4.0 }]);
        let before = at(&f, 2.0);
        f.step(&stand, &[], &[SonarReading::NoEcho]);
        assert!(at(&f, 2.0) < before);
        // An echo starts the count again.
        f.step(&stand, &[], &[SonarReading::Echo { range_m: 0.3 }]);
        let before = at(&f, 2.0);
        f.step(&stand, &[], &[SonarReading::NoEcho]);
        assert_eq!(at(&f, 2.0), before, "a lone no-echo after an echo leaves 2 m alone");
        // The first scan counts: a no-echo in it confirms the first step's.
        let mut f = ParticleFilter::new(f.config.clone(), f.geometry.clone(), Pose2::default(), 3).unwrap();
        f.integrate_first_scan(&[], &[SonarReading::NoEcho]);
        assert_eq!(at(&f, 2.0), 0.0);
        f.step(&stand, &[], &[SonarReading::NoEcho]);
        assert!(at(&f, 2.0) < 0.0);
    }

    /// Resampling gives each new particle its parent's pose and map, cell for cell, whether it
    /// took the parent's map (the first copy) or shares its tiles (the others), for any order of
    /// the drawn indices; copies of one parent share their tiles, the old generation keeps no tile,
    /// and a copy that is written leaves its siblings alone. (That the first copy takes the map
    /// rather than sharing it leaves the same maps and reference counts behind; what it saves is
    /// the counting, shown by the timings in `docs/performance.md`.)
    #[test]
    fn resampling_gives_each_particle_its_parents_map() {
        for scheme in [ResamplingScheme::LowVariance, ResamplingScheme::Multinomial] {
            let mut config = FilterConfig { particles: 12, ..FilterConfig::default() };
            config.resampling.scheme = scheme;
            let mut f = ParticleFilter::new(config, CrawlerGeometry::default(), Pose2::new(0.0, 0.0, 0.0), 7).unwrap();
            // Every particle gets a map of its own: the same readings from different poses.
            for (i, p) in f.particles.iter_mut().enumerate() {
                p.pose = Pose2::new(0.1 * i as f64, -0.05 * i as f64, 0.2 * i as f64);
            }
            f.update_maps(&[SonarReading::Echo { range_m: 1.2 }; 4]);
            // The parents as values, so that resampling is free to recycle their tiles.
            let bounds: Vec<(Cell, Cell)> = f.particles.iter().map(|p| p.map.written_bounds().unwrap()).collect();
            let parents: Vec<(Pose2, Vec<u32>)> =
                f.particles.iter().zip(&bounds).map(|(p, &b)| (p.pose, cells_of(&p.map, b))).collect();
            let pool_before = f.pool.len();
            // Most of the weight on particles 2, 5 and 9: they are copied several times, most
            // others not at all.
            for (i, w) in f.weights.iter_mut().enumerate() {
                *w = if [2, 5, 9].contains(&i) { 0.3 } else { 0.1 / 9.0 };
            }
            assert!(f.resample_if_needed(0.0));
            let indices = f.indices.clone();
            assert!(indices.iter().filter(|&&i| i == 2).count() >= 2, "{indices:?}");
            assert!((0..12).any(|i| !indices.contains(&i)), "{indices:?}");
            if scheme == ResamplingScheme::Multinomial {
                assert!(!indices.is_sorted(), "the draws come in any order: {indices:?}");
            }
            assert!(f.pool.len() > pool_before, "the tiles of the parents drawn by nobody were recycled");
            for (d, &src) in indices.iter().enumerate() {
                let (new, (pose, cells)) = (&f.particles[d], &parents[src]);
                assert_eq!(new.pose, *pose, "particle {d} from {src}");
                assert_eq!(new.log_weight, -(12f64).ln());
                assert_eq!(new.map.written_bounds(), Some(bounds[src]));
                assert!(cells_of(&new.map, bounds[src]) == *cells, "particle {d}'s map is not its parent {src}'s");
                // A cell the parent wrote: 0.5 m along its first sonar's axis, in the cone's free space.
                let sensor = pose.compose(&f.geometry.sonars[0].robot_from_sensor);
                let (x_m, y_m) = (sensor.x_m + 0.5 * sensor.yaw_rad.cos(), sensor.y_m + 0.5 * sensor.yaw_rad.sin());
                let cell = new.map.geometry().cell_of(x_m, y_m);
                assert_ne!(new.map.log_odds(cell), 0.0);
                for (e, _) in indices.iter().enumerate().filter(|&(e, &s)| s == src && e != d) {
                    assert!(new.map.shares_tile_with(&f.particles[e].map, cell), "copies {d} and {e} of {src}");
                }
            }
            assert!(f.spare.iter().all(|p| p.map.written_bounds().is_none()), "the old generation let go");
            // The maps stay apart: writing into one copy leaves its sibling and the parent alone.
            let twins: Vec<usize> = (0..12).filter(|&d| indices[d] == 2).collect();
            let (a, b) = (twins[0], twins[1]);
            let before = f.particles[b].map.clone();
            let pool = &f.pool;
            f.inverse_sonar.integrate(
                &mut f.particles[a].map,
                &Pose2::new(0.3, 0.3, 1.0),
                &f.geometry.sonars[0],
                SonarReading::Echo { range_m: 0.8 },
                pool,
            );
            assert!(!same_cells(&f.particles[a].map, &f.particles[b].map));
            assert!(
                same_cells(&f.particles[b].map, &before) && cells_of(&f.particles[b].map, bounds[2]) == parents[2].1
            );
        }
    }
}
