//! The plots of one run: trajectories over the first filter's best map, errors over time, N_eff.

use anyhow::Result;
use slam_core::Pose2;
use std::path::Path;

use crate::plots::{Series, plot_errors, plot_neff, plot_neff_fraction, plot_trajectories};
use crate::report::RunReport;
use crate::session::{CrawlerSource, Session};

/// Writes `trajectories.png`, `errors.png` and `neff.png` into `dir`.
pub fn write_run_plots<S: CrawlerSource>(dir: &Path, session: &Session<S>, report: &RunReport) -> Result<()> {
    let truth: Vec<Pose2> = session.observations.iter().filter_map(|o| o.truth).collect();
    let series: Vec<Series> =
        session.filters.iter().map(|t| Series { label: t.spec.name.as_str(), poses: t.estimates.as_slice() }).collect();
    let title = format!("{} | seed {} | {} steps", report.world, report.seed, report.steps);
    let map = session.filters.first().map(|t| &t.filter.best_particle().map);
    plot_trajectories(&dir.join("trajectories.png"), &title, map, &truth, &session.dead_reckoning, &series)?;
    if truth.len() == session.observations.len() {
        let with_heading = report.filters.iter().all(|f| f.heading_rmse_rad.is_some());
        plot_errors(&dir.join("errors.png"), &title, &truth, &session.dead_reckoning, &series, with_heading)?;
    }
    // Filters of different sizes share one axis as a fraction of their particle count.
    let counts: Vec<usize> = session.filters.iter().map(|t| t.spec.config.particles).collect();
    if counts.windows(2).all(|w| w[0] == w[1]) {
        let neff: Vec<(&str, &[f64])> =
            session.filters.iter().map(|t| (t.spec.name.as_str(), t.n_eff.as_slice())).collect();
        plot_neff(&dir.join("neff.png"), &title, &neff)?;
    } else {
        let neff: Vec<(&str, &[f64], usize)> = session
            .filters
            .iter()
            .map(|t| (t.spec.name.as_str(), t.n_eff.as_slice(), t.spec.config.particles))
            .collect();
        plot_neff_fraction(&dir.join("neff.png"), &title, &neff)?;
    }
    Ok(())
}
