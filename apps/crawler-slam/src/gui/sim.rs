//! The viewer's simulation driver: one [`Session`] over the simulated crawler, stepped inside the
//! eframe frame loop, drawn through the `viewer` crate.
//!
//! Each frame: run as many steps as the speed asks for (never more than the frame's budget of wall
//! time, see [`Pacer`], so the window stays responsive), apply the user's events,
//! refresh the [`Snapshot`] and draw it. Who decides the next command is a [`Driver`]: the run's
//! trajectory (steered by the simulated operator unless `--open-loop`), the explorer, the PID
//! towards a clicked point, or nobody (teleoperation only).
//!
//! Teleoperation with "measure" is an ordinary session step: move, sense, filter. Without it the
//! simulated crawler moves but nothing is sensed or filtered; the move is remembered as odometry
//! and composed with the next measured step's command, so the filters see the whole motion (one
//! prediction over both moves) together with the next measurement, as the seed's "move without
//! measuring" did. The source ([`GuiSource`]) then executes only the new part of the move.
//!
//! The run is recorded like a headless one (unless `--no-record`): every measured step, and every
//! door opened or closed and obstacle moved (`/world/edit`), so that a replay shows and scores
//! against the world the crawler sensed. The recording is finished when the window closes.

use anyhow::{Context, Result};
use crawler_io::WorldEdit;
use eframe::egui;
use explore::{ExploreDecision, Explorer};
use sim::{Operator, SimCrawler, Trajectory};
use slam_core::angle::angle_diff_rad;
use slam_core::{CrawlerGeometry, MotionCommand, Pose2};
use std::path::PathBuf;
use std::sync::Arc;
use viewer::{ExplorationView, MapImage, Snapshot, TrajectoryChoice, UserEvent, ViewerState};

use super::finish::Finish;
use super::pacing::Pacer;
use super::scene::{MapCache, filter_views, refresh_filters, shape_view, sonar_views, world_image, world_view};
use super::{FrameDriver, run_window};
use crate::evaluation::{EvaluationOptions, evaluate, free_fraction, reachable_free_points};
use crate::goal_drive::{GOAL_ARRIVED, GoalDrive};
use crate::recording::SessionRecorder;
use crate::report::ExplorationReport;
use crate::run_output::write_run_folder;
use crate::session::{CrawlerSource, Observation, Session};
use crate::sim_run::{COVERAGE_EVERY_STEPS, Drive, GRID_EVERY_STEPS, SimRunPlan, exploration_report};
use crate::sim_source::SimSource;

/// Largest correction the simulated operator adds to a planned step, metres (as in `sim_run`).
const OPERATOR_MAX_CORRECTION_M: f64 = 0.03;
/// Largest correction the simulated operator adds to a planned step, radians (as in `sim_run`).
const OPERATOR_MAX_CORRECTION_RAD: f64 = 0.087;
/// Opens the viewer on a prepared plan and runs until the window is closed, or, with
/// `quit_after_steps`, until that many steps are done (then saves `screenshot`, if given, and
/// closes). With `screenshot` alone the picture is taken when the plan's own drive is done. With
/// `record` the run is recorded there (see the module doc).
pub fn run(
    plan: SimRunPlan,
    screenshot: Option<PathBuf>,
    quit_after_steps: Option<usize>,
    record: Option<PathBuf>,
    folders: Vec<PathBuf>,
) -> Result<()> {
    let title = format!("crawler-slam: {}", plan.world_name);
    run_window(&title, SimApp::new(plan, screenshot, quit_after_steps, record, folders)?)
}

/// The simulator as a source that can be told the crawler already made part of a move (see the
/// module doc: moves without a measurement).
pub struct GuiSource {
    /// The simulated crawler and its start pose.
    pub sim: SimSource,
    /// What the crawler still has to execute of the next command, when part of it was executed
    /// already without a measurement.
    physical: Option<MotionCommand>,
    /// Whether an unmeasured move since the last measurement collided.
    pending_collided: bool,
}

impl CrawlerSource for GuiSource {
    fn geometry(&self) -> &CrawlerGeometry {
        self.sim.geometry()
    }

    fn start_pose(&self) -> Pose2 {
        self.sim.start_pose()
    }

    fn observe(&mut self) -> Result<Observation> {
        self.sim.observe()
    }

    fn execute(&mut self, command: &MotionCommand) -> Result<Observation> {
        let physical = self.physical.take().unwrap_or(*command);
        let mut observation = self.sim.execute(&physical)?;
        observation.collided |= std::mem::take(&mut self.pending_collided);
        Ok(observation)
    }
}

/// Who decides the next command.
enum Driver {
    /// Nobody: teleoperation only.
    Idle,
    /// A list of commands, steered by the operator unless open loop.
    Trajectory { commands: Vec<MotionCommand>, next: usize, operator: Option<Operator> },
    /// The explorer on the first filter's map.
    Explore(Box<Explorer>),
    /// The PID towards a point, on the first filter's estimate, behind the sonar stop.
    Goal(GoalDrive),
}

impl Driver {
    fn mode(&self) -> String {
        match self {
            Driver::Idle => "teleoperation".into(),
            Driver::Trajectory { commands, next, operator } => {
                let how = if operator.is_some() { "operator" } else { "open loop" };
                format!("trajectory {next}/{} ({how})", commands.len())
            }
            Driver::Explore(e) if e.is_on_trail() => "exploring (over its trail: nothing reachable without it)".into(),
            Driver::Explore(_) => "exploring".into(),
            Driver::Goal(drive) => format!("going to ({:.2}, {:.2})", drive.goal_m.0, drive.goal_m.1),
        }
    }
}

/// The command of `a` followed by `b`, as one command (translate, then rotate, in the body frame).
fn compose(a: &MotionCommand, b: &MotionCommand) -> MotionCommand {
    let p = b.apply(&a.apply(&Pose2::default()));
    MotionCommand::new(p.x_m, p.y_m, p.yaw_rad)
}

/// The viewer app: the session, who drives it, and what is drawn.
struct SimApp {
    plan: SimRunPlan,
    session: Session<GuiSource>,
    driver: Driver,
    running: bool,
    viewer: ViewerState,
    snapshot: Snapshot,
    /// The composed odometry of moves made without a measurement since the last one.
    pending: Option<MotionCommand>,
    /// The crawler moved without a measurement, or the world was edited, since the last measured
    /// step: the last readings no longer hold for the sonar stop, which then reads afresh.
    readings_stale: bool,
    pacer: Pacer,
    world_image: Arc<MapImage>,
    /// The explorer of the last exploration, kept to show its frontiers after it stopped.
    last_explorer: Option<Box<Explorer>>,
    maps: MapCache,
    finish: Finish,
    /// Run folders (`--out`, the archive) written when the window closes, as a headless run's.
    folders: Vec<PathBuf>,
    /// The last exploration, for the report's `exploration` section.
    exploration: Option<ExplorationLog>,
}

/// What the viewer keeps of an exploration, or of a drive to a goal, for the report written when
/// the window closes (its `exploration` section, as headless `--explore` and `--goal` runs have).
struct ExplorationLog {
    /// A drive to a goal rather than an exploration.
    goal: bool,
    /// The true free space reachable from where the exploration started (the world as it was then).
    reachable: Vec<(f64, f64)>,
    /// `(step, explored_fraction)` every [`COVERAGE_EVERY_STEPS`] steps while exploring.
    coverage: Vec<(usize, f64)>,
    /// Why it stopped; `None` while it runs.
    stop_reason: Option<String>,
}

impl ExplorationLog {
    fn start(crawler: &SimCrawler, goal: bool) -> Self {
        let reachable = reachable_free_points(crawler.world(), &crawler.true_pose(), crawler.geometry().radius_m);
        Self { goal, reachable, coverage: Vec::new(), stop_reason: None }
    }
}

impl SimApp {
    fn new(
        plan: SimRunPlan,
        screenshot: Option<PathBuf>,
        quit_after_steps: Option<usize>,
        record: Option<PathBuf>,
        folders: Vec<PathBuf>,
    ) -> Result<Self> {
        let crawler =
            SimCrawler::new(plan.world.clone(), plan.geometry.clone(), plan.start, plan.crawler.clone(), plan.seed);
        let source = GuiSource { sim: SimSource::new(crawler), physical: None, pending_collided: false };
        let mut session = Session::start(source, &plan.specs, plan.seed)
            .with_context(|| format!("starting the run on {} (seed {})", plan.world_name, plan.seed))?;
        if let Some(path) = &record {
            session.record_into(SessionRecorder::create(path, &plan.run_metadata(), GRID_EVERY_STEPS)?)?;
        }
        let driver = match &plan.drive {
            Drive::Trajectory { open_loop } => trajectory_driver(&plan.trajectory, plan.start, plan.steps, *open_loop),
            Drive::Explore => Driver::Explore(Box::new(Explorer::new(plan.explore.clone()))),
            Drive::Goal { x_m, y_m } => Driver::Goal(GoalDrive::new((*x_m, *y_m), &plan.explore)),
        };
        let exploration = (!matches!(plan.drive, Drive::Trajectory { .. }))
            .then(|| ExplorationLog::start(&session.source.sim.crawler, matches!(plan.drive, Drive::Goal { .. })));
        let world_image = Arc::new(world_image(&plan.world));
        let snapshot = Snapshot {
            running: true,
            robot_radius_m: plan.geometry.radius_m,
            true_path: vec![[plan.start.x_m, plan.start.y_m]],
            filters: filter_views(&session.filters, plan.start),
            ..Default::default()
        };
        let mut viewer = ViewerState::default();
        if quit_after_steps.is_some() {
            viewer.speed_steps_per_s = 1000.0;
        }
        Ok(Self {
            plan,
            session,
            driver,
            running: true,
            viewer,
            snapshot,
            pending: None,
            readings_stale: false,
            pacer: Pacer::default(),
            world_image,
            last_explorer: None,
            maps: MapCache::default(),
            finish: Finish::new(screenshot, quit_after_steps),
            folders,
            exploration,
        })
    }

    fn crawler(&mut self) -> &mut SimCrawler {
        &mut self.session.source.sim.crawler
    }

    /// The driver's next command, or `None` when it is done (it then says why in the status).
    fn next_command(&mut self) -> Option<MotionCommand> {
        let truth = self.session.source.sim.crawler.true_pose();
        // What the sonars hear now, for the sonar stop of explorations and goal drives (read afresh,
        // without filtering, when the last measured step's readings no longer hold).
        let readings = if self.readings_stale && matches!(self.driver, Driver::Explore(_) | Driver::Goal(_)) {
            self.crawler().read_sonars()
        } else {
            self.session.latest_sonar().to_vec()
        };
        let track = &self.session.filters[0];
        let estimate = track.filter.estimate().mean;
        match &mut self.driver {
            Driver::Idle => None,
            Driver::Trajectory { commands, next, operator } => {
                let planned = *commands.get(*next)?;
                *next += 1;
                Some(match operator {
                    Some(op) => op.next_command(&truth, &planned).unwrap_or(planned),
                    None => planned,
                })
            }
            Driver::Explore(explorer) => {
                explorer.sense(&track.filter.geometry().sonars, &readings);
                match explorer.next_command(&track.filter.best_particle().map, &estimate) {
                    ExploreDecision::Move(command) => Some(command),
                    ExploreDecision::Stop(reason) => {
                        self.snapshot.status = format!("exploration stopped: {reason}");
                        if let Some(log) = &mut self.exploration {
                            log.stop_reason = Some(reason.to_string());
                        }
                        None
                    }
                }
            }
            Driver::Goal(drive) => match drive.next_command(&estimate, &track.filter.geometry().sonars, &readings) {
                Ok(command) => Some(command),
                Err(reason) => {
                    let (x, y) = drive.goal_m;
                    self.snapshot.status = if reason == GOAL_ARRIVED {
                        format!("arrived at ({x:.2}, {y:.2})")
                    } else {
                        format!("stopped short of ({x:.2}, {y:.2}): {reason}")
                    };
                    if let Some(log) = self.exploration.as_mut().filter(|log| log.goal) {
                        log.stop_reason = Some(reason.into());
                    }
                    None
                }
            },
        }
    }

    /// One step of the driver; false when it had nothing to do (it is then dropped).
    fn advance(&mut self) -> Result<bool> {
        let Some(command) = self.next_command() else {
            if let Driver::Trajectory { commands, .. } = &self.driver {
                self.snapshot.status = format!("trajectory done ({} commands)", commands.len());
            }
            if let Driver::Explore(explorer) = std::mem::replace(&mut self.driver, Driver::Idle) {
                self.last_explorer = Some(explorer);
            }
            self.running = false;
            return Ok(false);
        };
        self.measured_step(command)?;
        Ok(true)
    }

    /// Moves, senses and filters; the odometry includes the moves made without a measurement.
    fn measured_step(&mut self, command: MotionCommand) -> Result<()> {
        let odometry = match self.pending.take() {
            Some(pending) => {
                self.session.source.physical = Some(command);
                compose(&pending, &command)
            }
            None => command,
        };
        let collided = self.session.step(odometry)?.collided;
        self.readings_stale = false;
        if let Driver::Explore(explorer) = &mut self.driver {
            if collided {
                explorer.report_collision();
            }
            let k = self.session.commands.len();
            if let Some(log) = &mut self.exploration
                && k.is_multiple_of(COVERAGE_EVERY_STEPS)
            {
                let map = &self.session.filters[0].filter.best_particle().map;
                log.coverage.push((k, free_fraction(map, &log.reachable)));
            }
        }
        self.record_step();
        Ok(())
    }

    /// The crawler moved, or the world changed, outside the explorer's commands: the echoes its
    /// sonar stop remembers no longer hold.
    fn forget_remembered_echoes(&mut self) {
        if let Driver::Explore(explorer) = &mut self.driver {
            explorer.forget_echoes();
        }
    }

    /// Moves the crawler without sensing or filtering (see the module doc).
    fn unmeasured_move(&mut self, command: MotionCommand) {
        let outcome = self.crawler().execute(command);
        self.session.source.pending_collided |= outcome.collided;
        self.readings_stale = true;
        self.pending = Some(match self.pending {
            Some(p) => compose(&p, &command),
            None => command,
        });
        let t = outcome.true_pose;
        self.snapshot.true_path.push([t.x_m, t.y_m]);
        self.snapshot.status = "moved without a measurement: the next measured step takes the whole move".into();
    }

    /// Appends the last step to the snapshot's histories.
    fn record_step(&mut self) {
        let s = &self.session;
        let observation = s.observations.last().expect("a step was taken");
        let truth = observation.truth.unwrap_or_else(|| s.source.sim.crawler.true_pose());
        self.snapshot.true_path.push([truth.x_m, truth.y_m]);
        if let Some(dr) = s.dead_reckoning.last() {
            self.snapshot.dead_reckoning_path.push([dr.x_m, dr.y_m]);
        }
        for (view, track) in self.snapshot.filters.iter_mut().zip(&s.filters) {
            let estimate = *track.estimates.last().expect("every filter stepped");
            view.path.push([estimate.x_m, estimate.y_m]);
            view.n_eff.push(track.n_eff.last().copied().unwrap_or_default());
            let error_m = estimate.distance_m(&truth);
            view.position_error_m.push(error_m);
            view.heading_error_rad.push(angle_diff_rad(estimate.yaw_rad, truth.yaw_rad).abs());
            let total = view.cumulative_error_m.last().copied().unwrap_or(0.0) + error_m;
            view.cumulative_error_m.push(total);
        }
    }

    fn apply(&mut self, event: UserEvent) -> Result<()> {
        match event {
            UserEvent::Run => {
                if matches!(self.driver, Driver::Idle) {
                    self.snapshot.status =
                        "nothing to run: run a trajectory, explore, click the map or teleoperate".into();
                } else {
                    self.running = true;
                }
            }
            UserEvent::Pause => self.running = false,
            UserEvent::Step => {
                self.running = false;
                if !self.advance()? && self.snapshot.status.is_empty() {
                    self.snapshot.status = "nothing to step: no trajectory, exploration or goal".into();
                }
            }
            UserEvent::SetSpeed(_) => {}
            UserEvent::Teleop { command, measure } => {
                self.running = false;
                if measure {
                    self.snapshot.status.clear();
                    self.measured_step(command)?;
                } else {
                    self.unmeasured_move(command);
                }
                self.forget_remembered_echoes();
            }
            UserEvent::RunTrajectory(choice) => {
                let trajectory = match choice {
                    TrajectoryChoice::Default => Some(self.plan.trajectory.clone()),
                    TrajectoryChoice::File(path) => match Trajectory::load(&path) {
                        Ok(t) if t.is_empty() => {
                            self.snapshot.status = format!("{} has no commands", path.display());
                            None
                        }
                        Ok(t) => Some(t),
                        Err(e) => {
                            self.snapshot.status = format!("cannot run the trajectory: {e}");
                            None
                        }
                    },
                };
                if let Some(t) = trajectory {
                    let open_loop = matches!(self.plan.drive, Drive::Trajectory { open_loop: true });
                    let here = self.session.source.sim.crawler.true_pose();
                    self.replace_driver(trajectory_driver(&t, here, t.len(), open_loop), "a trajectory");
                    self.snapshot.status = format!("running a trajectory of {} commands from here", t.len());
                    self.running = true;
                }
            }
            UserEvent::StartExploration => {
                self.replace_driver(
                    Driver::Explore(Box::new(Explorer::new(self.plan.explore.clone()))),
                    "a new exploration",
                );
                self.exploration = Some(ExplorationLog::start(&self.session.source.sim.crawler, false));
                self.snapshot.status = "exploring".into();
                self.running = true;
            }
            UserEvent::StopExploration => match std::mem::replace(&mut self.driver, Driver::Idle) {
                Driver::Explore(explorer) => {
                    self.last_explorer = Some(explorer);
                    self.running = false;
                    self.snapshot.status = "exploration stopped by the user".into();
                    if let Some(log) = &mut self.exploration {
                        log.stop_reason = Some("stopped by the user".into());
                    }
                }
                other => self.driver = other,
            },
            UserEvent::GoTo { x_m, y_m } => {
                self.replace_driver(Driver::Goal(GoalDrive::new((x_m, y_m), &self.plan.explore)), "a go-to goal");
                self.exploration = Some(ExplorationLog::start(&self.session.source.sim.crawler, true));
                self.snapshot.status = format!("driving to ({x_m:.2}, {y_m:.2}) on the first filter's estimate");
                self.running = true;
            }
            UserEvent::SelectFilter(_) => self.maps.invalidate(),
            UserEvent::ToggleDoor(id) => {
                let open = self.crawler().world().doors().iter().find(|d| d.id == id).map(|d| d.open);
                match open {
                    Some(open) => {
                        self.crawler().world_mut().set_door_open(&id, !open)?;
                        self.readings_stale = true;
                        self.forget_remembered_echoes();
                        self.snapshot.status = format!("door {id} {}", if open { "closed" } else { "opened" });
                        self.record_world_edit(WorldEdit::Door { id, open: !open })?;
                    }
                    None => self.snapshot.status = format!("no door `{id}`"),
                }
            }
            UserEvent::MoveObstacle { id, x_m, y_m } => {
                if self.move_obstacle(&id, x_m, y_m) {
                    self.readings_stale = true;
                    self.forget_remembered_echoes();
                    self.record_world_edit(WorldEdit::Obstacle { id, x_m, y_m })?;
                }
            }
            UserEvent::Seek(_) => self.snapshot.status = "this is a live simulation, not a replay".into(),
        }
        Ok(())
    }

    /// Hands the crawler to another driver. An exploration or a drive to a goal that it interrupts
    /// ends there with a stop reason that says what replaced it; an explorer is kept (frontiers,
    /// steps over the trail).
    fn replace_driver(&mut self, driver: Driver, replacement: &str) {
        let replaced = std::mem::replace(&mut self.driver, driver);
        if !matches!(replaced, Driver::Explore(_) | Driver::Goal(_)) {
            return;
        }
        if let Some(log) = self.exploration.as_mut().filter(|log| log.stop_reason.is_none()) {
            log.stop_reason = Some(format!("replaced by {replacement}"));
        }
        if let Driver::Explore(explorer) = replaced {
            self.last_explorer = Some(explorer);
        }
    }

    /// Records a change of the world after the current step, when the run is recorded.
    fn record_world_edit(&mut self, edit: WorldEdit) -> Result<()> {
        let step = self.session.commands.len() as u64;
        match &mut self.session.recorder {
            Some(recorder) => recorder.record_world_edit(step, &edit),
            None => Ok(()),
        }
    }

    /// Moves an obstacle unless it would land on the crawler; true if it moved.
    fn move_obstacle(&mut self, id: &str, x_m: f64, y_m: f64) -> bool {
        let radius_m = self.plan.geometry.radius_m;
        let crawler = &mut self.session.source.sim.crawler;
        let pose = crawler.true_pose();
        let before = crawler.world().movable_obstacles().iter().find(|o| o.id == id).map(|o| o.shape);
        let world = crawler.world_mut();
        let (status, moved) = match before {
            None => (format!("no obstacle `{id}`"), false),
            Some(before) => match world.move_obstacle(id, x_m, y_m) {
                Err(e) => (format!("cannot move obstacle {id}: {e}"), false),
                Ok(()) if world.disk_collides(pose.x_m, pose.y_m, radius_m) => {
                    let [cx, cy] = shape_view(&before).center_m();
                    let _ = world.move_obstacle(id, cx, cy);
                    (format!("obstacle {id} would cover the crawler; left where it was"), false)
                }
                Ok(()) => (format!("obstacle {id} moved to ({x_m:.2}, {y_m:.2})"), true),
            },
        };
        self.snapshot.status = status;
        moved
    }

    /// Runs the steps the speed asks for this frame, within the frame's time budget.
    fn run_steps(&mut self) -> Result<()> {
        let racing = self.finish.racing(self.session.commands.len());
        self.pacer.begin_frame(self.viewer.speed_steps_per_s, self.running, racing);
        while self.running && self.pacer.take_step() {
            if self.finish.steps_reached(self.session.commands.len()) {
                self.running = false;
                break;
            }
            if !self.advance()? {
                break;
            }
        }
        self.pacer.end_frame(self.viewer.speed_steps_per_s);
        Ok(())
    }

    /// Refreshes the parts of the snapshot that are not histories.
    fn refresh_snapshot(&mut self) {
        let s = &self.session;
        let crawler = &s.source.sim.crawler;
        let snap = &mut self.snapshot;
        snap.step = s.commands.len();
        snap.running = self.running;
        snap.mode = self.driver.mode();
        let truth = crawler.true_pose();
        snap.true_pose = Some(truth);
        snap.world = world_view(crawler.world(), &self.world_image);
        let readings = &s.observations.last().unwrap_or(&s.initial).sonar;
        snap.sonars = sonar_views(crawler.geometry(), &truth, readings);
        let step = snap.step;
        refresh_filters(snap, &s.filters, self.viewer.selected_filter, step, &mut self.maps);
        let geometry = *s.filters[0].filter.best_particle().map.geometry();
        let to_m = |c: &slam_core::Cell| {
            let (x, y) = geometry.center_of(*c);
            [x, y]
        };
        snap.exploration = match &self.driver {
            Driver::Explore(explorer) => ExplorationView {
                available: true,
                active: true,
                frontiers: explorer.frontiers().iter().flat_map(|f| f.cells.iter().map(to_m)).collect(),
                planned_path: explorer.path().iter().map(to_m).collect(),
                goal: explorer.goal().map(|c| to_m(&c)),
            },
            Driver::Goal(drive) => {
                ExplorationView { available: true, goal: Some([drive.goal_m.0, drive.goal_m.1]), ..Default::default() }
            }
            _ => match &self.last_explorer {
                Some(explorer) => ExplorationView {
                    available: true,
                    active: false,
                    frontiers: explorer.frontiers().iter().flat_map(|f| f.cells.iter().map(to_m)).collect(),
                    planned_path: Vec::new(),
                    goal: None,
                },
                None => ExplorationView { available: true, ..Default::default() },
            },
        };
    }

    /// The report's exploration section, when the run explored or drove to a goal (the last
    /// one's).
    fn exploration_report(&self) -> Option<ExplorationReport> {
        let log = self.exploration.as_ref()?;
        let explorer = match &self.driver {
            Driver::Explore(explorer) => Some(explorer),
            _ => self.last_explorer.as_ref(),
        };
        let steps = self.session.commands.len();
        let doing = if log.goal { "driving to the goal" } else { "exploring" };
        let stop_reason = log
            .stop_reason
            .clone()
            .unwrap_or_else(|| format!("the viewer was closed while {doing}, after {steps} steps"));
        let explorer = if log.goal { None } else { explorer.map(|e| &**e) };
        let start = self.plan.start;
        Some(exploration_report(
            &self.session,
            start,
            Some(&log.reachable),
            stop_reason,
            log.coverage.clone(),
            explorer,
        ))
    }

    /// Whether the run is over for `--quit-after-steps` and `--screenshot`: that many steps, or
    /// (with the screenshot alone) the plan's own drive done.
    fn done(&self) -> bool {
        let idle = !self.running && matches!(self.driver, Driver::Idle);
        match self.finish.quit_after_steps {
            Some(n) => self.session.commands.len() >= n || idle,
            None => self.finish.screenshot.is_some() && idle,
        }
    }
}

impl FrameDriver for SimApp {
    fn finish(&mut self) -> Result<()> {
        // Every output is attempted whatever fails before it (a recording that does not finish,
        // an `--out` folder that cannot be written must not cost the archive); the errors are
        // reported together at the end.
        let mut errors = Vec::new();
        match self.session.finish_recording() {
            Ok(Some(path)) => eprintln!("recorded {}", path.display()),
            Ok(None) => {}
            Err(e) => errors.push(format!("{e:#}")),
        }
        if !self.folders.is_empty() {
            // Scored against the world as it is now, edits included, as a replay of the run is.
            let world = self.session.source.sim.crawler.world();
            let plan = &self.plan;
            let mut report =
                evaluate(&self.session, &plan.world_name, Some(world), plan.seed, &EvaluationOptions::default());
            report.exploration = self.exploration_report();
            print!("{}", report.table());
            for dir in std::mem::take(&mut self.folders) {
                match write_run_folder(&dir, plan, &self.session, &report, true) {
                    Ok(()) => eprintln!("wrote {}", dir.display()),
                    Err(e) => errors.push(format!("{e:#}")),
                }
            }
        }
        if errors.is_empty() { Ok(()) } else { Err(anyhow::anyhow!(errors.join("; "))) }
    }

    fn frame(&mut self, ui: &mut egui::Ui) -> Result<()> {
        self.run_steps()?;
        self.refresh_snapshot();
        let events = viewer::ui(ui, &self.snapshot, &mut self.viewer);
        for event in events {
            self.apply(event)?;
        }
        let done = self.done();
        if done {
            self.running = false;
        }
        self.finish.poll(ui.ctx(), done, self.session.commands.len())?;
        if self.running {
            ui.ctx().request_repaint();
        }
        Ok(())
    }
}

fn trajectory_driver(trajectory: &Trajectory, from: Pose2, steps: usize, open_loop: bool) -> Driver {
    let operator = (!open_loop)
        .then(|| Operator::new(trajectory, from, steps, OPERATOR_MAX_CORRECTION_M, OPERATOR_MAX_CORRECTION_RAD));
    Driver::Trajectory { commands: trajectory.cycle(steps).collect(), next: 0, operator }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim_run::{EMBEDDED_WORLD_NAME, PlanInputs};
    use crawler_io::{Replay, WorldEditRecord};

    /// A run in the viewer is recorded, door and obstacle edits included, each after the step it
    /// was made at; an edit that did not happen (an obstacle that would cover the crawler) is not.
    #[test]
    fn the_viewer_records_its_run_and_the_world_edits() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("gui.mcap");
        let filters = vec!["likelihood-field:20".to_string()];
        let plan = SimRunPlan::prepare(PlanInputs {
            world_name: EMBEDDED_WORLD_NAME.to_string(),
            world: sim::default_world(),
            start: None,
            trajectory: None,
            steps: Some(10),
            seed: 3,
            filters: &filters,
            config: &crate::run_config::RunConfig::default(),
            drive: Drive::Trajectory { open_loop: false },
        })
        .unwrap();
        let folder = dir.path().join("run");
        // A folder that cannot be written (a file is in the way) fails, after the others are done.
        let blocked = dir.path().join("blocked");
        std::fs::write(&blocked, "a file").unwrap();
        let folders = vec![blocked.join("run"), folder.clone()];
        let mut app = SimApp::new(plan, None, None, Some(path.clone()), folders).unwrap();
        for _ in 0..3 {
            assert!(app.advance().unwrap());
        }
        app.apply(UserEvent::ToggleDoor("west_room".into())).unwrap();
        app.advance().unwrap();
        app.advance().unwrap();
        app.apply(UserEvent::MoveObstacle { id: "crate".into(), x_m: 10.25, y_m: 4.0 }).unwrap();
        // Onto the crawler: refused, and not recorded.
        let here = app.session.source.sim.crawler.true_pose();
        app.apply(UserEvent::MoveObstacle { id: "crate".into(), x_m: here.x_m, y_m: here.y_m }).unwrap();
        assert!(app.snapshot.status.contains("would cover the crawler"), "{}", app.snapshot.status);
        app.advance().unwrap();
        let e = app.finish().unwrap_err();
        assert!(format!("{e:#}").contains("blocked"), "{e:#}");

        // The run's folder, as a headless run writes it.
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(folder.join("report.json")).unwrap()).unwrap();
        assert_eq!(report["steps"], 6, "{report}");
        assert!(report["filters"][0]["ate_rmse_m"].as_f64().is_some_and(f64::is_finite), "{report}");
        assert!(report.get("exploration").is_none(), "a trajectory run has no exploration section: {report}");
        for f in ["trajectories.csv", "readings.csv", "config.toml", "trajectories.png"] {
            assert!(folder.join(f).is_file(), "the folder lacks {f}");
        }
        let replay = Replay::open(&path).unwrap();
        assert_eq!(replay.steps.len(), 7, "the scan before the first move and six steps");
        assert_eq!(
            replay.world_edits,
            vec![
                WorldEditRecord { step: 3, edit: WorldEdit::Door { id: "west_room".into(), open: false } },
                WorldEditRecord { step: 5, edit: WorldEdit::Obstacle { id: "crate".into(), x_m: 10.25, y_m: 4.0 } },
            ]
        );
    }

    fn explore_plan(steps: usize) -> SimRunPlan {
        SimRunPlan::prepare(PlanInputs {
            world_name: EMBEDDED_WORLD_NAME.to_string(),
            world: sim::default_world(),
            start: None,
            trajectory: None,
            steps: Some(steps),
            seed: 2,
            filters: &["likelihood-field:20".to_string()],
            config: &crate::run_config::RunConfig::default(),
            drive: Drive::Explore,
        })
        .unwrap()
    }

    fn report_in(folder: &std::path::Path) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(folder.join("report.json")).unwrap()).unwrap()
    }

    /// An exploration in the viewer reports its `exploration` section as a headless one does: the
    /// explored fraction of the true free space reachable from the start, the coverage every 100
    /// steps, and why it stopped (here: closed while exploring, or stopped by the user).
    #[test]
    fn an_exploration_in_the_viewer_reports_its_exploration_section() {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().join("run");
        let plan = explore_plan(1000);
        let (world, start, radius_m) = (plan.world.clone(), plan.start, plan.geometry.radius_m);
        let mut app = SimApp::new(plan, None, None, None, vec![folder.clone()]).unwrap();
        for _ in 0..230 {
            assert!(app.advance().unwrap(), "the explorer stopped early: {}", app.snapshot.status);
        }
        let map = app.session.filters[0].filter.best_particle().map.clone();
        let truth = app.session.source.sim.crawler.true_pose();
        app.finish().unwrap();
        let e = &report_in(&folder)["exploration"];
        assert_eq!(e["steps"], 230, "{e}");
        assert_eq!(e["stop_reason"], "the viewer was closed while exploring, after 230 steps", "{e}");
        let expected = free_fraction(&map, &reachable_free_points(&world, &start, radius_m));
        assert!(expected > 0.05, "the explorer mapped some of the world: {expected}");
        assert_eq!(e["explored_fraction"].as_f64().unwrap(), expected, "{e}");
        let coverage: Vec<(usize, f64)> = serde_json::from_value(e["coverage"].clone()).unwrap();
        assert_eq!(coverage.iter().map(|c| c.0).collect::<Vec<_>>(), [100, 200], "{e}");
        assert!(coverage[0].1 > 0.0 && coverage[0].1 <= coverage[1].1 + 0.05, "{e}");
        let walked_m = e["path_length_m"].as_f64().unwrap();
        assert!(walked_m >= start.distance_m(&truth) && walked_m < 230.0 * 0.1, "{e}");

        // Stopped from the viewer's button, explored again from the menu, then closed: the report is
        // the second exploration's.
        let folder = dir.path().join("restarted");
        let mut app = SimApp::new(explore_plan(1000), None, None, None, vec![folder.clone()]).unwrap();
        for _ in 0..150 {
            app.advance().unwrap();
        }
        app.apply(UserEvent::StopExploration).unwrap();
        assert_eq!(app.exploration.as_ref().unwrap().stop_reason.as_deref(), Some("stopped by the user"));
        app.apply(UserEvent::StartExploration).unwrap();
        for _ in 0..20 {
            app.advance().unwrap();
        }
        app.finish().unwrap();
        let e = &report_in(&folder)["exploration"];
        assert_eq!(e["stop_reason"], "the viewer was closed while exploring, after 170 steps", "{e}");
        assert_eq!(e["coverage"], serde_json::json!([]), "the first exploration's coverage is not the second's: {e}");

        // An exploration interrupted by a go-to click ends there; the drive to the goal is then the
        // last one, and it ends when a trajectory replaces it.
        let folder = dir.path().join("replaced");
        let mut app = SimApp::new(explore_plan(1000), None, None, None, vec![folder.clone()]).unwrap();
        for _ in 0..20 {
            app.advance().unwrap();
        }
        app.apply(UserEvent::GoTo { x_m: 1.0, y_m: 1.0 }).unwrap();
        assert!(app.last_explorer.is_some(), "the interrupted explorer is kept");
        assert!(app.exploration.as_ref().unwrap().goal, "the go-to drive is logged now");
        app.apply(UserEvent::RunTrajectory(TrajectoryChoice::Default)).unwrap();
        app.finish().unwrap();
        let e = &report_in(&folder)["exploration"];
        assert_eq!((&e["stop_reason"], &e["steps"]), (&"replaced by a trajectory".into(), &20.into()), "{e}");

        // A drive to a goal (`--goal`) that gets there says so, as a headless run does.
        let folder = dir.path().join("goal");
        let mut plan = explore_plan(1000);
        plan.drive = Drive::Goal { x_m: 1.2, y_m: 0.65 };
        let mut app = SimApp::new(plan, None, None, None, vec![folder.clone()]).unwrap();
        while app.advance().unwrap() {
            assert!(app.session.commands.len() < 200, "no arrival");
        }
        app.finish().unwrap();
        let e = &report_in(&folder)["exploration"];
        assert_eq!((&e["stop_reason"], &e["steps_over_trail"]), (&GOAL_ARRIVED.into(), &0.into()), "{e}");
        assert!(e["explored_fraction"].as_f64().unwrap() > 0.0 && e["coverage"] == serde_json::json!([]), "{e}");
    }

    /// The explorer's sonar stop remembers echoes in the body frame its own commands carry; a move
    /// by hand, or a world edit, leaves them in the wrong place (or wrong), so they are forgotten.
    #[test]
    fn a_move_by_hand_or_a_world_edit_forgets_the_remembered_echoes() {
        let mut app = SimApp::new(explore_plan(1000), None, None, None, Vec::new()).unwrap();
        let remembered = |app: &SimApp| match &app.driver {
            Driver::Explore(e) => e.sonar_stop().memory().len(),
            _ => panic!("not exploring"),
        };
        let hear_something = |app: &mut SimApp| {
            while remembered(app) == 0 {
                assert!(app.advance().unwrap(), "the explorer stopped: {}", app.snapshot.status);
                assert!(app.session.commands.len() < 1000, "no echo within 0.25 m");
            }
        };
        hear_something(&mut app);
        app.apply(UserEvent::Teleop { command: MotionCommand::new(0.0, 0.0, 0.26), measure: false }).unwrap();
        assert_eq!(remembered(&app), 0);
        hear_something(&mut app);
        app.apply(UserEvent::Teleop { command: MotionCommand::new(0.0, 0.0, 0.26), measure: true }).unwrap();
        assert_eq!(remembered(&app), 0);
        hear_something(&mut app);
        let door = app.crawler().world().doors().first().expect("the embedded world has a door").id.clone();
        app.apply(UserEvent::ToggleDoor(door)).unwrap();
        assert_eq!(remembered(&app), 0);
    }

    #[test]
    fn composed_commands_equal_the_moves_in_sequence() {
        let a = MotionCommand::new(0.1, 0.02, 0.3);
        let b = MotionCommand::new(-0.05, 0.04, -0.1);
        let start = Pose2::new(1.0, 2.0, 0.5);
        let two = b.apply(&a.apply(&start));
        let one = compose(&a, &b).apply(&start);
        assert!(two.distance_m(&one) < 1e-12 && angle_diff_rad(two.yaw_rad, one.yaw_rad).abs() < 1e-12);
    }
}
