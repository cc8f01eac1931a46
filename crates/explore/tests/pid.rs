//! The PID heading controller and the waypoint follower: wrap-around, bounded commands,
//! convergence without overshoot in a simulated loop, and configuration parsing.

use explore::{ExploreConfig, HeadingPid, PidConfig, Steer, WaypointFollower};
use slam_core::{Cell, CellGeometry, MotionCommand, Pose2};
use std::f64::consts::PI;

fn command(steer: Steer) -> MotionCommand {
    match steer {
        Steer::Move(cmd) => cmd,
        Steer::Arrived => panic!("arrived too early"),
    }
}

#[test]
fn goal_behind_turns_at_most_max_turn_the_right_way() {
    let config = PidConfig::default();
    let max = config.max_turn_rad;
    // Behind and slightly left: turn left (counter-clockwise) by the limit, no step forward.
    let mut pid = HeadingPid::new(config.clone());
    let cmd = command(pid.step(&Pose2::new(0.0, 0.0, 0.0), (-1.0, 0.1)));
    assert_eq!(cmd.dyaw_rad, max);
    assert_eq!((cmd.dx_m, cmd.dy_m), (0.0, 0.0));
    // Behind and slightly right: turn right.
    let mut pid = HeadingPid::new(config.clone());
    let cmd = command(pid.step(&Pose2::new(0.0, 0.0, 0.0), (-1.0, -0.1)));
    assert_eq!(cmd.dyaw_rad, -max);
    // Across the +-pi seam: facing 175 deg, goal at -175 deg is 10 deg to the left, not 350 right.
    let mut pid = HeadingPid::new(config.clone());
    let yaw = 175f64.to_radians();
    let dir = (-175f64).to_radians();
    let cmd = command(pid.step(&Pose2::new(1.0, 1.0, yaw), (1.0 + dir.cos(), 1.0 + dir.sin())));
    assert!(cmd.dyaw_rad > 0.0 && cmd.dyaw_rad < max, "dyaw {}", cmd.dyaw_rad);
    let expected = (config.kp + config.ki) * 10f64.to_radians();
    assert!((cmd.dyaw_rad - expected).abs() < 1e-9);
    // Small heading error: walks forward by the scaled step.
    assert!((cmd.dx_m - 0.05 * 10f64.to_radians().cos()).abs() < 1e-12);
}

#[test]
fn integral_is_clamped_and_derivative_uses_the_seed_sign() {
    let config =
        PidConfig { kp: 0.0, ki: 1.0, kd: 0.0, integral_limit_rad: 0.3, max_turn_rad: 10.0, ..PidConfig::default() };
    let mut pid = HeadingPid::new(config);
    // The goal stays at +90 deg (the robot does not move): the integral saturates.
    for _ in 0..10 {
        pid.step(&Pose2::default(), (0.0, 1.0));
    }
    assert!((pid.integral_rad() - 0.3).abs() < 1e-12);
    // Derivative only: error goes 0.5 -> 0.2, error' = previous - current = 0.3.
    let mut pid = HeadingPid::new(PidConfig { kp: 0.0, ki: 0.0, kd: 1.0, max_turn_rad: 10.0, ..PidConfig::default() });
    let goal = (10.0, 0.0);
    assert_eq!(command(pid.step(&Pose2::new(0.0, 0.0, -0.5), goal)).dyaw_rad, 0.0);
    let d = command(pid.step(&Pose2::new(0.0, 0.0, -0.2), goal)).dyaw_rad;
    assert!((d - 0.3).abs() < 1e-12, "derivative {d}");
}

/// Drives the noise-free model to `goal`; returns the number of commands. Checks every command's
/// bounds and that the distance to the goal never grows (no overshoot).
fn drive(config: &PidConfig, mut pose: Pose2, goal: (f64, f64)) -> usize {
    let mut pid = HeadingPid::new(config.clone());
    let mut distance = (goal.0 - pose.x_m).hypot(goal.1 - pose.y_m);
    for k in 0..500 {
        match pid.step(&pose, goal) {
            Steer::Arrived => {
                assert!(distance <= config.tolerance_m);
                return k;
            }
            Steer::Move(cmd) => {
                assert!(cmd.dyaw_rad.abs() <= config.max_turn_rad + 1e-12);
                assert!(cmd.translation_m() <= config.step_m + 1e-12);
                pose = cmd.apply(&pose);
                let d = (goal.0 - pose.x_m).hypot(goal.1 - pose.y_m);
                assert!(d <= distance + 1e-12, "distance grew from {distance} to {d}");
                distance = d;
            }
        }
    }
    panic!("did not arrive at {goal:?}; still {distance} m away");
}

#[test]
fn converges_within_tolerance_without_overshoot() {
    for omnidirectional in [false, true] {
        let config = PidConfig { omnidirectional, ..PidConfig::default() };
        for (i, yaw_deg) in [0.0, 90.0, 180.0, -135.0, 45.0].iter().enumerate() {
            for goal in [(1.0, 0.0), (-0.7, 0.4), (0.03, -1.2), (0.2, 0.21)] {
                let start = Pose2::new(0.1 * i as f64, 0.0, yaw_deg * PI / 180.0);
                let steps = drive(&config, start, goal);
                // Straight-line steps plus at most a half turn of 15-degree rotations (and a few
                // for the controller to settle).
                let d = (goal.0 - start.x_m).hypot(goal.1 - start.y_m);
                let bound = (d / config.step_m).ceil() as usize + 12 + 10;
                assert!(steps <= bound, "{steps} steps for {d} m (bound {bound})");
            }
        }
    }
}

#[test]
fn already_at_the_goal_means_arrived() {
    let mut pid = HeadingPid::new(PidConfig::default());
    assert_eq!(pid.step(&Pose2::new(1.0, 1.0, 2.0), (1.03, 0.97)), Steer::Arrived);
}

#[test]
fn follower_walks_a_cell_path_and_skips_reached_waypoints() {
    let geometry = CellGeometry::new(0.05);
    let path: Vec<Cell> = (0..10).map(|i| Cell::new(i, 0)).chain((1..10).map(|j| Cell::new(9, j))).collect();
    let mut follower = WaypointFollower::new(PidConfig::default());
    follower.set_path(&path, &geometry);
    assert_eq!(follower.remaining().len(), 19);
    // Start on the first cell's centre: it is skipped at once.
    let mut pose = Pose2::new(0.025, 0.025, 0.0);
    let mut steps = 0;
    while let Steer::Move(cmd) = follower.step(&pose) {
        pose = cmd.apply(&pose);
        steps += 1;
        assert!(steps < 200, "follower did not finish");
        // Stays near the L-shaped path.
        assert!(pose.y_m < 0.1 || pose.x_m > 0.35, "strayed to {pose:?}");
    }
    let (gx, gy) = geometry.center_of(*path.last().unwrap());
    assert!((pose.x_m - gx).hypot(pose.y_m - gy) <= 0.05);
    assert!(follower.remaining().is_empty());
    assert_eq!(follower.step(&pose), Steer::Arrived);
}

#[test]
fn configs_parse_from_toml_with_defaults_and_reject_unknown_keys() {
    let config: ExploreConfig = toml::from_str("robot_radius_m = 0.1\n[pid]\nmax_turn_rad = 0.5\n").unwrap();
    assert_eq!(config.robot_radius_m, 0.1);
    assert_eq!(config.pid.max_turn_rad, 0.5);
    assert_eq!(config.pid.step_m, PidConfig::default().step_m);
    assert_eq!(config.steps_per_plan, 5);
    assert!(toml::from_str::<ExploreConfig>("robot_radius = 0.1").is_err());
    assert!(toml::from_str::<PidConfig>("kp = 1.0\nki_gain = 2.0").is_err());
    let round = toml::to_string(&ExploreConfig::default()).unwrap();
    assert_eq!(toml::from_str::<ExploreConfig>(&round).unwrap(), ExploreConfig::default());
}

#[test]
fn sweep_offset_is_a_triangle_wave() {
    let config = PidConfig {
        omnidirectional: true,
        sweep_amplitude_rad: 30f64.to_radians(),
        sweep_rate_rad: 10f64.to_radians(),
        ..PidConfig::default()
    };
    // 0, 10, 20, 30, 20, 10, 0, -10, -20, -30, -20, -10, 0 degrees: a period of 4 A / r = 12.
    let expected = [0.0, 10.0, 20.0, 30.0, 20.0, 10.0, 0.0, -10.0, -20.0, -30.0, -20.0, -10.0, 0.0];
    for (k, deg) in expected.iter().enumerate() {
        let got = config.sweep_offset_rad(k as u64).to_degrees();
        assert!((got - deg).abs() < 1e-9, "k = {k}: {got} degrees, expected {deg}");
        assert!((config.sweep_offset_rad(k as u64 + 12) - config.sweep_offset_rad(k as u64)).abs() < 1e-9);
    }
    assert_eq!(PidConfig::default().sweep_offset_rad(5), 0.0);
}

/// With the sweep, a long straight walk keeps stepping straight at the goal (the path is the
/// same) while the heading swings to both sides of the goal's direction by nearly the amplitude.
#[test]
fn sweep_swings_the_heading_but_walks_straight_at_the_goal() {
    let amplitude = 40f64.to_radians(); // a multiple of the default rate (10 degrees): the wave reaches it
    let config = PidConfig { omnidirectional: true, sweep_amplitude_rad: amplitude, ..PidConfig::default() };
    let goal = (3.0, 0.0);
    let mut pid = HeadingPid::new(config.clone());
    let mut pose = Pose2::new(0.0, 0.0, 0.0);
    let (mut lowest, mut highest) = (0.0f64, 0.0f64);
    let mut steps = 0;
    while let Steer::Move(cmd) = pid.step(&pose, goal) {
        assert!(cmd.dyaw_rad.abs() <= config.max_turn_rad + 1e-12);
        pose = cmd.apply(&pose);
        assert!(pose.y_m.abs() < 1e-9, "left the straight line: {pose:?}");
        lowest = lowest.min(pose.yaw_rad);
        highest = highest.max(pose.yaw_rad);
        steps += 1;
        assert!(steps < 100, "did not arrive");
    }
    assert!((pose.x_m - goal.0).abs() <= config.tolerance_m);
    // Straight steps only: the sweep costs no extra commands.
    assert_eq!(steps, (goal.0 / config.step_m).ceil() as usize - 1);
    assert!(highest > 0.9 * amplitude && highest < amplitude + 0.05, "swung left to {highest}");
    assert!(lowest < -0.9 * amplitude && lowest > -amplitude - 0.05, "swung right to {lowest}");
}

#[test]
fn sweep_needs_the_omnidirectional_walk_and_a_bounded_rate() {
    let swept = PidConfig { sweep_amplitude_rad: 0.5, ..PidConfig::default() };
    assert!(swept.validate().unwrap_err().contains("omnidirectional"));
    let too_fast = PidConfig { omnidirectional: true, sweep_rate_rad: 1.0, ..swept.clone() };
    assert!(too_fast.validate().unwrap_err().contains("sweep_rate_rad"));
    let too_wide = PidConfig { omnidirectional: true, sweep_amplitude_rad: 2.0, ..PidConfig::default() };
    assert!(too_wide.validate().unwrap_err().contains("sweep_amplitude_rad"));
    assert!(PidConfig { omnidirectional: true, ..swept }.validate().is_ok());
    let explore = ExploreConfig {
        pid: PidConfig { sweep_amplitude_rad: 0.5, ..PidConfig::default() },
        ..ExploreConfig::default()
    };
    assert!(explore.validate().is_err(), "the explore config checks its PID");
    let forgetful = ExploreConfig { remembered_goals: 0, ..ExploreConfig::default() };
    assert!(forgetful.validate().unwrap_err().contains("explore.remembered_goals"));
    assert!(ExploreConfig { remembered_goals: 4, ..ExploreConfig::default() }.validate().is_ok());
}
