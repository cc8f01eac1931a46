//! The simulated crawler against hand-computed answers.

use sim::{SimCrawler, SimCrawlerConfig, World};
use slam_core::{CrawlerGeometry, ImuReading, MotionCommand, Pose2, SonarReading};
use std::path::Path;

/// A 6 m x 6 m open field at 0.01 m with a wall whose west face is at x = 1, plus `extra` TOML.
fn field(extra: &str) -> World {
    let text =
        format!("resolution_m = 0.01\nmargin_m = 3.0\n[[boxes]]\nmin_m = [1.0, -3.0]\nmax_m = [1.05, 3.0]\n{extra}");
    World::from_toml_str(&text, Path::new("."), "field").unwrap()
}

fn crawler(world: World, config: SimCrawlerConfig, seed: u64) -> SimCrawler {
    SimCrawler::new(world, CrawlerGeometry::default(), Pose2::default(), config, seed)
}

fn front(c: &mut SimCrawler) -> Option<f64> {
    c.read_sonars()[0].range_m()
}

#[test]
fn front_sonar_sees_wall_at_known_distance() {
    let mut c = crawler(field(""), SimCrawlerConfig::noise_free(), 1);
    // The sensor sits 0.08 m ahead of the centre: 1.0 - 0.08.
    let r = front(&mut c).unwrap();
    assert!((r - 0.92).abs() < 1e-9, "{r}");
    // Turned 5 degrees, the ray perpendicular to the wall (bearing 0) is still inside the cone,
    // so the range is the perpendicular distance, not the distance along the axis.
    let mut c = SimCrawler::new(
        field(""),
        CrawlerGeometry::default(),
        Pose2::new(0.0, 0.0, 5f64.to_radians()),
        SimCrawlerConfig::noise_free(),
        1,
    );
    let sensor_x = 0.08 * 5f64.to_radians().cos();
    let r = front(&mut c).unwrap();
    assert!((r - (1.0 - sensor_x)).abs() < 1e-3, "{r}");
}

#[test]
fn nearest_in_cone_beats_the_axis() {
    // A small post 0.5 m from the sensor, 7 degrees off the axis (inside the 7.5 degree half cone).
    let a = 7f64.to_radians();
    let (px, py) = (0.08 + 0.5 * a.cos(), 0.5 * a.sin());
    let post = format!("[[boxes]]\ncenter_m = [{px}, {py}]\nsize_m = [0.02, 0.02]\n");
    let mut c = crawler(field(&post), SimCrawlerConfig::noise_free(), 1);
    let r = front(&mut c).unwrap();
    assert!(r > 0.48 && r < 0.5, "{r}");
    // Outside the cone (9.5 degrees, more than a cell beyond its edge) it is not seen; the wall is.
    let b = 9.5f64.to_radians();
    let (px, py) = (0.08 + 0.5 * b.cos(), 0.5 * b.sin());
    let post = format!("[[boxes]]\ncenter_m = [{px}, {py}]\nsize_m = [0.005, 0.005]\n");
    let mut c = crawler(field(&post), SimCrawlerConfig::noise_free(), 1);
    assert!((front(&mut c).unwrap() - 0.92).abs() < 1e-9);
}

#[test]
fn beyond_max_range_is_no_echo() {
    let text = "resolution_m = 0.05\nmargin_m = 0.0\n[[segments]]\nfrom_m = [-6, -6]\nto_m = [-6, 6]\n[[segments]]\nfrom_m = [6, -6]\nto_m = [6, 6]\n[[segments]]\nfrom_m = [-6, 6]\nto_m = [6, 6]\n[[segments]]\nfrom_m = [-6, -6]\nto_m = [6, -6]\n";
    let w = World::from_toml_str(text, Path::new("."), "big").unwrap();
    let mut c = crawler(w, SimCrawlerConfig::noise_free(), 1);
    assert!(c.read_sonars().iter().all(|r| *r == SonarReading::NoEcho));
}

#[test]
fn collision_stops_at_the_wall() {
    let mut c = crawler(field(""), SimCrawlerConfig::noise_free(), 1);
    let o = c.execute(MotionCommand::new(2.0, 0.0, 0.5));
    assert!(o.collided);
    let p = c.true_pose();
    // The body (radius 0.08) stops within one sub-step of touching x = 1.0.
    assert!(p.x_m <= 0.92 + 1e-9 && p.x_m > 0.92 - 0.0026, "{p:?}");
    assert!((p.yaw_rad - 0.5).abs() < 1e-12, "the turn still happens");
    assert_eq!(c.collisions(), 1);
    assert!((o.executed.dx_m - p.x_m).abs() < 1e-9);
    let o = c.execute(MotionCommand::new(-0.5, 0.0, 0.0));
    assert!(!o.collided);
    assert_eq!(c.collisions(), 1);
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let run = |seed| {
        let mut c = crawler(field(""), SimCrawlerConfig::default(), seed);
        let mut log = Vec::new();
        for i in 0..200 {
            let cmd =
                if i % 20 < 10 { MotionCommand::new(0.03, 0.0, 0.0) } else { MotionCommand::new(-0.03, 0.0, 0.1) };
            c.execute(cmd);
            log.push(format!("{:?} {:?} {:?} {:?}", c.true_pose(), c.read_sonars(), c.read_imu(), c.read_imu_delta()));
        }
        log
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn sonar_noise_dropouts_and_random_readings() {
    let mut c = crawler(field(""), SimCrawlerConfig::default(), 3);
    let n = 5_000;
    let (mut none, mut near) = (0, Vec::new());
    for _ in 0..n {
        match front(&mut c) {
            None => none += 1,
            Some(r) if (r - 0.92).abs() < 0.2 => near.push(r),
            Some(_) => {}
        }
    }
    let p_none = none as f64 / n as f64;
    assert!((p_none - 0.02).abs() < 0.008, "{p_none}");
    let mean = near.iter().sum::<f64>() / near.len() as f64;
    let sd = (near.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / near.len() as f64).sqrt();
    assert!((mean - 0.92).abs() < 0.003, "{mean}");
    assert!((sd - (0.01 + 0.01 * 0.92)).abs() < 0.003, "{sd}");
    let random = n - none - near.len();
    assert!(random > 15 && random < 110, "{random}");
}

#[test]
fn walking_straight_veers_left() {
    let mut sum = 0.0;
    let seeds = 40;
    for seed in 0..seeds {
        let mut c = SimCrawler::new(
            field(""),
            CrawlerGeometry::default(),
            Pose2::new(-2.0, 0.0, 0.0),
            SimCrawlerConfig::default(),
            seed,
        );
        for _ in 0..40 {
            c.execute(MotionCommand::new(0.05, 0.0, 0.0));
        }
        sum += c.true_pose().yaw_rad;
    }
    let mean_deg = (sum / seeds as f64).to_degrees();
    assert!(mean_deg > 2.0 && mean_deg < 6.0, "{mean_deg} deg after 2 m");
}

#[test]
fn imu_reads_yaw_and_its_change() {
    let mut c = crawler(field(""), SimCrawlerConfig::noise_free(), 1);
    c.execute(MotionCommand::new(0.0, 0.0, 0.3));
    match c.read_imu() {
        ImuReading::AbsoluteYaw { yaw_rad } => assert!((yaw_rad - 0.3).abs() < 1e-12),
        other => panic!("{other:?}"),
    }
    match c.read_imu_delta() {
        ImuReading::DeltaYaw { dyaw_rad } => assert!((dyaw_rad - 0.3).abs() < 1e-12),
        other => panic!("{other:?}"),
    }
    // A drifting bias shows in the absolute yaw but the robot does not turn.
    let cfg = SimCrawlerConfig { imu_bias_drift_rad_per_step: 1e-3, ..SimCrawlerConfig::noise_free() };
    let mut c = crawler(field(""), cfg, 1);
    for _ in 0..100 {
        c.execute(MotionCommand::new(0.0, 0.0, 0.0));
    }
    match c.read_imu() {
        ImuReading::AbsoluteYaw { yaw_rad } => assert!((yaw_rad - 0.1).abs() < 1e-9),
        other => panic!("{other:?}"),
    }
    assert_eq!(c.true_pose().yaw_rad, 0.0);
}

#[test]
fn doors_change_what_the_crawler_sees() {
    let door = "[[doors]]\nid = \"d\"\nfrom_m = [0.5, -1.0]\nto_m = [0.5, 1.0]\nthickness_m = 0.02\nopen = true\n";
    let mut c = crawler(field(door), SimCrawlerConfig::noise_free(), 1);
    assert!((front(&mut c).unwrap() - 0.92).abs() < 1e-9);
    c.world_mut().set_door_open("d", false).unwrap();
    let r = front(&mut c).unwrap();
    assert!((r - 0.41).abs() < 0.011, "{r}");
}
