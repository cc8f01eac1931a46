//! The JSON report of a run and its terminal table.

use serde::Serialize;

/// Errors of dead reckoning (the commands integrated without any correction).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DeadReckoningReport {
    /// RMS position error over all steps, metres.
    pub ate_rmse_m: f64,
    /// Position error at the end, metres.
    pub final_error_m: f64,
}

/// Results of one filter.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FilterReport {
    /// The filter's spec as given.
    pub name: String,
    /// `likelihood-field` or `beam`.
    pub model: String,
    /// Particle count.
    pub particles: usize,
    /// RMS position error over all steps in the world frame, metres.
    pub ate_rmse_m: f64,
    /// Position error at the end, metres.
    pub final_error_m: f64,
    /// Mean squared error in x, m^2.
    pub mse_x_m2: f64,
    /// Mean squared error in y, m^2.
    pub mse_y_m2: f64,
    /// RMS heading error, radians; absent with position-only ground truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_rmse_rad: Option<f64>,
    /// Sum of the position errors over all steps, metres (the seed's cumulative error).
    pub cumulative_error_m: f64,
    /// The first step of the run (from 1) from which the running ATE, the RMS position error over
    /// the steps so far that have ground truth, stays below dead reckoning's to the end of the run;
    /// `null` when it is not below at the end, or without ground truth.
    pub ate_below_dead_reckoning_from_step: Option<usize>,
    /// Relative pose error over 1 step, translation (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rpe1_m: Option<f64>,
    /// Relative pose error over 1 step, rotation (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rpe1_rad: Option<f64>,
    /// Relative pose error over 10 steps, translation (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rpe10_m: Option<f64>,
    /// Relative pose error over 10 steps, rotation (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rpe10_rad: Option<f64>,
    /// F1 of the best particle's occupied cells against the walls the true path could sense.
    pub map_f1: f64,
    /// Precision of the same map comparison.
    pub map_precision: f64,
    /// Recall of the same map comparison.
    pub map_recall: f64,
    /// Share of the free space reachable from the start that the best particle's map marks free.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub free_space_mapped: Option<f64>,
    /// Mean effective sample size over the steps.
    pub mean_n_eff: f64,
    /// The IMU bias the filter estimated by the end, radians per step (`filter.imu.bias_gain`);
    /// `filter.imu.initial_bias_rad_per_step` when nothing is estimated (gain 0 or the IMU off).
    pub imu_bias_rad_per_step: f64,
    /// Mean wall-clock milliseconds per filter step.
    pub ms_per_step: f64,
}

/// How an exploration (or drive-to-goal) run went.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ExplorationReport {
    /// Share of the true free space reachable from the start that the first filter's best map
    /// marks free; `null` for a real run (no true world to compare with).
    pub explored_fraction: Option<f64>,
    /// Area the first filter's best map marks free, square metres (what a real run can say about
    /// its coverage).
    pub mapped_free_m2: f64,
    /// Length of the path, metres: the true one where every step has ground truth (simulated
    /// runs, a real run whose `--ground-truth` track covers every step), else the first filter's
    /// estimate.
    pub path_length_m: f64,
    /// Commands executed.
    pub steps: usize,
    /// Moves that ended against an obstacle.
    pub collisions: usize,
    /// Why it stopped.
    pub stop_reason: String,
    /// Commands issued while the explorer planned over its own trail because nothing was
    /// reachable without it (0 when driving to a goal).
    pub steps_over_trail: u64,
    /// Decisions whose translation the explorer's sonar stop refused (a sonar heard an echo that the
    /// step would have come within the stop distance of); each became a new search or a turn on
    /// the spot, so these are not among `steps` (0 when driving to a goal).
    pub sonar_stops: u64,
    /// Walks to the reachable cell nearest to a frontier that would have stopped the run as
    /// unreachable, to look at it from there (`explore.look_gap_m`; 0 when off and for a goal
    /// drive).
    pub look_walks: u64,
    /// Escapes from the inflation planned across walls mapped under the robot's footprint, where
    /// the cells that lean free and the trail led nowhere (consecutive searches count once); each
    /// would otherwise have stopped the run "trapped" (0 for a goal drive).
    pub footprint_escapes: u64,
    /// `(step, explored_fraction)` every 100 steps.
    pub coverage: Vec<(usize, f64)>,
    /// Where the frontiers left at the stop lie and why each was not pursued, when the explorer
    /// stopped for want of a frontier to pursue (explored, unreachable frontiers remain, no
    /// progress); empty after the other stops and for a goal drive.
    pub frontiers_left: Vec<explore::FrontierLeft>,
}

/// The report of one run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunReport {
    /// The world's name or path.
    pub world: String,
    /// The run's seed.
    pub seed: u64,
    /// Steps taken.
    pub steps: usize,
    /// Moves that ended against an obstacle.
    pub collisions: usize,
    /// Dead reckoning for comparison.
    pub dead_reckoning: DeadReckoningReport,
    /// One entry per filter, in the order given.
    pub filters: Vec<FilterReport>,
    /// Exploration results, for `--explore` and `--goal` runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exploration: Option<ExplorationReport>,
}

impl RunReport {
    /// A plain-text table of the filters against dead reckoning.
    pub fn table(&self) -> String {
        let mut out =
            format!("{} | seed {} | {} steps | {} collisions\n", self.world, self.seed, self.steps, self.collisions);
        out += &format!(
            "{:<34} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8} {:>9}\n",
            "filter", "ATE m", "final m", "MSE x", "MSE y", "map F1", "N_eff", "ms/step"
        );
        // Unknown values (no ground truth, no world to score the map) print as "-".
        let v = |x: f64, digits: usize| if x.is_finite() { format!("{x:.digits$}") } else { "-".to_string() };
        out += &format!(
            "{:<34} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8} {:>9}\n",
            "dead reckoning",
            v(self.dead_reckoning.ate_rmse_m, 3),
            v(self.dead_reckoning.final_error_m, 3),
            "-",
            "-",
            "-",
            "-",
            "-"
        );
        if let Some(e) = &self.exploration {
            out += &format!(
                "exploration: {} | explored {} of the reachable free space, {:.1} m2 mapped free | {} steps ({} over its trail; {} translations refused by the sonar stop), {:.1} m, {} collisions\n",
                e.stop_reason,
                e.explored_fraction.map_or("-".to_string(), |f| format!("{:.1}%", 100.0 * f)),
                e.mapped_free_m2,
                e.steps,
                e.steps_over_trail,
                e.sonar_stops,
                e.path_length_m,
                e.collisions
            );
        }
        for f in &self.filters {
            let f1 = if self.world == "real" { "-".to_string() } else { v(f.map_f1, 3) };
            out += &format!(
                "{:<34} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8} {:>9}\n",
                f.name,
                v(f.ate_rmse_m, 3),
                v(f.final_error_m, 3),
                v(f.mse_x_m2, 4),
                v(f.mse_y_m2, 4),
                f1,
                v(f.mean_n_eff, 1),
                v(f.ms_per_step, 2)
            );
        }
        out
    }
}
