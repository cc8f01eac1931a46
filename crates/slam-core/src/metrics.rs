//! Error metrics of a trajectory estimate against ground truth (report 5.5, 6.1) and of a map
//! against the true walls. Pure functions over slices.

use crate::angle::angle_diff_rad;
use crate::pose::Pose2;

/// Errors of an estimated trajectory against the truth, step by step aligned, in the world frame
/// (no alignment: both start at the true start pose).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct TrajectoryErrors {
    /// Root mean square of the position error over all steps, metres (ATE RMSE).
    pub ate_rmse_m: f64,
    /// Position error at the last step, metres.
    pub final_error_m: f64,
    /// Mean squared error in x, m^2.
    pub mse_x_m2: f64,
    /// Mean squared error in y, m^2.
    pub mse_y_m2: f64,
    /// RMS heading error, radians (`None` with position-only ground truth).
    pub heading_rmse_rad: Option<f64>,
    /// Sum over steps of the position error, metres (the seed's cumulative error).
    pub cumulative_error_m: f64,
}

/// Per-step position error in metres.
pub fn position_errors_m(estimate: &[Pose2], truth: &[Pose2]) -> Vec<f64> {
    estimate.iter().zip(truth).map(|(e, t)| e.distance_m(t)).collect()
}

/// Computes [`TrajectoryErrors`]; `with_heading` false omits the heading metric (position-only
/// truth, like the seed's ceiling camera). Empty inputs give all zeros.
pub fn trajectory_errors(estimate: &[Pose2], truth: &[Pose2], with_heading: bool) -> TrajectoryErrors {
    let n = estimate.len().min(truth.len());
    if n == 0 {
        return TrajectoryErrors::default();
    }
    let (mut sx, mut sy, mut syaw, mut cum) = (0.0, 0.0, 0.0, 0.0);
    for (e, t) in estimate.iter().zip(truth) {
        let (dx, dy) = (e.x_m - t.x_m, e.y_m - t.y_m);
        sx += dx * dx;
        sy += dy * dy;
        cum += dx.hypot(dy);
        syaw += angle_diff_rad(e.yaw_rad, t.yaw_rad).powi(2);
    }
    let nf = n as f64;
    TrajectoryErrors {
        ate_rmse_m: ((sx + sy) / nf).sqrt(),
        final_error_m: estimate[n - 1].distance_m(&truth[n - 1]),
        mse_x_m2: sx / nf,
        mse_y_m2: sy / nf,
        heading_rmse_rad: with_heading.then(|| (syaw / nf).sqrt()),
        cumulative_error_m: cum,
    }
}

/// The first step (counted from 1) from which the running ATE of `estimate` (the RMS position
/// error over steps 1 to k) stays below that of `reference` up to the last step, both against
/// `truth`: how long an estimate takes to be better than, say, dead reckoning for good. `None`
/// when it is not below at the last step (or there are no steps). Ties count as not below. Inputs
/// of different lengths are compared over the shortest.
pub fn running_ate_below_from_step(estimate: &[Pose2], reference: &[Pose2], truth: &[Pose2]) -> Option<usize> {
    let n = estimate.len().min(reference.len()).min(truth.len());
    let (mut sum_e, mut sum_r) = (0.0, 0.0);
    // Comparing sums of squares is comparing the running RMS: both divide by the same k.
    let mut below_from = None;
    for k in 0..n {
        sum_e += estimate[k].distance_m(&truth[k]).powi(2);
        sum_r += reference[k].distance_m(&truth[k]).powi(2);
        if sum_e < sum_r {
            below_from.get_or_insert(k + 1);
        } else {
            below_from = None;
        }
    }
    below_from
}

/// Relative pose error over `delta` steps (TUM benchmark): RMS of the translation (metres) and
/// rotation (radians) of `(truth_i^-1 truth_{i+d})^-1 (est_i^-1 est_{i+d})`. `None` when the
/// trajectory is shorter than `delta + 1`.
pub fn relative_pose_error(estimate: &[Pose2], truth: &[Pose2], delta: usize) -> Option<(f64, f64)> {
    let n = estimate.len().min(truth.len());
    if delta == 0 || n <= delta {
        return None;
    }
    let (mut st, mut sr) = (0.0, 0.0);
    for i in 0..n - delta {
        let de = estimate[i].inverse().compose(&estimate[i + delta]);
        let dt = truth[i].inverse().compose(&truth[i + delta]);
        let err = dt.inverse().compose(&de);
        st += err.x_m * err.x_m + err.y_m * err.y_m;
        sr += err.yaw_rad * err.yaw_rad;
    }
    let m = (n - delta) as f64;
    Some(((st / m).sqrt(), (sr / m).sqrt()))
}

/// Precision, recall and F1 of a set of estimated occupied points against true wall points.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct MapScore {
    /// Share of estimated occupied cells that lie within tolerance of a true wall.
    pub precision: f64,
    /// Share of the true (sensed) wall cells that have an estimated occupied cell within tolerance.
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
}

/// Scores a map: `estimated` and `truth` are cell centres in metres; `estimate_near(x, y)` and
/// `truth_near(x, y)` answer whether the other side has an occupied cell within the tolerance.
pub fn map_score(
    estimated: &[(f64, f64)],
    truth: &[(f64, f64)],
    mut truth_near: impl FnMut(f64, f64) -> bool,
    mut estimate_near: impl FnMut(f64, f64) -> bool,
) -> MapScore {
    let hits = estimated.iter().filter(|&&(x, y)| truth_near(x, y)).count();
    let found = truth.iter().filter(|&&(x, y)| estimate_near(x, y)).count();
    let precision = if estimated.is_empty() { 0.0 } else { hits as f64 / estimated.len() as f64 };
    let recall = if truth.is_empty() { 0.0 } else { found as f64 / truth.len() as f64 };
    let f1 = if precision + recall > 0.0 { 2.0 * precision * recall / (precision + recall) } else { 0.0 };
    MapScore { precision, recall, f1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_by_hand() {
        let truth = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.0, 0.0, 0.0)];
        let est = [Pose2::new(0.0, 0.3, 0.1), Pose2::new(1.4, 0.0, -0.1)];
        let e = trajectory_errors(&est, &truth, true);
        assert!((e.mse_x_m2 - 0.08).abs() < 1e-12);
        assert!((e.mse_y_m2 - 0.045).abs() < 1e-12);
        assert!((e.ate_rmse_m - (0.125f64).sqrt()).abs() < 1e-12);
        assert!((e.final_error_m - 0.4).abs() < 1e-12);
        assert!((e.cumulative_error_m - 0.7).abs() < 1e-12);
        assert!((e.heading_rmse_rad.unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(trajectory_errors(&est, &truth, false).heading_rmse_rad, None);
    }

    #[test]
    fn rpe_ignores_a_constant_offset_but_sees_drift() {
        let truth: Vec<Pose2> = (0..5).map(|i| Pose2::new(i as f64, 0.0, 0.0)).collect();
        let shifted: Vec<Pose2> = truth.iter().map(|p| Pose2::new(p.x_m + 2.0, p.y_m - 1.0, 0.0)).collect();
        let (t, r) = relative_pose_error(&shifted, &truth, 1).unwrap();
        assert!(t < 1e-12 && r < 1e-12);
        let stretched: Vec<Pose2> = truth.iter().map(|p| Pose2::new(p.x_m * 1.1, 0.0, 0.0)).collect();
        let (t, _) = relative_pose_error(&stretched, &truth, 1).unwrap();
        assert!((t - 0.1).abs() < 1e-12);
        assert_eq!(relative_pose_error(&stretched, &truth, 5), None);
    }

    #[test]
    fn map_score_by_hand() {
        let est = [(0.0, 0.0), (1.0, 0.0), (5.0, 5.0)];
        let truth = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)];
        let near = |set: &[(f64, f64)], x: f64, y: f64| set.iter().any(|&(a, b)| (a - x).hypot(b - y) < 0.5);
        let s = map_score(&est, &truth, |x, y| near(&truth, x, y), |x, y| near(&est, x, y));
        assert!((s.precision - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.recall - 0.5).abs() < 1e-12);
        assert!((s.f1 - 2.0 * (2.0 / 3.0) * 0.5 / (2.0 / 3.0 + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn running_ate_below_from_step_by_hand() {
        let at = |x: f64| Pose2::new(x, 0.0, 0.0);
        let truth = [at(0.0); 5];
        // Position errors per step: estimate 0, 3, 1, 1, 1; reference 0, 1, 2, 2, 2. Sums of
        // squares: estimate 0, 9, 10, 11, 12; reference 0, 1, 5, 9, 13. Below at step 5 only
        // (step 1 is a tie).
        let estimate = [at(0.0), at(3.0), at(1.0), at(-1.0), at(1.0)];
        let reference = [at(0.0), at(1.0), at(2.0), at(2.0), at(-2.0)];
        assert_eq!(running_ate_below_from_step(&estimate, &reference, &truth), Some(5));
        // Below from the start: errors 0, 0.5, 1, 1, 1 against 0.5, 1, 2, 2, 2 (sums 0, 0.25,
        // 1.25, 2.25, 3.25 against 0.25, 1.25, 5.25, 9.25, 13.25).
        let close = [at(0.0), at(0.5), at(1.0), at(1.0), at(1.0)];
        let reference = [at(0.5), at(1.0), at(2.0), at(2.0), at(2.0)];
        assert_eq!(running_ate_below_from_step(&close, &reference, &truth), Some(1));
        // The first estimate against it: below at step 1 (0 against 0.25), above from step 2 (9
        // against 1.25), below again at step 5 (12 against 13.25).
        assert_eq!(running_ate_below_from_step(&estimate, &reference, &truth), Some(5));
        // Not below at the end: none. Nor with no steps.
        assert_eq!(running_ate_below_from_step(&reference, &estimate, &truth), None);
        assert_eq!(running_ate_below_from_step(&[], &[], &[]), None);
        // Below, then above, then below again: from the last crossing.
        let estimate = [at(1.0), at(0.0), at(5.0), at(0.0), at(0.0), at(0.0)];
        let reference = [at(2.0), at(0.0), at(0.0), at(3.0), at(3.0), at(3.0)];
        // Sums: estimate 1, 1, 26, 26, 26, 26; reference 4, 4, 4, 13, 22, 31.
        assert_eq!(running_ate_below_from_step(&estimate, &reference, &[at(0.0); 6]), Some(6));
    }
}
