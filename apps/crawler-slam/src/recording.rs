//! Recording a session to MCAP as it runs: every step's raw data (enough to replay it exactly),
//! the first filter's estimate and particles every step, and its best map and the paths at a
//! configurable rate, for Foxglove.

use anyhow::{Context, Result};
use crawler_io::{EstimateRecord, GridRecord, Recorder, RunMetadata, StepRecord};
use slam_core::{CellState, MotionCommand, OccupancyGrid, Pose2};
use std::path::{Path, PathBuf};

use crate::session::{FilterTrack, Observation};

/// Particles recorded per step at most (a subsample of larger filters).
const MAX_RECORDED_PARTICLES: usize = 500;

/// A session's recorder with its rates.
pub struct SessionRecorder {
    recorder: Recorder,
    path: PathBuf,
    /// Record the best map every this many steps (0: only at the end).
    grid_every_steps: u64,
}

impl SessionRecorder {
    /// Creates `path` and writes the run's metadata (source, config, seed, geometry, start).
    pub fn create(path: &Path, metadata: &RunMetadata, grid_every_steps: u64) -> Result<Self> {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        let recorder =
            Recorder::create(path, metadata).with_context(|| format!("creating recording {}", path.display()))?;
        Ok(Self { recorder, path: path.to_path_buf(), grid_every_steps })
    }

    /// Records step `step` (0 is the scan before the first move).
    pub fn record(
        &mut self,
        step: u64,
        command: Option<&MotionCommand>,
        observation: &Observation,
        dead_reckoning: Pose2,
        first: Option<&FilterTrack>,
    ) -> Result<()> {
        let rec = StepRecord {
            step,
            command: command.copied(),
            executed: None,
            collided: observation.collided,
            sonar: observation.sonar.clone(),
            imu: observation.imu.clone(),
            truth: observation.truth,
        };
        self.recorder.record_step(&rec).with_context(|| format!("recording step {step} to {}", self.path.display()))?;
        if let Some(track) = first {
            let particles = track.filter.particles();
            let stride = particles.len().div_ceil(MAX_RECORDED_PARTICLES).max(1);
            let estimate = EstimateRecord {
                estimate: track.filter.estimate().mean,
                odometry: dead_reckoning,
                particles: particles.iter().step_by(stride).map(|p| p.pose).collect(),
            };
            self.recorder.record_estimate(step, &estimate)?;
            if self.grid_every_steps > 0 && step.is_multiple_of(self.grid_every_steps) {
                self.recorder.record_grid(step, &grid_record(&track.filter.best_particle().map))?;
                self.recorder.record_paths(step)?;
            }
        }
        Ok(())
    }

    /// Records a change of the simulated world made after step `step` (see
    /// [`Recorder::record_world_edit`]).
    pub fn record_world_edit(&mut self, step: u64, edit: &crawler_io::WorldEdit) -> Result<()> {
        self.recorder
            .record_world_edit(step, edit)
            .with_context(|| format!("recording a world edit to {}", self.path.display()))
    }

    /// Writes the final map and paths and closes the file (also done, without the final map, if the
    /// recorder is dropped: on error or Ctrl-C nothing recorded is lost).
    pub fn finish(mut self, step: u64, first: Option<&FilterTrack>) -> Result<PathBuf> {
        if let Some(track) = first {
            self.recorder.record_grid(step, &grid_record(&track.filter.best_particle().map))?;
        }
        self.recorder.record_paths(step)?;
        self.recorder.finish().with_context(|| format!("finishing {}", self.path.display()))?;
        Ok(self.path)
    }
}

/// A map as a `foxglove.Grid`-ready record: 0..100 occupancy, -1 unknown, rows from the bottom.
pub fn grid_record(map: &OccupancyGrid) -> GridRecord {
    let res = map.geometry().resolution_m();
    let Some((lo, hi)) = map.written_bounds() else {
        return GridRecord {
            origin_x_m: 0.0,
            origin_y_m: 0.0,
            cell_size_m: res,
            width: 0,
            height: 0,
            cells: Vec::new(),
        };
    };
    let (w, h) = ((hi.ix - lo.ix + 1) as u32, (hi.iy - lo.iy + 1) as u32);
    let mut cells = Vec::with_capacity((w * h) as usize);
    for iy in lo.iy..=hi.iy {
        for ix in lo.ix..=hi.ix {
            let c = slam_core::Cell::new(ix, iy);
            cells.push(match map.state(c) {
                CellState::Unknown => -1,
                _ => (100.0 * slam_core::occupancy_grid::probability(map.log_odds(c) as f64)).round() as i8,
            });
        }
    }
    GridRecord {
        origin_x_m: lo.ix as f64 * res,
        origin_y_m: lo.iy as f64 * res,
        cell_size_m: res,
        width: w,
        height: h,
        cells,
    }
}
