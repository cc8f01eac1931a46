//! The command line.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Particle-filter SLAM for a walking robot with four sonars and an IMU.
#[derive(Debug, Parser)]
#[command(name = "crawler-slam", version, about, propagate_version = true)]
pub struct Cli {
    /// What to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate the crawler in a world and run filters on what it senses.
    Sim(SimArgs),
    /// Evaluate filters headless over worlds x seeds, in parallel, with tables and plots.
    Batch(BatchArgs),
}

/// Arguments of `crawler-slam batch`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BatchArgs {
    /// `merge`: combine shard outputs.
    #[command(subcommand)]
    pub command: Option<BatchCommand>,
    /// The sweep to run.
    #[command(flatten)]
    pub run: BatchRunArgs,
}

/// Subcommands of `batch`.
#[derive(Debug, Subcommand)]
pub enum BatchCommand {
    /// Combine the outputs of `batch --shard K/N` runs into one sweep folder.
    Merge(MergeArgs),
}

/// Arguments of `crawler-slam batch merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Where the merged sweep goes.
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite results already in the output folder.
    #[arg(long)]
    pub force: bool,
    /// The shard output folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
}

/// Arguments of a `batch` sweep. Anything given here overrides the `--sweep` file.
#[derive(Debug, Args)]
pub struct BatchRunArgs {
    /// A TOML sweep file (worlds, filters, seeds, steps, jobs, [config]); `DIR/config.toml` of an
    /// earlier sweep reruns it.
    #[arg(long)]
    pub sweep: Option<PathBuf>,
    /// A world to run (repeatable): a TOML world, a map_server YAML, or `embedded`.
    #[arg(long = "world", value_name = "PATH")]
    pub worlds: Vec<String>,
    /// A filter (repeatable), as in `sim`; all run side by side on identical data.
    #[arg(long = "filter", value_name = "SPEC")]
    pub filters: Vec<String>,
    /// Seeds `A..B`, both ends included (`1..6` is six seeds).
    #[arg(long)]
    pub seeds: Option<String>,
    /// Steps per run (default: each world's trajectory length).
    #[arg(long)]
    pub steps: Option<usize>,
    /// A trajectory file used for every world instead of the worlds' own.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// TOML overriding the simulator and base filter parameters.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Runs in parallel (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only the K-th of N slices of the sweep (`K/N`); merge the slices with `batch merge`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Send trajectories open loop (see `sim --open-loop`).
    #[arg(long)]
    pub open_loop: bool,
    /// Explore autonomously instead of following trajectories (see `sim --explore`).
    #[arg(long, conflicts_with = "open_loop")]
    pub explore: bool,
    /// Evaluate against positions only, like a ceiling camera: heading metrics are omitted.
    #[arg(long)]
    pub position_only_truth: bool,
    /// Skip the per-run plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Overwrite results already in the output folder.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `crawler-slam sim`.
#[derive(Debug, Args)]
#[command(after_help = concat!(
    "FILTER SPECS\n  MODEL:PARTICLES[,key=value...], MODEL = likelihood-field | beam.\n",
    "  Keys are dotted config names (beam.sigma_hit_m=0.1) or short names:\n",
    "  rays, spread_deg, imu=on|off, resampling, neff, arc_points, radius, resolution, free_fraction.\n",
    "  Example: --filter likelihood-field:100 --filter beam:100,rays=3,spread_deg=5"
))]
pub struct SimArgs {
    /// Run without a window. Without it the desktop viewer opens when a display is available
    /// (DISPLAY or WAYLAND_DISPLAY set); otherwise the run is headless with a one-line note.
    #[arg(long)]
    pub headless: bool,
    /// Viewer: save a PNG of the window here and close, after `--quit-after-steps` steps (or once
    /// the run's trajectory, exploration or goal is done).
    #[arg(long, value_name = "PATH", conflicts_with = "headless")]
    pub screenshot: Option<PathBuf>,
    /// Viewer: close the window after this many steps (taking the `--screenshot` first).
    #[arg(long, value_name = "N", conflicts_with = "headless")]
    pub quit_after_steps: Option<usize>,
    /// World file: native TOML or a ROS map_server YAML. Default: the embedded loop world.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Start pose `X,Y,YAW` in metres and degrees; default: the world's own.
    #[arg(long, value_parser = parse_start, allow_hyphen_values = true)]
    pub start: Option<(f64, f64, f64)>,
    /// Trajectory file (one `dx_m dy_m dyaw_deg` per line); default: the world's own.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Steps to run; default: the trajectory's length. A shorter trajectory repeats.
    #[arg(long)]
    pub steps: Option<usize>,
    /// Explore autonomously (frontiers, D* Lite, PID) on the first filter's map until nothing
    /// reachable is left unknown; `--steps` is the budget (default 6000).
    #[arg(long, conflicts_with_all = ["trajectory", "goal", "open_loop"])]
    pub explore: bool,
    /// Drive to the point `X,Y` (metres) with the PID on the first filter's estimate.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, conflicts_with_all = ["trajectory", "open_loop"])]
    pub goal: Option<(f64, f64)>,
    /// Send the trajectory's commands as they are. By default a simulated operator steers the
    /// crawler along the trajectory's reference path by watching its true pose (the commands sent,
    /// corrections included, are the odometry the filters see), so drift does not walk it into walls.
    #[arg(long)]
    pub open_loop: bool,
    /// Seed of every random stream of the run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A filter to run (repeatable); default: likelihood-field:100.
    #[arg(long = "filter", value_name = "SPEC")]
    pub filters: Vec<String>,
    /// TOML file overriding the simulator and base filter parameters.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the run's folder here: report, trajectories, commands and readings, each filter's best
    /// map (map_server YAML + PGM), the effective config and plots (`docs/formats.md`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn parse_point(s: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y] = parts.as_slice() else {
        return Err(format!("`{s}` is not X,Y (metres)"));
    };
    let num = |v: &str| v.parse::<f64>().ok().filter(|f| f.is_finite()).ok_or_else(|| format!("`{v}` is not a number"));
    Ok((num(x)?, num(y)?))
}

fn parse_start(s: &str) -> Result<(f64, f64, f64), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y, yaw] = parts.as_slice() else {
        return Err(format!("`{s}` is not X,Y,YAW (metres, metres, degrees)"));
    };
    let num = |v: &str| v.parse::<f64>().ok().filter(|f| f.is_finite()).ok_or_else(|| format!("`{v}` is not a number"));
    Ok((num(x)?, num(y)?, num(yaw)?))
}
