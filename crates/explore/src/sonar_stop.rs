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
//! job.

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

/// The latest echoes and the stop distance. See the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct SonarStop {
    stop_m: f64,
    echoes: Vec<Echo>,
}

impl SonarStop {
    /// A bumper that keeps `stop_m` metres between the body and every echo in the direction of
    /// travel; 0 disables it. It hears nothing until [`SonarStop::sense`] is called.
    pub fn new(stop_m: f64) -> Self {
        Self { stop_m, echoes: Vec::new() }
    }

    /// Takes the latest readings, one per mount (extra readings or mounts are ignored); no-echo
    /// readings and echoes that are not finite are left out. Allocates only when there are more
    /// sonars than ever before.
    pub fn sense(&mut self, mounts: &[SonarMount], readings: &[SonarReading]) {
        self.echoes.clear();
        for (mount, reading) in mounts.iter().zip(readings) {
            if let Some(range_m) = reading.range_m().filter(|z| z.is_finite()) {
                let (axis_y, axis_x) = mount.robot_from_sensor.yaw_rad.sin_cos();
                self.echoes.push(Echo { axis_x, axis_y, range_m });
            }
        }
    }

    /// Whether `cmd` may be executed: true for rotations on the spot, when disabled, and unless the
    /// step moves towards an echo and would end nearer than the stop distance to it.
    pub fn allows(&self, cmd: &MotionCommand) -> bool {
        if self.stop_m <= 0.0 || (cmd.dx_m == 0.0 && cmd.dy_m == 0.0) {
            return true;
        }
        self.echoes.iter().all(|e| {
            let towards_m = cmd.dx_m * e.axis_x + cmd.dy_m * e.axis_y;
            towards_m <= PARALLEL_M || e.range_m - towards_m >= self.stop_m
        })
    }

    /// Forgets the readings: until the next [`SonarStop::sense`] it hears nothing.
    pub fn forget(&mut self) {
        self.echoes.clear();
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
