//! # crawler-io
//!
//! Everything between the particle filter and a crawler that is not the simulator:
//!
//! - [`protocol`]: the line protocol of `docs/protocol.md` (the contract with the firmware):
//!   typed [`Request`] / [`Reply`], their wire form both ways, the integer units on the wire
//!   (millimetres, centidegrees) with documented rounding, and [`ParseError`]s that name the
//!   offending bytes. Property-tested and fuzzed (`fuzz/`).
//! - [`client`]: [`RemoteCrawler`], a blocking client over TCP (through `bridge-py`, with the
//!   optional `AUTH` token) or a serial port, with deadlines, retries that never run a move
//!   twice (sequence numbers), and a clear [`ClientError`] on disconnect.
//! - [`emulator`] and [`serve`]: a firmware [`Emulator`] over any [`EmulatedRobot`], served on
//!   TCP ([`serve_tcp`], one client at a time like the bridge) or a pseudo-terminal
//!   ([`serve_pty`]).
//! - [`record`]: MCAP recording of a run ([`Recorder`]: the raw channels to replay it exactly,
//!   and Foxglove-viewable channels) and [`Replay`], which also reads a file cut short.
//!
//! ```
//! use crawler_io::{EmulatedRobot, Emulator};
//! use slam_core::{MotionCommand, SonarReading};
//!
//! struct Still;
//! impl EmulatedRobot for Still {
//!     fn execute(&mut self, cmd: MotionCommand) -> (MotionCommand, bool) { (cmd, false) }
//!     fn sonars(&mut self) -> Vec<SonarReading> { vec![SonarReading::NoEcho; 4] }
//!     fn imu_absolute(&mut self) -> f64 { 0.0 }
//!     fn imu_delta(&mut self) -> f64 { 0.0 }
//! }
//!
//! let mut fw = Emulator::new(Still, "doc");
//! assert_eq!(fw.handle_line(b"HELLO 1\n").unwrap(), "OK HELLO 1 crawler doc\n");
//! assert_eq!(fw.handle_line(b"MOVE 0 50 0 -1500\n").unwrap(), "OK MOVE 0 50 0 -1500\n");
//! assert_eq!(fw.handle_line(b"SONAR\n").unwrap(), "OK SONAR - - - -\n");
//! ```
//!
//! crawler-io depends on slam-core for its message types and never on sim or explore
//! (`scripts/check_dependencies.py`).
#![deny(missing_docs)]

pub mod client;
pub mod emulator;
pub mod framing;
pub mod protocol;
pub mod record;
pub mod serve;

pub use client::{ClientError, MoveReply, RemoteCrawler, Timeouts};
pub use emulator::{EmulatedRobot, Emulator};
pub use protocol::{ErrorCode, ParseError, Reply, Request, StatusReport, WireMotion};
pub use record::{
    EstimateRecord, GridRecord, RecordError, Recorder, RecorderOptions, Replay, RunMetadata, StepRecord, WorldEdit,
    WorldEditRecord,
};
pub use serve::{serve_pty, serve_tcp};
