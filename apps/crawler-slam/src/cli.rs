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
    /// Rerun filters on a recorded run (MCAP): the recorded ones reproduce it exactly.
    Replay(ReplayArgs),
    /// Behave like the crawler's firmware over TCP or a pseudo-terminal, backed by the simulator.
    Emulate(EmulateArgs),
    /// Run the filters on a real crawler (through bridge-py over TCP, or a serial port).
    Real(RealArgs),
}

/// Arguments of `crawler-slam emulate`.
#[derive(Debug, Args)]
pub struct EmulateArgs {
    /// World file; default: the embedded loop world.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Serve the protocol on this TCP address, e.g. 127.0.0.1:5555 (port 0 picks one; the address
    /// is printed).
    #[arg(long, conflicts_with = "pty")]
    pub listen: Option<String>,
    /// Serve it on a new pseudo-terminal; its path is printed on stdout.
    #[arg(long)]
    pub pty: bool,
    /// Start pose `X,Y,YAW` (metres, degrees); default: the world's own.
    #[arg(long, value_parser = parse_start, allow_hyphen_values = true)]
    pub start: Option<(f64, f64, f64)>,
    /// Seed of the simulated crawler's noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// TOML overriding the simulator's parameters (`[crawler]`).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Arguments of `crawler-slam real`.
#[derive(Debug, Args)]
pub struct RealArgs {
    /// The bridge (or an emulator): `tcp://HOST:PORT`.
    #[arg(long, conflicts_with = "serial")]
    pub connect: Option<String>,
    /// The microcontroller's serial port, e.g. /dev/ttyUSB0.
    #[arg(long)]
    pub serial: Option<String>,
    /// Baud rate of the serial port.
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// Shared token of the bridge's `--token`.
    #[arg(long)]
    pub token: Option<String>,
    /// Trajectory file; default: the embedded world's default trajectory, `--steps` long.
    #[arg(long, conflicts_with = "explore")]
    pub trajectory: Option<PathBuf>,
    /// Explore autonomously on the first filter's map.
    #[arg(long)]
    pub explore: bool,
    /// Steps to run (default 100).
    #[arg(long)]
    pub steps: Option<usize>,
    /// A filter to run (repeatable); default: likelihood-field:100.
    #[arg(long = "filter", value_name = "SPEC")]
    pub filters: Vec<String>,
    /// TOML overriding the base filter and exploration parameters.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed of the filters' random streams.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Record to this MCAP file; default: `runs/<date>T<time>Z-real/record.mcap` with the report.
    #[arg(long, conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Do not record or archive the run.
    #[arg(long)]
    pub no_record: bool,
    /// Write the JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Positions from an external tracker: CSV `t_s,x_m,y_m` (Unix seconds); heading metrics are
    /// then omitted.
    #[arg(long)]
    pub ground_truth: Option<PathBuf>,
}

/// Arguments of `crawler-slam replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording (`sim --record`, `real --record`, or a run folder's `record.mcap`).
    pub recording: PathBuf,
    /// Replay without a window and print the report. Without it the viewer opens on the replay,
    /// with a timeline to scrub, when a display is available (DISPLAY or WAYLAND_DISPLAY set);
    /// otherwise the replay is headless with a one-line note.
    #[arg(long)]
    pub headless: bool,
    /// Viewer: save a PNG of the window here and close, after `--quit-after-steps` steps (or at the
    /// end of the recording).
    #[arg(long, value_name = "PATH", conflicts_with = "headless")]
    pub screenshot: Option<PathBuf>,
    /// Viewer: close the window after this many steps (taking the `--screenshot` first).
    #[arg(long, value_name = "N", conflicts_with = "headless")]
    pub quit_after_steps: Option<usize>,
    /// Filters to run instead of the recorded ones (repeatable), on the recorded base config.
    #[arg(long = "filter", value_name = "SPEC")]
    pub filters: Vec<String>,
    /// Seed instead of the recorded one.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write the JSON report here (headless replays only).
    #[arg(long)]
    pub report: Option<PathBuf>,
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
#[command(after_help = crate::filter_spec::filter_spec_help())]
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
    /// Record the run to this MCAP file (raw channels to replay it, Foxglove channels to view it).
    /// Default: `runs/<date>T<time>Z-<world>/record.mcap`, with the run's folder beside it.
    #[arg(long, conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Do not record or archive the run.
    #[arg(long)]
    pub no_record: bool,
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
