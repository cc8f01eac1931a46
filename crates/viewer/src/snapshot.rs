//! The scene the viewer draws: plain data, built by the session driver (each frame or each step).
//!
//! Everything is in the map frame, which is the world frame of the simulator (the filters start at
//! the true start pose), in metres and radians (REP-103).

use crate::map_image::MapImage;
use slam_core::Pose2;
use std::sync::Arc;

/// A point `[x_m, y_m]` in the map frame.
pub type PointM = [f64; 2];

/// Everything the viewer shows of a session at one moment.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// Steps taken so far (the filters' step counter).
    pub step: usize,
    /// Whether the session advances on its own (else it waits for Step or teleoperation).
    pub running: bool,
    /// What drives the crawler right now, for the status line ("trajectory", "exploring", ...).
    pub mode: String,
    /// A one-line message from the session driver (why exploration stopped, an error, ...).
    pub status: String,
    /// The true world (ground truth), when known.
    pub world: WorldView,
    /// The true pose of the crawler, when known.
    pub true_pose: Option<Pose2>,
    /// The true path so far, one point per move.
    pub true_path: Vec<PointM>,
    /// Dead reckoning (the commands integrated from the start), one point per step.
    pub dead_reckoning_path: Vec<PointM>,
    /// Radius of the crawler's footprint, metres.
    pub robot_radius_m: f64,
    /// The sonar cones at the true pose with the readings of the last measurement.
    pub sonars: Vec<SonarView>,
    /// The filters of the run, side by side.
    pub filters: Vec<FilterView>,
    /// What the explorer sees and plans.
    pub exploration: ExplorationView,
    /// Present when the session replays a recording: the viewer then shows a timeline and offers
    /// nothing that drives the crawler or edits the world (see [`Snapshot::is_replay`]).
    pub replay: Option<ReplayInfo>,
}

impl Snapshot {
    /// Whether this is a replay of a recording. A replay can be run, paused, stepped and scrubbed,
    /// but not steered: the viewer then hides teleoperation (buttons and keys), trajectories,
    /// exploration and door toggles, and ignores clicks on the map (go-to), clicks on doors and
    /// obstacle drags.
    pub fn is_replay(&self) -> bool {
        self.replay.is_some()
    }
}

/// The true world: its raster and the parts that can change while running.
#[derive(Debug, Clone, Default)]
pub struct WorldView {
    /// The true occupancy (free, walls, unknown) as an image, including closed doors and obstacles.
    pub image: Option<Arc<MapImage>>,
    /// The doors, open or closed.
    pub doors: Vec<DoorView>,
    /// The obstacles that can be moved.
    pub obstacles: Vec<ObstacleView>,
}

/// A door of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct DoorView {
    /// Its id, unique in the world.
    pub id: String,
    /// The door leaf.
    pub shape: ShapeView,
    /// Whether it is open.
    pub open: bool,
}

/// A movable obstacle of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleView {
    /// Its id, unique in the world.
    pub id: String,
    /// Its shape at its current position.
    pub shape: ShapeView,
}

/// A solid shape in the map frame (mirrors the simulator's shapes without depending on it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShapeView {
    /// A thick segment (a wall or door leaf) from (x0, y0) to (x1, y1).
    Segment {
        /// Start x, metres.
        x0_m: f64,
        /// Start y, metres.
        y0_m: f64,
        /// End x, metres.
        x1_m: f64,
        /// End y, metres.
        y1_m: f64,
        /// Full thickness, metres.
        thickness_m: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Lower-left x, metres.
        x_min_m: f64,
        /// Lower-left y, metres.
        y_min_m: f64,
        /// Upper-right x, metres.
        x_max_m: f64,
        /// Upper-right y, metres.
        y_max_m: f64,
    },
    /// A disk.
    Circle {
        /// Centre x, metres.
        x_m: f64,
        /// Centre y, metres.
        y_m: f64,
        /// Radius, metres.
        radius_m: f64,
    },
}

impl ShapeView {
    /// The shape's centre, metres.
    pub fn center_m(&self) -> PointM {
        match *self {
            ShapeView::Segment { x0_m, y0_m, x1_m, y1_m, .. } => [0.5 * (x0_m + x1_m), 0.5 * (y0_m + y1_m)],
            ShapeView::Box { x_min_m, y_min_m, x_max_m, y_max_m } => {
                [0.5 * (x_min_m + x_max_m), 0.5 * (y_min_m + y_max_m)]
            }
            ShapeView::Circle { x_m, y_m, .. } => [x_m, y_m],
        }
    }

    /// Distance from a point to the shape (0 inside), metres.
    pub fn distance_m(&self, x_m: f64, y_m: f64) -> f64 {
        match *self {
            ShapeView::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
                let (dx, dy) = (x1_m - x0_m, y1_m - y0_m);
                let len2 = dx * dx + dy * dy;
                let t = if len2 > 0.0 { (((x_m - x0_m) * dx + (y_m - y0_m) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let (px, py) = (x0_m + t * dx - x_m, y0_m + t * dy - y_m);
                ((px * px + py * py).sqrt() - 0.5 * thickness_m).max(0.0)
            }
            ShapeView::Box { x_min_m, y_min_m, x_max_m, y_max_m } => {
                let dx = (x_min_m - x_m).max(x_m - x_max_m).max(0.0);
                let dy = (y_min_m - y_m).max(y_m - y_max_m).max(0.0);
                (dx * dx + dy * dy).sqrt()
            }
            ShapeView::Circle { x_m: cx, y_m: cy, radius_m } => {
                (((x_m - cx).powi(2) + (y_m - cy).powi(2)).sqrt() - radius_m).max(0.0)
            }
        }
    }

    /// The same shape moved so that its centre is at (x, y).
    pub fn centred_at(&self, x_m: f64, y_m: f64) -> ShapeView {
        let [cx, cy] = self.center_m();
        let (dx, dy) = (x_m - cx, y_m - cy);
        match *self {
            ShapeView::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
                ShapeView::Segment { x0_m: x0_m + dx, y0_m: y0_m + dy, x1_m: x1_m + dx, y1_m: y1_m + dy, thickness_m }
            }
            ShapeView::Box { x_min_m, y_min_m, x_max_m, y_max_m } => ShapeView::Box {
                x_min_m: x_min_m + dx,
                y_min_m: y_min_m + dy,
                x_max_m: x_max_m + dx,
                y_max_m: y_max_m + dy,
            },
            ShapeView::Circle { radius_m, .. } => ShapeView::Circle { x_m, y_m, radius_m },
        }
    }
}

/// One sonar cone at the true pose and its last reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SonarView {
    /// The sensor's pose in the map frame (yaw is the cone's axis).
    pub world_from_sensor: Pose2,
    /// Half the cone's opening, radians.
    pub half_opening_rad: f64,
    /// The longest range it reports, metres.
    pub max_range_m: f64,
    /// The last reading: the range of the echo, or `None` for no echo (or no measurement yet).
    pub range_m: Option<f64>,
}

/// One filter of the run and what it believes.
#[derive(Debug, Clone, Default)]
pub struct FilterView {
    /// The filter's name (its spec as written).
    pub name: String,
    /// Number of particles of the filter.
    pub particle_count: usize,
    /// Particle poses (possibly a subsample).
    pub particles: Vec<Pose2>,
    /// The weighted mean estimate.
    pub estimate: Pose2,
    /// The best particle's map; the driver builds it for the selected filter only.
    pub map: Option<Arc<MapImage>>,
    /// The estimated path, one point per step.
    pub path: Vec<PointM>,
    /// N_eff after each step.
    pub n_eff: Vec<f64>,
    /// Position error of the estimate against the truth after each step, metres.
    pub position_error_m: Vec<f64>,
    /// Absolute heading error after each step, radians.
    pub heading_error_rad: Vec<f64>,
    /// Running sum of the position errors, metres.
    pub cumulative_error_m: Vec<f64>,
}

/// What the explorer sees and plans, for the map panel.
#[derive(Debug, Clone, Default)]
pub struct ExplorationView {
    /// Whether the session can explore (the Explore button is disabled otherwise).
    pub available: bool,
    /// Whether exploration is running.
    pub active: bool,
    /// Frontier cells (centres), metres.
    pub frontiers: Vec<PointM>,
    /// The planned path, metres.
    pub planned_path: Vec<PointM>,
    /// The current goal (an exploration goal or a clicked point), metres.
    pub goal: Option<PointM>,
}

/// A recording being replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplayInfo {
    /// Number of steps in the recording; the timeline runs from 0 to this.
    pub length: usize,
}
