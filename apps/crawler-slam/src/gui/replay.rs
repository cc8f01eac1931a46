//! The viewer's replay driver: a recording replayed with its filters rerun on the recorded
//! readings, exactly as `replay --headless` reruns them (the same [`ReplayTimeline`] steps the same
//! session loop, so the same seed gives the same estimates), drawn through the `viewer` crate with
//! a timeline to scrub.
//!
//! Run, pause, step and speed work as in the simulation. The timeline (a [`UserEvent::Seek`]) goes
//! to any step: back through the timeline's last checkpoint at or before it, then forward, spread
//! over frames within the frame's time budget so the window stays responsive; the run is paused
//! while the user scrubs. The world panel shows the recorded truth (pose, path, sonar cones with the
//! recorded readings) when the recording has it, over the world when it is at hand (see
//! [`ReplayPlan`]; doors and obstacles as the user left them at each step); the map panel shows
//! the selected filter's best map, particles and paths. The snapshot is marked as a replay, so the
//! viewer offers no teleoperation, exploration, goals or world edits: none of them can change a
//! recording.

use anyhow::Result;
use eframe::egui;
use sim::World;
use slam_core::Pose2;
use slam_core::angle::angle_diff_rad;
use std::path::PathBuf;
use std::sync::Arc;
use viewer::{MapImage, ReplayInfo, Snapshot, UserEvent, ViewerState, WorldView};

use super::finish::Finish;
use super::pacing::{FAST_FRAME_STEP_BUDGET, Pacer};
use super::scene::{MapCache, filter_views, refresh_filters, sonar_views, world_image, world_view};
use super::{FrameDriver, run_window};
use crate::replay_plan::{ReplayPlan, edits_up_to, world_with_edits};
use crate::replay_timeline::ReplayTimeline;
use crate::session::CrawlerSource;
use crawler_io::WorldEditRecord;

/// Opens the viewer on a replay and runs until the window is closed, or, with `quit_after_steps`,
/// until that many steps (at most the recording's) are replayed; then saves `screenshot`, if given,
/// and closes. With `screenshot` alone the picture is taken at the end of the recording.
pub fn run(plan: ReplayPlan, screenshot: Option<PathBuf>, quit_after_steps: Option<usize>) -> Result<()> {
    let title = format!("crawler-slam: replay of {}", plan.world_name);
    run_window(&title, ReplayApp::new(plan, screenshot, quit_after_steps)?)
}

/// The replay in the viewer: the timeline, what is drawn, and the run state.
pub struct ReplayApp {
    timeline: ReplayTimeline,
    /// The true world at the current step and its image, when at hand.
    world: Option<(World, Arc<MapImage>)>,
    /// The world at the start of the run, and the doors and obstacles changed during it.
    start_world: Option<World>,
    world_edits: Vec<WorldEditRecord>,
    /// How many of `world_edits` the shown world has.
    edits_shown: usize,
    /// Name of the recorded world or source, for the status line.
    source_name: String,
    position_only_truth: bool,
    /// The start pose (where the filters' paths begin).
    start: Pose2,
    running: bool,
    /// The step a seek is heading for, while it is being computed.
    seek_target: Option<usize>,
    viewer: ViewerState,
    snapshot: Snapshot,
    /// Steps of the session that the snapshot's histories hold.
    synced: usize,
    pacer: Pacer,
    maps: MapCache,
    finish: Finish,
}

impl ReplayApp {
    /// Starts the replay at step 0, running.
    pub fn new(plan: ReplayPlan, screenshot: Option<PathBuf>, quit_after_steps: Option<usize>) -> Result<Self> {
        let timeline = ReplayTimeline::new(&plan)?;
        let start = plan.replay.metadata.start_pose;
        let world = plan.world.clone().map(|w| {
            let image = Arc::new(world_image(&w));
            (w, image)
        });
        let world_edits = plan.replay.world_edits.clone();
        let session = timeline.session();
        let snapshot = Snapshot {
            robot_radius_m: session.source.geometry().radius_m,
            filters: filter_views(&session.filters, start),
            replay: Some(ReplayInfo { length: timeline.last_step() }),
            ..Default::default()
        };
        let mut viewer = ViewerState::default();
        if quit_after_steps.is_some() {
            viewer.speed_steps_per_s = 1000.0;
        }
        let mut app = Self {
            timeline,
            world,
            start_world: plan.world,
            world_edits,
            edits_shown: 0,
            source_name: plan.world_name,
            position_only_truth: plan.position_only_truth,
            start,
            running: true,
            seek_target: None,
            viewer,
            snapshot,
            synced: 0,
            pacer: Pacer::default(),
            maps: MapCache::default(),
            finish: Finish::new(screenshot, quit_after_steps),
        };
        app.reset_histories();
        Ok(app)
    }

    /// Empties the snapshot's histories down to the start (before a rebuild).
    fn reset_histories(&mut self) {
        let initial = self.timeline.session().initial.truth;
        let snap = &mut self.snapshot;
        snap.true_path = initial.map(|t| vec![[t.x_m, t.y_m]]).unwrap_or_default();
        snap.dead_reckoning_path.clear();
        for view in &mut snap.filters {
            view.path = vec![[self.start.x_m, self.start.y_m]];
            view.n_eff.clear();
            view.position_error_m.clear();
            view.heading_error_rad.clear();
            view.cumulative_error_m.clear();
        }
        self.synced = 0;
    }

    /// Appends the steps the session took since the last sync to the snapshot's histories.
    fn sync_histories(&mut self) {
        let s = self.timeline.session();
        let snap = &mut self.snapshot;
        for j in self.synced..s.commands.len() {
            let truth = s.observations[j].truth;
            if let Some(t) = truth {
                snap.true_path.push([t.x_m, t.y_m]);
            }
            let dr = s.dead_reckoning[j];
            snap.dead_reckoning_path.push([dr.x_m, dr.y_m]);
            for (view, track) in snap.filters.iter_mut().zip(&s.filters) {
                let estimate = track.estimates[j];
                view.path.push([estimate.x_m, estimate.y_m]);
                view.n_eff.push(track.n_eff[j]);
                if let Some(t) = truth {
                    let error_m = estimate.distance_m(&t);
                    view.position_error_m.push(error_m);
                    if !self.position_only_truth {
                        view.heading_error_rad.push(angle_diff_rad(estimate.yaw_rad, t.yaw_rad).abs());
                    }
                    let total = view.cumulative_error_m.last().copied().unwrap_or(0.0) + error_m;
                    view.cumulative_error_m.push(total);
                }
            }
        }
        self.synced = s.commands.len();
    }

    /// Starts going to `step`: back to a checkpoint now, forward over the next frames.
    fn seek(&mut self, step: usize) {
        let step = step.min(self.timeline.last_step());
        let before = self.timeline.step();
        if self.timeline.rewind_for(step) < before {
            self.reset_histories();
            self.maps.invalidate();
        }
        self.seek_target = (step > self.timeline.step()).then_some(step);
        self.running = false;
        self.snapshot.status.clear();
    }

    /// Completes a seek in progress at once.
    fn finish_seek(&mut self) -> Result<()> {
        if let Some(target) = self.seek_target.take() {
            self.timeline.seek(target)?;
        }
        Ok(())
    }

    fn apply(&mut self, event: UserEvent) -> Result<()> {
        match event {
            UserEvent::Run if self.timeline.at_end() && self.seek_target.is_none() => {
                self.snapshot.status = "at the end of the recording: move the timeline back to replay".into();
            }
            UserEvent::Run => self.running = true,
            UserEvent::Pause => self.running = false,
            UserEvent::Step => {
                self.running = false;
                self.finish_seek()?;
                if !self.timeline.step_forward()? {
                    self.snapshot.status = "at the end of the recording".into();
                }
            }
            UserEvent::SetSpeed(_) => {}
            UserEvent::SelectFilter(_) => self.maps.invalidate(),
            UserEvent::Seek(step) => self.seek(step),
            UserEvent::Teleop { .. }
            | UserEvent::RunTrajectory(_)
            | UserEvent::StartExploration
            | UserEvent::StopExploration
            | UserEvent::GoTo { .. }
            | UserEvent::ToggleDoor(_)
            | UserEvent::MoveObstacle { .. } => {
                self.snapshot.status = "a replay cannot move the crawler or change its world".into();
            }
        }
        Ok(())
    }

    /// Continues a seek, or runs the steps the speed asks for, within the frame's time budget.
    fn run_steps(&mut self) -> Result<()> {
        if let Some(target) = self.seek_target {
            self.pacer.begin_frame(self.viewer.speed_steps_per_s, false, false);
            while self.timeline.step() < target && self.pacer.in_budget(FAST_FRAME_STEP_BUDGET) {
                self.timeline.step_forward()?;
            }
            if self.timeline.step() >= target {
                self.seek_target = None;
            }
            return Ok(());
        }
        let racing = self.finish.racing(self.timeline.step());
        let was_running = self.running;
        self.pacer.begin_frame(self.viewer.speed_steps_per_s, self.running, racing);
        while self.running && self.pacer.take_step() {
            if self.finish.steps_reached(self.timeline.step()) || !self.timeline.step_forward()? {
                self.running = false;
            }
        }
        self.pacer.end_frame(self.viewer.speed_steps_per_s);
        if was_running && self.timeline.at_end() {
            self.running = false;
            self.snapshot.status = format!("end of the recording ({} steps)", self.timeline.last_step());
        }
        Ok(())
    }

    /// Refreshes the snapshot for the session's current step.
    fn refresh_snapshot(&mut self) {
        self.sync_histories();
        let s = self.timeline.session();
        let snap = &mut self.snapshot;
        snap.step = self.timeline.step();
        snap.running = self.running;
        snap.mode = match self.seek_target {
            Some(target) => format!("replay of {}: seeking step {target}", self.source_name),
            None => format!("replay of {} ({} steps)", self.source_name, self.timeline.last_step()),
        };
        let current = s.observations.last().unwrap_or(&s.initial);
        snap.true_pose = current.truth;
        snap.sonars = match current.truth {
            Some(truth) => sonar_views(s.source.geometry(), &truth, &current.sonar),
            None => Vec::new(),
        };
        let edits = edits_up_to(&self.world_edits, snap.step);
        if edits != self.edits_shown
            && let Some(start) = &self.start_world
        {
            let world = world_with_edits(start, &self.world_edits[..edits]);
            let image = Arc::new(world_image(&world));
            self.world = Some((world, image));
            self.edits_shown = edits;
        }
        snap.world = match &self.world {
            Some((world, image)) => world_view(world, image),
            None => WorldView::default(),
        };
        let step = snap.step;
        refresh_filters(snap, &s.filters, self.viewer.selected_filter, step, &mut self.maps);
    }

    /// Whether the run is over for `--quit-after-steps` and `--screenshot`.
    fn done(&self) -> bool {
        let at_end = self.timeline.at_end() && self.seek_target.is_none();
        match self.finish.quit_after_steps {
            Some(_) => self.finish.steps_reached(self.timeline.step()) || at_end,
            None => self.finish.screenshot.is_some() && at_end && !self.running,
        }
    }
}

impl FrameDriver for ReplayApp {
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
        self.finish.poll(ui.ctx(), done, self.timeline.step())?;
        if self.running || self.seek_target.is_some() {
            ui.ctx().request_repaint();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay_timeline::tests::record_sim_run;
    use eframe::egui::accesskit::Role;
    use egui_kittest::Harness;
    use egui_kittest::kittest::Queryable;
    use std::path::Path;

    fn harness(path: &Path) -> Harness<'static, ReplayApp> {
        let plan = ReplayPlan::open(path, &[], None).unwrap();
        let app = ReplayApp::new(plan, None, None).unwrap();
        Harness::builder().with_size(super::super::WINDOW_SIZE).build_ui_state(|ui, app| app.frame(ui).unwrap(), app)
    }

    /// Frames until no seek is left (a seek is spread over frames).
    fn settle(h: &mut Harness<'_, ReplayApp>) {
        for _ in 0..500 {
            h.step();
            if h.state().seek_target.is_none() {
                h.step();
                return;
            }
        }
        panic!("the seek did not finish");
    }

    /// The filters' estimates after running straight to `step`.
    fn straight(path: &Path, step: usize) -> Vec<(Vec<Pose2>, Vec<Pose2>)> {
        let mut t = ReplayTimeline::new(&ReplayPlan::open(path, &[], None).unwrap()).unwrap();
        t.seek(step).unwrap();
        t.session()
            .filters
            .iter()
            .map(|f| (f.estimates.clone(), f.filter.particles().iter().map(|p| p.pose).collect()))
            .collect()
    }

    fn shown(h: &Harness<'_, ReplayApp>) -> Vec<(Vec<Pose2>, Vec<Pose2>)> {
        h.state()
            .timeline
            .session()
            .filters
            .iter()
            .map(|f| (f.estimates.clone(), f.filter.particles().iter().map(|p| p.pose).collect()))
            .collect()
    }

    /// Checks that the snapshot shows the session's state at `step`: histories one per step, the
    /// recorded truth of that step, the filters' current estimates.
    fn assert_snapshot_at(h: &Harness<'_, ReplayApp>, step: usize) {
        let app = h.state();
        let snap = &app.snapshot;
        let session = app.timeline.session();
        assert_eq!(snap.step, step);
        assert_eq!(snap.true_path.len(), step + 1);
        let truth = if step == 0 { session.initial.truth } else { session.observations[step - 1].truth };
        assert_eq!(snap.true_pose, truth);
        assert!(truth.is_some(), "a simulated recording has truth");
        for (view, track) in snap.filters.iter().zip(&session.filters) {
            assert_eq!(view.path.len(), step + 1);
            assert_eq!(view.position_error_m.len(), step);
            assert_eq!(view.estimate, track.filter.estimate().mean);
            if step > 0 {
                let last = track.estimates[step - 1];
                assert_eq!(view.path[step], [last.x_m, last.y_m]);
            }
        }
        assert_eq!(snap.sonars.len(), session.source.geometry().sonars.len());
        assert!(snap.world.image.is_some(), "the embedded world is shown");
        assert!(snap.filters[0].map.is_some(), "the selected filter's map is shown");
    }

    #[test]
    fn the_timeline_scrubs_the_replayed_session() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        record_sim_run(&path, 80, 2);
        let mut h = harness(&path);
        h.step();
        assert!(h.state().running, "a replay starts running");
        assert!(h.query_by_label("Timeline:").is_some());
        assert!(h.query_by_label("Forward").is_none() && h.query_by_label("Explore").is_none());
        h.get_by_label("Pause").click();
        h.step();
        h.step();
        assert!(!h.state().running);

        // Forward past what was computed.
        h.get_by_role_and_label(Role::Slider, "step").set_value_accesskit(60.0);
        settle(&mut h);
        assert_eq!(h.state().timeline.step(), 60);
        assert_snapshot_at(&h, 60);
        assert_eq!(shown(&h), straight(&path, 60));

        // Back, between checkpoints: exactly the forward run's state.
        h.get_by_role_and_label(Role::Slider, "step").set_value_accesskit(33.0);
        settle(&mut h);
        assert_eq!(h.state().timeline.step(), 33);
        assert_snapshot_at(&h, 33);
        assert_eq!(shown(&h), straight(&path, 33));

        // Step once, then drag the slider with the pointer to about a quarter of the timeline.
        h.get_by_label("Step").click();
        h.step();
        assert_eq!(h.state().timeline.step(), 34);
        let rail = h.get_by_role_and_label(Role::Slider, "step").rect();
        let from = rail.left_center() + egui::vec2(rail.width() * 0.42, 0.0);
        let to = rail.left_center() + egui::vec2(rail.width() * 0.25, 0.0);
        h.hover_at(from);
        h.drag_at(from);
        h.step();
        for k in 1..=6 {
            h.hover_at(from + (to - from) * (k as f32 / 6.0));
            h.step();
        }
        h.drop_at(to);
        settle(&mut h);
        let k = h.state().timeline.step();
        assert!((12..=28).contains(&k), "dragged to step {k}");
        assert_eq!(h.state().viewer.seek_step, k);
        assert_snapshot_at(&h, k);
        assert_eq!(shown(&h), straight(&path, k));

        // Run fast to the end: it stops there.
        h.get_by_role_and_label(Role::Slider, "steps/s").set_value_accesskit(1000.0);
        h.get_by_label("Run").click();
        let started = std::time::Instant::now();
        while started.elapsed() < std::time::Duration::from_secs(60) {
            h.step();
            if !h.state().running {
                break;
            }
        }
        assert_eq!(h.state().timeline.step(), 80);
        assert!(h.state().snapshot.status.contains("end of the recording"), "{}", h.state().snapshot.status);
        assert_snapshot_at(&h, 80);
        h.key_press(egui::Key::W);
        h.step();
        assert!(!h.state().snapshot.status.contains("cannot"), "a key drove the replay");
        assert_eq!(h.state().timeline.step(), 80);
    }
}
