//! One module per subcommand.

pub mod batch;
pub mod replay;
pub mod sim;
