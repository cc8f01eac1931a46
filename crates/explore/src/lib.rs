//! # explore
//!
//! Autonomous exploration for the crawler (report 5.4), on the estimated map of the best particle
//! from the estimated pose:
//!
//! - [`nav_grid`]: a dense three-valued snapshot of the tiled [`OccupancyGrid`](slam_core::OccupancyGrid)
//!   over its written bounds, on which everything else plans;
//! - [`inflation`]: obstacles grown by the robot's radius plus a margin (a disc), and the way out
//!   when the estimated pose lies inside an inflated obstacle (across the robot's footprint as the last
//!   resort);
//! - [`frontier`]: free cells next to unexplored cells, grouped into frontiers with a size and the
//!   number of unexplored cells behind them;
//! - [`region_growing`]: the closest frontier by path (Dijkstra-ordered region growing);
//! - [`clearance`]: cell weights that keep paths away from mapped walls where there is room;
//! - [`look_point`]: where to stand to look at a frontier the robot cannot reach (a door the
//!   sonar arcs drew shut), before giving up on it;
//! - [`dstar_lite`]: D* Lite (Koenig and Likhachev 2002) with incremental repair, on weighted cells;
//! - [`pid`]: the seed's PID on the heading error and a waypoint follower;
//! - [`trail`]: the cells the robot has stood on, a way through doors that sonar arcs closed;
//! - [`sonar_stop`]: the sonars as a bumper, refusing steps into echoes the map does not show;
//! - [`echo_memory`]: the echoes of the last steps in the body frame, so that the bumper still
//!   hears an obstacle a turn has taken out of every cone;
//! - [`goal_progress`]: whether the goals chosen lately get closer, to set aside those that do not;
//! - [`explorer`]: the loop that ties them together, one command per call, and always says why it
//!   stops;
//! - [`frontier_left`]: the frontiers left at such a stop, where they are and why each was not
//!   pursued.
//!
//! The dense arrays share one indexing scheme, [`grid_window`]. The crate depends on `slam-core`
//! only.
//!
//! ```
//! use explore::{ExploreConfig, ExploreDecision, Explorer};
//! use slam_core::tile::TilePool;
//! use slam_core::{Cell, CrawlerGeometry, GridConfig, OccupancyGrid, Pose2, SonarReading};
//!
//! // A 1 m x 1 m free square walled in, fully mapped except a strip of unknown at its east end.
//! let pool = TilePool::new(16);
//! let mut map = OccupancyGrid::new(&GridConfig::default());
//! for ix in -1..=20 {
//!     for iy in -1..=20 {
//!         let wall = ix == -1 || iy == -1 || ix == 20 || iy == 20;
//!         if ix < 16 || wall {
//!             map.set_log_odds(Cell::new(ix, iy), if wall { 3.0 } else { -2.0 }, &pool);
//!         }
//!     }
//! }
//! let mut explorer = Explorer::new(ExploreConfig::default());
//! let pose = Pose2::new(0.2, 0.5, 0.0);
//! // What the sonars hear now, for the sonar stop: nothing ahead within range, a wall behind.
//! let readings = [SonarReading::NoEcho, SonarReading::NoEcho, SonarReading::Echo { range_m: 0.12 }, SonarReading::NoEcho];
//! explorer.sense(&CrawlerGeometry::default().sonars, &readings);
//! match explorer.next_command(&map, &pose) {
//!     ExploreDecision::Move(cmd) => assert!(cmd.dx_m > 0.0), // heads east, to the unknown strip
//!     ExploreDecision::Stop(reason) => panic!("stopped: {reason}"),
//! }
//! assert_eq!(explorer.frontiers().len(), 1);
//! ```
#![deny(missing_docs)]

pub mod clearance;
pub mod dstar_lite;
pub mod echo_memory;
pub mod explorer;
pub mod frontier;
pub mod frontier_left;
pub mod goal_progress;
pub mod grid_window;
pub mod inflation;
pub mod look_point;
pub mod nav_grid;
pub mod pid;
pub mod region_growing;
pub mod sonar_stop;
pub mod trail;

pub use clearance::clearance_costs;
pub use dstar_lite::{BLOCKED, CellCost, DStarLite, PlannerError};
pub use explorer::{
    ExploreConfig, ExploreDecision, Explorer, Mode, SetAside, SetAsideReason, StopReason, connected_space,
};
pub use frontier::{Adjacency, Frontier, detect_frontiers, unexplored_regions};
pub use frontier_left::{FrontierLeft, FrontierStatus};
pub use grid_window::GridWindow;
pub use inflation::{InflatedGrid, inflation_radius_cells, nearest_traversable, nearest_traversable_through_footprint};
pub use look_point::{LookPoint, closest_look_point};
pub use nav_grid::{NavCell, NavGrid};
pub use pid::{HeadingPid, PidConfig, Steer, WaypointFollower};
pub use region_growing::{FrontierReach, NoFrontierReached, closest_frontier, closest_frontier_costed};
pub use trail::Trail;
