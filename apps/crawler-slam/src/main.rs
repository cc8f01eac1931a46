//! The crawler-slam command line. See `crawler-slam --help`.

mod cli;
mod commands;
mod emulated_sim;
mod evaluation;
mod filter_spec;
mod goal_drive;
mod gui;
mod output_paths;
mod plots;
mod recording;
mod remote_source;
mod replay_plan;
mod replay_source;
mod replay_timeline;
mod report;
mod run_archive;
mod run_config;
mod run_output;
mod run_plots;
mod session;
mod sim_run;
mod sim_source;
mod summary;
mod sweep;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let result = match cli.command {
        cli::Command::Sim(args) => commands::sim::run(args),
        cli::Command::Batch(args) => commands::batch::run(args),
        cli::Command::Replay(args) => commands::replay::run(args),
        cli::Command::Emulate(args) => commands::emulate::run(args),
        cli::Command::Real(args) => commands::real::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
