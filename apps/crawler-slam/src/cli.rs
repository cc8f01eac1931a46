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
    /// Run without a window (the viewer is not built yet, so this is always the case for now).
    #[arg(long)]
    pub headless: bool,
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
    /// Write the run's files here: each filter's best map (map_server YAML + PGM), the true,
    /// dead-reckoning and estimated trajectories (`trajectories.csv`) and the effective config.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn parse_start(s: &str) -> Result<(f64, f64, f64), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y, yaw] = parts.as_slice() else {
        return Err(format!("`{s}` is not X,Y,YAW (metres, metres, degrees)"));
    };
    let num = |v: &str| {
        v.parse::<f64>()
            .ok()
            .filter(|f| f.is_finite())
            .ok_or_else(|| format!("`{v}` is not a number"))
    };
    Ok((num(x)?, num(y)?, num(yaw)?))
}
