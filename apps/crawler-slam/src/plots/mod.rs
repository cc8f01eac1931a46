//! PNG plots of a run or a sweep, made for people to look at: trajectories over the estimated map,
//! errors over time, N_eff over time and ATE per filter over seeds.
//!
//! Every function writes one PNG file and returns an error (naming the file) when it cannot;
//! empty inputs and non-finite values never panic: NaN breaks a line, and a plot without any data
//! says so in its middle. Text uses an embedded font, so no system fonts are needed. Colours are
//! shared by all plots (see [`style`]): truth red, dead reckoning grey dashed, filters blue,
//! orange, green, ... in the order given.

mod ate_boxes;
mod errors;
mod neff;
pub mod style;
#[cfg(test)]
mod test_util;
mod trajectories;

pub use ate_boxes::plot_ate_boxes;
pub use errors::plot_errors;
pub use neff::{plot_neff, plot_neff_fraction};
pub use trajectories::plot_trajectories;

use slam_core::Pose2;

/// One filter's estimated trajectory and the name its legend shows.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend label, e.g. the filter spec `likelihood-field:100`.
    pub label: &'a str,
    /// The estimated pose per step (element `i` is compared with the true pose `i`).
    pub poses: &'a [Pose2],
}
