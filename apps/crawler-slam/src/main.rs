//! The crawler-slam command line. See `crawler-slam --help`.

mod cli;
mod commands;
mod evaluation;
mod filter_spec;
mod gui;
mod output_paths;
mod plots;
mod report;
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
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
