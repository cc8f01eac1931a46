//! End-to-end behaviour of the particle filter in a small room: it beats dead reckoning under
//! drift, and it is bit-for-bit deterministic whatever the thread count.

mod common;

use slam_core::metrics::trajectory_errors;
use slam_core::{
    Cell, CrawlerGeometry, FilterConfig, ImuReading, MotionCommand, ParticleFilter, Pose2, SensorModelKind,
};

struct Run {
    truth: Vec<Pose2>,
    dead_reckoning: Vec<Pose2>,
    estimate: Vec<Pose2>,
}

/// The robot veers: each forward step of 4 cm turns it 0.3 degrees to the left (7.5 deg/m) and pushes it 2 mm sideways
/// more than commanded. The IMU is off, so only the sonars can correct this.
fn run(model: SensorModelKind, particles: usize, threads: usize, seed: u64) -> Run {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let room = common::Room::new(2.0, 1.5);
        let geometry = CrawlerGeometry::default();
        let mut config = FilterConfig { particles, model, ..FilterConfig::default() };
        config.imu.enabled = false;
        let start = Pose2::new(-0.5, -0.5, 0.0);
        let mut filter = ParticleFilter::new(config, geometry.clone(), start, seed).unwrap();
        let (mut truth, mut dr) = (start, start);
        let mut sonar = Vec::new();
        common::read(&room, &truth, &geometry, &mut sonar);
        filter.integrate_first_scan(&[], &sonar);
        let mut out = Run { truth: vec![], dead_reckoning: vec![], estimate: vec![] };
        for step in 0..160 {
            let cmd = common::command(step);
            let actual = if cmd.dx_m > 0.0 { MotionCommand::new(cmd.dx_m, 0.002, 0.3f64.to_radians()) } else { cmd };
            truth = actual.apply(&truth);
            dr = cmd.apply(&dr);
            common::read(&room, &truth, &geometry, &mut sonar);
            let s = filter.step(&cmd, &[] as &[ImuReading], &sonar);
            out.truth.push(truth);
            out.dead_reckoning.push(dr);
            out.estimate.push(s.estimate.mean);
        }
        out
    })
}

#[test]
fn likelihood_field_beats_dead_reckoning_under_drift() {
    let r = run(SensorModelKind::LikelihoodField, 200, 2, 1);
    let dr = trajectory_errors(&r.dead_reckoning, &r.truth, true);
    let est = trajectory_errors(&r.estimate, &r.truth, true);
    eprintln!("ATE filter {:.3} m, dead reckoning {:.3} m", est.ate_rmse_m, dr.ate_rmse_m);
    assert!(
        est.ate_rmse_m < 0.5 * dr.ate_rmse_m,
        "filter ATE {:.3} m vs dead reckoning {:.3} m",
        est.ate_rmse_m,
        dr.ate_rmse_m
    );
}

#[test]
fn beam_model_beats_dead_reckoning_under_drift() {
    let r = run(SensorModelKind::Beam, 200, 2, 1);
    let dr = trajectory_errors(&r.dead_reckoning, &r.truth, true);
    let est = trajectory_errors(&r.estimate, &r.truth, true);
    eprintln!("ATE filter {:.3} m, dead reckoning {:.3} m", est.ate_rmse_m, dr.ate_rmse_m);
    assert!(
        est.ate_rmse_m < 0.7 * dr.ate_rmse_m,
        "filter ATE {:.3} m vs dead reckoning {:.3} m",
        est.ate_rmse_m,
        dr.ate_rmse_m
    );
}

#[test]
fn identical_estimates_for_one_and_two_threads() {
    for model in [SensorModelKind::LikelihoodField, SensorModelKind::Beam] {
        let a = run(model, 50, 1, 9);
        let b = run(model, 50, 2, 9);
        assert_eq!(a.estimate, b.estimate, "{model:?}");
        let c = run(model, 50, 2, 10);
        assert_ne!(a.estimate, c.estimate, "another seed gives another run");
    }
}

/// Every cell of two maps over the union of what they wrote, bit for bit.
fn same_map(a: &slam_core::OccupancyGrid, b: &slam_core::OccupancyGrid) -> bool {
    let (Some((a0, a1)), Some((b0, b1))) = (a.written_bounds(), b.written_bounds()) else {
        return a.written_bounds() == b.written_bounds();
    };
    let (x0, y0, x1, y1) = (a0.ix.min(b0.ix), a0.iy.min(b0.iy), a1.ix.max(b1.ix), a1.iy.max(b1.iy));
    (y0..=y1).all(|iy| {
        (x0..=x1).all(|ix| a.log_odds(Cell::new(ix, iy)).to_bits() == b.log_odds(Cell::new(ix, iy)).to_bits())
    })
}

/// A clone continues exactly as the original (the replay timeline's checkpoints rely on it), and
/// the two never see each other's writes although their maps share tiles.
#[test]
fn a_clone_continues_exactly_as_the_original() {
    let room = common::Room::new(2.0, 1.5);
    let geometry = CrawlerGeometry::default();
    let config = FilterConfig { particles: 40, ..FilterConfig::default() };
    let start = Pose2::new(-0.5, -0.5, 0.0);
    let mut original = ParticleFilter::new(config, geometry.clone(), start, 4).unwrap();
    let mut truth = start;
    let mut sonar = Vec::new();
    common::read(&room, &truth, &geometry, &mut sonar);
    original.integrate_first_scan(&[], &sonar);
    let mut inputs = Vec::new();
    for step in 0..140 {
        let cmd = common::command(step);
        truth = cmd.apply(&truth);
        common::read(&room, &truth, &geometry, &mut sonar);
        inputs.push((cmd, sonar.clone()));
    }
    for (cmd, sonar) in &inputs[..60] {
        original.step(cmd, &[], sonar);
    }
    let mut clone = original.clone();
    // The clone runs ahead first: if it wrote into a shared tile, the original would see it.
    let ahead: Vec<_> = inputs[60..].iter().map(|(cmd, sonar)| clone.step(cmd, &[], sonar)).collect();
    let behind: Vec<_> = inputs[60..].iter().map(|(cmd, sonar)| original.step(cmd, &[], sonar)).collect();
    assert_eq!(ahead, behind);
    assert_eq!(clone.steps(), original.steps());
    assert_eq!(clone.weights(), original.weights());
    for (a, b) in clone.particles().iter().zip(original.particles()) {
        assert_eq!(a.pose, b.pose);
        assert_eq!(a.log_weight.to_bits(), b.log_weight.to_bits());
        assert!(same_map(&a.map, &b.map));
    }
    assert!(ahead.iter().any(|s| s.resampled), "the run resampled (maps were shared and rewritten)");
}

/// With `map_update.min_travel_m = 0.1` and `min_rotation_rad = 0.3`, 4 cm steps update the maps
/// at every third step (0.04, 0.08 < 0.1, then 0.12), a 0.35 rad turn at once, a 0.2 rad turn
/// not; the maps stay exactly as they were on the steps in between, and with the defaults every
/// step updates them.
#[test]
fn maps_take_in_readings_after_the_configured_travel_or_turn() {
    let room = common::Room::new(2.0, 1.5);
    let geometry = CrawlerGeometry::default();
    let start = Pose2::new(-0.5, -0.5, 0.0);
    let mut config = FilterConfig { particles: 8, ..FilterConfig::default() };
    config.map_update.min_travel_m = 0.1;
    config.map_update.min_rotation_rad = 0.3;
    let mut gated = ParticleFilter::new(config, geometry.clone(), start, 3).unwrap();
    let mut every_step =
        ParticleFilter::new(FilterConfig { particles: 8, ..FilterConfig::default() }, geometry.clone(), start, 3)
            .unwrap();
    let mut sonar = Vec::new();
    let mut truth = start;
    common::read(&room, &truth, &geometry, &mut sonar);
    gated.integrate_first_scan(&[], &sonar);
    every_step.integrate_first_scan(&[], &sonar);
    let forward = MotionCommand::new(0.04, 0.0, 0.0);
    let commands =
        [forward, forward, forward, forward, MotionCommand::new(0.0, 0.0, 0.35), MotionCommand::new(0.0, 0.0, 0.2)];
    let mut updated = Vec::new();
    for cmd in &commands {
        truth = cmd.apply(&truth);
        common::read(&room, &truth, &geometry, &mut sonar);
        let before: Vec<_> = gated.particles().iter().map(|p| p.map.clone()).collect();
        let s = gated.step(cmd, &[] as &[ImuReading], &sonar);
        updated.push(s.map_updated);
        if !s.map_updated {
            // Resampling may reorder the particles; every map after the step is one of the maps before.
            for p in gated.particles() {
                assert!(before.iter().any(|m| same_map(m, &p.map)), "a map changed on a step without map update");
            }
        }
        assert!(every_step.step(cmd, &[] as &[ImuReading], &sonar).map_updated);
    }
    // Travel 0.04, 0.08, 0.12 (update, restart), 0.04; turn 0.35 (update); turn 0.2 (no update).
    assert_eq!(updated, [false, false, true, false, true, false]);

    // A limit of 0 is no trigger: with only the travel limit set, turning alone never updates.
    let mut config = FilterConfig { particles: 8, ..FilterConfig::default() };
    config.map_update.min_travel_m = 0.1;
    let mut travel_only = ParticleFilter::new(config, geometry.clone(), start, 3).unwrap();
    let turn = MotionCommand::new(0.0, 0.0, 0.5);
    let updated: Vec<bool> = [turn, turn, forward, forward, forward]
        .iter()
        .map(|cmd| travel_only.step(cmd, &[], &sonar).map_updated)
        .collect();
    assert_eq!(updated, [false, false, false, false, true]);
}

#[test]
fn a_negative_map_update_distance_is_refused() {
    let mut config = FilterConfig::default();
    config.map_update.min_travel_m = -0.1;
    let err = ParticleFilter::new(config, CrawlerGeometry::default(), Pose2::new(0.0, 0.0, 0.0), 1).err();
    assert!(err.expect("refused").to_string().contains("map_update.min_travel_m"));
}
