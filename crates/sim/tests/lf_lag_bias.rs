//! The measurement behind the likelihood field's default of 3 arc endpoints (see
//! `slam_core::likelihood_field`): on the loop world, with a perfect map built along the true path,
//! the posterior mean over a 9 x 9 x 9 grid of pose offsets (1 cm, 1 cm, 0.01 rad) is averaged over
//! the forward steps. With the textbook single endpoint it lags behind the true pose.
//!
//! Run with `cargo test --release -p sim --test lf_lag_bias -- --ignored --nocapture`.

use sim::{SimCrawler, SimCrawlerConfig, World};
use slam_core::likelihood_field::{LikelihoodField, LikelihoodFieldConfig};
use slam_core::motion_model::MotionNoiseConfig;
use slam_core::sensor_model::SensorModel;
use slam_core::{FilterConfig, ParticleFilter, Pose2};
use std::path::Path;

/// Mean posterior offset (along-track m, cross-track m, yaw rad) with `arc_points` endpoints.
fn mean_offset(arc_points: usize) -> (f64, f64, f64) {
    let world = World::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/loop.toml")).unwrap();
    let geometry = world.crawler.clone().unwrap_or_default();
    let start = world.start_pose(None, geometry.radius_m);
    let trajectory = world.trajectory.clone().unwrap();
    let mut sim_config = SimCrawlerConfig::noise_free();
    sim_config.sonar_sigma_m = 0.01;
    sim_config.sonar_sigma_per_m = 0.01;
    let mut crawler = SimCrawler::new(world, geometry.clone(), start, sim_config, 1);
    // One noise-free particle maps along the true path.
    let mut mapper_config = FilterConfig { particles: 1, ..FilterConfig::default() };
    mapper_config.motion = MotionNoiseConfig {
        translation_sigma_per_m: 0.0,
        translation_sigma_floor_m: 0.0,
        yaw_sigma_per_rad: 0.0,
        yaw_sigma_per_m: 0.0,
        yaw_sigma_floor_rad: 0.0,
    };
    mapper_config.imu.enabled = false;
    let mut mapper = ParticleFilter::new(mapper_config, geometry.clone(), start, 1).unwrap();
    mapper.integrate_first_scan(&[], &crawler.read_sonars());
    let lf = LikelihoodFieldConfig { arc_points, ..LikelihoodFieldConfig::default() };
    let model = SensorModel::LikelihoodField(LikelihoodField::new(&lf, 0.05, 4.0));
    let (mut sum, mut n) = ((0.0, 0.0, 0.0), 0.0);
    for (k, cmd) in trajectory.cycle(600).enumerate() {
        crawler.execute(cmd);
        let sonar = crawler.read_sonars();
        if cmd.dx_m > 0.0 && k > 5 {
            let truth = crawler.true_pose();
            let map = &mapper.particles()[0].map;
            let mut scored = Vec::new();
            for ia in -4..=4 {
                for ic in -4..=4 {
                    for iy in -4..=4 {
                        let (a, c, y) = (ia as f64 * 0.01, ic as f64 * 0.01, iy as f64 * 0.01);
                        let pose = truth.compose(&Pose2::new(a, c, y));
                        scored.push((model.scan_log_likelihood(map, &pose, &geometry.sonars, &sonar), a, c, y));
                    }
                }
            }
            let max = scored.iter().map(|s| s.0).fold(f64::NEG_INFINITY, f64::max);
            let z: f64 = scored.iter().map(|s| (s.0 - max).exp()).sum();
            for (l, a, c, y) in scored {
                let w = (l - max).exp() / z;
                sum = (sum.0 + w * a, sum.1 + w * c, sum.2 + w * y);
            }
            n += 1.0;
        }
        mapper.step(&cmd, &[], &sonar);
    }
    (sum.0 / n, sum.1 / n, sum.2 / n)
}

#[test]
#[ignore = "a measurement (about 10 s in release), not a check; see the module doc"]
fn likelihood_field_lag_bias() {
    let one = mean_offset(1);
    let three = mean_offset(3);
    eprintln!("1 endpoint: along {:+.4} m, cross {:+.4} m, yaw {:+.4} rad", one.0, one.1, one.2);
    eprintln!("3 endpoints: along {:+.4} m, cross {:+.4} m, yaw {:+.4} rad", three.0, three.1, three.2);
    assert!(three.0.abs() < one.0.abs(), "3 endpoints lag less than 1");
}
