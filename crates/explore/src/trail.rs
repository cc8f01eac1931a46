//! The cells the robot's estimated centre has stood on.
//!
//! A sonar arc drawn across a doorway the robot walked through (an echo from the door frame, a
//! cone that grazed the wall) closes the door in the map, and the rest of the building looks
//! unreachable or even walled off. The robot's own trail says otherwise: it fitted through there.
//! The explorer plans over the trail only when nothing can be reached without it
//! ([`crate::Explorer`]), the way costmaps clear the robot's footprint; first over its current
//! piece ([`Trail::recent`]), and over the older pieces too ([`Trail::since`]) only when that
//! reaches nothing: the trail is in the frame of the estimate at the time, so an old piece can
//! disagree with a map corrected since (and lead through an outer wall), while the map around the
//! current piece was drawn from about the same poses.
//!
//! Successive cells are joined 4-connected, so that the trail is a passable corridor for 8-connected
//! moves that do not cut corners (a diagonal step adds one of the two cells it brushes, which the
//! robot's footprint covered but its centre did not). A jump of the estimate by more than
//! [`MAX_JOIN_CELLS`] cells (a resampling that moved the estimate) starts a new piece instead of
//! drawing a line through cells the robot never stood on; the pieces before it are in the frame of
//! the estimate before the correction, and [`Trail::recent`] leaves them out.

use slam_core::Cell;
use std::collections::HashMap;

/// Successive cells at most this far apart (Chebyshev, cells) are joined by a 4-connected line.
pub const MAX_JOIN_CELLS: i32 = 2;

/// The cells on the robot's path, joined 4-connected, each with the last step it was stood on.
#[derive(Debug, Clone, Default)]
pub struct Trail {
    last_step: HashMap<Cell, u64>,
    last: Option<Cell>,
    /// The step of the first cell of the current piece (after the last jump).
    piece_start: u64,
}

impl Trail {
    /// An empty trail.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the robot's cell at `step`, joined to the previous one when they are close.
    pub fn record(&mut self, cell: Cell, step: u64) {
        let joined = self.last.filter(|l| (l.ix - cell.ix).abs().max((l.iy - cell.iy).abs()) <= MAX_JOIN_CELLS);
        if self.last.is_some() && joined.is_none() {
            self.piece_start = step;
        }
        if let Some(mut at) = joined {
            // Step along the axis with more to go, so consecutive cells share an edge.
            while at != cell {
                let (dx, dy) = (cell.ix - at.ix, cell.iy - at.iy);
                if dx.abs() >= dy.abs() {
                    at.ix += dx.signum();
                } else {
                    at.iy += dy.signum();
                }
                self.last_step.insert(at, step);
            }
        }
        self.last_step.insert(cell, step);
        self.last = Some(cell);
    }

    /// The cells stood on at step `since` or later and since the last jump of the estimate, in no
    /// particular order.
    pub fn recent(&self, since: u64) -> impl Iterator<Item = Cell> + '_ {
        let since = since.max(self.piece_start);
        self.last_step.iter().filter(move |&(_, &s)| s >= since).map(|(&c, _)| c)
    }

    /// The cells stood on at step `since` or later, the pieces before jumps of the estimate
    /// included, in no particular order.
    pub fn since(&self, since: u64) -> impl Iterator<Item = Cell> + '_ {
        self.last_step.iter().filter(move |&(_, &s)| s >= since).map(|(&c, _)| c)
    }

    /// Forgets the cells last stood on before `step` (they no longer count as recent).
    pub fn forget_before(&mut self, step: u64) {
        self.last_step.retain(|_, s| *s >= step);
    }

    /// The last step at which the robot stood on `cell` (or passed it between two recorded cells).
    pub fn last_step(&self, cell: Cell) -> Option<u64> {
        self.last_step.get(&cell).copied()
    }

    /// Number of cells on the trail.
    pub fn len(&self) -> usize {
        self.last_step.len()
    }

    /// True before the first [`record`](Self::record).
    pub fn is_empty(&self) -> bool {
        self.last_step.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(ix: i32, iy: i32) -> Cell {
        Cell::new(ix, iy)
    }

    fn sorted(cells: impl Iterator<Item = Cell>) -> Vec<Cell> {
        let mut v: Vec<Cell> = cells.collect();
        v.sort();
        v
    }

    #[test]
    fn a_diagonal_step_is_joined_through_an_edge_neighbour() {
        let mut t = Trail::new();
        t.record(c(0, 0), 1);
        t.record(c(1, 1), 2);
        assert_eq!(t.len(), 3);
        assert_eq!((t.last_step(c(0, 0)), t.last_step(c(1, 1))), (Some(1), Some(2)));
        // Exactly one of the two cells the diagonal brushes joins them.
        assert!(t.last_step(c(1, 0)).is_some() ^ t.last_step(c(0, 1)).is_some());
    }

    #[test]
    fn a_two_cell_knight_move_is_a_four_connected_line() {
        let mut t = Trail::new();
        t.record(c(5, 5), 1);
        t.record(c(7, 4), 2);
        // Along x first while it has more to go (ties too), then along y.
        assert_eq!(sorted(t.recent(0)), vec![c(5, 5), c(6, 5), c(7, 4), c(7, 5)]);
    }

    #[test]
    fn a_jump_of_the_estimate_starts_a_new_piece() {
        let mut t = Trail::new();
        t.record(c(0, 0), 1);
        t.record(c(1, 0), 2);
        t.record(c(4, 0), 3);
        // Not joined, and the piece before the jump is no longer recent.
        assert_eq!(t.len(), 3);
        assert_eq!(t.last_step(c(2, 0)), None);
        assert_eq!(sorted(t.recent(0)), vec![c(4, 0)]);
        // The next short step joins to the new piece.
        t.record(c(5, 0), 4);
        assert_eq!(sorted(t.recent(0)), vec![c(4, 0), c(5, 0)]);
    }

    #[test]
    fn standing_still_and_revisiting_add_nothing_but_refresh_the_step() {
        let mut t = Trail::new();
        for (step, cell) in [c(0, 0), c(0, 0), c(1, 0), c(0, 0), c(1, 0)].into_iter().enumerate() {
            t.record(cell, step as u64);
        }
        assert_eq!(t.len(), 2);
        assert_eq!((t.last_step(c(0, 0)), t.last_step(c(1, 0))), (Some(3), Some(4)));
    }

    #[test]
    fn recent_keeps_the_cells_stood_on_since_a_step() {
        let mut t = Trail::new();
        for (step, ix) in (0..6).enumerate() {
            t.record(c(ix, 0), step as u64 * 10);
        }
        t.record(c(5, 1), 60); // back next to the last cell: joined
        assert_eq!(sorted(t.recent(40)), vec![c(4, 0), c(5, 0), c(5, 1)]);
        assert_eq!(t.recent(61).count(), 0);
        t.forget_before(50);
        assert_eq!(sorted(t.recent(0)), vec![c(5, 0), c(5, 1)]);
        assert_eq!(t.len(), 2);
    }
}
