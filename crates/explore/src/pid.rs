//! Point-based navigation (report 5.4): a PID controller on the heading error to a goal, producing
//! bounded body-frame motion commands, and a follower for a path of waypoints.
//!
//! Per step `k`, with the robot at `(x, y, theta)` and the goal at `(x_goal, y_goal)`:
//!
//! ```text
//! phi_k       = atan2(y_goal - y, x_goal - x)
//! error_k     = angdiff(phi_k, theta_k)                 (wrapped to [-pi, pi))
//! error'_k    = angdiff(error_{k-1}, error_k)            (the seed's sign: previous minus current)
//! error_1:k   = clamp(error_1:k-1 + error_k, +-integral_limit_rad)   (anti-windup)
//! omega_k     = kp error_k + ki error_1:k + kd error'_k  (radians per step)
//! ```
//!
//! Because the seed defines the derivative as *previous minus current*, a damping derivative gain
//! is negative (the default `kd` is `-0.1`). The rotation of a command is `omega_k` clamped to
//! `+-max_turn_rad`. The translation is a forward step (body x) of
//! `min(step_m, d) * cos(error_k)` when `|error_k| <= max_walk_heading_error_rad` and zero
//! otherwise (turn on the spot first), where `d` is the distance to the goal: moving forward by at
//! most `d cos(error)` never passes the goal, so the distance to the goal never grows. With
//! `omnidirectional = true` the robot instead steps straight at the goal in the body frame
//! (`dx, dy`) by `min(step_m, d)` while the PID turns it. Within `tolerance_m` of the goal the
//! controller reports [`Steer::Arrived`].
//!
//! **Heading sweep** (`sweep_amplitude_rad = A > 0`, omnidirectional only). Four 15-degree sonar
//! cones leave most directions between their axes unseen, so a wall corner met diagonally stays
//! unseen until it lies ahead or abeam. With the sweep the PID steers to `phi_k + s_k` instead of
//! `phi_k`, where `s_k` is a triangle wave of amplitude `A` that changes by `sweep_rate_rad` per
//! command (0, r, 2r, ... A, ..., -A, ...), and the change `s_{k+1} - s_k` is fed forward into
//! `omega_k` so that the heading follows the wave without lag. The translation still goes straight
//! at the goal (its body-frame direction is `angdiff(phi_k, theta_k)`), so the path is the same and
//! only the sonars look around: with `A = 45` degrees every direction lies in some cone once per
//! period of `4 A / sweep_rate_rad` commands. Measured in exploration (`docs/experiments.md`, "The
//! occupied band behind the echo"): on the loop it collides no more often than the forward walk
//! (the omnidirectional walk without it collides more), but on the Intel building 7 of 8 sweeping
//! runs collided against 4 of 8, so it is off by default.
//!
//! A command translates first and then rotates ([`MotionCommand`]), so the translation uses the
//! heading the robot has when the command starts.

use serde::{Deserialize, Serialize};
use slam_core::angle::angle_diff_rad;
use slam_core::{Cell, CellGeometry, MotionCommand, Pose2};
use std::f64::consts::FRAC_PI_2;

/// Gains and limits of the point-based navigation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidConfig {
    /// Proportional gain on the heading error, radians of turn per radian of error (default 0.8).
    pub kp: f64,
    /// Integral gain on the accumulated heading error, per radian-step (default 0.05); it
    /// compensates a systematic veer.
    pub ki: f64,
    /// Derivative gain on `error_{k-1} - error_k` (the seed's sign), per radian (default -0.1,
    /// which damps).
    pub kd: f64,
    /// Anti-windup clamp of the accumulated error, radians (default 0.5).
    pub integral_limit_rad: f64,
    /// Largest rotation per command, radians (default 15 degrees = 0.2618).
    pub max_turn_rad: f64,
    /// Forward step length per command, metres (default 0.05).
    pub step_m: f64,
    /// Heading error above which the robot only turns, radians (default 45 degrees = 0.7854).
    pub max_walk_heading_error_rad: f64,
    /// Distance to the goal at which it counts as reached, metres (default 0.05).
    pub tolerance_m: f64,
    /// Step sideways as well as forward (the crawler is omnidirectional); default false: walk
    /// forward and turn, as the seed's trajectories do.
    pub omnidirectional: bool,
    /// Amplitude of the heading sweep around the direction to the goal, radians (module docs);
    /// needs `omnidirectional`. Default 0: no sweep.
    pub sweep_amplitude_rad: f64,
    /// Change of the heading sweep per command, radians (default 10 degrees = 0.1745).
    pub sweep_rate_rad: f64,
}

impl Default for PidConfig {
    fn default() -> Self {
        Self {
            kp: 0.8,
            ki: 0.05,
            kd: -0.1,
            integral_limit_rad: 0.5,
            max_turn_rad: 15f64.to_radians(),
            step_m: 0.05,
            max_walk_heading_error_rad: 45f64.to_radians(),
            tolerance_m: 0.05,
            omnidirectional: false,
            sweep_amplitude_rad: 0.0,
            sweep_rate_rad: 10f64.to_radians(),
        }
    }
}

impl PidConfig {
    /// Checks the limits and the sweep; the message names the offending key (under `explore.pid`).
    pub fn validate(&self) -> Result<(), String> {
        let a = self.sweep_amplitude_rad;
        if !(a.is_finite() && (0.0..=FRAC_PI_2).contains(&a)) {
            return Err(format!("explore.pid.sweep_amplitude_rad = {a}: must lie in 0..=pi/2 radians"));
        }
        if a > 0.0 {
            if !self.omnidirectional {
                return Err("explore.pid.sweep_amplitude_rad > 0 needs explore.pid.omnidirectional = true (walking \
                     forward with the heading swept would zigzag)"
                    .to_string());
            }
            let r = self.sweep_rate_rad;
            if !(r.is_finite() && r > 0.0 && r <= self.max_turn_rad) {
                return Err(format!(
                    "explore.pid.sweep_rate_rad = {r}: must be positive and at most max_turn_rad ({})",
                    self.max_turn_rad
                ));
            }
        }
        Ok(())
    }

    /// The heading sweep's offset after `k` commands, radians: a triangle wave of amplitude
    /// `sweep_amplitude_rad` and slope `sweep_rate_rad` per command, 0 at `k = 0` and rising first.
    pub fn sweep_offset_rad(&self, k: u64) -> f64 {
        let a = self.sweep_amplitude_rad;
        if a <= 0.0 {
            return 0.0;
        }
        let u = (k as f64 * self.sweep_rate_rad) % (4.0 * a);
        if u < a {
            u
        } else if u < 3.0 * a {
            2.0 * a - u
        } else {
            u - 4.0 * a
        }
    }
}

/// What the controller wants the robot to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Steer {
    /// Execute this command.
    Move(MotionCommand),
    /// The goal lies within the tolerance; no command.
    Arrived,
}

/// The PID heading controller with its state (accumulated and previous error).
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingPid {
    config: PidConfig,
    integral_rad: f64,
    previous_error_rad: Option<f64>,
    /// Commands issued, the heading sweep's phase.
    sweep_step: u64,
}

impl HeadingPid {
    /// A controller with zero state.
    pub fn new(config: PidConfig) -> Self {
        Self { config, integral_rad: 0.0, previous_error_rad: None, sweep_step: 0 }
    }

    /// The configuration.
    pub fn config(&self) -> &PidConfig {
        &self.config
    }

    /// Clears the accumulated and the previous error and restarts the heading sweep.
    pub fn reset(&mut self) {
        self.integral_rad = 0.0;
        self.previous_error_rad = None;
        self.sweep_step = 0;
    }

    /// Forgets the previous error only (call when the goal jumps, so the derivative does not
    /// kick); the integral, which learns a systematic veer, is kept.
    pub fn new_goal(&mut self) {
        self.previous_error_rad = None;
    }

    /// The accumulated heading error in radians.
    pub fn integral_rad(&self) -> f64 {
        self.integral_rad
    }

    /// One control step towards `goal_m = (x_m, y_m)` from `pose`.
    pub fn step(&mut self, pose: &Pose2, goal_m: (f64, f64)) -> Steer {
        let c = &self.config;
        let (gx, gy) = (goal_m.0 - pose.x_m, goal_m.1 - pose.y_m);
        let distance_m = gx.hypot(gy);
        if distance_m <= c.tolerance_m {
            return Steer::Arrived;
        }
        let phi = gy.atan2(gx);
        // The bearing of the goal in the body frame sets the translation; the PID steers to the
        // goal's direction plus the sweep's offset (0 without a sweep).
        let bearing = angle_diff_rad(phi, pose.yaw_rad);
        let sweep = c.sweep_offset_rad(self.sweep_step);
        let sweep_change = c.sweep_offset_rad(self.sweep_step + 1) - sweep;
        self.sweep_step += 1;
        let error = angle_diff_rad(phi + sweep, pose.yaw_rad);
        let derivative = self.previous_error_rad.map_or(0.0, |prev| angle_diff_rad(prev, error));
        self.integral_rad = (self.integral_rad + error).clamp(-c.integral_limit_rad, c.integral_limit_rad);
        self.previous_error_rad = Some(error);
        let mut omega = c.kp * error + c.ki * self.integral_rad + c.kd * derivative;
        if c.sweep_amplitude_rad > 0.0 {
            omega += sweep_change;
        }
        let dyaw = omega.clamp(-c.max_turn_rad, c.max_turn_rad);
        let length = c.step_m.min(distance_m);
        let (dx, dy) = if c.omnidirectional {
            (length * bearing.cos(), length * bearing.sin())
        } else if bearing.abs() <= c.max_walk_heading_error_rad {
            (length * bearing.cos(), 0.0)
        } else {
            (0.0, 0.0)
        };
        Steer::Move(MotionCommand::new(dx, dy, dyaw))
    }
}

/// Follows a list of waypoints in turn with a [`HeadingPid`].
#[derive(Debug, Clone, PartialEq)]
pub struct WaypointFollower {
    pid: HeadingPid,
    waypoints_m: Vec<(f64, f64)>,
    next: usize,
}

impl WaypointFollower {
    /// A follower without waypoints.
    pub fn new(config: PidConfig) -> Self {
        Self { pid: HeadingPid::new(config), waypoints_m: Vec::new(), next: 0 }
    }

    /// Replaces the waypoints (metres, map frame).
    pub fn set_waypoints(&mut self, waypoints_m: Vec<(f64, f64)>) {
        self.waypoints_m = waypoints_m;
        self.next = 0;
        self.pid.new_goal();
    }

    /// Replaces the waypoints by the centres of a path of cells.
    pub fn set_path(&mut self, path: &[Cell], geometry: &CellGeometry) {
        self.set_waypoints(path.iter().map(|c| geometry.center_of(*c)).collect());
    }

    /// Drops all waypoints.
    pub fn clear(&mut self) {
        self.set_waypoints(Vec::new());
    }

    /// The waypoints not yet reached.
    pub fn remaining(&self) -> &[(f64, f64)] {
        &self.waypoints_m[self.next..]
    }

    /// The waypoint being steered to.
    pub fn current(&self) -> Option<(f64, f64)> {
        self.waypoints_m.get(self.next).copied()
    }

    /// The controller (for its configuration and state).
    pub fn pid(&self) -> &HeadingPid {
        &self.pid
    }

    /// One control step: skips the waypoints already within the tolerance, then steers to the next;
    /// [`Steer::Arrived`] when the last one is reached (or there are none).
    pub fn step(&mut self, pose: &Pose2) -> Steer {
        while let Some(goal) = self.current() {
            match self.pid.step(pose, goal) {
                Steer::Arrived => {
                    self.next += 1;
                    self.pid.new_goal();
                }
                steer => return steer,
            }
        }
        Steer::Arrived
    }
}
