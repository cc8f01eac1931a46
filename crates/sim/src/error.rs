//! The error type of the crate: every variant names the file (and line) it is about.

use std::path::PathBuf;

/// Everything that can go wrong when loading worlds and trajectories or driving the simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("{path}: cannot read: {source}", path = path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be parsed; `line` and `column` are 1-based.
    #[error("{path}:{line}:{column}: {message}", path = path.display())]
    Parse {
        /// The file (or a pseudo path such as `<inline>` for text without a file).
        path: PathBuf,
        /// 1-based line of the offending text.
        line: usize,
        /// 1-based column of the offending text.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A file parsed but its content is not a valid world (e.g. a negative resolution).
    #[error("{path}: {message}", path = path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the offending item.
        message: String,
    },
    /// An image of a map_server map could not be decoded.
    #[error("{path}: cannot decode map image: {message}", path = path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// The world file's extension is neither `.toml` nor `.yaml`/`.yml`.
    #[error("{path}: unsupported world file extension (expected .toml, .yaml or .yml)", path = path.display())]
    UnsupportedExtension {
        /// The file.
        path: PathBuf,
    },
    /// No door with this id exists in the world.
    #[error("unknown door id `{0}`")]
    UnknownDoor(String),
    /// A run-time argument is not usable (e.g. a non-finite position).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// No movable obstacle with this id exists in the world.
    #[error("unknown movable obstacle id `{0}`")]
    UnknownObstacle(String),
}

/// 1-based (line, column) of a byte offset in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    let column = String::from_utf8_lossy(&before[line_start..]).chars().count() + 1;
    (line, column)
}
