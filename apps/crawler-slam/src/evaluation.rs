//! Turns a finished session into its report: trajectory errors against ground truth and the best
//! particle's map against the world's walls.

use sim::World;
use slam_core::metrics::{
    MapScore, TrajectoryErrors, map_score, relative_pose_error, running_ate_below_from_step, trajectory_errors,
};
use slam_core::{Cell, CellState, CrawlerGeometry, OccupancyGrid, Pose2};

use crate::report::{DeadReckoningReport, FilterReport, RunReport};
use crate::session::{CrawlerSource, Session};

/// How to evaluate a session.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EvaluationOptions {
    /// Treat the ground truth as positions only (like the seed's ceiling camera): heading metrics
    /// are omitted, not faked.
    pub position_only_truth: bool,
}

/// Builds the report of a session against its ground truth. `world` scores the maps; `None`
/// skips map metrics.
pub fn evaluate<S: CrawlerSource>(
    session: &Session<S>,
    world_name: &str,
    world: Option<&World>,
    seed: u64,
    options: &EvaluationOptions,
) -> RunReport {
    // Steps with ground truth (all of them in simulation; those a tracker saw in a real run): the
    // estimates are compared at exactly those steps.
    let with_truth: Vec<usize> =
        session.observations.iter().enumerate().filter_map(|(i, o)| o.truth.map(|_| i)).collect();
    let truth: Vec<Pose2> = with_truth.iter().filter_map(|&i| session.observations[i].truth).collect();
    let at_truth =
        |poses: &[Pose2]| -> Vec<Pose2> { with_truth.iter().filter_map(|&i| poses.get(i).copied()).collect() };
    let has_heading = !options.position_only_truth;
    // Errors of poses already taken at the steps with ground truth (`at_truth`).
    let errors = |aligned: &[Pose2]| {
        if truth.is_empty() {
            // No ground truth: every trajectory metric is unknown (null in JSON), not zero.
            TrajectoryErrors {
                ate_rmse_m: f64::NAN,
                final_error_m: f64::NAN,
                mse_x_m2: f64::NAN,
                mse_y_m2: f64::NAN,
                heading_rmse_rad: None,
                cumulative_error_m: f64::NAN,
            }
        } else {
            trajectory_errors(aligned, &truth, has_heading)
        }
    };
    let dead_reckoning_at_truth = at_truth(&session.dead_reckoning);
    let dr = errors(&dead_reckoning_at_truth);
    let mut path = vec![session.source.start_pose()];
    path.extend_from_slice(&truth);
    let sensed: Vec<(f64, f64)> = match world {
        Some(w) => sensed_wall_points(w, &path, session.source.geometry()),
        None => Vec::new(),
    };
    let reachable: Vec<(f64, f64)> = match world {
        Some(w) => reachable_free_points(w, &session.source.start_pose(), session.source.geometry().radius_m),
        None => Vec::new(),
    };
    let filters = session
        .filters
        .iter()
        .map(|track| {
            let estimates_at_truth = at_truth(&track.estimates);
            let e = errors(&estimates_at_truth);
            // RPE needs the true heading to express relative motions; omitted without it.
            let rpe = |d| relative_pose_error(&estimates_at_truth, &truth, d).filter(|_| has_heading);
            let (rpe1, rpe10) = (rpe(1), rpe(10));
            let best_map = &track.filter.best_particle().map;
            let score = match world {
                Some(w) => score_map(best_map, w, &sensed),
                None => MapScore::default(),
            };
            let steps = track.estimates.len().max(1) as f64;
            FilterReport {
                name: track.spec.name.clone(),
                model: track.spec.config.model.name().to_string(),
                particles: track.spec.config.particles,
                ate_rmse_m: e.ate_rmse_m,
                final_error_m: e.final_error_m,
                mse_x_m2: e.mse_x_m2,
                mse_y_m2: e.mse_y_m2,
                heading_rmse_rad: e.heading_rmse_rad,
                cumulative_error_m: e.cumulative_error_m,
                // Counted over the steps with ground truth; reported as the run's step (from 1).
                ate_below_dead_reckoning_from_step: running_ate_below_from_step(
                    &estimates_at_truth,
                    &dead_reckoning_at_truth,
                    &truth,
                )
                .map(|k| with_truth[k - 1] + 1),
                rpe1_m: rpe1.map(|r| r.0),
                rpe1_rad: rpe1.map(|r| r.1),
                rpe10_m: rpe10.map(|r| r.0),
                rpe10_rad: rpe10.map(|r| r.1),
                map_f1: score.f1,
                map_precision: score.precision,
                map_recall: score.recall,
                free_space_mapped: world.map(|_| free_fraction(best_map, &reachable)),
                mean_n_eff: track.n_eff.iter().fold(0.0, |a, b| a + b) / steps,
                imu_bias_rad_per_step: track.filter.imu_bias_rad_per_step(),
                ms_per_step: track.step_time().as_secs_f64() * 1e3 / steps,
            }
        })
        .collect();
    RunReport {
        world: world_name.to_string(),
        seed,
        steps: session.commands.len(),
        collisions: session.collisions,
        dead_reckoning: DeadReckoningReport { ate_rmse_m: dr.ate_rmse_m, final_error_m: dr.final_error_m },
        filters,
        exploration: None,
    }
}

/// Centres of the true free cells a crawler of `radius_m` can reach from `start`.
pub fn reachable_free_points(world: &World, start: &Pose2, radius_m: f64) -> Vec<(f64, f64)> {
    let g = world.geometry();
    world.reachable_free_cells(start, radius_m).into_iter().map(|c| g.center_of(c)).collect()
}

/// Share of the given true free points that `map` marks free (0 when there are none).
pub fn free_fraction(map: &OccupancyGrid, free_points: &[(f64, f64)]) -> f64 {
    if free_points.is_empty() {
        return 0.0;
    }
    let g = map.geometry();
    let mapped = free_points.iter().filter(|&&(x, y)| map.state(g.cell_of(x, y)) == CellState::Free).count();
    mapped as f64 / free_points.len() as f64
}

/// The cells of `map` in the given state, over the rectangle its written tiles cover.
fn cells_in_state(map: &OccupancyGrid, state: CellState) -> impl Iterator<Item = Cell> + '_ {
    let (lo, hi) = map.written_bounds().unwrap_or((Cell::new(0, 0), Cell::new(-1, -1)));
    (lo.iy..=hi.iy)
        .flat_map(move |iy| (lo.ix..=hi.ix).map(move |ix| Cell::new(ix, iy)))
        .filter(move |&c| map.state(c) == state)
}

/// The area of the cells `map` marks free, square metres.
pub fn free_area_m2(map: &OccupancyGrid) -> f64 {
    cells_in_state(map, CellState::Free).count() as f64 * map.geometry().resolution_m().powi(2)
}

/// Centres of the wall cells that the sonars could sense from the true path.
pub fn sensed_wall_points(world: &World, path: &[Pose2], geometry: &CrawlerGeometry) -> Vec<(f64, f64)> {
    let g = world.geometry();
    world.wall_cells_sensed_along(path, geometry).into_iter().map(|c| g.center_of(c)).collect()
}

/// Centres of the occupied cells of a map.
pub fn occupied_points(map: &OccupancyGrid) -> Vec<(f64, f64)> {
    let g = map.geometry();
    cells_in_state(map, CellState::Occupied).map(|c| g.center_of(c)).collect()
}

/// Precision, recall and F1 of the map's occupied cells against the world, with a tolerance of one
/// map cell (in each axis).
pub fn score_map(map: &OccupancyGrid, world: &World, sensed_walls: &[(f64, f64)]) -> MapScore {
    let tol = map.geometry().resolution_m();
    let world_res = world.resolution_m();
    let reach = (tol / world_res).ceil() as i32;
    let wg = *world.geometry();
    let truth_near = |x: f64, y: f64| {
        let c = wg.cell_of(x, y);
        (-reach..=reach).any(|dy| (-reach..=reach).any(|dx| world.is_occupied(Cell::new(c.ix + dx, c.iy + dy))))
    };
    let mg = *map.geometry();
    let estimate_near = |x: f64, y: f64| {
        let c = mg.cell_of(x, y);
        (-1..=1).any(|dy| (-1..=1).any(|dx| map.is_occupied(Cell::new(c.ix + dx, c.iy + dy))))
    };
    map_score(&occupied_points(map), sensed_walls, truth_near, estimate_near)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter_spec::parse_filter_spec;
    use crate::sim_source::SimSource;
    use sim::{SimCrawler, SimCrawlerConfig, default_world};
    use slam_core::{FilterConfig, MotionCommand};

    /// `ate_below_dead_reckoning_from_step` is a step of the run: with the ground truth of the
    /// first steps missing (a tracker that saw the robot late), the step counted over the steps
    /// with truth is shifted by the steps without it.
    #[test]
    fn the_step_below_dead_reckoning_counts_the_runs_steps() {
        let world = default_world();
        let geometry = CrawlerGeometry::default();
        let start = Pose2::new(1.0, 1.0, 0.0);
        let crawler = SimCrawler::new(world.clone(), geometry, start, SimCrawlerConfig::default(), 3);
        let spec = parse_filter_spec("likelihood-field:20", &FilterConfig::default()).unwrap();
        let mut session = Session::start(SimSource::new(crawler), &[spec], 3).unwrap();
        for k in 0..200 {
            let turn = if k % 40 < 20 { 0.08 } else { -0.08 };
            session.step(MotionCommand::new(0.02, 0.0, turn)).unwrap();
        }
        let options = EvaluationOptions { position_only_truth: true };
        let full = evaluate(&session, "default", None, 3, &options).filters[0].ate_below_dead_reckoning_from_step;
        // By hand over every step: the same definition as the metric.
        let truth: Vec<Pose2> = session.observations.iter().map(|o| o.truth.unwrap()).collect();
        let expected = running_ate_below_from_step(&session.filters[0].estimates, &session.dead_reckoning, &truth);
        assert_eq!(full, expected);
        let dr = trajectory_errors(&session.dead_reckoning, &truth, false).ate_rmse_m;
        let lf = trajectory_errors(&session.filters[0].estimates, &truth, false).ate_rmse_m;
        assert!(expected.is_some_and(|s| s > 1), "the case needs a crossing: {expected:?} {lf} {dr}");
        // Without the truth of the first 10 steps: counted from step 11 on, reported as run steps.
        for o in &mut session.observations[..10] {
            o.truth = None;
        }
        let late = evaluate(&session, "default", None, 3, &options).filters[0].ate_below_dead_reckoning_from_step;
        let counted = running_ate_below_from_step(
            &session.filters[0].estimates[10..],
            &session.dead_reckoning[10..],
            &truth[10..],
        );
        assert!(counted.is_some(), "{counted:?}");
        assert_eq!(late, counted.map(|k| k + 10));
    }
}
