//! `crawler-slam replay RUN.mcap`: reruns filters on a recording. With the recorded configuration
//! and seed it reproduces the recorded run's estimates exactly; with other `--filter`s it compares
//! them on the same data (the seed's replay of real runs). With a display it opens the viewer on
//! the replay, with a timeline to scrub (`gui::replay`); headless it prints the report.

use anyhow::{Context, Result};

use crate::cli::ReplayArgs;
use crate::evaluation::{EvaluationOptions, evaluate};
use crate::output_paths::check_output_file;
use crate::replay_plan::ReplayPlan;
use crate::replay_source::ReplaySource;
use crate::session::Session;

/// Runs the subcommand.
pub fn run(args: ReplayArgs) -> Result<()> {
    let windowed = crate::gui::windowed(args.headless);
    if let Some(path) = &args.report {
        check_output_file(path)?;
    }
    let plan = ReplayPlan::open(&args.recording, &args.filters, args.seed)?;
    if windowed {
        if args.report.is_some() {
            eprintln!("note: the viewer writes no report; replay with --headless for --report");
        }
        return crate::gui::replay::run(plan, args.screenshot.clone(), args.quit_after_steps);
    }
    let source = ReplaySource::new(&plan.replay)?;
    let commands = source.commands();

    let pool = rayon::ThreadPoolBuilder::new().build().context("starting the thread pool")?;
    let session = pool.install(|| -> Result<_> {
        let mut session = Session::start(source, &plan.specs, plan.seed)?;
        for command in commands {
            session.step(command)?;
        }
        Ok(session)
    })?;

    let options = EvaluationOptions { position_only_truth: plan.position_only_truth };
    // The maps are scored against the world as it was at the end (doors and obstacles the user
    // changed during the run included).
    let world = plan.world_after(session.commands.len());
    let report = evaluate(&session, &plan.world_name, world.as_ref(), plan.seed, &options);
    print!("{}", report.table());
    if plan.replay.truncated {
        eprintln!("note: the recording was cut short; replayed its {} complete steps", session.commands.len());
    }
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("writing report {}", path.display()))?;
    }
    Ok(())
}
