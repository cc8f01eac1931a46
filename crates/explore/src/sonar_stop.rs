//! The sonars as a bumper: a translation that would take the body nearer than a stop distance to
//! an echo the sonars hear now is not taken, whatever the map and the estimate say.
//!
//! The planner works on the estimated map from the estimated pose; when the estimate is off by
//! more than the inflation margin, a planned step can run into a wall that the front sonar reads a
//! few centimetres away (on the loop world all five collisions of 36 exploration runs were
//! forward steps taken while a sonar facing the direction of travel read 2 to 8 cm). The check
//! uses the raw readings only, so it holds however wrong the estimate is.
//!
//! For each sonar with an echo at range `z` (measured from the sensor, which sits on the body's
//! edge) and axis `u` in the body frame, a translation `t` (body frame, before the command's
//! rotation, as [`MotionCommand::apply`] moves) brings the body `t . u` nearer to the echo along
//! the axis. The step is refused when it moves towards the echo (`t . u > 0`) and `z - t . u` falls
//! below the stop distance. Steps along a near wall or away from it are allowed: the planner may
//! pass a door jamb a few centimetres off (its inflation is measured between cell centres), and a
//! body that is too close must be able to leave. Sonar cones are narrow (15 degrees), so
//! obstacles between the four axes go unheard; this is a last line of defence, not the planner's
//! job. With an [`EchoMemory`] ([`SonarStop::with_memory`]) the stop also remembers the echoes of
//! the last steps, so that an obstacle heard before a turn still stops a step into it.

use crate::echo_memory::EchoMemory;
use slam_core::{MotionCommand, SonarMount, SonarReading};

/// One echo in the body frame: the sonar's axis and the measured range.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Echo {
    axis_x: f64,
    axis_y: f64,
    range_m: f64,
}

/// Steps that approach an echo by less than this (metres) run along it: the axes of sonars
/// mounted at +-90 degrees are only nearly perpendicular to a step straight ahead in floating
/// point (`cos(pi / 2)` is 6e-17).
const PARALLEL_M: f64 = 1e-9;

/// Remembered echoes are kept this far from the body (metres; the stop distance when that is
/// smaller): enough for the commands' error over the few steps between hearing an echo and
/// walking into it (5 % of each step's length in the simulator), and far less than the stop
/// distance, because the planner takes the robot past walls and through doors a few centimetres
/// off (the remembered echoes there refuse only what would nearly touch them). With the true poses,
/// each of the six Intel collisions behind the memory would have come 0.2 to 4.4 cm into a
/// remembered point.
pub const REMEMBERED_STOP_M: f64 = 0.01;

/// The latest echoes, the remembered ones, and the stop distance. See the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct SonarStop {
    stop_m: f64,
    echoes: Vec<Echo>,
    /// The body's radius, for the remembered echoes (the latest are measured from the body's
    /// edge, where the sensors sit).
    radius_m: f64,
    memory: EchoMemory,
}

impl SonarStop {
    /// A bumper that keeps `stop_m` metres between the body and every echo in the direction of
    /// travel; 0 disables it. It hears nothing until [`SonarStop::sense`] is called, and it
    /// remembers nothing.
    pub fn new(stop_m: f64) -> Self {
        Self::with_memory(stop_m, 0.0, 0.0)
    }

    /// A bumper that also keeps `stop_m` between a body of `radius_m` and the echoes heard until
    /// the robot has walked `forget_after_m` ([`EchoMemory`]; 0 remembers nothing). The robot's
    /// moves must be reported with [`SonarStop::moved`].
    pub fn with_memory(stop_m: f64, radius_m: f64, forget_after_m: f64) -> Self {
        let forget_after_m = if stop_m > 0.0 { forget_after_m } else { 0.0 };
        Self { stop_m, echoes: Vec::new(), radius_m, memory: EchoMemory::new(forget_after_m) }
    }

    /// Takes the latest readings, one per mount (extra readings or mounts are ignored); no-echo
    /// readings and echoes that are not finite are left out. The memory forgets what they prove
    /// wrong and remembers their echoes. Allocates only when there are more sonars than ever
    /// before (and the memory up to its bound).
    pub fn sense(&mut self, mounts: &[SonarMount], readings: &[SonarReading]) {
        self.memory.hear(mounts, readings);
        self.echoes.clear();
        for (mount, reading) in mounts.iter().zip(readings) {
            if let Some(range_m) = reading.range_m().filter(|z| z.is_finite()) {
                let (axis_y, axis_x) = mount.robot_from_sensor.yaw_rad.sin_cos();
                self.echoes.push(Echo { axis_x, axis_y, range_m });
            }
        }
    }

    /// Whether `cmd` may be executed: true for rotations on the spot, when disabled, and unless the
    /// step moves towards a latest echo and would end nearer than the stop distance to it, or
    /// comes nearer to a remembered one and within the stop distance of it
    /// ([`EchoMemory::allows`]).
    pub fn allows(&self, cmd: &MotionCommand) -> bool {
        if self.stop_m <= 0.0 || (cmd.dx_m == 0.0 && cmd.dy_m == 0.0) {
            return true;
        }
        self.echoes.iter().all(|e| {
            let towards_m = cmd.dx_m * e.axis_x + cmd.dy_m * e.axis_y;
            towards_m <= PARALLEL_M || e.range_m - towards_m >= self.stop_m
        }) && self.memory.allows(cmd, self.radius_m, self.remembered_stop_m())
    }

    /// The distance kept from remembered echoes ([`REMEMBERED_STOP_M`]).
    fn remembered_stop_m(&self) -> f64 {
        self.stop_m.min(REMEMBERED_STOP_M)
    }

    /// The remembered echo (body frame, metres) that refuses `cmd`, when the memory refuses it
    /// ([`EchoMemory::refusing_point`]; a refusal by the latest readings alone gives `None`).
    pub fn remembered_obstacle(&self, cmd: &MotionCommand) -> Option<(f64, f64)> {
        if self.stop_m <= 0.0 {
            return None;
        }
        self.memory.refusing_point(cmd, self.radius_m, self.remembered_stop_m())
    }

    /// The robot executed `cmd`: the remembered echoes follow it into the new body frame.
    pub fn moved(&mut self, cmd: &MotionCommand) {
        self.memory.moved(cmd);
    }

    /// Forgets the remembered echoes: the robot was moved, or the world changed, outside the
    /// commands reported with [`SonarStop::moved`].
    pub fn forget_remembered(&mut self) {
        self.memory.clear();
    }

    /// Forgets the latest readings: until the next [`SonarStop::sense`] it hears nothing new (the
    /// remembered echoes stay).
    pub fn forget(&mut self) {
        self.echoes.clear();
    }

    /// The echoes remembered ([`EchoMemory`]).
    pub fn memory(&self) -> &EchoMemory {
        &self.memory
    }

    /// The nearest echo heard, in metres from its sensor.
    pub fn nearest_echo_m(&self) -> Option<f64> {
        self.echoes.iter().map(|e| e.range_m).min_by(f64::total_cmp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::CrawlerGeometry;

    /// The default crawler (front, left, back, right) hearing `ranges` (None: no echo).
    fn hearing(ranges: [Option<f64>; 4]) -> SonarStop {
        let mut stop = SonarStop::new(0.05);
        let readings: Vec<SonarReading> =
            ranges.iter().map(|r| r.map_or(SonarReading::NoEcho, |range_m| SonarReading::Echo { range_m })).collect();
        stop.sense(&CrawlerGeometry::default().sonars, &readings);
        stop
    }

    #[test]
    fn a_step_towards_a_near_echo_is_refused_by_its_length() {
        // Front echo at 0.10 m: a 4 cm step leaves 6 cm (allowed), a 6 cm step 4 cm (refused).
        let stop = hearing([Some(0.10), None, None, None]);
        assert!(stop.allows(&MotionCommand::new(0.04, 0.0, 0.0)));
        assert!(!stop.allows(&MotionCommand::new(0.06, 0.0, 0.0)));
        // Exactly at the stop distance is allowed: 0.10 - 0.05 = 0.05.
        assert!(stop.allows(&MotionCommand::new(0.05, 0.0, 0.0)));
        // Backing away and turning on the spot are always allowed.
        assert!(stop.allows(&MotionCommand::new(-0.05, 0.0, 0.0)));
        assert!(stop.allows(&MotionCommand::new(0.0, 0.0, 0.26)));
    }

    #[test]
    fn a_diagonal_step_counts_its_component_along_the_axis() {
        // Front echo at 0.09 m; a step of 5 cm at 45 degrees moves 3.54 cm towards it: 5.46 cm left.
        let stop = hearing([Some(0.09), None, None, None]);
        let d = 0.05 / 2f64.sqrt();
        assert!(stop.allows(&MotionCommand::new(d, d, 0.0)));
        // Straight ahead, 5 cm: 4 cm left.
        assert!(!stop.allows(&MotionCommand::new(0.05, 0.0, 0.0)));
    }

    #[test]
    fn a_near_wall_refuses_steps_towards_it_only() {
        // Right sonar (axis -y) reads 2 cm: sliding forward along the wall (a door jamb passed
        // close) and moving away are allowed; any step with a component towards it is refused.
        let stop = hearing([None, None, None, Some(0.02)]);
        assert!(stop.allows(&MotionCommand::new(0.05, 0.0, 0.0)));
        assert!(stop.allows(&MotionCommand::new(0.0, 0.05, 0.0)));
        assert!(stop.allows(&MotionCommand::new(-0.03, 0.03, 0.0)));
        assert!(!stop.allows(&MotionCommand::new(0.0, -0.01, 0.0)));
        assert!(!stop.allows(&MotionCommand::new(0.05, -0.001, 0.0)));
        // 8 cm off: a step of 5 cm at 45 degrees towards it leaves 4.46 cm (refused), at 30
        // degrees 5.5 cm (allowed).
        let stop = hearing([None, None, None, Some(0.08)]);
        let at = |deg: f64| MotionCommand::new(0.05 * deg.to_radians().cos(), -0.05 * deg.to_radians().sin(), 0.0);
        assert!(!stop.allows(&at(45.0)));
        assert!(stop.allows(&at(30.0)));
    }

    #[test]
    fn no_echo_far_echoes_and_a_disabled_stop_allow_everything() {
        let cmd = MotionCommand::new(0.05, 0.0, 0.0);
        assert!(hearing([None, None, None, None]).allows(&cmd));
        // Echoes beside and behind the step do not matter, however near.
        assert!(hearing([Some(0.5), Some(0.02), Some(0.02), Some(0.02)]).allows(&cmd));
        let mut off = SonarStop::new(0.0);
        off.sense(&CrawlerGeometry::default().sonars, &[SonarReading::Echo { range_m: 0.01 }; 4]);
        assert!(off.allows(&cmd));
        // Before any reading it hears nothing.
        assert!(SonarStop::new(0.05).allows(&cmd));
    }

    #[test]
    fn a_remembered_echo_stops_a_step_into_it_after_a_turn() {
        // The front sonar hears a post 3 cm ahead; the robot turns 45 degrees left on the spot and
        // hears nothing now (the post lies at -45 degrees, between the front and right cones). A
        // 4 cm step ahead would take the body from 3 cm to 0.65 cm off the post's axis point at
        // (0.0778, -0.0778): sqrt(0.0378^2 + 0.0778^2) - 0.08 = 0.0065 m (and nearer to the rest of
        // its surface), below the 1 cm kept from remembered echoes. The stop without memory lets
        // it through.
        let mounts = CrawlerGeometry::default().sonars;
        let post =
            [SonarReading::Echo { range_m: 0.03 }, SonarReading::NoEcho, SonarReading::NoEcho, SonarReading::NoEcho];
        let turn = MotionCommand::new(0.0, 0.0, 45f64.to_radians());
        let ahead = MotionCommand::new(0.04, 0.0, 0.0);
        let mut with = SonarStop::with_memory(0.05, 0.08, 0.5);
        let mut without = SonarStop::new(0.05);
        for stop in [&mut with, &mut without] {
            stop.sense(&mounts, &post);
            stop.forget();
            stop.moved(&turn);
            stop.sense(&mounts, &[SonarReading::NoEcho; 4]);
        }
        assert!(!with.allows(&ahead));
        assert!(without.allows(&ahead));
        // A 1 cm step ahead only comes within 2.3 cm of the post's surface (remembered across the
        // old axis, now the line through (0.0778, -0.0778) along (1, 1); the centre (0.01, 0) lies
        // |(-0.0678 - 0.0778)| / sqrt 2 = 0.1029 m from it): allowed, as is walking away from it.
        assert!(with.allows(&MotionCommand::new(0.01, 0.0, 0.0)));
        assert!(with.allows(&MotionCommand::new(0.0, 0.04, 0.0)));
        assert_eq!(with.memory().len(), crate::echo_memory::ECHO_POINTS);
        with.forget_remembered();
        assert!(with.allows(&ahead) && with.memory().is_empty());
    }

    #[test]
    fn sense_replaces_the_previous_readings() {
        let mut stop = hearing([Some(0.03), None, None, None]);
        assert_eq!(stop.nearest_echo_m(), Some(0.03));
        let cmd = MotionCommand::new(0.05, 0.0, 0.0);
        assert!(!stop.allows(&cmd));
        stop.sense(&CrawlerGeometry::default().sonars, &[SonarReading::NoEcho; 4]);
        assert!(stop.allows(&cmd));
        assert_eq!(stop.nearest_echo_m(), None);
    }
}
