//! # viewer
//!
//! The egui desktop viewer of crawler-slam. It draws a [`Snapshot`] of a session and hands back
//! what the user asked for as [`UserEvent`]s; it never runs a filter or touches a crawler. The
//! session loop lives in the app (`apps/crawler-slam/src/gui/`), which builds the snapshot, calls
//! [`ui`] once per frame and applies the events.
//!
//! The layout follows the seed's GUI (report figure 14):
//! - a control bar: run, pause, single step, speed; teleoperation buttons (forward, back,
//!   sideways, rotate, with or without a measurement) and keys (W A S D or arrows, Q E); run a
//!   trajectory; start and stop exploration; the filter selector; door toggles; a replay timeline
//!   when the snapshot is a replay (which then offers none of the controls that drive the crawler
//!   or edit the world, see [`Snapshot::is_replay`]);
//! - the true world on the left with doors, movable obstacles (drag one to move it, click a door
//!   to toggle it), the true path in red and the sonar cones with their readings;
//! - the selected filter's best map on the right with its particles, the estimated path in blue,
//!   the true path in red, dead reckoning, frontiers and the planned path (click to drive there);
//! - live plots below: position error, heading error, cumulative error and N_eff of every filter.
//!
//! Each map panel pans (drag), zooms (scroll) and re-fits (double-click) on its own, and has a
//! scale bar in metres. Map images ([`MapImage`]) come from the filter's
//! [`OccupancyGrid`](slam_core::OccupancyGrid) through [`MapImage::from_grid`]; the viewer
//! uploads a texture again only when an image's `revision` changes.
//!
//! ```
//! use viewer::{FilterView, Snapshot, UserEvent, ViewerState};
//! use slam_core::Pose2;
//!
//! let snapshot = Snapshot {
//!     filters: vec![FilterView { name: "likelihood-field:100".into(), particle_count: 100, ..Default::default() }],
//!     true_pose: Some(Pose2::new(1.0, 1.0, 0.0)),
//!     ..Default::default()
//! };
//! let mut state = ViewerState::default();
//! let ctx = egui::Context::default();
//! let mut events: Vec<UserEvent> = Vec::new();
//! let output = ctx.run_ui(egui::RawInput::default(), |ui| events = viewer::ui(ui, &snapshot, &mut state));
//! output.drop_without_applying_deltas(); // a real app hands the output to its renderer
//! assert!(events.is_empty()); // nobody clicked
//! ```
#![deny(missing_docs)]

mod app;
pub mod event;
pub mod map_image;
mod scene;
pub mod snapshot;
pub mod state;

pub use app::{FILTER_COLORS, ui};
pub use event::{TrajectoryChoice, UserEvent};
pub use map_image::{MapImage, occupancy_color};
pub use scene::{DEAD_RECKONING, DOOR_CLOSED, DOOR_OPEN, ESTIMATE, FRONTIER, OBSTACLE, PARTICLE, PLAN, TRUE_PATH};
pub use snapshot::{
    DoorView, ExplorationView, FilterView, ObstacleView, PointM, ReplayInfo, ShapeView, Snapshot, SonarView, WorldView,
};
pub use state::{View2d, ViewerState};
