//! Echoes remembered while the robot turns: an obstacle a sonar heard a few steps ago still stops
//! a step into it after a turn has taken it out of every cone.
//!
//! The four 15-degree cones leave most directions unheard, and the body is wider than the front
//! cone up to 0.6 m ahead. In the Intel building, every one of the six collisions of eight
//! exploration runs (2026-12-21 defaults) hit an obstacle that the front sonar had heard two to six
//! steps before, 2 to 19 cm away: the robot then turned by 30 to 60 degrees, which put the obstacle
//! between the cones, and stepped into it (`docs/experiments.md`, "Remembered echoes").
//!
//! Each echo is kept as points on its arc (the echo came from somewhere on it) in the body frame,
//! carried along by the commands the robot executes ([`EchoMemory::moved`]), like a local costmap
//! kept in the odometry frame: over the few steps that matter, the commands are accurate to
//! millimetres, however far the map's estimate is off. A point is forgotten once the robot has
//! walked `forget_after_m` since it was heard, and when a later reading proves it wrong: an echo
//! from farther away in a cone that covers the point (a sonar reports the nearest echo in its cone,
//! so nothing was there). A reading without an echo proves nothing (sonars drop echoes).
//!
//! A translation is refused when it brings the body's disc nearer to a remembered point and
//! within the stop distance of it anywhere along the step (see [`EchoMemory::allows`]). Steps
//! away from a point, or past it without coming nearer, are allowed, so the robot can always
//! leave.

use slam_core::{MotionCommand, Pose2, SonarMount, SonarReading};

/// Points sampled on each echo's arc, edges and axis included.
const ARC_POINTS: usize = 5;
/// Echoes farther than this from their sensor are not kept (metres). The points sample the
/// echo's whole arc, and only one of them is the obstacle; the arc of a far echo spans a door
/// (at 0.5 m, 15 degrees span 13 cm), and its other points then refused every step through it.
/// Near echoes are the ones a turn takes out of sight before the robot reaches them; farther ones
/// the front sonar hears again on the way.
const MAX_KEPT_RANGE_M: f64 = 0.25;
/// A later echo must lie this much farther than a point for it to prove the point wrong (metres):
/// a few standard deviations of the simulated sonar's range noise (1 cm plus 1 % of the range).
const CONTRADICTION_MARGIN_M: f64 = 0.03;
/// Only a point within this share of a cone's half opening around its axis is proved wrong by it:
/// the edge of the cone is where the echo's direction is least certain.
const CONTRADICTION_HALF_OPENING_SHARE: f64 = 0.8;
/// At most this many points are kept; the oldest go first (256 echoes).
const CAPACITY: usize = 256 * ARC_POINTS;
/// Steps that come nearer to a point by less than this (metres) pass beside it: the points sample
/// the arc the echo came from, and a body walking along a wall passes the arc's points ahead of the
/// side sonar's axis about a millimetre nearer (a point 7.5 degrees ahead of the side at 0.12 m from
/// the centre: 0.12 (1 - cos 7.5 deg) = 1.0 mm). Walking into an obstacle comes centimetres nearer
/// (2.3 cm for a 4 cm step towards a post at 45 degrees).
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

    /// The number of points held (each echo is [`ARC_POINTS`] points).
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
                let sensor = &mount.robot_from_sensor;
                let limit_rad = CONTRADICTION_HALF_OPENING_SHARE * mount.half_opening_rad();
                self.points.retain(|p| !proved_wrong(sensor, limit_rad, range_m, p));
            }
        }
        for (mount, reading) in mounts.iter().zip(readings) {
            let Some(range_m) = echo_range_m(reading).filter(|&z| z <= MAX_KEPT_RANGE_M) else {
                continue;
            };
            let half = mount.half_opening_rad();
            for k in 0..ARC_POINTS {
                let bearing = -half + 2.0 * half * k as f64 / (ARC_POINTS - 1) as f64;
                let (s, c) = bearing.sin_cos();
                let (x_m, y_m) = mount.robot_from_sensor.transform_point(range_m * c, range_m * s);
                self.points.push(Point { x_m, y_m, heard_at_m: self.walked_m });
            }
        }
        if self.points.len() > CAPACITY {
            let excess = self.points.len() - CAPACITY;
            self.points.drain(..excess);
        }
    }

    /// The robot executed `cmd`: the points move into the new body frame, and those heard more than
    /// `forget_after_m` of walking ago are forgotten.
    pub fn moved(&mut self, cmd: &MotionCommand) {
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

/// Whether an echo at `range_m` from `sensor` (body frame) shows that nothing stood at `p`: the
/// point lies within `limit_rad` of the cone's axis and clearly nearer than the echo.
fn proved_wrong(sensor: &Pose2, limit_rad: f64, range_m: f64, p: &Point) -> bool {
    let (x, y) = sensor.inverse().transform_point(p.x_m, p.y_m);
    let distance_m = x.hypot(y);
    x > 0.0 && y.atan2(x).abs() <= limit_rad && distance_m + CONTRADICTION_MARGIN_M < range_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::CrawlerGeometry;

    const RADIUS_M: f64 = 0.08;
    const STOP_M: f64 = 0.05;

    fn readings(ranges: [Option<f64>; 4]) -> Vec<SonarReading> {
        ranges.iter().map(|r| r.map_or(SonarReading::NoEcho, |range_m| SonarReading::Echo { range_m })).collect()
    }

    /// A memory of 0.6 m that heard `ranges` on the default crawler (front, left, back, right).
    fn heard(ranges: [Option<f64>; 4]) -> EchoMemory {
        let mut memory = EchoMemory::new(0.6);
        memory.hear(&CrawlerGeometry::default().sonars, &readings(ranges));
        memory
    }

    #[test]
    fn an_echo_is_kept_as_points_on_its_arc_in_the_body_frame() {
        // Front sonar at (0.08, 0), echo at 0.10 m: the axis point is at x = 0.18, the edge points
        // at 7.5 degrees, 0.10 * sin(7.5 deg) = 0.0131 m to either side.
        let memory = heard([Some(0.10), None, None, None]);
        assert_eq!(memory.len(), ARC_POINTS);
        let axis = memory.points[ARC_POINTS / 2];
        assert!((axis.x_m - 0.18).abs() < 1e-12 && axis.y_m.abs() < 1e-12);
        let edge = memory.points[0];
        assert!((edge.y_m + 0.10 * 7.5f64.to_radians().sin()).abs() < 1e-12);
        assert!((edge.x_m - (0.08 + 0.10 * 7.5f64.to_radians().cos())).abs() < 1e-12);
        // Echoes beyond 0.25 m, no-echo readings and a disabled memory keep nothing.
        assert!(heard([Some(0.26), None, None, None]).is_empty());
        let mut off = EchoMemory::new(0.0);
        off.hear(&CrawlerGeometry::default().sonars, &readings([Some(0.1); 4]));
        assert!(off.is_empty() && !off.is_enabled());
    }

    /// The Intel collisions: the front sonar hears a post 2 cm ahead, the robot turns 45 degrees
    /// to the left, and the post is now at bearing -45 degrees, between the front and right cones.
    /// A 4 cm step straight ahead would bring the body within 0.3 cm of it (hand-computed below);
    /// the memory refuses it.
    #[test]
    fn a_turn_does_not_take_a_heard_obstacle_out_of_mind() {
        let mut memory = heard([Some(0.02), None, None, None]);
        memory.moved(&MotionCommand::new(0.0, 0.0, 45f64.to_radians()));
        // The axis point (0.10, 0) is now at 0.10 * (cos 45, -sin 45) = (0.0707, -0.0707).
        let axis = memory.points[ARC_POINTS / 2];
        assert!((axis.x_m - 0.0707107).abs() < 1e-6 && (axis.y_m + 0.0707107).abs() < 1e-6);
        // After 4 cm ahead the centre is at (0.04, 0): sqrt(0.0307^2 + 0.0707^2) = 0.0771 m from
        // it, 0.077 - 0.08 < 0: into the post.
        let ahead = MotionCommand::new(0.04, 0.0, 0.0);
        assert!(!memory.allows(&ahead, RADIUS_M, STOP_M));
        // Turning on, stepping back, or to the left (away from it) is allowed.
        assert!(memory.allows(&MotionCommand::new(0.0, 0.0, 0.26), RADIUS_M, STOP_M));
        assert!(memory.allows(&MotionCommand::new(-0.04, 0.0, 0.0), RADIUS_M, STOP_M));
        assert!(memory.allows(&MotionCommand::new(0.0, 0.04, 0.0), RADIUS_M, STOP_M));
        // The current readings alone (the sonar stop) cannot know: nothing is in a cone now.
    }

    #[test]
    fn a_step_is_judged_by_its_nearest_approach_not_its_end() {
        // The left sonar at (0, 0.08) hears 0.04 m: the axis point is at (0, 0.12), 0.04 m from the
        // body. Walking 0.3 m ahead in one step passes it (nearest approach at the start; the arc's
        // point 7.5 degrees ahead, at (0.0052, 0.1197), is passed 0.1 mm nearer, beside it):
        // allowed. With the point moved ahead, at (0.1, 0.12) (the robot stepped 0.1 m back), a
        // step of 0.2 m ahead comes within 0.12 - 0.08 = 0.04 < 0.05 of it half way: refused,
        // although it ends 0.156 m away.
        let mut memory = heard([None, Some(0.04), None, None]);
        assert!(memory.allows(&MotionCommand::new(0.3, 0.0, 0.0), RADIUS_M, STOP_M));
        memory.moved(&MotionCommand::new(-0.1, 0.0, 0.0));
        assert!(!memory.allows(&MotionCommand::new(0.2, 0.0, 0.0), RADIUS_M, STOP_M));
        // A point farther than the stop distance from the whole step never refuses: 0.06 m beside.
        let mut memory = heard([None, Some(0.06), None, None]);
        memory.moved(&MotionCommand::new(-0.1, 0.0, 0.0));
        assert!(memory.allows(&MotionCommand::new(0.2, 0.0, 0.0), RADIUS_M, STOP_M));
    }

    #[test]
    fn points_are_forgotten_after_the_walk_and_kept_while_turning() {
        let mut memory = heard([Some(0.05), None, None, None]);
        for _ in 0..24 {
            memory.moved(&MotionCommand::new(0.0, 0.0, 15f64.to_radians()));
        }
        // A full turn later the post is where it was, up to rounding.
        assert_eq!(memory.len(), ARC_POINTS);
        let axis = memory.points[ARC_POINTS / 2];
        assert!((axis.x_m - 0.13).abs() < 1e-9 && axis.y_m.abs() < 1e-9);
        // Walking back 0.55 m keeps it (0.6 m), 0.1 m more forgets it.
        for _ in 0..11 {
            memory.moved(&MotionCommand::new(-0.05, 0.0, 0.0));
        }
        assert_eq!(memory.len(), ARC_POINTS);
        memory.moved(&MotionCommand::new(-0.1, 0.0, 0.0));
        assert!(memory.is_empty());
    }

    #[test]
    fn a_farther_echo_in_the_same_cone_proves_a_point_wrong_and_no_echo_does_not() {
        let mounts = CrawlerGeometry::default().sonars;
        // A random echo 0.1 m ahead; the next reading of the front sonar hears 0.2 m.
        let mut memory = heard([Some(0.10), None, None, None]);
        memory.hear(&mounts, &readings([None, None, None, None]));
        assert_eq!(memory.len(), ARC_POINTS, "a dropped echo proves nothing");
        memory.hear(&mounts, &readings([Some(0.2), None, None, None]));
        // The three inner points of 0.1 m are gone (0.1 + 0.03 < 0.2; the edge points lie at 7.5
        // degrees, outside 0.8 of the half opening, and stay); the 0.2 m echo's five are new (at
        // x = 0.08 + 0.2 cos(b) > 0.2).
        let near: Vec<_> = memory.points.iter().filter(|p| p.x_m < 0.2).collect();
        assert_eq!(near.len(), 2, "{near:?}");
        assert!(near.iter().all(|p| p.y_m.abs() > 0.013));
        assert_eq!(memory.len(), 2 + ARC_POINTS);
        // An echo only slightly farther (within the range noise) proves nothing.
        let mut memory = heard([Some(0.10), None, None, None]);
        memory.hear(&mounts, &readings([Some(0.12), None, None, None]));
        assert_eq!(memory.len(), 2 * ARC_POINTS);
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
