//! # explore (placeholder)
//!
//! Will hold autonomous exploration: frontier detection, the closest frontier by region growing,
//! obstacle inflation, D* Lite planning and PID waypoint following, working on the best particle's
//! map. Nothing is implemented yet: the crate exists so that the workspace has its final shape and
//! its dependency rules (slam-core only; not sim, not crawler-io) are checked from day one.
#![deny(missing_docs)]
