//! The measurement behind the likelihood field's default of 3 arc endpoints (see
//! `slam_core::likelihood_field`): on the loop world, with a map built along the true path by a
//! noise-free particle, the posterior mean over a 9 x 9 x 9 grid of pose offsets (1 cm, 1 cm,
//! 0.01 rad) is averaged over the forward steps. With the textbook single endpoint it lags behind
//! the true pose. A second measurement splits the lag by sonar, on that map and on the world's own
//! raster (`docs/experiments.md`, "Where the lag comes from").
//!
//! Run with `cargo test --release -p sim --test lf_lag_bias -- --ignored --nocapture`.

use sim::{SimCrawler, SimCrawlerConfig, World};
use slam_core::likelihood_field::{LikelihoodField, LikelihoodFieldConfig};
use slam_core::motion_model::MotionNoiseConfig;
use slam_core::sensor_model::SensorModel;
use slam_core::tile::TilePool;
use slam_core::{Cell, FilterConfig, OccupancyGrid, ParticleFilter, Pose2};
use std::path::Path;

/// Which map the readings are scored against.
#[derive(Debug, Clone, Copy, PartialEq)]
enum MapSource {
    /// Built by the sonars along the true path (what a filter's particle on the true path has).
    Sonar,
    /// The world's raster: occupied cells at the upper clamp, free ones at the lower.
    World,
}

/// The world's raster as an occupancy grid.
fn world_map(world: &World, pool: &TilePool) -> OccupancyGrid {
    let mut map = OccupancyGrid::new(&slam_core::GridConfig::default());
    let (b, g) = (world.bounds(), *world.geometry());
    for iy in 0..b.height as i32 {
        for ix in 0..b.width as i32 {
            let c = Cell::new(b.min.ix + ix, b.min.iy + iy);
            let (x, y) = g.center_of(c);
            let cell = map.geometry().cell_of(x, y);
            map.set_log_odds(cell, if world.is_occupied(c) { 3.5 } else { -2.0 }, pool);
        }
    }
    map
}

/// Mean posterior offset (along-track m, cross-track m) per forward step with `arc_points`
/// endpoints: for each sonar alone (over the steps where it has an echo), then for all together.
fn mean_offsets(arc_points: usize, source: MapSource) -> Vec<(f64, f64)> {
    let world = World::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/loop.toml")).unwrap();
    let geometry = world.crawler.clone().unwrap_or_default();
    let start = world.start_pose(None, geometry.radius_m);
    let trajectory = world.trajectory.clone().unwrap();
    let pool = TilePool::new(1 << 14);
    let raster = world_map(&world, &pool);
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
    // On the sonars' map, endpoints at the band's centre, as the filter takes them (measurements in
    // the docs dated before 2026-12-21 had the band centred on the echo and the endpoint at the
    // range); on the world's raster, whose walls begin at the surface, at the range.
    let endpoint_offset_m = match source {
        MapSource::Sonar => FilterConfig::default().inverse_sonar.band_centre_beyond_range_m(),
        MapSource::World => 0.0,
    };
    let model =
        SensorModel::LikelihoodField(LikelihoodField::new(&lf, 0.05, 4.0).with_endpoint_offset_m(endpoint_offset_m));
    let n = geometry.sonars.len();
    let mut sums = vec![(0.0, 0.0, 0usize); n + 1];
    for (k, cmd) in trajectory.cycle(600).enumerate() {
        crawler.execute(cmd);
        let sonar = crawler.read_sonars();
        if cmd.dx_m > 0.0 && k > 5 {
            let truth = crawler.true_pose();
            let map = match source {
                MapSource::Sonar => &mapper.particles()[0].map,
                MapSource::World => &raster,
            };
            for (which, sum) in sums.iter_mut().enumerate() {
                let (mounts, readings) = if which < n {
                    (&geometry.sonars[which..=which], &sonar[which..=which])
                } else {
                    (&geometry.sonars[..], &sonar[..])
                };
                if which < n && readings[0].range_m().is_none_or(|z| z >= mounts[0].max_range_m) {
                    continue;
                }
                let mut scored = Vec::with_capacity(729);
                for ia in -4..=4 {
                    for ic in -4..=4 {
                        for iy in -4..=4 {
                            let (a, c, y) = (ia as f64 * 0.01, ic as f64 * 0.01, iy as f64 * 0.01);
                            let pose = truth.compose(&Pose2::new(a, c, y));
                            scored.push((model.scan_log_likelihood(map, &pose, mounts, readings), a, c));
                        }
                    }
                }
                let max = scored.iter().map(|s| s.0).fold(f64::NEG_INFINITY, f64::max);
                let z: f64 = scored.iter().map(|s| (s.0 - max).exp()).sum();
                for (l, a, c) in scored {
                    let w = (l - max).exp() / z;
                    sum.0 += w * a;
                    sum.1 += w * c;
                }
                sum.2 += 1;
            }
        }
        mapper.step(&cmd, &[], &sonar);
    }
    sums.into_iter().map(|(a, c, steps)| (a / steps.max(1) as f64, c / steps.max(1) as f64)).collect()
}

#[test]
#[ignore = "a measurement (about 10 s in release), not a check; see the module doc"]
fn likelihood_field_lag_bias() {
    let one = *mean_offsets(1, MapSource::Sonar).last().unwrap();
    let three = *mean_offsets(3, MapSource::Sonar).last().unwrap();
    eprintln!("1 endpoint: along {:+.4} m, cross {:+.4} m", one.0, one.1);
    eprintln!("3 endpoints: along {:+.4} m, cross {:+.4} m", three.0, three.1);
    assert!(three.0.abs() < one.0.abs(), "3 endpoints lag less than 1");
}

#[test]
#[ignore = "a measurement (about 20 s in release), not a check; see the module doc"]
fn likelihood_field_lag_by_sonar() {
    for source in [MapSource::Sonar, MapSource::World] {
        let offsets = mean_offsets(3, source);
        let names = ["front", "left", "rear", "right", "all four"];
        let row: Vec<String> =
            offsets.iter().zip(names).map(|((a, c), name)| format!("{name} {:+.2}/{:+.2}", 1e3 * a, 1e3 * c)).collect();
        eprintln!("{source:?} map, along/cross mm per forward step: {}", row.join(", "));
    }
}
