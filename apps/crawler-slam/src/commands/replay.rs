//! `crawler-slam replay RUN.mcap`: reruns filters on a recording. With the recorded configuration
//! and seed it reproduces the recorded run's estimates exactly; with other `--filter`s it compares
//! them on the same data (the seed's replay of real runs).

use anyhow::{Context, Result};
use crawler_io::Replay;
use sim::{World, default_world};
use std::path::Path;

use crate::cli::ReplayArgs;
use crate::evaluation::{EvaluationOptions, evaluate};
use crate::filter_spec::{FilterSpec, parse_filter_spec};
use crate::output_paths::check_output_file;
use crate::replay_source::ReplaySource;
use crate::run_config::RunConfig;
use crate::session::Session;
use crate::sim_run::EMBEDDED_WORLD_NAME;

/// Runs the subcommand.
pub fn run(args: ReplayArgs) -> Result<()> {
    if let Some(path) = &args.report {
        check_output_file(path)?;
    }
    let replay = Replay::open(&args.recording).with_context(|| format!("opening {}", args.recording.display()))?;
    for w in &replay.warnings {
        eprintln!("warning: {w}");
    }
    let recorded = RunConfig::parse(&replay.metadata.config_toml).context("the recording's configuration")?;
    let texts = if args.filters.is_empty() { recorded.filters.clone() } else { args.filters.clone() };
    let specs: Vec<FilterSpec> = texts.iter().map(|s| parse_filter_spec(s, &recorded.filter)).collect::<Result<_>>()?;
    let seed = args.seed.unwrap_or(replay.metadata.seed);
    let source = ReplaySource::new(&replay)?;
    let commands = source.commands();

    let pool = rayon::ThreadPoolBuilder::new().build().context("starting the thread pool")?;
    let session = pool.install(|| -> Result<_> {
        let mut session = Session::start(source, &specs, seed)?;
        for command in commands {
            session.step(command)?;
        }
        Ok(session)
    })?;

    // A simulated run names its world: score the maps against it when it is at hand.
    let world_name = replay.metadata.source.strip_prefix("sim:").unwrap_or(&replay.metadata.source).to_string();
    let world = if world_name == EMBEDDED_WORLD_NAME {
        Some(default_world())
    } else {
        Path::new(&world_name).is_file().then(|| World::load(Path::new(&world_name)).ok()).flatten()
    };
    let position_only = session.observations.iter().filter_map(|o| o.truth).any(|t| !t.yaw_rad.is_finite());
    let options = EvaluationOptions { position_only_truth: position_only };
    let report = evaluate(&session, &world_name, world.as_ref(), seed, &options);
    print!("{}", report.table());
    if replay.truncated {
        eprintln!("note: the recording was cut short; replayed its {} complete steps", session.commands.len());
    }
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("writing report {}", path.display()))?;
    }
    Ok(())
}
