//! One module per subcommand.

pub mod batch;
pub mod emulate;
pub mod real;
pub mod replay;
pub mod sim;
