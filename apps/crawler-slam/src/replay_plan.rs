//! A recording prepared for replay, headless or in the viewer: the recording itself, the filters to
//! rerun (the recorded ones, or `--filter`s on the recorded base config), the seed, and the world it
//! was recorded in when that is at hand.

use anyhow::{Context, Result};
use crawler_io::Replay;
use sim::{World, default_world};
use std::path::Path;

use crate::filter_spec::{FilterSpec, parse_filter_spec};
use crate::run_config::RunConfig;
use crate::sim_run::EMBEDDED_WORLD_NAME;

/// Everything a replay needs, checked before anything runs.
pub struct ReplayPlan {
    /// The recording, read whole.
    pub replay: Replay,
    /// The filters to rerun.
    pub specs: Vec<FilterSpec>,
    /// The seed of the filters' random streams (the recorded one unless `--seed`).
    pub seed: u64,
    /// The recorded source's world name (a path, or the embedded world's name), or the source
    /// itself for real runs.
    pub world_name: String,
    /// The true world: the embedded one, or the recorded world file when it exists and loads.
    pub world: Option<World>,
    /// The recorded truth has positions only (an external tracker): heading metrics are omitted.
    pub position_only_truth: bool,
}

impl ReplayPlan {
    /// Reads `recording` and resolves the filters (`filters` as written, empty: the recorded ones)
    /// and the seed (`None`: the recorded one). Prints the recording's warnings.
    pub fn open(recording: &Path, filters: &[String], seed: Option<u64>) -> Result<Self> {
        let replay = Replay::open(recording).with_context(|| format!("opening {}", recording.display()))?;
        for w in &replay.warnings {
            eprintln!("warning: {w}");
        }
        let recorded = RunConfig::parse(&replay.metadata.config_toml).context("the recording's configuration")?;
        let texts = if filters.is_empty() { recorded.filters.clone() } else { filters.to_vec() };
        let specs: Vec<FilterSpec> =
            texts.iter().map(|s| parse_filter_spec(s, &recorded.filter)).collect::<Result<_>>()?;
        let seed = seed.unwrap_or(replay.metadata.seed);
        // A simulated run names its world: show it and score the maps against it when it is at hand.
        let world_name = replay.metadata.source.strip_prefix("sim:").unwrap_or(&replay.metadata.source).to_string();
        let world = if world_name == EMBEDDED_WORLD_NAME {
            Some(default_world())
        } else {
            Path::new(&world_name).is_file().then(|| World::load(Path::new(&world_name)).ok()).flatten()
        };
        let position_only_truth = replay.steps.iter().filter_map(|s| s.truth).any(|t| !t.yaw_rad.is_finite());
        Ok(Self { replay, specs, seed, world_name, world, position_only_truth })
    }
}
