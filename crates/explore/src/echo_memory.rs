//! Echoes remembered while the robot turns: an obstacle a sonar heard a few steps ago still stops
//! a step into it after a turn has taken it out of every cone.
//!
//! The four 15-degree cones leave most directions unheard, and the body is wider than the front
//! cone up to 0.6 m ahead. In the Intel building, every one of the six collisions of eight
//! exploration runs (2026-12-21 defaults) hit an obstacle that the front sonar had heard two to four
//! steps before, 2 to 19 cm away: the robot then turned by 20 to 60 degrees, which put the obstacle
//! between the cones, and stepped into it (`docs/experiments.md`, "Remembered echoes").
//!
//! Each echo is kept as points in the body frame, carried along by the commands the robot executes
//! ([`EchoMemory::moved`]), like a local costmap kept in the odometry frame: over the few steps that
//! matter, the commands are accurate to millimetres, however far the map's estimate is off. The
//! points lie across the sensor's axis at the measured range, over the cone's width and
//! [`SURFACE_BEYOND_CONE_M`] beyond either edge: the surface that returned the echo lies somewhere
//! on the cone's arc and goes on beyond the cone, as the latest readings' stop assumes of a wall
//! across the axis ([`crate::sonar_stop`]). Points on the arc alone missed the rest of a slanted
//! surface (one of the Intel collisions left after the memory came 3.5 cm beside the arc's
//! points). A point is forgotten once the robot has walked `forget_after_m` since it was heard,
//! and when a later reading proves it wrong: an echo from farther away in a cone that covers the
//! point (a sonar reports the nearest echo in its cone, so nothing was there). A reading without an
//! echo proves nothing (sonars drop echoes).
//!
//! A translation is refused when it brings the body's disc nearer to a remembered point and
//! within the stop distance of it anywhere along the step (see [`EchoMemory::allows`]). Steps
//! away from a point, or past it without coming nearer, are allowed, so the robot can always
//! leave.

use slam_core::{MotionCommand, Pose2, SonarMount, SonarReading};

/// Points kept per echo, evenly across its axis (the middle one on the axis).
pub const ECHO_POINTS: usize = 11;
/// How far beyond the cone's edges a remembered echo's surface reaches (metres): at the ranges kept
/// (up to [`MAX_KEPT_RANGE_M`]) the cone is 0 to 6.6 cm wide, and a wall or a box seen there is
/// larger.
pub const SURFACE_BEYOND_CONE_M: f64 = 0.05;
/// Echoes farther than this from their sensor are not kept (metres). A far echo's points span a
/// door (at 0.5 m the cone alone is 13 cm wide), and with echoes up to 1 m kept, points there
/// refused every step through it. Near echoes are the ones a turn takes out of sight before the
/// robot reaches them; farther ones the front sonar hears again on the way.
pub const MAX_KEPT_RANGE_M: f64 = 0.25;
/// A later echo must lie this much farther than a point for it to prove the point wrong (metres):
/// a few standard deviations of the simulated sonar's range noise (1 cm plus 1 % of the range).
const CONTRADICTION_MARGIN_M: f64 = 0.03;
/// Only a point within this share of a cone's half opening around its axis is proved wrong by it:
/// the edge of the cone is where the echo's direction is least certain.
const CONTRADICTION_HALF_OPENING_SHARE: f64 = 0.8;
/// At most this many points are kept; the oldest go first (256 echoes).
const CAPACITY: usize = 256 * ECHO_POINTS;
/// Steps that come nearer to a point by less than this (metres) pass beside it, and rounding never
/// refuses a step along a remembered wall. Walking into an obstacle comes centimetres nearer (2.3
/// cm for a 4 cm step towards a post at 45 degrees).
const APPROACH_M: f64 = 0.002;

/// One point of a remembered echo, in the body frame of now.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    x_m: f64,
    y_m: f64,
    /// [`EchoMemory::walked_m`] when the echo was heard.
    heard_at_m: f64,
}

/// The echoes of the last steps, in the body frame. See the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct EchoMemory {
    forget_after_m: f64,
    points: Vec<Point>,
    /// The length of every translation executed so far.
    walked_m: f64,
}

impl EchoMemory {
    /// A memory that forgets an echo once the robot has walked `forget_after_m` metres since it
    /// was heard; 0 (or not a positive number) keeps nothing.
    pub fn new(forget_after_m: f64) -> Self {
        let forget_after_m = if forget_after_m > 0.0 { forget_after_m } else { 0.0 };
        Self { forget_after_m, points: Vec::new(), walked_m: 0.0 }
    }

    /// Whether the memory keeps anything.
    pub fn is_enabled(&self) -> bool {
        self.forget_after_m > 0.0
    }

    /// The number of points held (each echo is [`ECHO_POINTS`] points).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Takes the readings just taken (one per mount) into account: points they prove wrong are
    /// forgotten, and their echoes within [`MAX_KEPT_RANGE_M`] are remembered. Call it once per
    /// set of readings, before the decision that they serve.
    pub fn hear(&mut self, mounts: &[SonarMount], readings: &[SonarReading]) {
        if !self.is_enabled() {
            return;
        }
        for (mount, reading) in mounts.iter().zip(readings) {
            if let Some(range_m) = echo_range_m(reading) {
                let sensor_from_robot = mount.robot_from_sensor.inverse();
                let limit_rad = CONTRADICTION_HALF_OPENING_SHARE * mount.half_opening_rad();
                self.points.retain(|p| !proved_wrong(&sensor_from_robot, limit_rad, range_m, p));
            }
        }
        for (mount, reading) in mounts.iter().zip(readings) {
            let Some(range_m) = echo_range_m(reading).filter(|&z| z <= MAX_KEPT_RANGE_M) else {
                continue;
            };
            let half_width_m = range_m * mount.half_opening_rad().tan() + SURFACE_BEYOND_CONE_M;
            for k in 0..ECHO_POINTS {
                let offset_m = half_width_m * (2.0 * k as f64 / (ECHO_POINTS - 1) as f64 - 1.0);
                let (x_m, y_m) = mount.robot_from_sensor.transform_point(range_m, offset_m);
                self.points.push(Point { x_m, y_m, heard_at_m: self.walked_m });
            }
        }
        if self.points.len() > CAPACITY {
            let excess = self.points.len() - CAPACITY;
            self.points.drain(..excess);
        }
    }

    /// The robot executed `cmd`: the points move into the new body frame, and those heard more than
    /// `forget_after_m` of walking ago are forgotten. After a command that is not finite the body
    /// frame is unknown, and everything is forgotten.
    pub fn moved(&mut self, cmd: &MotionCommand) {
        if ![cmd.dx_m, cmd.dy_m, cmd.dyaw_rad].iter().all(|v| v.is_finite()) {
            self.clear();
            return;
        }
        self.walked_m += cmd.translation_m();
        if self.points.is_empty() {
            return;
        }
        let new_from_old = Pose2::new(cmd.dx_m, cmd.dy_m, cmd.dyaw_rad).inverse();
        let (walked, forget) = (self.walked_m, self.forget_after_m);
        self.points.retain_mut(|p| {
            (p.x_m, p.y_m) = new_from_old.transform_point(p.x_m, p.y_m);
            walked - p.heard_at_m <= forget
        });
    }

    /// Whether the translation of `cmd` (body frame, before its rotation) keeps a body of
    /// `radius_m` at least `stop_m` from every remembered point it comes nearer to: for each
    /// point, the nearest the body's centre passes along the step is compared with where it starts.
    /// Rotations on the spot are always allowed.
    pub fn allows(&self, cmd: &MotionCommand, radius_m: f64, stop_m: f64) -> bool {
        self.refusing_point(cmd, radius_m, stop_m).is_none()
    }

    /// The remembered point (body frame, metres) that refuses `cmd` ([`EchoMemory::allows`]), the
    /// one the step would come nearest to; `None` when the step is allowed.
    pub fn refusing_point(&self, cmd: &MotionCommand, radius_m: f64, stop_m: f64) -> Option<(f64, f64)> {
        let (tx, ty) = (cmd.dx_m, cmd.dy_m);
        let length_sq = tx * tx + ty * ty;
        // No translation, or none that can be judged (the simulator executes non-finite commands
        // as zero).
        if length_sq == 0.0 || !length_sq.is_finite() {
            return None;
        }
        let keep_m = radius_m + stop_m;
        let mut worst: Option<(f64, (f64, f64))> = None;
        for p in &self.points {
            let start_m = p.x_m.hypot(p.y_m);
            // The point's nearest approach to the segment from the centre to the step's end.
            let along = ((p.x_m * tx + p.y_m * ty) / length_sq).clamp(0.0, 1.0);
            let nearest_m = (p.x_m - along * tx).hypot(p.y_m - along * ty);
            let refuses = nearest_m < start_m - APPROACH_M && nearest_m < keep_m;
            if refuses && worst.is_none_or(|(w, _)| nearest_m < w) {
                worst = Some((nearest_m, (p.x_m, p.y_m)));
            }
        }
        worst.map(|(_, point)| point)
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.points.clear();
    }
}

/// The range of an echo worth reasoning about (finite, positive).
fn echo_range_m(reading: &SonarReading) -> Option<f64> {
    reading.range_m().filter(|z| z.is_finite() && *z > 0.0)
}

/// Whether an echo at `range_m` from a sensor (`sensor_from_robot`: the inverse of its mount)
/// shows that nothing stood at `p`: the point lies within `limit_rad` of the cone's axis and
/// clearly nearer than the echo.
fn proved_wrong(sensor_from_robot: &Pose2, limit_rad: f64, range_m: f64, p: &Point) -> bool {
    let (x, y) = sensor_from_robot.transform_point(p.x_m, p.y_m);
    let distance_m = x.hypot(y);
    x > 0.0 && y.atan2(x).abs() <= limit_rad && distance_m + CONTRADICTION_MARGIN_M < range_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::CrawlerGeometry;

    const RADIUS_M: f64 = 0.08;
    /// The distance the sonar stop keeps from remembered echoes.
    const STOP_M: f64 = 0.01;

    fn readings(ranges: [Option<f64>; 4]) -> Vec<SonarReading> {
        ranges.iter().map(|r| r.map_or(SonarReading::NoEcho, |range_m| SonarReading::Echo { range_m })).collect()
    }

    /// A memory of 0.6 m that heard `ranges` on the default crawler (front, left, back, right).
    fn heard(ranges: [Option<f64>; 4]) -> EchoMemory {
        let mut memory = EchoMemory::new(0.6);
        memory.hear(&CrawlerGeometry::default().sonars, &readings(ranges));
        memory
    }

    /// Half the width of a remembered echo at `range_m`: the cone's half width plus the surface
    /// beyond it.
    fn half_width_m(range_m: f64) -> f64 {
        range_m * 7.5f64.to_radians().tan() + SURFACE_BEYOND_CONE_M
    }

    #[test]
    fn an_echo_is_kept_as_points_across_its_axis_in_the_body_frame() {
        // Front sonar at (0.08, 0), echo at 0.10 m: the points lie on x = 0.18, from y = -w to w,
        // w = 0.10 tan(7.5 deg) + 0.05 = 0.0632 m, 0.0126 m apart, the middle one on the axis.
        let memory = heard([Some(0.10), None, None, None]);
        assert_eq!(memory.len(), ECHO_POINTS);
        let w = half_width_m(0.10);
        assert!((w - 0.063165).abs() < 1e-6);
        for (k, p) in memory.points.iter().enumerate() {
            assert!((p.x_m - 0.18).abs() < 1e-12, "{p:?}");
            assert!((p.y_m - (-w + 2.0 * w * k as f64 / 10.0)).abs() < 1e-12, "{p:?}");
        }
        assert!(memory.points[ECHO_POINTS / 2].y_m.abs() < 1e-12);
        // The right sonar at (0, -0.08) facing -y: its echo at 0.05 m lies on y = -0.13, and its
        // first point (offset -w, the sensor's right) at x = -w: the sensor's right is the body's
        // back.
        let memory = heard([None, None, None, Some(0.05)]);
        let first = memory.points[0];
        assert!((first.y_m + 0.13).abs() < 1e-12 && (first.x_m + half_width_m(0.05)).abs() < 1e-12, "{first:?}");
        // Echoes beyond 0.25 m, no-echo readings and a disabled memory keep nothing.
        assert!(heard([Some(0.26), None, None, None]).is_empty());
        let mut off = EchoMemory::new(0.0);
        off.hear(&CrawlerGeometry::default().sonars, &readings([Some(0.1); 4]));
        assert!(off.is_empty() && !off.is_enabled());
    }

    /// The Intel collisions: the front sonar hears a post 2 cm ahead, the robot turns 45 degrees
    /// to the left, and the post is now at bearing -45 degrees, between the front and right cones.
    /// A 4 cm step straight ahead would take the body 0.3 cm into it (hand-computed below); the
    /// memory refuses it.
    #[test]
    fn a_turn_does_not_take_a_heard_obstacle_out_of_mind() {
        let mut memory = heard([Some(0.02), None, None, None]);
        memory.moved(&MotionCommand::new(0.0, 0.0, 45f64.to_radians()));
        // The axis point (0.10, 0) is now at 0.10 * (cos 45, -sin 45) = (0.0707, -0.0707).
        let axis = memory.points[ECHO_POINTS / 2];
        assert!((axis.x_m - 0.0707107).abs() < 1e-6 && (axis.y_m + 0.0707107).abs() < 1e-6);
        // After 4 cm ahead the centre is at (0.04, 0): sqrt(0.0307^2 + 0.0707^2) = 0.0771 m from
        // it, 0.077 - 0.08 < 0: into the post.
        let ahead = MotionCommand::new(0.04, 0.0, 0.0);
        assert!(!memory.allows(&ahead, RADIUS_M, STOP_M));
        assert!(memory.refusing_point(&ahead, RADIUS_M, STOP_M).is_some());
        // Turning on, stepping back, or to the left (away from the whole surface) is allowed.
        assert!(memory.allows(&MotionCommand::new(0.0, 0.0, 0.26), RADIUS_M, STOP_M));
        assert!(memory.allows(&MotionCommand::new(-0.04, 0.0, 0.0), RADIUS_M, STOP_M));
        assert!(memory.allows(&MotionCommand::new(0.0, 0.04, 0.0), RADIUS_M, STOP_M));
        assert_eq!(memory.refusing_point(&MotionCommand::new(0.0, 0.04, 0.0), RADIUS_M, STOP_M), None);
    }

    #[test]
    fn a_step_is_judged_by_its_nearest_approach_not_its_end() {
        // The left sonar at (0, 0.08) hears a wall 2 cm off: its points lie on y = 0.10, 2 cm from
        // the body. Walking 0.3 m along it in one step passes them at 0.10 >= 0.08 + 0.01: allowed.
        let memory = heard([None, Some(0.02), None, None]);
        assert!(memory.allows(&MotionCommand::new(0.3, 0.0, 0.0), RADIUS_M, STOP_M));
        // Heard 0.5 cm off (y = 0.085), and the robot stepped 0.1 m back since: the points lie at
        // x = 0.1 -+ 0.0507. A step of 0.2 m ahead passes the middle one at 0.085 < 0.09 half way:
        // refused, although it ends where it started from it (sqrt(0.1^2 + 0.085^2) = 0.131 m).
        let mut memory = heard([None, Some(0.005), None, None]);
        memory.moved(&MotionCommand::new(-0.1, 0.0, 0.0));
        assert!(!memory.allows(&MotionCommand::new(0.2, 0.0, 0.0), RADIUS_M, STOP_M));
        let (_, y) = memory.refusing_point(&MotionCommand::new(0.2, 0.0, 0.0), RADIUS_M, STOP_M).unwrap();
        assert!((y - 0.085).abs() < 1e-9, "{y}");
        // Shorter steps are judged by where they end: 3 cm ahead ends sqrt(0.0193^2 + 0.085^2) =
        // 0.0872 m from the nearest point (x = 0.0493), nearer than 0.09: refused; 1 cm ahead ends
        // sqrt(0.0393^2 + 0.085^2) = 0.0936 m from it: allowed.
        assert!(!memory.allows(&MotionCommand::new(0.03, 0.0, 0.0), RADIUS_M, STOP_M));
        assert!(memory.allows(&MotionCommand::new(0.01, 0.0, 0.0), RADIUS_M, STOP_M));
    }

    #[test]
    fn points_are_forgotten_after_the_walk_and_kept_while_turning() {
        let mut memory = heard([Some(0.05), None, None, None]);
        for _ in 0..24 {
            memory.moved(&MotionCommand::new(0.0, 0.0, 15f64.to_radians()));
        }
        // A full turn later the post is where it was, up to rounding.
        assert_eq!(memory.len(), ECHO_POINTS);
        let axis = memory.points[ECHO_POINTS / 2];
        assert!((axis.x_m - 0.13).abs() < 1e-9 && axis.y_m.abs() < 1e-9);
        // Walking back 0.55 m keeps it (0.6 m), 0.1 m more forgets it.
        for _ in 0..11 {
            memory.moved(&MotionCommand::new(-0.05, 0.0, 0.0));
        }
        assert_eq!(memory.len(), ECHO_POINTS);
        memory.moved(&MotionCommand::new(-0.1, 0.0, 0.0));
        assert!(memory.is_empty());
    }

    #[test]
    fn a_farther_echo_in_the_same_cone_proves_a_point_wrong_and_no_echo_does_not() {
        let mounts = CrawlerGeometry::default().sonars;
        // A stray echo 0.1 m ahead (points on x = 0.18, 1.26 cm apart); the next reading of the
        // front sonar hears 0.2 m.
        let mut memory = heard([Some(0.10), None, None, None]);
        memory.hear(&mounts, &readings([None, None, None, None]));
        assert_eq!(memory.len(), ECHO_POINTS, "a dropped echo proves nothing");
        memory.hear(&mounts, &readings([Some(0.2), None, None, None]));
        // Within 0.8 of the half opening (6 degrees: |y| <= 0.10 tan 6 deg = 0.0105 m) only the
        // middle point lies, and 0.10 + 0.03 < 0.2: it is gone. The others lie outside the cone,
        // where the reading saw nothing, and stay; the 0.2 m echo's points are new (x = 0.28).
        let near: Vec<_> = memory.points.iter().filter(|p| p.x_m < 0.2).collect();
        assert_eq!(near.len(), ECHO_POINTS - 1, "{near:?}");
        assert!(near.iter().all(|p| p.y_m.abs() > 0.0105));
        assert_eq!(memory.len(), 2 * ECHO_POINTS - 1);
        // An echo only slightly farther (within the range noise) proves nothing.
        let mut memory = heard([Some(0.10), None, None, None]);
        memory.hear(&mounts, &readings([Some(0.12), None, None, None]));
        assert_eq!(memory.len(), 2 * ECHO_POINTS);
    }

    #[test]
    fn a_command_that_is_not_finite_forgets_everything() {
        let mut memory = heard([Some(0.05), None, None, None]);
        memory.moved(&MotionCommand::new(f64::NAN, 0.0, 0.0));
        assert!(memory.is_empty());
        // The walk stays finite: an echo heard after it is forgotten after 0.6 m, not at once.
        memory.hear(&CrawlerGeometry::default().sonars, &readings([Some(0.05), None, None, None]));
        memory.moved(&MotionCommand::new(0.0, 0.0, f64::INFINITY));
        assert!(memory.is_empty());
        memory.hear(&CrawlerGeometry::default().sonars, &readings([Some(0.05), None, None, None]));
        memory.moved(&MotionCommand::new(-0.5, 0.0, 0.0));
        assert_eq!(memory.len(), ECHO_POINTS);
    }

    #[test]
    fn the_memory_holds_a_bounded_number_of_points() {
        let mounts = CrawlerGeometry::default().sonars;
        let mut memory = EchoMemory::new(0.6);
        for k in 0..1000 {
            // Nearer and nearer echoes in all four cones, so none proves another wrong.
            let z = 0.25 - 0.0002 * k as f64;
            memory.hear(&mounts, &readings([Some(z); 4]));
        }
        assert_eq!(memory.len(), CAPACITY);
    }
}
