//! A replay that can go to any step: the session over a recording, plus checkpoints of its filters
//! for going back.
//!
//! Going forward is the ordinary session loop (`Session::step` with the recorded command), exactly
//! as the headless replay runs it, so the same seed gives the same estimates. Every
//! `checkpoint_every` steps, the first time a step is reached, the filters are cloned (particle maps
//! share their tiles copy-on-write, so a checkpoint costs the particle vectors and only the tiles
//! written since). Seeking back to step k restores the last checkpoint at or before k, forgets the
//! session's history after it, and reruns forward to k: the filter is deterministic for a seed, so
//! the state after the seek is bit for bit the state the forward run had at k (tested). Seeking
//! forward just steps on. At most [`MAX_CHECKPOINTS`] are kept: past that every other one is
//! dropped and the spacing doubles, so memory stays bounded and a seek back reruns at most one
//! spacing of steps.

use anyhow::{Result, bail};
use slam_core::{MotionCommand, ParticleFilter};

use crate::replay_plan::ReplayPlan;
use crate::replay_source::ReplaySource;
use crate::session::Session;

/// Steps between checkpoints at first.
pub const CHECKPOINT_EVERY_STEPS: usize = 25;
/// Checkpoints kept at most (the spacing doubles beyond).
pub const MAX_CHECKPOINTS: usize = 48;

/// The filters as they were after one step.
struct Checkpoint {
    step: usize,
    filters: Vec<ParticleFilter>,
}

/// A replay session that can seek (see the module doc).
pub struct ReplayTimeline {
    session: Session<ReplaySource>,
    commands: Vec<MotionCommand>,
    /// Sorted by step; always holds step 0.
    checkpoints: Vec<Checkpoint>,
    checkpoint_every: usize,
}

impl ReplayTimeline {
    /// Starts the session on the plan's recording (the first scan integrated: step 0).
    pub fn new(plan: &ReplayPlan) -> Result<Self> {
        let source = ReplaySource::new(&plan.replay)?;
        let commands = source.commands();
        let session = Session::start(source, &plan.specs, plan.seed)?;
        Self::from_session(session, commands)
    }

    /// A timeline over a session that has just started on a recording whose commands are `commands`.
    fn from_session(session: Session<ReplaySource>, commands: Vec<MotionCommand>) -> Result<Self> {
        if !session.commands.is_empty() {
            bail!("a replay timeline starts at step 0");
        }
        let filters = session.filters.iter().map(|t| t.filter.clone()).collect();
        Ok(Self {
            session,
            commands,
            checkpoints: vec![Checkpoint { step: 0, filters }],
            checkpoint_every: CHECKPOINT_EVERY_STEPS,
        })
    }

    /// The session at the current step.
    pub fn session(&self) -> &Session<ReplaySource> {
        &self.session
    }

    /// The current step: moves replayed so far.
    pub fn step(&self) -> usize {
        self.session.commands.len()
    }

    /// The recording's length in moves: the last step.
    pub fn last_step(&self) -> usize {
        self.commands.len()
    }

    /// Whether the current step is the recording's last.
    pub fn at_end(&self) -> bool {
        self.step() >= self.last_step()
    }

    /// Replays the next recorded step; `false` (and nothing done) at the end of the recording.
    pub fn step_forward(&mut self) -> Result<bool> {
        let Some(&command) = self.commands.get(self.step()) else {
            return Ok(false);
        };
        self.session.step(command)?;
        self.checkpoint_if_due();
        Ok(true)
    }

    /// Goes back to the last checkpoint at or before `step` when `step` is behind the current step
    /// (nothing otherwise), so that stepping forward reaches `step`. Returns the step now current.
    pub fn rewind_for(&mut self, step: usize) -> usize {
        if step >= self.step() {
            return self.step();
        }
        let index = self.checkpoints.partition_point(|c| c.step <= step) - 1;
        let checkpoint = &self.checkpoints[index];
        self.session.truncate_history(checkpoint.step);
        for (track, filter) in self.session.filters.iter_mut().zip(&checkpoint.filters) {
            track.filter = filter.clone();
        }
        self.session.source.rewind(checkpoint.step);
        checkpoint.step
    }

    /// Goes to `step` (clamped to the recording's end): back through a checkpoint, then forward.
    pub fn seek(&mut self, step: usize) -> Result<()> {
        let step = step.min(self.last_step());
        self.rewind_for(step);
        while self.step() < step {
            self.step_forward()?;
        }
        Ok(())
    }

    fn checkpoint_if_due(&mut self) {
        let step = self.step();
        let last = self.checkpoints.last().map_or(0, |c| c.step);
        if !step.is_multiple_of(self.checkpoint_every) || step <= last {
            return;
        }
        let filters = self.session.filters.iter().map(|t| t.filter.clone()).collect();
        self.checkpoints.push(Checkpoint { step, filters });
        if self.checkpoints.len() > MAX_CHECKPOINTS {
            self.checkpoint_every *= 2;
            let every = self.checkpoint_every;
            self.checkpoints.retain(|c| c.step.is_multiple_of(every));
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::evaluation::EvaluationOptions;
    use crate::sim_run::{Drive, PlanInputs, SimRunPlan};
    use slam_core::Pose2;
    use std::path::Path;

    /// Records a short simulated run of the embedded world into `path` (the app's own recording
    /// code: `SimRunPlan::run` with a recorder), with two filters.
    pub(crate) fn record_sim_run(path: &Path, steps: usize, seed: u64) {
        let filters = ["likelihood-field:12".to_string(), "beam:8,rays=3".to_string()];
        let plan = SimRunPlan::prepare(PlanInputs {
            world_name: crate::sim_run::EMBEDDED_WORLD_NAME.to_string(),
            world: sim::default_world(),
            start: None,
            trajectory: None,
            steps: Some(steps),
            seed,
            filters: &filters,
            config: &crate::run_config::RunConfig::default(),
            drive: Drive::Trajectory { open_loop: false },
        })
        .unwrap();
        plan.run(&EvaluationOptions::default(), Some(path), || {}).unwrap();
    }

    /// What a step's state is made of: every filter's estimate history, current particles (pose
    /// and weight, bit for bit) and best map, and the session's histories.
    fn state(t: &ReplayTimeline) -> Vec<String> {
        let s = t.session();
        let mut out = vec![format!("{:?} {:?} {}", s.commands, s.dead_reckoning, s.collisions)];
        for track in &s.filters {
            let f = &track.filter;
            let particles: Vec<(Pose2, u64)> = f.particles().iter().map(|p| (p.pose, p.log_weight.to_bits())).collect();
            let map = crate::recording::grid_record(&f.best_particle().map);
            out.push(format!("{:?} {:?} {particles:?} {} {:?}", track.estimates, track.n_eff, f.steps(), map));
        }
        out
    }

    fn timeline(path: &Path, seed: Option<u64>) -> ReplayTimeline {
        ReplayTimeline::new(&ReplayPlan::open(path, &[], seed).unwrap()).unwrap()
    }

    #[test]
    fn seeking_back_gives_exactly_the_state_of_running_straight_there() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        record_sim_run(&path, 90, 3);
        let mut straight = timeline(&path, None);
        assert_eq!(straight.last_step(), 90);
        let mut at = std::collections::BTreeMap::new();
        while straight.step_forward().unwrap() {
            if [0, 1, 24, 25, 26, 37, 50, 88].contains(&straight.step()) {
                at.insert(straight.step(), state(&straight));
            }
        }
        assert!(!straight.step_forward().unwrap(), "nothing past the end");
        assert_eq!(straight.step(), 90);

        let mut scrubbed = timeline(&path, None);
        scrubbed.seek(90).unwrap();
        assert_eq!(state(&scrubbed), state(&straight));
        // Backwards across checkpoints, forwards again, and back to steps between checkpoints.
        for k in [37, 26, 88, 25, 50, 1, 24, 37] {
            scrubbed.seek(k).unwrap();
            assert_eq!(scrubbed.step(), k);
            assert_eq!(state(&scrubbed), at[&k], "step {k}");
        }
        scrubbed.seek(1000).unwrap();
        assert_eq!(scrubbed.step(), 90, "seeking past the end stops at the end");
        assert_eq!(state(&scrubbed), state(&straight));
        // The steps replayed again after each seek back are timed once: one time per step kept.
        for track in &scrubbed.session().filters {
            assert_eq!(track.step_times.len(), 90);
        }
        assert_eq!(scrubbed.checkpoints.iter().map(|c| c.step).collect::<Vec<_>>(), vec![0, 25, 50, 75]);

        // The headless replay's loop gives the same estimates.
        let plan = ReplayPlan::open(&path, &[], None).unwrap();
        let source = ReplaySource::new(&plan.replay).unwrap();
        let commands = source.commands();
        let mut session = Session::start(source, &plan.specs, plan.seed).unwrap();
        for c in commands {
            session.step(c).unwrap();
        }
        for (a, b) in session.filters.iter().zip(&straight.session().filters) {
            assert_eq!(a.estimates, b.estimates);
        }
        // And another seed does not (the comparison can fail).
        let mut other = timeline(&path, Some(4));
        other.seek(50).unwrap();
        assert_ne!(state(&other), at[&50]);
    }

    #[test]
    fn checkpoints_stay_bounded() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        record_sim_run(&path, 60, 1);
        let mut t = timeline(&path, None);
        t.checkpoint_every = 1;
        t.seek(60).unwrap();
        let steps: Vec<usize> = t.checkpoints.iter().map(|c| c.step).collect();
        assert!(steps.len() <= MAX_CHECKPOINTS, "{steps:?}");
        assert_eq!(t.checkpoint_every, 2);
        assert!(steps.iter().all(|s| s % 2 == 0) && steps[0] == 0, "{steps:?}");
        let before = state(&t);
        t.seek(33).unwrap();
        t.seek(60).unwrap();
        assert_eq!(state(&t), before);
    }
}
