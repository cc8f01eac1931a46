//! Loading worlds from files and text, and the embedded default world.

use crate::error::SimError;
use crate::world::World;
use crate::world_toml::{load_world, parse_world, read_relative};
use std::path::{Path, PathBuf};

/// The default world's TOML, embedded so that the simulator runs anywhere.
pub const DEFAULT_WORLD_TOML: &str = include_str!("../../../worlds/loop.toml");
/// The default world's trajectory, embedded.
pub const DEFAULT_WORLD_TRAJECTORY: &str = include_str!("../../../worlds/loop.traj");

impl World {
    /// Loads a world file: `.toml` is the native format, `.yaml`/`.yml` a ROS map_server map.
    pub fn load(path: &Path) -> Result<World, SimError> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("toml") => load_world(path),
            Some("yaml" | "yml") => crate::map_server::load_map_server(path),
            _ => Err(SimError::UnsupportedExtension { path: path.to_owned() }),
        }
    }

    /// Parses a native world from text. A `trajectory = "file"` is read relative to `base_dir`;
    /// messages name `base_dir/<name>.toml`.
    pub fn from_toml_str(text: &str, base_dir: &Path, name: &str) -> Result<World, SimError> {
        let path = base_dir.join(format!("{name}.toml"));
        parse_world(text, &path, name, &|f| read_relative(base_dir, f))
    }
}

/// The embedded default world (`worlds/loop.toml` with `worlds/loop.traj`).
pub fn default_world() -> World {
    let path = PathBuf::from("<embedded>/loop.toml");
    parse_world(DEFAULT_WORLD_TOML, &path, "loop", &|_| {
        Ok((DEFAULT_WORLD_TRAJECTORY.to_owned(), PathBuf::from("<embedded>/loop.traj")))
    })
    .expect("the embedded default world is valid (checked by a test)")
}
