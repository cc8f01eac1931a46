//! The crawler-slam command line. See `crawler-slam --help`.

mod cli;
mod commands;
mod evaluation;
mod filter_spec;
mod report;
mod run_config;
mod session;
mod sim_source;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let result = match cli.command {
        cli::Command::Sim(args) => commands::sim::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
