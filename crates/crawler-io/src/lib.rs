//! # crawler-io
#![deny(missing_docs)]

pub mod framing;
pub mod protocol;
