//! What the user asked for; the session driver applies it.

use slam_core::MotionCommand;
use std::path::PathBuf;

/// A trajectory to run.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectoryChoice {
    /// The run's own trajectory (the world's, the `--trajectory` file, or a generated route).
    Default,
    /// A trajectory file (one `dx_m dy_m dyaw_deg` per line).
    File(PathBuf),
}

/// One request from the user, returned by [`ui`](crate::ui) in the order it happened.
#[derive(Debug, Clone, PartialEq)]
pub enum UserEvent {
    /// Advance on its own.
    Run,
    /// Stop advancing.
    Pause,
    /// One step of whatever drives the crawler.
    Step,
    /// Target speed, steps per second.
    SetSpeed(f32),
    /// Teleoperation: move the crawler by `command` (body frame), and sense and filter if
    /// `measure`; without a measurement the move only counts as odometry.
    Teleop {
        /// The move.
        command: MotionCommand,
        /// Whether to take a measurement after the move.
        measure: bool,
    },
    /// Follow a trajectory from where the crawler stands.
    RunTrajectory(TrajectoryChoice),
    /// Start autonomous exploration.
    StartExploration,
    /// Stop autonomous exploration.
    StopExploration,
    /// Drive to a point of the map (clicked in the map panel), metres.
    GoTo {
        /// Goal x, metres.
        x_m: f64,
        /// Goal y, metres.
        y_m: f64,
    },
    /// Show this filter's map and particles.
    SelectFilter(usize),
    /// Open a closed door or close an open one.
    ToggleDoor(String),
    /// Move a movable obstacle so that its centre is at (x, y), metres.
    MoveObstacle {
        /// The obstacle's id.
        id: String,
        /// New centre x, metres.
        x_m: f64,
        /// New centre y, metres.
        y_m: f64,
    },
    /// Replay: jump to this step of the recording.
    Seek(usize),
}
