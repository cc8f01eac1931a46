//! # slam-core
//!
//! Online SLAM with a grid-based Rao-Blackwellized particle filter for robots with a few cheap
//! ultrasonic range sensors and an IMU that gives yaw. Every particle carries a pose and its own
//! log-odds occupancy grid; grids are tiled and share tiles copy-on-write.
//!
//! The crate is pure: no I/O, no async, no GUI. It is deterministic for a given seed whatever the
//! number of rayon threads.
//!
//! Map of the crate:
//! - geometry: [`angle`], [`pose`], [`cell`];
//! - inputs: [`motion`] (the body-frame command), [`sensors`] (sonar and IMU readings, mounts);
//! - maps: [`tile`], [`occupancy_grid`], [`inverse_sonar`], [`map_export`];
//! - models: [`motion_model`], [`imu_fusion`], [`raycast`] (and [`dense_raycast`] for static maps), [`beam_model`], [`likelihood_field`],
//!   [`sensor_model`];
//! - the filter: [`resampling`], [`estimate`], [`particle_filter`], seeded streams in [`rng`];
//! - evaluation: [`metrics`].
#![deny(missing_docs)]

pub mod angle;
pub mod beam_model;
pub mod cell;
pub mod dense_raycast;
pub mod estimate;
pub mod imu_fusion;
pub mod inverse_sonar;
pub mod likelihood_field;
pub mod map_export;
pub mod metrics;
pub mod motion;
pub mod motion_model;
pub mod occupancy_grid;
pub mod particle_filter;
pub mod pose;
pub mod raycast;
pub mod resampling;
pub mod rng;
pub mod sensor_model;
pub mod sensors;
pub mod tile;

pub use cell::{Cell, CellGeometry};
pub use motion::MotionCommand;
pub use occupancy_grid::{CellState, GridConfig, OccupancyGrid};
pub use particle_filter::{ConfigError, FilterConfig, Particle, ParticleFilter, StepSummary};
pub use pose::Pose2;
pub use sensor_model::SensorModelKind;
pub use sensors::{CrawlerGeometry, ImuReading, SonarMount, SonarReading};
