//! The frontiers left when the explorer stops, each with the reason it was not pursued.
//!
//! A stop such as "164 frontier(s) remain but none is reachable" says how many, not where. The
//! explorer keeps the frontiers it judged when it decided to stop
//! ([`Explorer::frontiers_left`](crate::Explorer::frontiers_left)), so a run's report can show
//! where the unexplored space it could not get to lies and why.

use crate::explorer::SetAsideReason;
use serde::Serialize;

/// Why a frontier left at the stop was not pursued.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FrontierStatus {
    /// The robot's free space does not touch it: a free patch behind a mapped wall.
    Isolated,
    /// The robot's free space touches it but region growing over the inflated grid cannot reach
    /// it, and little unexplored space lies behind it (`max_pocket_cells`).
    Pocket,
    /// The robot's free space touches it, region growing over the inflated grid cannot reach it,
    /// and more unexplored space lies behind it than a pocket holds.
    Unreachable,
    /// A goal near it was set aside because D* Lite found no path there.
    SetAsideUnreachable,
    /// A goal near it was set aside because going there made no progress.
    SetAsideNoProgress,
}

impl FrontierStatus {
    /// The status of a frontier near a goal set aside for `reason`.
    pub fn set_aside(reason: SetAsideReason) -> Self {
        match reason {
            SetAsideReason::Unreachable => FrontierStatus::SetAsideUnreachable,
            SetAsideReason::NoProgress => FrontierStatus::SetAsideNoProgress,
        }
    }

    /// Whether the stop counts it as explored space's leftovers (isolated patches and pockets),
    /// not as unexplored space the robot could not get to.
    pub fn counts_as_explored(self) -> bool {
        matches!(self, FrontierStatus::Isolated | FrontierStatus::Pocket)
    }
}

/// One frontier left at the stop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrontierLeft {
    /// Mean of its cell centres, metres (map frame).
    pub x_m: f64,
    /// Mean of its cell centres, metres (map frame).
    pub y_m: f64,
    /// Number of frontier cells.
    pub cells: usize,
    /// Unexplored cells behind it (see [`Frontier::unexplored_cells`](crate::Frontier::unexplored_cells)).
    pub unexplored_cells: usize,
    /// Why it was not pursued.
    pub status: FrontierStatus,
}
