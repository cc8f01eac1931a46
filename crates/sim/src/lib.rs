//! # sim
//!
//! The simulated side of crawler-slam: true worlds and a simulated crawler that walks in them.
//!
//! - [`World`]: a true occupancy raster anchored at the world origin (the same cell lattice as
//!   the filter's grids), with doors that open and close, movable obstacles, a start pose, a
//!   default trajectory and an optional crawler geometry. Load one with [`World::load`] from the
//!   native TOML format ([`world_toml`], `worlds/README.md`) or a ROS map_server YAML + PGM/PNG
//!   ([`map_server`]); [`default_world`] is embedded in the binary.
//! - [`Trajectory`]: the plain-text list of motion commands ([`trajectory`] documents the format);
//!   [`generate_route`] makes a collision-free route for worlds that have none
//!   ([`World::trajectory_or_route`] picks whichever applies).
//! - [`SimCrawler`]: executes [`slam_core::MotionCommand`]s with noise, a leftward drift and
//!   collisions, and reads its four sonar cones and its IMU ([`SimCrawlerConfig`] has the defaults).
//! - Ground truth for evaluation: [`World::wall_cells_sensed_along`] and
//!   [`World::reachable_free_cells`].
//!
//! ```
//! use sim::{default_world, SimCrawler, SimCrawlerConfig};
//! let world = default_world();
//! let geometry = world.crawler.clone().unwrap_or_default();
//! let start = world.start_pose(None, geometry.radius_m);
//! let trajectory = world.trajectory.clone().unwrap_or_default();
//! let mut crawler = SimCrawler::new(world, geometry, start, SimCrawlerConfig::default(), 7);
//! for cmd in trajectory.cycle(20) {
//!     let outcome = crawler.execute(cmd);
//!     let sonars = crawler.read_sonars();
//!     let imu = crawler.read_imu();
//!     assert_eq!(sonars.len(), 4);
//!     let _ = (outcome, imu);
//! }
//! ```
#![deny(missing_docs)]

pub mod collision;
pub mod crawler;
pub mod crawler_config;
pub mod error;
pub mod ground_truth;
pub mod load;
pub mod map_server;
pub mod operator;
pub mod raycast;
pub mod route;
pub mod shapes;
pub mod sonar_cone;
pub mod start_pose;
pub mod trajectory;
pub mod world;
pub mod world_toml;

pub use crawler::{MoveOutcome, SimCrawler};
pub use crawler_config::SimCrawlerConfig;
pub use error::SimError;
pub use load::default_world;
pub use operator::Operator;
pub use raycast::RayHit;
pub use route::{RouteConfig, generate_route};
pub use shapes::Shape;
pub use trajectory::Trajectory;
pub use world::{CellBounds, CellKind, Door, MovableObstacle, World, WorldSource};
