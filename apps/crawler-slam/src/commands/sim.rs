//! `crawler-slam sim`: the simulated crawler, the filters and the report.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use sim::{Operator, RouteConfig, SimCrawler, Trajectory, World, default_world, generate_route};
use slam_core::map_export::to_map_server;
use slam_core::{GridConfig, Pose2};
use std::path::Path;

use crate::cli::SimArgs;
use crate::evaluation::evaluate;
use crate::filter_spec::{FilterSpec, parse_filter_spec};
use crate::run_config::RunConfig;
use crate::session::Session;
use crate::sim_source::SimSource;

/// Largest correction the simulated operator adds to a planned step: translation in metres.
const OPERATOR_MAX_CORRECTION_M: f64 = 0.03;
/// Largest correction the simulated operator adds to a planned step: rotation in radians (5 deg).
const OPERATOR_MAX_CORRECTION_RAD: f64 = 0.087;

/// Runs the subcommand.
pub fn run(args: SimArgs) -> Result<()> {
    if !args.headless {
        eprintln!("note: the desktop viewer is not built yet; running headless");
    }
    let config = match &args.config {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::default(),
    };
    let world = match &args.world {
        Some(path) => {
            World::load(path).with_context(|| format!("loading world {}", path.display()))?
        }
        None => default_world(),
    };
    let world_name = args.world.as_ref().map_or_else(
        || "loop (embedded)".to_string(),
        |p| p.display().to_string(),
    );
    let geometry = world.crawler.clone().unwrap_or_default();
    let start_override = args
        .start
        .map(|(x, y, yaw)| Pose2::new(x, y, yaw.to_radians()));
    let start = world.start_pose(start_override, geometry.radius_m);
    if world.disk_collides(start.x_m, start.y_m, geometry.radius_m) {
        bail!(
            "start pose ({:.3}, {:.3}) is inside an obstacle of {world_name} (the crawler's radius is {} m)",
            start.x_m,
            start.y_m,
            geometry.radius_m
        );
    }
    let trajectory = match (&args.trajectory, &world.trajectory) {
        (Some(path), _) => Trajectory::load(path)
            .with_context(|| format!("loading trajectory {}", path.display()))?,
        (None, Some(t)) => t.clone(),
        (None, None) => {
            generate_route(&world, &geometry, start, &RouteConfig::default(), args.seed)
        }
    };
    if trajectory.is_empty() {
        bail!("the trajectory has no commands");
    }
    let steps = args.steps.unwrap_or(trajectory.len());

    let mut base = config.filter.clone();
    if base.grid.resolution_m == GridConfig::default().resolution_m {
        // Unless the config file chose a map resolution, use the one the world recommends.
        base.grid.resolution_m = world.recommended_map_resolution_m;
    }
    let spec_texts = if !args.filters.is_empty() {
        args.filters.clone()
    } else if !config.filters.is_empty() {
        config.filters.clone()
    } else {
        vec!["likelihood-field:100".to_string()]
    };
    let specs: Vec<FilterSpec> = spec_texts
        .iter()
        .map(|s| parse_filter_spec(s, &base))
        .collect::<Result<_>>()?;
    for path in [&args.report, &args.out].into_iter().flatten() {
        check_writable(path)?;
    }

    let truth_world = world.clone();
    let crawler = SimCrawler::new(world, geometry, start, config.crawler.clone(), args.seed);
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .context("starting the thread pool")?;
    // The session runs inside the pool so the filters' parallel loops never go through rayon's
    // global injector (which allocates).
    let session = pool.install(|| -> Result<_> {
        let mut session = Session::start(SimSource::new(crawler), &specs, args.seed)?;
        let progress = ProgressBar::new(steps as u64);
        progress.set_style(
            ProgressStyle::with_template(
                "{spinner} {bar:40} {pos}/{len} steps  {per_sec}  eta {eta}",
            )
            .expect("valid template"),
        );
        let mut operator = (!args.open_loop).then(|| {
            Operator::new(
                &trajectory,
                start,
                steps,
                OPERATOR_MAX_CORRECTION_M,
                OPERATOR_MAX_CORRECTION_RAD,
            )
        });
        for planned in trajectory.cycle(steps) {
            let command = match &mut operator {
                Some(op) => op
                    .next_command(&session.source.crawler.true_pose(), &planned)
                    .unwrap_or(planned),
                None => planned,
            };
            session.step(command)?;
            progress.inc(1);
        }
        progress.finish_and_clear();
        Ok(session)
    })?;

    let report = evaluate(&session, &world_name, Some(&truth_world), args.seed);
    print!("{}", report.table());
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report).expect("reports serialize");
        std::fs::write(path, json + "\n")
            .with_context(|| format!("writing report {}", path.display()))?;
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut effective = config.clone();
        effective.filter = base.clone();
        effective.filters = spec_texts.clone();
        std::fs::write(dir.join("config.toml"), effective.to_toml())?;
        std::fs::write(dir.join("trajectories.csv"), trajectories_csv(&session))?;
        for (i, track) in session.filters.iter().enumerate() {
            let stem = format!("map-{i}-{}", sanitize(&track.spec.name));
            let map = to_map_server(&track.filter.best_particle().map, &format!("{stem}.pgm"));
            std::fs::write(dir.join(format!("{stem}.pgm")), &map.pgm)?;
            std::fs::write(dir.join(format!("{stem}.yaml")), &map.yaml)?;
        }
    }
    Ok(())
}

/// One row per step: the true pose, dead reckoning and each filter's estimate (x_m, y_m, yaw_rad).
fn trajectories_csv<S: crate::session::CrawlerSource>(session: &Session<S>) -> String {
    let mut out = String::from("step,true_x_m,true_y_m,true_yaw_rad,dr_x_m,dr_y_m,dr_yaw_rad");
    for i in 0..session.filters.len() {
        out += &format!(",f{i}_x_m,f{i}_y_m,f{i}_yaw_rad");
    }
    out.push('\n');
    let pose = |p: &Pose2| format!(",{:.5},{:.5},{:.5}", p.x_m, p.y_m, p.yaw_rad);
    for (k, obs) in session.observations.iter().enumerate() {
        out += &k.to_string();
        out += &obs.truth.map_or_else(|| ",,,".to_string(), |p| pose(&p));
        out += &pose(&session.dead_reckoning[k]);
        for track in &session.filters {
            out += &pose(&track.estimates[k]);
        }
        out.push('\n');
    }
    out
}

/// Fails early, before a long run, when an output path cannot be written.
fn check_writable(path: &Path) -> Result<()> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.exists() {
        bail!(
            "cannot write {}: folder {} does not exist",
            path.display(),
            parent.display()
        );
    }
    Ok(())
}

fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
