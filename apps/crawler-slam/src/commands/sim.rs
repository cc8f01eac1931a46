//! `crawler-slam sim`: the simulated crawler, the filters and the report.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use sim::{Trajectory, World, default_world};
use slam_core::Pose2;

use crate::cli::SimArgs;
use crate::evaluation::EvaluationOptions;
use crate::output_paths::check_output_file;
use crate::run_archive::new_run_dir;
use crate::run_config::RunConfig;
use crate::run_output::write_run_folder;
use crate::sim_run::{Drive, EMBEDDED_WORLD_NAME, PlanInputs, SimRunPlan};

/// Runs the subcommand.
pub fn run(args: SimArgs) -> Result<()> {
    let windowed = crate::gui::windowed(args.headless);
    let config = match &args.config {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::default(),
    };
    let (world, world_name) = match &args.world {
        Some(path) => (
            World::load(path).with_context(|| format!("loading world {}", path.display()))?,
            path.display().to_string(),
        ),
        None => (default_world(), EMBEDDED_WORLD_NAME.to_string()),
    };
    let trajectory = match &args.trajectory {
        Some(path) => Some(Trajectory::load(path).with_context(|| format!("loading trajectory {}", path.display()))?),
        None => None,
    };
    let plan = SimRunPlan::prepare(PlanInputs {
        world_name,
        world,
        start: args.start.map(|(x, y, yaw)| Pose2::new(x, y, yaw.to_radians())),
        trajectory,
        steps: args.steps,
        seed: args.seed,
        filters: &args.filters,
        config: &config,
        drive: if args.explore {
            Drive::Explore
        } else if let Some((x_m, y_m)) = args.goal {
            Drive::Goal { x_m, y_m }
        } else {
            Drive::Trajectory { open_loop: args.open_loop }
        },
    })?;
    // Every run is archived under runs/ unless told otherwise (or recorded where it is told), a
    // run in the viewer too (its folder is written when the window closes).
    let archive = (!args.no_record && args.record.is_none()).then(|| new_run_dir(&plan.world_name));
    let record = args.record.clone().or_else(|| archive.as_ref().map(|d| d.join("record.mcap")));
    if windowed {
        let folders = args.out.iter().chain(archive.iter()).cloned().collect();
        return crate::gui::sim::run(plan, args.screenshot.clone(), args.quit_after_steps, record, folders);
    }
    if let Some(path) = &args.report {
        check_output_file(path)?;
    }

    let pool = rayon::ThreadPoolBuilder::new().build().context("starting the thread pool")?;
    // The run happens inside the pool so the filters' parallel loops never go through rayon's
    // global injector (which allocates).
    let outcome = pool.install(|| {
        let progress = ProgressBar::new(plan.steps as u64);
        progress.set_style(
            ProgressStyle::with_template("{spinner} {bar:40} {pos}/{len} steps  {per_sec}  eta {eta}")
                .expect("valid template"),
        );
        let outcome = plan.run(&EvaluationOptions::default(), record.as_deref(), || progress.inc(1));
        progress.finish_and_clear();
        outcome
    })?;

    print!("{}", outcome.report.table());
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&outcome.report)? + "\n";
        std::fs::write(path, json).with_context(|| format!("writing report {}", path.display()))?;
    }
    for dir in args.out.iter().chain(archive.iter()) {
        write_run_folder(dir, &plan, &outcome.session, &outcome.report, true)?;
        eprintln!("wrote {}", dir.display());
    }
    if let Some(path) = &record {
        eprintln!("recorded {}", path.display());
    }
    Ok(())
}
