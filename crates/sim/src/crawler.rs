//! The simulated crawler: noisy, drifting omnidirectional motion with collisions, sonar cones
//! with noise, dropouts and random echoes, and an IMU whose yaw has noise and a drifting bias.

use crate::crawler_config::SimCrawlerConfig;
use crate::world::World;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use slam_core::angle::wrap_angle_rad;
use slam_core::{CrawlerGeometry, ImuReading, MotionCommand, Pose2, SonarReading};

/// What happened when the crawler executed a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveOutcome {
    /// Whether the move was cut short by an obstacle (the crawler stopped at the last free
    /// sub-step; the rotation was still carried out).
    pub collided: bool,
    /// The command that was asked for.
    pub commanded: MotionCommand,
    /// The motion the crawler really made, in the body frame of its previous true pose.
    pub executed: MotionCommand,
    /// The true pose after the move.
    pub true_pose: Pose2,
}

/// A simulated crawler in a world it owns (change doors and obstacles through
/// [`SimCrawler::world_mut`]). Reproducible: the same world, start, config, seed and calls give
/// the same readings.
#[derive(Debug, Clone)]
pub struct SimCrawler {
    world: World,
    geometry: CrawlerGeometry,
    config: SimCrawlerConfig,
    pose: Pose2,
    rng: ChaCha8Rng,
    collisions: usize,
    steps: usize,
    imu_bias_rad: f64,
    /// IMU yaw (true yaw + bias, noise-free) before the last move.
    imu_yaw_before_move_rad: f64,
}

impl SimCrawler {
    /// A crawler of `geometry` at `start` in `world`, with noise from `config` seeded by `seed`.
    pub fn new(world: World, geometry: CrawlerGeometry, start: Pose2, config: SimCrawlerConfig, seed: u64) -> Self {
        Self {
            world,
            geometry,
            config,
            pose: start,
            rng: ChaCha8Rng::seed_from_u64(seed),
            collisions: 0,
            steps: 0,
            imu_bias_rad: 0.0,
            imu_yaw_before_move_rad: start.yaw_rad,
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, to open doors or move obstacles while the crawler runs.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The crawler's geometry.
    pub fn geometry(&self) -> &CrawlerGeometry {
        &self.geometry
    }

    /// The noise configuration.
    pub fn config(&self) -> &SimCrawlerConfig {
        &self.config
    }

    /// The true pose (ground truth).
    pub fn true_pose(&self) -> Pose2 {
        self.pose
    }

    /// Puts the crawler somewhere else without moving through the world (a "kidnapping"); the
    /// IMU keeps its bias and sees the change of yaw.
    pub fn set_true_pose(&mut self, pose: Pose2) {
        self.pose = pose;
    }

    /// Number of moves cut short by a collision so far.
    pub fn collisions(&self) -> usize {
        self.collisions
    }

    /// Number of commands executed so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        if sigma > 0.0 && sigma.is_finite() {
            let z: f64 = self.rng.sample(StandardNormal);
            sigma * z
        } else {
            0.0
        }
    }

    /// Executes one command: noise and drift are added (report 5.1 with `w_k`), the translation is
    /// swept in sub-steps and stops at the last sub-step where the body disk is clear, then the
    /// rotation is applied. Non-finite commands are treated as zero.
    pub fn execute(&mut self, cmd: MotionCommand) -> MoveOutcome {
        let c = &self.config;
        let clean = |v: f64| if v.is_finite() { v } else { 0.0 };
        let (dx, dy, dyaw) = (clean(cmd.dx_m), clean(cmd.dy_m), clean(cmd.dyaw_rad));
        let dist = dx.hypot(dy);
        let f = if dx < 0.0 { c.backward_drift_factor } else { 1.0 };
        let (st, sr) = (
            c.translation_sigma_per_m * dist * f,
            c.rotation_sigma_per_rad * dyaw.abs() + c.rotation_sigma_per_m * dist * f,
        );
        let (drift_yaw, drift_lat) = (c.drift_yaw_rad_per_m * dx.abs() * f, c.drift_lateral_per_m * dx.abs() * f);
        let (bias_drift, bias_walk, substep) =
            (c.imu_bias_drift_rad_per_step, c.imu_bias_walk_sigma_rad, c.collision_substep_m);
        let ndx = dx + self.gauss(st);
        let ndy = dy + self.gauss(st) + drift_lat;
        let ndyaw = dyaw + self.gauss(sr) + drift_yaw;

        let before = self.pose;
        let len = ndx.hypot(ndy);
        let step = substep.min(0.25 * self.world.resolution_m()).max(1e-4);
        let n = ((len / step).ceil() as usize).max(1);
        let r = self.geometry.radius_m;
        let mut reached = (before.x_m, before.y_m);
        let mut collided = false;
        if len > 0.0 {
            for i in 1..=n {
                let t = i as f64 / n as f64;
                let p = before.transform_point(t * ndx, t * ndy);
                if self.world.disk_collides(p.0, p.1, r) {
                    collided = true;
                    break;
                }
                reached = p;
            }
        }
        self.pose = Pose2::new(reached.0, reached.1, before.yaw_rad + ndyaw);
        self.collisions += collided as usize;
        self.steps += 1;
        self.imu_yaw_before_move_rad = before.yaw_rad + self.imu_bias_rad;
        self.imu_bias_rad += bias_drift + self.gauss(bias_walk);
        let rel = before.inverse().compose(&self.pose);
        MoveOutcome {
            collided,
            commanded: cmd,
            executed: MotionCommand::new(rel.x_m, rel.y_m, rel.yaw_rad),
            true_pose: self.pose,
        }
    }

    /// One reading per sonar of the geometry, in its order.
    pub fn read_sonars(&mut self) -> Vec<SonarReading> {
        let mut out = Vec::with_capacity(self.geometry.sonars.len());
        self.read_sonars_into(&mut out);
        out
    }

    /// Like [`SimCrawler::read_sonars`], into a reused buffer (cleared first).
    pub fn read_sonars_into(&mut self, out: &mut Vec<SonarReading>) {
        out.clear();
        for k in 0..self.geometry.sonars.len() {
            let mount = self.geometry.sonars[k];
            let truth =
                self.world.nearest_in_cone(&self.pose.compose(&mount.robot_from_sensor), &mount).map(|h| h.range_m);
            let c = &self.config;
            let (p_drop, p_rand) = (c.sonar_dropout_probability, c.sonar_random_probability);
            let (s0, s1) = (c.sonar_sigma_m, c.sonar_sigma_per_m);
            let u: f64 = self.rng.random();
            let reading = if u < p_drop {
                SonarReading::NoEcho
            } else if u < p_drop + p_rand {
                let v: f64 = self.rng.random();
                SonarReading::Echo { range_m: mount.min_range_m + v * (mount.max_range_m - mount.min_range_m).max(0.0) }
            } else {
                match truth {
                    None => SonarReading::NoEcho,
                    Some(t) => {
                        let z = t + self.gauss(s0 + s1 * t);
                        if z > mount.max_range_m {
                            SonarReading::NoEcho
                        } else {
                            SonarReading::Echo { range_m: z.max(mount.min_range_m) }
                        }
                    }
                }
            };
            out.push(reading);
        }
    }

    /// The IMU's absolute yaw: true yaw + frame offset + bias + noise, wrapped to [-pi, pi).
    pub fn read_imu(&mut self) -> ImuReading {
        let noise = self.gauss(self.config.imu_yaw_sigma_rad);
        ImuReading::AbsoluteYaw {
            yaw_rad: wrap_angle_rad(self.pose.yaw_rad + self.config.imu_yaw_offset_rad + self.imu_bias_rad + noise),
        }
    }

    /// The IMU's yaw change over the last executed move (including the bias change), with noise.
    pub fn read_imu_delta(&mut self) -> ImuReading {
        let noise = self.gauss(self.config.imu_yaw_sigma_rad);
        let now = self.pose.yaw_rad + self.imu_bias_rad;
        ImuReading::DeltaYaw { dyaw_rad: wrap_angle_rad(now - self.imu_yaw_before_move_rad + noise) }
    }
}
