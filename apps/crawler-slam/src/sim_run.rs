//! One simulated run, prepared and validated before anything runs: world, start, trajectory,
//! filters; then executed through the session loop and evaluated. `sim` and `batch` share it.

use anyhow::{Context, Result, bail};
use explore::{ExploreConfig, ExploreDecision, Explorer};
use sim::{Operator, RouteConfig, SimCrawler, SimCrawlerConfig, Trajectory, World, generate_route};
use slam_core::{CrawlerGeometry, FilterConfig, GridConfig, Pose2};

use crate::evaluation::{EvaluationOptions, evaluate, reachable_free_points};
use crate::filter_spec::{FilterSpec, parse_filter_spec};
use crate::goal_drive::GoalDrive;
use crate::recording::SessionRecorder;
use crate::report::{ExplorationReport, RunReport};
use crate::run_config::RunConfig;
use crate::session::{CrawlerSource, Session};
use crate::sim_source::SimSource;
use crawler_io::RunMetadata;
use std::path::Path;

/// Largest correction the simulated operator adds to a planned step: translation in metres.
const OPERATOR_MAX_CORRECTION_M: f64 = 0.03;
/// Largest correction the simulated operator adds to a planned step: rotation in radians (5 deg).
const OPERATOR_MAX_CORRECTION_RAD: f64 = 0.087;

/// The name of the embedded default world in reports and recordings.
pub const EMBEDDED_WORLD_NAME: &str = "loop (embedded)";

/// The filter specs used when none are given.
pub const DEFAULT_FILTER: &str = "likelihood-field:100";

/// Step budget of exploration and goal runs when `--steps` is not given.
pub const DEFAULT_EXPLORE_STEPS: usize = 6000;

/// Every how many steps a recording gets the best map and the paths (for Foxglove).
pub const GRID_EVERY_STEPS: u64 = 20;

/// Every how many steps the coverage curve of an exploration run is sampled.
pub(crate) const COVERAGE_EVERY_STEPS: usize = 100;

/// Who decides the next command.
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// The trajectory: steered along its reference path by the simulated operator, or sent verbatim
    /// (`open_loop`).
    Trajectory {
        /// Send the commands verbatim.
        open_loop: bool,
    },
    /// Autonomous exploration on the first filter's best map from its estimate.
    Explore,
    /// Drive to a point (metres, map frame) with the PID on the first filter's estimate.
    Goal {
        /// Goal x, metres.
        x_m: f64,
        /// Goal y, metres.
        y_m: f64,
    },
}

/// Everything a simulated run needs, checked.
#[derive(Clone)]
pub struct SimRunPlan {
    /// Name of the world in reports (its path, or "loop (embedded)").
    pub world_name: String,
    /// The true world.
    pub world: World,
    /// The crawler's geometry (the world's own, else the default crawler).
    pub geometry: CrawlerGeometry,
    /// Where the crawler and every filter start.
    pub start: Pose2,
    /// The commands (or the reference path the operator follows).
    pub trajectory: Trajectory,
    /// Steps to run.
    pub steps: usize,
    /// The seed of every random stream.
    pub seed: u64,
    /// The filters, side by side.
    pub specs: Vec<FilterSpec>,
    /// The base filter config the specs were applied to.
    pub base_filter: FilterConfig,
    /// The simulated crawler's imperfections.
    pub crawler: SimCrawlerConfig,
    /// Who decides the commands.
    pub drive: Drive,
    /// The explorer's settings (`[explore]`), for exploration runs and the PID and sonar stop of
    /// goal drives (the crawler's radius is the geometry's).
    pub explore: ExploreConfig,
}

/// What a plan is made from.
pub struct PlanInputs<'a> {
    /// Name of the world in reports.
    pub world_name: String,
    /// The world, loaded.
    pub world: World,
    /// `--start`, if given.
    pub start: Option<Pose2>,
    /// `--trajectory`, loaded, if given.
    pub trajectory: Option<Trajectory>,
    /// `--steps`, if given.
    pub steps: Option<usize>,
    /// `--seed`.
    pub seed: u64,
    /// Filter specs as written (empty: the config file's, else the default).
    pub filters: &'a [String],
    /// The run configuration.
    pub config: &'a RunConfig,
    /// Who decides the commands.
    pub drive: Drive,
}

impl SimRunPlan {
    /// Checks the inputs and resolves every default (see [`PlanInputs`]).
    pub fn prepare(inputs: PlanInputs) -> Result<Self> {
        let PlanInputs { world_name, world, start, trajectory, steps, seed, filters, config, drive } = inputs;
        let geometry = world.crawler.clone().unwrap_or_default();
        let start = world.start_pose(start, geometry.radius_m);
        if world.disk_collides(start.x_m, start.y_m, geometry.radius_m) {
            bail!(
                "start pose ({:.3}, {:.3}) is inside an obstacle of {world_name} (the crawler's radius is {} m)",
                start.x_m,
                start.y_m,
                geometry.radius_m
            );
        }
        let trajectory = match (trajectory, &world.trajectory) {
            (Some(t), _) => t,
            (None, Some(t)) => t.clone(),
            (None, None) => generate_route(&world, &geometry, start, &RouteConfig::default(), seed),
        };
        if trajectory.is_empty() {
            bail!("the trajectory has no commands");
        }
        let default_steps = match drive {
            Drive::Trajectory { .. } => trajectory.len(),
            Drive::Explore | Drive::Goal { .. } => DEFAULT_EXPLORE_STEPS,
        };
        let steps = steps.unwrap_or(default_steps);
        if let Drive::Goal { x_m, y_m } = drive
            && world.disk_collides(x_m, y_m, geometry.radius_m)
        {
            bail!("goal ({x_m:.3}, {y_m:.3}) is inside an obstacle of {world_name}");
        }
        if steps == 0 {
            bail!("--steps must be at least 1");
        }
        let mut base_filter = config.filter.clone();
        if base_filter.grid.resolution_m == GridConfig::default().resolution_m {
            // Unless the config file chose a map resolution, use the one the world recommends.
            base_filter.grid.resolution_m = world.recommended_map_resolution_m;
        }
        let texts: Vec<String> = if !filters.is_empty() {
            filters.to_vec()
        } else if !config.filters.is_empty() {
            config.filters.clone()
        } else {
            vec![DEFAULT_FILTER.to_string()]
        };
        let specs = texts.iter().map(|s| parse_filter_spec(s, &base_filter)).collect::<Result<_>>()?;
        Ok(Self {
            world_name,
            world,
            start,
            trajectory,
            steps,
            seed,
            specs,
            base_filter,
            crawler: config.crawler.clone(),
            drive,
            explore: config.explore_for(&geometry),
            geometry,
        })
    }

    /// The effective configuration of this run, to write next to its results.
    pub fn effective_config(&self) -> RunConfig {
        RunConfig {
            filter: self.base_filter.clone(),
            crawler: self.crawler.clone(),
            filters: self.specs.iter().map(|s| s.name.clone()).collect(),
            explore: self.explore.clone(),
        }
    }

    /// What a recording of this plan's run starts with: the source `sim:<world>`, the effective
    /// configuration, the seed, the geometry and the start.
    pub fn run_metadata(&self) -> RunMetadata {
        RunMetadata {
            source: format!("sim:{}", self.world_name),
            config_toml: self.effective_config().to_toml(),
            seed: self.seed,
            geometry: self.geometry.clone(),
            start_pose: self.start,
        }
    }

    /// Runs the plan in the current rayon context, calling `on_step` after every step, and
    /// evaluates it.
    pub fn run(
        &self,
        options: &EvaluationOptions,
        record: Option<&Path>,
        mut on_step: impl FnMut(),
    ) -> Result<SimRunOutcome> {
        let crawler =
            SimCrawler::new(self.world.clone(), self.geometry.clone(), self.start, self.crawler.clone(), self.seed);
        let mut session = Session::start(SimSource::new(crawler), &self.specs, self.seed)
            .with_context(|| format!("starting the run on {} (seed {})", self.world_name, self.seed))?;
        if let Some(path) = record {
            session.record_into(SessionRecorder::create(path, &self.run_metadata(), GRID_EVERY_STEPS)?)?;
        }
        let mut exploration = None;
        match &self.drive {
            Drive::Trajectory { open_loop } => {
                let mut operator = (!open_loop).then(|| {
                    Operator::new(
                        &self.trajectory,
                        self.start,
                        self.steps,
                        OPERATOR_MAX_CORRECTION_M,
                        OPERATOR_MAX_CORRECTION_RAD,
                    )
                });
                for planned in self.trajectory.cycle(self.steps) {
                    let command = match &mut operator {
                        Some(op) => op.next_command(&session.source.crawler.true_pose(), &planned).unwrap_or(planned),
                        None => planned,
                    };
                    session.step(command)?;
                    on_step();
                }
            }
            Drive::Explore => {
                let mut explorer = Explorer::new(self.explore.clone());
                exploration = Some(self.explore(&mut session, &mut explorer, &mut on_step)?);
            }
            Drive::Goal { x_m, y_m } => {
                let mut drive = GoalDrive::new((*x_m, *y_m), &self.explore);
                let mut stop = format!("step budget of {} steps used up before reaching the goal", self.steps);
                for _ in 0..self.steps {
                    let pose = session.filters[0].filter.estimate().mean;
                    match drive.next_command(&pose, &self.geometry.sonars, session.latest_sonar()) {
                        Ok(command) => {
                            session.step(command)?;
                            on_step();
                        }
                        Err(reason) => {
                            stop = reason.into();
                            break;
                        }
                    }
                }
                let reachable = reachable_free_points(&self.world, &self.start, self.geometry.radius_m);
                exploration = Some(exploration_report(&session, self.start, Some(&reachable), stop, Vec::new(), None));
            }
        }
        session.finish_recording()?;
        let mut report = evaluate(&session, &self.world_name, Some(&self.world), self.seed, options);
        report.exploration = exploration;
        Ok(SimRunOutcome { session, report })
    }

    /// The exploration loop (report 5.4): the explorer plans on the first filter's best map from
    /// its estimate; every command is executed, sensed and filtered before the next decision.
    fn explore(
        &self,
        session: &mut Session<SimSource>,
        explorer: &mut Explorer,
        on_step: &mut impl FnMut(),
    ) -> Result<ExplorationReport> {
        let reachable = reachable_free_points(&self.world, &self.start, self.geometry.radius_m);
        let mut coverage = Vec::new();
        let mut stop = None;
        while session.commands.len() < self.steps {
            let track = &session.filters[0];
            explorer.sense(&track.filter.geometry().sonars, session.latest_sonar());
            let decision = explorer.next_command(&track.filter.best_particle().map, &track.filter.estimate().mean);
            match decision {
                ExploreDecision::Move(command) => {
                    if session.step(command)?.collided {
                        explorer.report_collision();
                    }
                    on_step();
                }
                ExploreDecision::Stop(reason) => {
                    stop = Some(reason.to_string());
                    break;
                }
            }
            let k = session.commands.len();
            if k.is_multiple_of(COVERAGE_EVERY_STEPS) {
                let map = &session.filters[0].filter.best_particle().map;
                coverage.push((k, crate::evaluation::free_fraction(map, &reachable)));
            }
        }
        let stop = stop.unwrap_or_else(|| format!("step budget: {} steps used up with frontiers left", self.steps));
        Ok(exploration_report(session, self.start, Some(&reachable), stop, coverage, Some(explorer)))
    }
}

/// The exploration section of a session's report: the first filter's best map against
/// `reachable` (the true free space reachable from where the exploration started, see
/// [`reachable_free_points`]; `None` for a real run), the length of the path from the session's
/// `start` (true where every step has ground truth, else the first filter's estimate), the whole
/// session's steps and collisions, and the `explorer`'s counts (none for a goal drive). Shared by
/// headless runs, real runs and the viewer.
pub(crate) fn exploration_report<S: CrawlerSource>(
    session: &Session<S>,
    start: Pose2,
    reachable: Option<&[(f64, f64)]>,
    stop_reason: String,
    coverage: Vec<(usize, f64)>,
    explorer: Option<&Explorer>,
) -> ExplorationReport {
    let map = &session.filters[0].filter.best_particle().map;
    let truth: Option<Vec<Pose2>> = session.observations.iter().map(|o| o.truth).collect();
    let path = truth.unwrap_or_else(|| session.filters[0].estimates.clone());
    let mut previous = start;
    let mut path_length_m = 0.0;
    for p in &path {
        path_length_m += previous.distance_m(p);
        previous = *p;
    }
    ExplorationReport {
        explored_fraction: reachable.map(|r| crate::evaluation::free_fraction(map, r)),
        mapped_free_m2: crate::evaluation::free_area_m2(map),
        path_length_m,
        steps: session.commands.len(),
        collisions: session.collisions,
        stop_reason,
        steps_over_trail: explorer.map_or(0, Explorer::steps_over_trail),
        sonar_stops: explorer.map_or(0, Explorer::sonar_stops),
        look_walks: explorer.map_or(0, Explorer::look_walks),
        footprint_escapes: explorer.map_or(0, Explorer::footprint_escapes),
        coverage,
        frontiers_left: explorer.map_or_else(Vec::new, |e| e.frontiers_left().to_vec()),
    }
}

/// A finished simulated run.
pub struct SimRunOutcome {
    /// The session with everything it saw and estimated.
    pub session: Session<SimSource>,
    /// Its evaluation.
    pub report: RunReport,
}
