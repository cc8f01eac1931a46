//! A recording as a [`CrawlerSource`]: it hands back, step by step, exactly what the crawler
//! sensed, and checks that the commands asked for are the recorded ones.

use anyhow::{Result, bail};
use crawler_io::{Replay, StepRecord};
use slam_core::{CrawlerGeometry, MotionCommand, Pose2};

use crate::session::{CrawlerSource, Observation};

/// A recorded run played back.
pub struct ReplaySource {
    geometry: CrawlerGeometry,
    start: Pose2,
    steps: Vec<StepRecord>,
    next: usize,
}

impl ReplaySource {
    /// Plays back `replay`; its first step must be the scan before the first move (step 0).
    pub fn new(replay: &Replay) -> Result<Self> {
        match replay.steps.first() {
            Some(s) if s.step == 0 && s.command.is_none() => {}
            _ => bail!("the recording does not start with the scan before the first move (step 0)"),
        }
        Ok(Self {
            geometry: replay.metadata.geometry.clone(),
            start: replay.metadata.start_pose,
            steps: replay.steps.clone(),
            next: 0,
        })
    }

    /// Plays on from step `step`: the next `execute` returns step `step + 1`'s readings (clamped to
    /// the recording's end). The session's filters must be put back to their state after `step`
    /// alongside (see `ReplayTimeline`).
    pub fn rewind(&mut self, step: usize) {
        self.next = (step + 1).min(self.steps.len());
    }

    /// The recorded commands, in order (step 1 onwards).
    pub fn commands(&self) -> Vec<MotionCommand> {
        self.steps.iter().skip(1).map_while(|s| s.command).collect()
    }

    fn observation(rec: &StepRecord) -> Observation {
        Observation { sonar: rec.sonar.clone(), imu: rec.imu.clone(), truth: rec.truth, collided: rec.collided }
    }
}

impl CrawlerSource for ReplaySource {
    fn geometry(&self) -> &CrawlerGeometry {
        &self.geometry
    }

    fn start_pose(&self) -> Pose2 {
        self.start
    }

    fn observe(&mut self) -> Result<Observation> {
        self.next = 1;
        Ok(Self::observation(&self.steps[0]))
    }

    fn execute(&mut self, command: &MotionCommand) -> Result<Observation> {
        let Some(rec) = self.steps.get(self.next) else {
            bail!("the recording ends after step {}", self.next - 1);
        };
        if rec.command.as_ref() != Some(command) {
            bail!("step {}: command {command:?} is not the recorded {:?}", rec.step, rec.command);
        }
        self.next += 1;
        Ok(Self::observation(rec))
    }
}
