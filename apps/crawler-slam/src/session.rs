//! The one session loop: source (simulated or real crawler, or a recording) -> filters -> (next
//! command) -> record. Every front end (headless sim, batch, replay, real, viewer) drives this.

use anyhow::Result;
use slam_core::{CrawlerGeometry, ImuReading, MotionCommand, ParticleFilter, Pose2, SonarReading};
use std::time::{Duration, Instant};

use crate::filter_spec::FilterSpec;
use crate::recording::SessionRecorder;

/// What the crawler reports after a move (or at the start).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observation {
    /// One reading per sonar, in the order of the geometry's mounts.
    pub sonar: Vec<SonarReading>,
    /// IMU readings taken after the move (averaged by the filter).
    pub imu: Vec<ImuReading>,
    /// Ground truth when known (simulator, or an external tracker).
    pub truth: Option<Pose2>,
    /// Whether the move ended early against an obstacle, when the source can tell.
    pub collided: bool,
}

/// Anything that behaves like a crawler: the simulator, a real robot over TCP or serial, a
/// recording. The session loop cannot tell them apart.
pub trait CrawlerSource {
    /// The sonar layout and footprint.
    fn geometry(&self) -> &CrawlerGeometry;
    /// The pose the filters start from (the map frame's origin pose).
    fn start_pose(&self) -> Pose2;
    /// Senses without moving (the scan before the first move).
    fn observe(&mut self) -> Result<Observation>;
    /// Executes a move, then senses.
    fn execute(&mut self, command: &MotionCommand) -> Result<Observation>;
}

/// One filter of the run and what it estimated.
#[derive(Clone)]
pub struct FilterTrack {
    /// The spec it was built from.
    pub spec: FilterSpec,
    /// The filter itself.
    pub filter: ParticleFilter,
    /// Estimate after each step.
    pub estimates: Vec<Pose2>,
    /// N_eff after each step.
    pub n_eff: Vec<f64>,
    /// Wall-clock time spent in `step`, one entry per step (truncated with the history, so that
    /// steps replayed again after a seek back are not counted twice).
    pub step_times: Vec<Duration>,
}

impl FilterTrack {
    /// Wall-clock time spent in `step` over the steps kept.
    pub fn step_time(&self) -> Duration {
        self.step_times.iter().sum()
    }
}

/// The state of a running session.
pub struct Session<S: CrawlerSource> {
    /// Where commands go and observations come from.
    pub source: S,
    /// The filters running side by side on the same data.
    pub filters: Vec<FilterTrack>,
    /// Commands sent so far.
    pub commands: Vec<MotionCommand>,
    /// Observations after each command.
    pub observations: Vec<Observation>,
    /// The observation before the first move.
    pub initial: Observation,
    /// Dead reckoning: the commands integrated from the start pose, after each step.
    pub dead_reckoning: Vec<Pose2>,
    /// Number of moves that ended in a collision.
    pub collisions: usize,
    /// Where the session is recorded, if it is.
    pub recorder: Option<SessionRecorder>,
}

impl<S: CrawlerSource> Session<S> {
    /// Builds one filter per spec, takes the initial scan and integrates it into every map.
    pub fn start(mut source: S, specs: &[FilterSpec], seed: u64) -> Result<Self> {
        let start = source.start_pose();
        let geometry = source.geometry().clone();
        let mut filters = Vec::with_capacity(specs.len());
        for spec in specs {
            let filter = ParticleFilter::new(spec.config.clone(), geometry.clone(), start, seed)
                .map_err(|e| anyhow::anyhow!("filter `{}`: {e}", spec.name))?;
            filters.push(FilterTrack {
                spec: spec.clone(),
                filter,
                estimates: Vec::new(),
                n_eff: Vec::new(),
                step_times: Vec::new(),
            });
        }
        let initial = source.observe()?;
        for track in &mut filters {
            track.filter.integrate_first_scan(&initial.imu, &initial.sonar);
        }
        Ok(Self {
            source,
            filters,
            commands: Vec::new(),
            observations: Vec::new(),
            initial,
            dead_reckoning: Vec::new(),
            collisions: 0,
            recorder: None,
        })
    }

    /// One step of the loop: execute the command, then step every filter on what was sensed.
    pub fn step(&mut self, command: MotionCommand) -> Result<&Observation> {
        let observation = self.source.execute(&command)?;
        let previous = self.dead_reckoning.last().copied().unwrap_or_else(|| self.source.start_pose());
        self.dead_reckoning.push(command.apply(&previous));
        self.collisions += usize::from(observation.collided);
        for track in &mut self.filters {
            let t0 = Instant::now();
            let summary = track.filter.step(&command, &observation.imu, &observation.sonar);
            track.step_times.push(t0.elapsed());
            track.estimates.push(summary.estimate.mean);
            track.n_eff.push(summary.n_eff);
        }
        self.commands.push(command);
        self.observations.push(observation);
        if let Some(rec) = &mut self.recorder {
            let k = self.commands.len();
            rec.record(
                k as u64,
                Some(&command),
                &self.observations[k - 1],
                self.dead_reckoning[k - 1],
                self.filters.first(),
            )?;
        }
        Ok(self.observations.last().expect("just pushed"))
    }

    /// The latest sonar readings: the last step's, or the initial scan's before the first step.
    pub fn latest_sonar(&self) -> &[SonarReading] {
        &self.observations.last().unwrap_or(&self.initial).sonar
    }

    /// Forgets everything after step `steps`: commands, observations, dead reckoning, every
    /// filter's estimates, N_eff and step times, and the collisions among the forgotten moves. The filters and
    /// the source are the caller's to put back into their state after step `steps` (the replay
    /// timeline restores both from a checkpoint). A recorder, if any, has already written them.
    pub fn truncate_history(&mut self, steps: usize) {
        self.commands.truncate(steps);
        self.observations.truncate(steps);
        self.dead_reckoning.truncate(steps);
        self.collisions = self.observations.iter().filter(|o| o.collided).count();
        for track in &mut self.filters {
            track.estimates.truncate(steps);
            track.n_eff.truncate(steps);
            track.step_times.truncate(steps);
        }
    }

    /// Starts recording into `recorder`, beginning with the scan before the first move.
    pub fn record_into(&mut self, mut recorder: SessionRecorder) -> Result<()> {
        let start = self.source.start_pose();
        recorder.record(0, None, &self.initial, start, self.filters.first())?;
        self.recorder = Some(recorder);
        Ok(())
    }

    /// Finishes the recording, if any, and says where it is.
    pub fn finish_recording(&mut self) -> Result<Option<std::path::PathBuf>> {
        match self.recorder.take() {
            Some(rec) => Ok(Some(rec.finish(self.commands.len() as u64, self.filters.first())?)),
            None => Ok(None),
        }
    }
}
