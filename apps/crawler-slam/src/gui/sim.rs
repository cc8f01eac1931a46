//! The desktop viewer's session driver: one [`Session`] over the simulated crawler, stepped inside
//! the eframe frame loop, drawn through the `viewer` crate.
//!
//! Each frame: apply the user's events from the previous frame, run as many steps as the speed
//! asks for (never more than [`FRAME_STEP_BUDGET`] of wall time, so the window stays responsive),
//! refresh the [`Snapshot`] and draw it. Who decides the next command is a [`Driver`]: the run's
//! trajectory (steered by the simulated operator unless `--open-loop`), the explorer, the PID
//! towards a clicked point, or nobody (teleoperation only).
//!
//! Teleoperation with "measure" is an ordinary session step: move, sense, filter. Without it the
//! simulated crawler moves but nothing is sensed or filtered; the move is remembered as odometry
//! and composed with the next measured step's command, so the filters see the whole motion (one
//! prediction over both moves) together with the next measurement, as the seed's "move without
//! measuring" did. The source ([`GuiSource`]) then executes only the new part of the move.

use anyhow::{Context, Result, anyhow};
use eframe::egui;
use explore::pid::{HeadingPid, Steer};
use explore::{ExploreConfig, ExploreDecision, Explorer};
use sim::{Operator, Shape, SimCrawler, Trajectory, World};
use slam_core::angle::angle_diff_rad;
use slam_core::{CrawlerGeometry, MotionCommand, Pose2};
use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use viewer::{
    DoorView, ExplorationView, FilterView, MapImage, ObstacleView, ShapeView, Snapshot, SonarView, TrajectoryChoice,
    UserEvent, ViewerState, WorldView,
};

use crate::session::{CrawlerSource, Observation, Session};
use crate::sim_run::{Drive, SimRunPlan};
use crate::sim_source::SimSource;

/// Largest correction the simulated operator adds to a planned step, metres (as in `sim_run`).
const OPERATOR_MAX_CORRECTION_M: f64 = 0.03;
/// Largest correction the simulated operator adds to a planned step, radians (as in `sim_run`).
const OPERATOR_MAX_CORRECTION_RAD: f64 = 0.087;
/// Wall time spent stepping per frame at most.
const FRAME_STEP_BUDGET: Duration = Duration::from_millis(25);
/// Wall time spent stepping per frame at most while racing to `--quit-after-steps`.
const FAST_FRAME_STEP_BUDGET: Duration = Duration::from_millis(80);
/// Most particles drawn per filter (a regular subsample beyond).
const MAX_DRAWN_PARTICLES: usize = 2000;
/// Frames drawn after the last step before the screenshot is taken (lets the layout settle).
const SETTLE_FRAMES: u32 = 3;
/// The window's size, points.
const WINDOW_SIZE: [f32; 2] = [1400.0, 900.0];

/// Opens the viewer on a prepared plan and runs until the window is closed, or, with
/// `quit_after_steps`, until that many steps are done (then saves `screenshot`, if given, and
/// closes). With `screenshot` alone the picture is taken when the plan's own drive is done.
pub fn run(plan: SimRunPlan, screenshot: Option<PathBuf>, quit_after_steps: Option<usize>) -> Result<()> {
    let app = GuiApp::new(plan, screenshot, quit_after_steps)?;
    let failure = app.failure.clone();
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size(WINDOW_SIZE).with_title("crawler-slam"),
        ..Default::default()
    };
    eframe::run_native("crawler-slam", options, Box::new(move |_cc| Ok(Box::new(app))))
        .map_err(|e| anyhow!("the viewer window failed: {e}"))?;
    match failure.borrow_mut().take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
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
    /// The PID towards a point, on the first filter's estimate.
    Goal { pid: HeadingPid, goal_m: (f64, f64) },
}

impl Driver {
    fn mode(&self) -> String {
        match self {
            Driver::Idle => "teleoperation".into(),
            Driver::Trajectory { commands, next, operator } => {
                let how = if operator.is_some() { "operator" } else { "open loop" };
                format!("trajectory {next}/{} ({how})", commands.len())
            }
            Driver::Explore(_) => "exploring".into(),
            Driver::Goal { goal_m, .. } => format!("going to ({:.2}, {:.2})", goal_m.0, goal_m.1),
        }
    }
}

/// The command of `a` followed by `b`, as one command (translate, then rotate, in the body frame).
fn compose(a: &MotionCommand, b: &MotionCommand) -> MotionCommand {
    let p = b.apply(&a.apply(&Pose2::default()));
    MotionCommand::new(p.x_m, p.y_m, p.yaw_rad)
}

fn shape_view(shape: &Shape) -> ShapeView {
    match *shape {
        Shape::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
            ShapeView::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m }
        }
        Shape::Box { x_min_m, y_min_m, x_max_m, y_max_m } => ShapeView::Box { x_min_m, y_min_m, x_max_m, y_max_m },
        Shape::Circle { x_m, y_m, radius_m } => ShapeView::Circle { x_m, y_m, radius_m },
    }
}

/// The static part of the true world (free white, walls black, unknown grey); doors and obstacles
/// are drawn on top by the viewer.
fn world_image(world: &World) -> MapImage {
    let b = world.bounds();
    MapImage::from_fn(b.min, b.width, b.height, world.resolution_m(), 0, |c| match world.kind(c) {
        sim::CellKind::Free => [255, 255, 255, 255],
        sim::CellKind::Occupied => [25, 25, 25, 255],
        sim::CellKind::Unknown => [150, 150, 150, 255],
    })
}

fn world_view(world: &World, image: &Arc<MapImage>) -> WorldView {
    WorldView {
        image: Some(image.clone()),
        doors: world
            .doors()
            .iter()
            .map(|d| DoorView { id: d.id.clone(), shape: shape_view(&d.shape), open: d.open })
            .collect(),
        obstacles: world
            .movable_obstacles()
            .iter()
            .map(|o| ObstacleView { id: o.id.clone(), shape: shape_view(&o.shape) })
            .collect(),
    }
}

/// The viewer app: the session, who drives it, and what is drawn.
struct GuiApp {
    plan: SimRunPlan,
    session: Session<GuiSource>,
    driver: Driver,
    running: bool,
    viewer: ViewerState,
    snapshot: Snapshot,
    /// The composed odometry of moves made without a measurement since the last one.
    pending: Option<MotionCommand>,
    /// Steps owed by the speed setting (fractional).
    owed_steps: f64,
    last_frame: Option<Instant>,
    world_image: Arc<MapImage>,
    /// The explorer of the last exploration, kept to show its frontiers after it stopped.
    last_explorer: Option<Box<Explorer>>,
    /// (filter, step) of the map image in the snapshot.
    map_built_for: Option<(usize, usize)>,
    map_revision: u64,
    quit_after_steps: Option<usize>,
    screenshot: Option<PathBuf>,
    shot: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
    shot_requested: bool,
    frames_since_done: u32,
    closing: bool,
    failure: Rc<RefCell<Option<anyhow::Error>>>,
}

impl GuiApp {
    fn new(plan: SimRunPlan, screenshot: Option<PathBuf>, quit_after_steps: Option<usize>) -> Result<Self> {
        let crawler =
            SimCrawler::new(plan.world.clone(), plan.geometry.clone(), plan.start, plan.crawler.clone(), plan.seed);
        let source = GuiSource { sim: SimSource::new(crawler), physical: None, pending_collided: false };
        let session = Session::start(source, &plan.specs, plan.seed)
            .with_context(|| format!("starting the run on {} (seed {})", plan.world_name, plan.seed))?;
        let driver = match &plan.drive {
            Drive::Trajectory { open_loop } => trajectory_driver(&plan.trajectory, plan.start, plan.steps, *open_loop),
            Drive::Explore(config) => Driver::Explore(Box::new(explorer(config, &plan.geometry))),
            Drive::Goal { x_m, y_m } => {
                Driver::Goal { pid: HeadingPid::new(ExploreConfig::default().pid), goal_m: (*x_m, *y_m) }
            }
        };
        let world_image = Arc::new(world_image(&plan.world));
        let snapshot = Snapshot {
            running: true,
            robot_radius_m: plan.geometry.radius_m,
            true_path: vec![[plan.start.x_m, plan.start.y_m]],
            filters: session
                .filters
                .iter()
                .map(|t| FilterView {
                    name: t.spec.name.clone(),
                    particle_count: t.filter.particles().len(),
                    path: vec![[plan.start.x_m, plan.start.y_m]],
                    ..Default::default()
                })
                .collect(),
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
            owed_steps: 0.0,
            last_frame: None,
            world_image,
            last_explorer: None,
            map_built_for: None,
            map_revision: 0,
            quit_after_steps,
            screenshot,
            shot: Arc::new(Mutex::new(None)),
            shot_requested: false,
            frames_since_done: 0,
            closing: false,
            failure: Rc::new(RefCell::new(None)),
        })
    }

    fn crawler(&mut self) -> &mut SimCrawler {
        &mut self.session.source.sim.crawler
    }

    /// The driver's next command, or `None` when it is done (it then says why in the status).
    fn next_command(&mut self) -> Option<MotionCommand> {
        let truth = self.session.source.sim.crawler.true_pose();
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
            Driver::Explore(explorer) => match explorer.next_command(&track.filter.best_particle().map, &estimate) {
                ExploreDecision::Move(command) => Some(command),
                ExploreDecision::Stop(reason) => {
                    self.snapshot.status = format!("exploration stopped: {reason}");
                    None
                }
            },
            Driver::Goal { pid, goal_m } => match pid.step(&estimate, *goal_m) {
                Steer::Move(command) => Some(command),
                Steer::Arrived => {
                    self.snapshot.status = format!("arrived at ({:.2}, {:.2})", goal_m.0, goal_m.1);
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
        if collided && let Driver::Explore(explorer) = &mut self.driver {
            explorer.report_collision();
        }
        self.record_step();
        Ok(())
    }

    /// Moves the crawler without sensing or filtering (see the module doc).
    fn unmeasured_move(&mut self, command: MotionCommand) {
        let outcome = self.crawler().execute(command);
        self.session.source.pending_collided |= outcome.collided;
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
                    self.driver = trajectory_driver(&t, here, t.len(), open_loop);
                    self.snapshot.status = format!("running a trajectory of {} commands from here", t.len());
                    self.running = true;
                }
            }
            UserEvent::StartExploration => {
                let config = match &self.plan.drive {
                    Drive::Explore(c) => c.clone(),
                    _ => ExploreConfig::default(),
                };
                self.driver = Driver::Explore(Box::new(explorer(&config, &self.plan.geometry)));
                self.snapshot.status = "exploring".into();
                self.running = true;
            }
            UserEvent::StopExploration => match std::mem::replace(&mut self.driver, Driver::Idle) {
                Driver::Explore(explorer) => {
                    self.last_explorer = Some(explorer);
                    self.running = false;
                    self.snapshot.status = "exploration stopped by the user".into();
                }
                other => self.driver = other,
            },
            UserEvent::GoTo { x_m, y_m } => {
                self.driver = Driver::Goal { pid: HeadingPid::new(ExploreConfig::default().pid), goal_m: (x_m, y_m) };
                self.snapshot.status = format!("driving to ({x_m:.2}, {y_m:.2}) on the first filter's estimate");
                self.running = true;
            }
            UserEvent::SelectFilter(_) => self.map_built_for = None,
            UserEvent::ToggleDoor(id) => {
                let open = self.crawler().world().doors().iter().find(|d| d.id == id).map(|d| d.open);
                match open {
                    Some(open) => {
                        self.crawler().world_mut().set_door_open(&id, !open)?;
                        self.snapshot.status = format!("door {id} {}", if open { "closed" } else { "opened" });
                    }
                    None => self.snapshot.status = format!("no door `{id}`"),
                }
            }
            UserEvent::MoveObstacle { id, x_m, y_m } => self.move_obstacle(&id, x_m, y_m),
            UserEvent::Seek(_) => self.snapshot.status = "this is a live simulation, not a replay".into(),
        }
        Ok(())
    }

    /// Moves an obstacle unless it would land on the crawler.
    fn move_obstacle(&mut self, id: &str, x_m: f64, y_m: f64) {
        let radius_m = self.plan.geometry.radius_m;
        let crawler = &mut self.session.source.sim.crawler;
        let pose = crawler.true_pose();
        let before = crawler.world().movable_obstacles().iter().find(|o| o.id == id).map(|o| o.shape);
        let world = crawler.world_mut();
        self.snapshot.status = match before {
            None => format!("no obstacle `{id}`"),
            Some(before) => match world.move_obstacle(id, x_m, y_m) {
                Err(e) => format!("cannot move obstacle {id}: {e}"),
                Ok(()) if world.disk_collides(pose.x_m, pose.y_m, radius_m) => {
                    let [cx, cy] = shape_view(&before).center_m();
                    let _ = world.move_obstacle(id, cx, cy);
                    format!("obstacle {id} would cover the crawler; left where it was")
                }
                Ok(()) => format!("obstacle {id} moved to ({x_m:.2}, {y_m:.2})"),
            },
        };
    }

    /// Runs the steps the speed asks for this frame, within the frame's time budget.
    fn run_steps(&mut self) -> Result<()> {
        let now = Instant::now();
        let dt = self.last_frame.map_or(0.0, |t| (now - t).as_secs_f64().min(0.1));
        self.last_frame = Some(now);
        if !self.running {
            self.owed_steps = 0.0;
            return Ok(());
        }
        let racing = self.quit_after_steps.is_some_and(|n| self.session.commands.len() < n);
        let budget = if racing { FAST_FRAME_STEP_BUDGET } else { FRAME_STEP_BUDGET };
        self.owed_steps += f64::from(self.viewer.speed_steps_per_s) * dt;
        if racing {
            self.owed_steps = f64::INFINITY;
        }
        while self.running && self.owed_steps >= 1.0 && now.elapsed() < budget {
            if let Some(n) = self.quit_after_steps
                && self.session.commands.len() >= n
            {
                self.running = false;
                break;
            }
            if !self.advance()? {
                break;
            }
            self.owed_steps -= 1.0;
        }
        // Do not build up a backlog when stepping is slower than asked.
        self.owed_steps = self.owed_steps.min(f64::from(self.viewer.speed_steps_per_s) * 0.1 + 1.0);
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
        snap.sonars = crawler
            .geometry()
            .sonars
            .iter()
            .enumerate()
            .map(|(i, mount)| SonarView {
                world_from_sensor: truth.compose(&mount.robot_from_sensor),
                half_opening_rad: mount.half_opening_rad(),
                max_range_m: mount.max_range_m,
                range_m: readings.get(i).and_then(|r| r.range_m()),
            })
            .collect();
        let selected = self.viewer.selected_filter.min(s.filters.len() - 1);
        for (i, (view, track)) in snap.filters.iter_mut().zip(&s.filters).enumerate() {
            let particles = track.filter.particles();
            let every = particles.len().div_ceil(MAX_DRAWN_PARTICLES).max(1);
            view.particles = particles.iter().step_by(every).map(|p| p.pose).collect();
            view.estimate = track.filter.estimate().mean;
            if i != selected {
                view.map = None;
            }
        }
        if self.map_built_for != Some((selected, snap.step)) {
            self.map_revision += 1;
            let grid = &s.filters[selected].filter.best_particle().map;
            snap.filters[selected].map = MapImage::from_grid(grid, self.map_revision).map(Arc::new);
            self.map_built_for = Some((selected, snap.step));
        }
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
            Driver::Goal { goal_m, .. } => {
                ExplorationView { available: true, goal: Some([goal_m.0, goal_m.1]), ..Default::default() }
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

    /// `--quit-after-steps` and `--screenshot`: once done, let the frame settle, take the picture,
    /// save it and close.
    fn finish_if_done(&mut self, ctx: &egui::Context) -> Result<()> {
        if self.closing {
            return Ok(());
        }
        let done = match self.quit_after_steps {
            Some(n) => self.session.commands.len() >= n || (!self.running && matches!(self.driver, Driver::Idle)),
            None => self.screenshot.is_some() && !self.running && matches!(self.driver, Driver::Idle),
        };
        if !done {
            return Ok(());
        }
        self.running = false;
        self.frames_since_done += 1;
        ctx.request_repaint();
        let Some(path) = self.screenshot.clone() else {
            self.closing = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return Ok(());
        };
        if self.frames_since_done < SETTLE_FRAMES {
            return Ok(());
        }
        if !self.shot_requested {
            self.shot_requested = true;
            let slot = self.shot.clone();
            ctx.request_screenshot(move |image| {
                if let Ok(mut s) = slot.lock() {
                    *s = Some(image);
                }
            });
            return Ok(());
        }
        let image = self.shot.lock().map_err(|_| anyhow!("screenshot slot poisoned"))?.take();
        if let Some(image) = image {
            let [w, h] = image.size;
            image::save_buffer(&path, image.as_raw(), w as u32, h as u32, image::ExtendedColorType::Rgba8)
                .with_context(|| format!("writing the screenshot {}", path.display()))?;
            eprintln!("wrote {} ({w} x {h}) after {} steps", path.display(), self.session.commands.len());
            self.closing = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        Ok(())
    }

    fn frame(&mut self, ui: &mut egui::Ui) -> Result<()> {
        self.run_steps()?;
        self.refresh_snapshot();
        let events = viewer::ui(ui, &self.snapshot, &mut self.viewer);
        for event in events {
            self.apply(event)?;
        }
        self.finish_if_done(ui.ctx())?;
        if self.running {
            ui.ctx().request_repaint();
        }
        Ok(())
    }
}

impl eframe::App for GuiApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if self.closing && self.failure.borrow().is_some() {
            return;
        }
        if let Err(e) = self.frame(ui) {
            *self.failure.borrow_mut() = Some(e);
            self.closing = true;
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

fn trajectory_driver(trajectory: &Trajectory, from: Pose2, steps: usize, open_loop: bool) -> Driver {
    let operator = (!open_loop)
        .then(|| Operator::new(trajectory, from, steps, OPERATOR_MAX_CORRECTION_M, OPERATOR_MAX_CORRECTION_RAD));
    Driver::Trajectory { commands: trajectory.cycle(steps).collect(), next: 0, operator }
}

fn explorer(config: &ExploreConfig, geometry: &CrawlerGeometry) -> Explorer {
    let mut config = config.clone();
    config.robot_radius_m = geometry.radius_m;
    Explorer::new(config)
}

#[cfg(test)]
mod tests {
    use super::*;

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
