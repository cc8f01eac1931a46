//! # crawler-io (placeholder)
//!
//! Will hold the crawler's line protocol (parsing and formatting, with property and fuzz tests),
//! the TCP and serial clients that talk to the robot through `bridge-py`, and MCAP recording and
//! replay of runs. Nothing is implemented yet: the crate exists so that the workspace has its final
//! shape and its dependency rules (it may depend on slam-core, never on sim) are checked from day
//! one.
#![deny(missing_docs)]
