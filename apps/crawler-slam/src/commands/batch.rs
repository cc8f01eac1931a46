//! `crawler-slam batch`: headless sweeps over worlds and seeds with several filters side by side,
//! in parallel, with a summary, per-run folders and plots; `batch merge` joins shard outputs.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use sim::{Trajectory, World, default_world};
use std::path::{Path, PathBuf};

use crate::cli::{BatchArgs, BatchCommand, BatchRunArgs, MergeArgs};
use crate::evaluation::EvaluationOptions;
use crate::output_paths::prepare_output_dir;
use crate::plots::plot_ate_boxes;
use crate::run_config::RunConfig;
use crate::run_output::write_run_folder;
use crate::sim_run::{DEFAULT_FILTER, Drive, PlanInputs, SimRunPlan};
use crate::summary::{Summary, SummaryRow};
use crate::sweep::{EMBEDDED_WORLD, RunId, Shard, SweepFile, expand_runs, parse_seeds};

/// Runs the subcommand.
pub fn run(args: BatchArgs) -> Result<()> {
    match args.command {
        Some(BatchCommand::Merge(merge)) => run_merge(merge),
        None => run_sweep(args.run),
    }
}

/// Combines CLI arguments and an optional sweep file (the CLI wins) into the effective sweep.
fn effective_sweep(args: &BatchRunArgs) -> Result<SweepFile> {
    let mut sweep = match &args.sweep {
        Some(path) => SweepFile::load(path)?,
        None => SweepFile::default(),
    };
    if !args.worlds.is_empty() {
        sweep.worlds = args.worlds.clone();
    }
    if !args.filters.is_empty() {
        sweep.filters = args.filters.clone();
    }
    if let Some(seeds) = &args.seeds {
        sweep.seeds = seeds.clone();
    }
    sweep.steps = args.steps.or(sweep.steps);
    sweep.jobs = args.jobs.or(sweep.jobs);
    sweep.open_loop |= args.open_loop;
    sweep.explore |= args.explore;
    sweep.position_only_truth |= args.position_only_truth;
    if args.no_plots {
        sweep.plots = Some(false);
    }
    if let Some(path) = &args.config {
        sweep.config = RunConfig::load(path)?;
    }
    if sweep.worlds.is_empty() {
        sweep.worlds = vec![EMBEDDED_WORLD.to_string()];
    }
    if sweep.filters.is_empty() {
        sweep.filters =
            if sweep.config.filters.is_empty() { vec![DEFAULT_FILTER.into()] } else { sweep.config.filters.clone() };
    }
    if sweep.seeds.is_empty() {
        sweep.seeds = "1".into();
    }
    Ok(sweep)
}

fn load_world(name: &str) -> Result<World> {
    if name == EMBEDDED_WORLD {
        return Ok(default_world());
    }
    World::load(Path::new(name)).with_context(|| format!("loading world {name}"))
}

fn run_sweep(args: BatchRunArgs) -> Result<()> {
    let sweep = effective_sweep(&args)?;
    let seeds = parse_seeds(&sweep.seeds)?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let out = args.out.clone().context("--out DIR is required (the folder for the sweep's results)")?;
    if let Some(jobs) = sweep.jobs.filter(|&j| j == 0) {
        bail!("--jobs must be at least 1, not {jobs}");
    }
    // Everything is checked before anything is written: worlds load, filters parse, plans build.
    let trajectory = match &args.trajectory {
        Some(p) => Some(Trajectory::load(p).with_context(|| format!("loading trajectory {}", p.display()))?),
        None => None,
    };
    let worlds: Vec<World> = sweep.worlds.iter().map(|w| load_world(w)).collect::<Result<_>>()?;
    let runs = expand_runs(&sweep.worlds, &seeds, shard);
    let plans: Vec<(RunId, SimRunPlan)> = runs
        .into_iter()
        .map(|id| {
            let plan = SimRunPlan::prepare(PlanInputs {
                world_name: id.world.clone(),
                world: worlds[id.world_index].clone(),
                start: None,
                trajectory: trajectory.clone(),
                steps: sweep.steps,
                seed: id.seed,
                filters: &sweep.filters,
                config: &sweep.config,
                drive: if sweep.explore { Drive::Explore } else { Drive::Trajectory { open_loop: sweep.open_loop } },
            })
            .with_context(|| format!("run {} ({} seed {})", id.run, id.world, id.seed))?;
            Ok((id, plan))
        })
        .collect::<Result<_>>()?;
    prepare_output_dir(&out, "summary.csv", args.force)?;
    std::fs::write(out.join("config.toml"), sweep.to_toml()).context("writing config.toml")?;

    let jobs = sweep.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let total: u64 = plans.iter().map(|(_, p)| p.steps as u64).sum();
    eprintln!(
        "batch: {} runs ({} worlds x {} seeds{}), {} filters each, {} jobs",
        plans.len(),
        sweep.worlds.len(),
        seeds.len(),
        shard.map_or(String::new(), |s| format!(", shard {}/{}", s.index, s.count)),
        sweep.filters.len(),
        jobs
    );
    let progress = ProgressBar::new(total);
    progress.set_style(
        ProgressStyle::with_template("{spinner} {bar:40} {percent}%  {pos}/{len} steps  elapsed {elapsed}  eta {eta}")
            .expect("valid template"),
    );
    let options = EvaluationOptions { position_only_truth: sweep.position_only_truth };
    let plots = sweep.plots.unwrap_or(true);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().context("starting the thread pool")?;
    let rows: Vec<Vec<SummaryRow>> = pool.install(|| {
        plans
            .par_iter()
            .map(|(id, plan)| -> Result<Vec<SummaryRow>> {
                let outcome = plan.run(&options, None, || progress.inc(1))?;
                write_run_folder(&out.join("runs").join(id.folder()), plan, &outcome.session, &outcome.report, plots)?;
                Ok(SummaryRow::from_report(id.run, &id.world, &outcome.report))
            })
            .collect::<Result<_>>()
    })?;
    progress.finish_and_clear();
    finish(&out, Summary::new(rows.into_iter().flatten().collect()))
}

/// Writes the summary files and the ATE plots, and prints the aggregate.
fn finish(out: &Path, summary: Summary) -> Result<()> {
    summary.write(out)?;
    let mut worlds: Vec<&str> = summary.runs.iter().map(|r| r.world.as_str()).collect();
    worlds.dedup();
    for (i, world) in worlds.iter().enumerate() {
        let per_filter: Vec<(&str, Vec<f64>)> = summary
            .aggregate
            .iter()
            .filter(|g| g.world == *world)
            .map(|g| {
                let values = summary
                    .runs
                    .iter()
                    .filter(|r| r.world == *world && r.filter == g.filter)
                    .map(|r| r.ate_rmse_m)
                    .collect();
                (g.filter.as_str(), values)
            })
            .collect();
        let file = out.join(format!("ate-{i}.png"));
        let seeds = summary.runs.iter().filter(|r| r.world == *world && r.filter_index == 0).count();
        plot_ate_boxes(&file, &format!("ATE per filter over {seeds} seeds: {world}"), &per_filter)?;
    }
    print!("{}", summary.table());
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn run_merge(args: MergeArgs) -> Result<()> {
    let mut rows = Vec::new();
    let mut config: Option<String> = None;
    for dir in &args.dirs {
        let s = Summary::read(dir)?;
        for r in s.runs {
            if rows.iter().any(|o: &SummaryRow| o.run == r.run && o.filter_index == r.filter_index) {
                bail!(
                    "run {} ({} seed {}) appears in more than one input; merge each shard once",
                    r.run,
                    r.world,
                    r.seed
                );
            }
            rows.push(r);
        }
        let text = std::fs::read_to_string(dir.join("config.toml"))
            .with_context(|| format!("reading {}/config.toml", dir.display()))?;
        match &config {
            None => config = Some(text),
            Some(c) if *c != text => bail!("{} was made by another sweep (its config.toml differs)", dir.display()),
            Some(_) => {}
        }
    }
    prepare_output_dir(&args.out, "summary.csv", args.force)?;
    std::fs::write(args.out.join("config.toml"), config.unwrap_or_default())?;
    for dir in &args.dirs {
        let runs = dir.join("runs");
        if runs.is_dir() {
            copy_tree(&runs, &args.out.join("runs"))?;
        }
    }
    finish(&args.out, Summary::new(rows))
}

fn copy_tree(from: &Path, to: &PathBuf) -> Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &dest)?;
        } else {
            std::fs::copy(entry.path(), &dest).with_context(|| format!("copying {}", entry.path().display()))?;
        }
    }
    Ok(())
}
