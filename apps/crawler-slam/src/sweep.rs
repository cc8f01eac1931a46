//! A batch sweep: worlds x seeds, every run with all filters side by side. Given on the command line
//! or as a TOML sweep file; the effective sweep is written as `config.toml` and reruns it exactly
//! (`crawler-slam batch --sweep DIR/config.toml --out NEW`).

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::run_config::RunConfig;

/// The name that stands for the embedded default world in a sweep's world list.
pub const EMBEDDED_WORLD: &str = "embedded";

/// A sweep, as in a TOML file. Paths are relative to the working directory.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepFile {
    /// World files (native TOML or map_server YAML), or `embedded` for the built-in loop world.
    pub worlds: Vec<String>,
    /// Filter specs, all run side by side on every world and seed.
    pub filters: Vec<String>,
    /// Seeds `A..B`, both ends included (`1..6` is six seeds); `A..=B` means the same.
    pub seeds: String,
    /// Steps per run (default: each world's trajectory length).
    pub steps: Option<usize>,
    /// Runs in parallel (default: the number of cores).
    pub jobs: Option<usize>,
    /// Send trajectories open loop instead of steering along their reference path.
    pub open_loop: bool,
    /// Explore autonomously instead of following the worlds' trajectories.
    pub explore: bool,
    /// Evaluate against positions only (no heading metrics).
    pub position_only_truth: bool,
    /// Draw the per-run plots (default true).
    pub plots: Option<bool>,
    /// Simulator and base filter parameters.
    pub config: RunConfig,
}

impl SweepFile {
    /// Reads a sweep file; errors name the file, line and column.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading sweep {}", path.display()))?;
        let sweep: Self = toml::from_str(&text).map_err(|e| {
            let at = e.span().map(|s| format!(":{}", text[..s.start].matches('\n').count() + 1)).unwrap_or_default();
            anyhow::anyhow!("{}{at}: {}", path.display(), e.message())
        })?;
        sweep.config.explore.validate().map_err(|e| anyhow::anyhow!("{}: [config] {e}", path.display()))?;
        Ok(sweep)
    }

    /// The sweep as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# could not serialize the sweep: {e}\n"))
    }
}

/// Parses `A..B` or `A..=B` (both inclusive) into the list of seeds.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>> {
    let t = text.trim();
    if let Ok(single) = t.parse::<u64>() {
        return Ok(vec![single]);
    }
    let Some((a, b)) = t.split_once("..") else {
        bail!("seed range `{text}` is not A..B (e.g. 1..6)");
    };
    let b = b.strip_prefix('=').unwrap_or(b);
    let parse =
        |v: &str| v.trim().parse::<u64>().with_context(|| format!("seed range `{text}`: `{v}` is not a whole number"));
    let (a, b) = (parse(a)?, parse(b)?);
    if a > b {
        bail!("seed range `{text}` is empty: {a} > {b}");
    }
    if b - a >= 100_000 {
        bail!("seed range `{text}` has more than 100000 seeds");
    }
    Ok((a..=b).collect())
}

/// `K/N`: run the K-th (1-based) of N slices of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This slice, 1..=count.
    pub index: usize,
    /// Number of slices.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N`.
    pub fn parse(text: &str) -> Result<Self> {
        let (k, n) = text.split_once('/').with_context(|| format!("shard `{text}` is not K/N (e.g. 1/4)"))?;
        let k: usize = k.trim().parse().with_context(|| format!("shard `{text}`: `{k}` is not a whole number"))?;
        let n: usize = n.trim().parse().with_context(|| format!("shard `{text}`: `{n}` is not a whole number"))?;
        if n == 0 || k == 0 || k > n {
            bail!("shard `{text}`: K must be in 1..=N and N at least 1");
        }
        Ok(Self { index: k, count: n })
    }

    /// Whether run number `run` (0-based, in sweep order) belongs to this slice.
    pub fn contains(&self, run: usize) -> bool {
        run % self.count == self.index - 1
    }
}

/// One run of the sweep: a world and a seed.
#[derive(Debug, Clone, PartialEq)]
pub struct RunId {
    /// Position in the full sweep (world-major, then seed), stable across shards.
    pub run: usize,
    /// Index into the sweep's worlds.
    pub world_index: usize,
    /// The world as written in the sweep.
    pub world: String,
    /// The seed.
    pub seed: u64,
}

impl RunId {
    /// The run's folder name under `runs/`: `<run>-<world stem>-seed<seed>`.
    pub fn folder(&self) -> PathBuf {
        let stem =
            Path::new(&self.world).file_stem().map_or_else(|| self.world.clone(), |s| s.to_string_lossy().into_owned());
        let safe: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
        PathBuf::from(format!("{:03}-{safe}-seed{}", self.run, self.seed))
    }
}

/// Every run of the sweep in order, or only the shard's.
pub fn expand_runs(worlds: &[String], seeds: &[u64], shard: Option<Shard>) -> Vec<RunId> {
    let all = worlds.iter().enumerate().flat_map(|(wi, w)| seeds.iter().map(move |&s| (wi, w.clone(), s)));
    all.enumerate()
        .filter(|(i, _)| shard.is_none_or(|s| s.contains(*i)))
        .map(|(run, (world_index, world, seed))| RunId { run, world_index, world, seed })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_inclusive() {
        assert_eq!(parse_seeds("1..6").unwrap(), vec![1, 2, 3, 4, 5, 6]);
        assert_eq!(parse_seeds("3..=4").unwrap(), vec![3, 4]);
        assert_eq!(parse_seeds("7").unwrap(), vec![7]);
        assert!(format!("{:#}", parse_seeds("6..1").unwrap_err()).contains("empty"));
        assert!(format!("{:#}", parse_seeds("a..b").unwrap_err()).contains("not a whole number"));
        assert!(format!("{:#}", parse_seeds("1-6").unwrap_err()).contains("A..B"));
    }

    #[test]
    fn shards_partition_the_sweep() {
        let worlds = vec!["a.toml".to_string(), "b.toml".to_string()];
        let seeds = parse_seeds("1..5").unwrap();
        let all = expand_runs(&worlds, &seeds, None);
        assert_eq!(all.len(), 10);
        let mut union: Vec<usize> = (1..=3)
            .flat_map(|k| expand_runs(&worlds, &seeds, Some(Shard { index: k, count: 3 })))
            .map(|r| r.run)
            .collect();
        union.sort();
        assert_eq!(union, (0..10).collect::<Vec<_>>());
        assert!(Shard::parse("0/2").is_err() && Shard::parse("3/2").is_err() && Shard::parse("x").is_err());
        assert_eq!(all[6].folder(), PathBuf::from("006-b-seed2"));
    }
}
