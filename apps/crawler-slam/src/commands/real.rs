//! `crawler-slam real`: the session loop against a real crawler (through `bridge-py` over TCP, or
//! over a serial port). Every run is recorded; the recording and the report are finished on normal
//! end, Ctrl-C, disconnect and error, so nothing the run saw is lost.

use anyhow::{Context, Result, bail};
use crawler_io::{RemoteCrawler, RunMetadata, Timeouts};
use explore::{ExploreDecision, Explorer};
use sim::{Trajectory, default_world};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cli::RealArgs;
use crate::evaluation::{EvaluationOptions, evaluate};
use crate::filter_spec::{FilterSpec, parse_filter_spec};
use crate::output_paths::check_output_file;
use crate::recording::SessionRecorder;
use crate::remote_source::{GroundTruthTrack, RemoteSource};
use crate::run_archive::new_run_dir;
use crate::run_config::RunConfig;
use crate::run_output::{readings_csv, trajectories_csv};
use crate::session::{CrawlerSource, Session};
use crate::sim_run::{DEFAULT_FILTER, GRID_EVERY_STEPS, exploration_report};

/// Steps of the default trajectory when `--steps` is not given.
const DEFAULT_REAL_STEPS: usize = 100;

/// Runs the subcommand.
pub fn run(args: RealArgs) -> Result<()> {
    let config = match &args.config {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::default(),
    };
    if let Some(path) = &args.report {
        check_output_file(path)?;
    }
    let texts = if !args.filters.is_empty() {
        args.filters.clone()
    } else if !config.filters.is_empty() {
        config.filters.clone()
    } else {
        vec![DEFAULT_FILTER.to_string()]
    };
    let specs: Vec<FilterSpec> = texts.iter().map(|s| parse_filter_spec(s, &config.filter)).collect::<Result<_>>()?;
    let trajectory = match &args.trajectory {
        Some(p) => Trajectory::load(p).with_context(|| format!("loading trajectory {}", p.display()))?,
        None => default_world().trajectory.unwrap_or_default(),
    };
    let truth = args.ground_truth.as_deref().map(GroundTruthTrack::load).transpose()?;
    let steps = args.steps.unwrap_or(DEFAULT_REAL_STEPS);

    let timeouts = Timeouts::default();
    let crawler = match (&args.connect, &args.serial) {
        (Some(url), None) => {
            let addr = url.strip_prefix("tcp://").with_context(|| format!("`{url}` is not tcp://HOST:PORT"))?;
            RemoteCrawler::connect_tcp(addr, args.token.as_deref(), timeouts)
                .with_context(|| format!("connecting to {url}"))?
        }
        (None, Some(path)) => RemoteCrawler::connect_serial(path, args.baud, timeouts)
            .with_context(|| format!("opening serial port {path}"))?,
        _ => bail!("give exactly one of --connect tcp://HOST:PORT and --serial PATH"),
    };
    let geometry = slam_core::CrawlerGeometry::default();
    let explore_config = config.explore_for(&geometry);
    let source = RemoteSource::new(crawler, geometry.clone(), truth);

    let archive: Option<PathBuf> = (!args.no_record && args.record.is_none()).then(|| new_run_dir("real"));
    let record = args.record.clone().or_else(|| archive.as_ref().map(|d| d.join("record.mcap")));
    let interrupted = Arc::new(AtomicBool::new(false));
    let flag = interrupted.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)).context("installing the Ctrl-C handler")?;

    let pool = rayon::ThreadPoolBuilder::new().build().context("starting the thread pool")?;
    let mut session = pool.install(|| Session::start(source, &specs, args.seed))?;
    if let Some(path) = &record {
        let effective = RunConfig { filters: texts.clone(), explore: explore_config.clone(), ..config.clone() };
        let metadata = RunMetadata {
            source: format!("real:{}", args.connect.as_deref().or(args.serial.as_deref()).unwrap_or("?")),
            config_toml: effective.to_toml(),
            seed: args.seed,
            geometry: geometry.clone(),
            start_pose: session.source.start_pose(),
        };
        session.record_into(SessionRecorder::create(path, &metadata, GRID_EVERY_STEPS)?)?;
    }

    // The loop: an error (a disconnect, a protocol error) or Ctrl-C ends it, and what was seen
    // up to then is kept.
    let mut explorer = args.explore.then(|| Explorer::new(explore_config));
    let mut explorer_stop = None;
    let mut planned = trajectory.cycle(steps);
    let outcome: Result<String> = pool.install(|| {
        while session.commands.len() < steps {
            if interrupted.load(Ordering::SeqCst) {
                return Ok("interrupted (Ctrl-C)".to_string());
            }
            let command = match &mut explorer {
                Some(e) => {
                    let track = &session.filters[0];
                    e.sense(&track.filter.geometry().sonars, session.latest_sonar());
                    match e.next_command(&track.filter.best_particle().map, &track.filter.estimate().mean) {
                        ExploreDecision::Move(c) => c,
                        ExploreDecision::Stop(reason) => {
                            explorer_stop = Some(reason.to_string());
                            return Ok(format!("exploration stopped: {reason}"));
                        }
                    }
                }
                None => match planned.next() {
                    Some(c) => c,
                    None => break,
                },
            };
            let collided = session.step(command)?.collided;
            if collided && let Some(e) = &mut explorer {
                e.report_collision();
            }
        }
        Ok(format!("{} steps done", session.commands.len()))
    });
    let recorded = session.finish_recording();
    let position_only = true; // an external tracker gives positions only
    let mut report =
        evaluate(&session, "real", None, args.seed, &EvaluationOptions { position_only_truth: position_only });
    if let Some(e) = &explorer {
        // Why the exploration ended: the explorer's own reason, else how the run did.
        let stop_reason = match (explorer_stop, &outcome) {
            (Some(reason), _) => reason,
            (None, Err(err)) => format!("the run ended early: {err:#}"),
            (None, Ok(_)) if session.commands.len() >= steps => {
                format!("step budget: {steps} steps used up with frontiers left")
            }
            (None, Ok(how)) => how.clone(),
        };
        let start = session.source.start_pose();
        report.exploration = Some(exploration_report(&session, start, None, stop_reason, Vec::new(), Some(e)));
    }
    print!("{}", report.table());
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")?;
    }
    if let Some(dir) = &archive {
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&report)? + "\n")?;
        std::fs::write(dir.join("trajectories.csv"), trajectories_csv(&session))?;
        std::fs::write(dir.join("readings.csv"), readings_csv(&session))?;
        eprintln!("wrote {}", dir.display());
    }
    if let Some(path) = recorded? {
        eprintln!("recorded {}", path.display());
    }
    let Session { source, .. } = session;
    let _ = source.close();
    match outcome {
        Ok(how) => {
            eprintln!("real run: {how}");
            Ok(())
        }
        Err(e) => Err(e.context("the run ended early; everything up to the error is recorded")),
    }
}
