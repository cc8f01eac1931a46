//! Where to look from at a frontier the robot cannot reach.
//!
//! A door that the arcs of wide sonar cones drew shut leaves the room behind it with a frontier
//! (cones that saw into the room from afar) that the inflated robot cannot reach: the mapped wall
//! is in the way. From across the corridor the door is never opened again, because a cone that
//! fits through it hears nothing of a room deeper than the sonar's range, and a reading without an
//! echo clears only a metre. From close by, the cones fit through the doorway and clear it, and the
//! frames' echoes draw short arcs that no longer span it. So before the explorer stops with
//! frontiers unreachable, it walks to the traversable cell nearest to one of them and looks.
//!
//! [`closest_look_point`] picks that cell: among the frontiers given, those with a cell within
//! `max_gap_cells` (straight line, through anything) of a cell the robot can reach, the one whose
//! nearest such cell is the shortest walk away.

use crate::frontier::Frontier;
use crate::grid_window::{DIAGONAL_COST, STRAIGHT_COST, disc_offsets};
use crate::inflation::InflatedGrid;
use slam_core::Cell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The cell to look at a frontier from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookPoint {
    /// Index of the frontier in the slice given to [`closest_look_point`].
    pub frontier: usize,
    /// The reachable cell nearest to the frontier: where to stand and look.
    pub look_from: Cell,
    /// The frontier's cell nearest to `look_from`.
    pub frontier_cell: Cell,
    /// Straight-line distance from `look_from` to `frontier_cell`, in cells.
    pub gap_cells: f64,
    /// Path cost from the robot to `look_from` in tenths of a cell (10 per straight move, 14 per
    /// diagonal), over traversable cells without cutting corners.
    pub path_cost: u32,
}

/// The look point of the frontier whose nearest reachable cell, within `max_gap_cells` of one of
/// its cells, is the shortest walk from `robot`; `None` when the robot's cell is not traversable
/// or no frontier lies that close to the space it can reach. Ties go to the lower index.
pub fn closest_look_point(
    inflated: &InflatedGrid,
    frontiers: &[Frontier],
    robot: Cell,
    max_gap_cells: f64,
) -> Option<LookPoint> {
    let window = *inflated.window();
    let passable = inflated.traversable();
    let start = window.index(robot).filter(|&s| passable[s])?;
    // Plain Dijkstra over the traversable cells: the path cost of every cell the robot can reach.
    let mut dist = vec![u32::MAX; window.len()];
    dist[start] = 0;
    let mut queue = BinaryHeap::from([Reverse((0u32, start))]);
    while let Some(Reverse((d, i))) = queue.pop() {
        if d > dist[i] {
            continue;
        }
        for (n, diagonal) in window.moves(i, passable) {
            let nd = d + if diagonal { DIAGONAL_COST } else { STRAIGHT_COST };
            if nd < dist[n] {
                dist[n] = nd;
                queue.push(Reverse((nd, n)));
            }
        }
    }
    let disc = disc_offsets(max_gap_cells);
    let mut best: Option<LookPoint> = None;
    for (k, frontier) in frontiers.iter().enumerate() {
        // This frontier's nearest reachable cell (ties: the shorter walk).
        let mut nearest: Option<(i32, u32, Cell, Cell)> = None;
        for &cell in &frontier.cells {
            for &(dx, dy) in &disc {
                let look = Cell::new(cell.ix + dx, cell.iy + dy);
                let Some(i) = window.index(look) else { continue };
                if dist[i] == u32::MAX {
                    continue;
                }
                let gap2 = dx * dx + dy * dy;
                if nearest.is_none_or(|(g, c, _, _)| (gap2, dist[i]) < (g, c)) {
                    nearest = Some((gap2, dist[i], look, cell));
                }
            }
        }
        if let Some((gap2, cost, look_from, frontier_cell)) = nearest
            && best.is_none_or(|b| cost < b.path_cost)
        {
            best = Some(LookPoint {
                frontier: k,
                look_from,
                frontier_cell,
                gap_cells: f64::from(gap2).sqrt(),
                path_cost: cost,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frontier::{Adjacency, detect_frontiers};
    use crate::grid_window::GridWindow;
    use crate::nav_grid::{NavCell, NavGrid};

    /// A 30 x 12 grid, free west of a wall at ix = 14 (mapped all across: the door shut), a strip
    /// of free cells east of it (what cones saw through the door) and unknown beyond.
    fn shut_door() -> NavGrid {
        NavGrid::from_fn(GridWindow::new(Cell::new(0, 0), 30, 12), 0.05, |c| match (c.ix, c.iy) {
            (0 | 29, _) | (_, 0 | 11) | (14, _) => NavCell::Occupied,
            (1..=13 | 15..=16, _) => NavCell::Free,
            _ => NavCell::Unknown,
        })
    }

    #[test]
    fn the_look_point_faces_the_frontier_across_the_shut_door() {
        let nav = shut_door();
        let inflated = InflatedGrid::new(&nav, 2.0);
        let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
        assert_eq!(frontiers.len(), 1, "{frontiers:?}");
        // The frontier is the column ix = 16; inflation by 2 cells leaves ix <= 11 traversable
        // (and 3 <= iy <= 8), so the nearest reachable cells are at ix = 11, a gap of 5 cells.
        let robot = Cell::new(3, 5);
        let look = closest_look_point(&inflated, &frontiers, robot, 6.0).expect("within 6 cells");
        assert_eq!(look.frontier, 0);
        assert_eq!(look.look_from.ix, 11);
        assert_eq!(look.frontier_cell.ix, 16);
        assert_eq!(look.gap_cells, 5.0);
        // On the robot's row: the look point straight east is 8 straight moves away, and so is the
        // frontier cell on the same row.
        assert_eq!((look.look_from.iy, look.frontier_cell.iy), (5, 5));
        assert_eq!(look.path_cost, 8 * STRAIGHT_COST);
        // Nothing within 4 cells: no look point.
        assert_eq!(closest_look_point(&inflated, &frontiers, robot, 4.9), None);
        // A robot inside the inflation gets none either (it must escape first).
        assert_eq!(closest_look_point(&inflated, &frontiers, Cell::new(13, 5), 6.0), None);
    }

    #[test]
    fn the_nearer_walk_wins_between_two_frontiers() {
        let nav = shut_door();
        let inflated = InflatedGrid::new(&nav, 2.0);
        let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
        let mut west = frontiers[0].clone();
        // A second frontier west of the robot, inside its free space (as if behind a box): the
        // look point next to it is 1 move from a robot at ix = 4.
        west.cells = vec![Cell::new(1, 5)];
        let two = [frontiers[0].clone(), west];
        let look = closest_look_point(&inflated, &two, Cell::new(4, 5), 6.0).expect("both within reach");
        assert_eq!(look.frontier, 1);
        assert_eq!(look.frontier_cell, Cell::new(1, 5));
        assert_eq!(look.look_from, Cell::new(3, 5), "the reachable cell nearest to (1, 5)");
        assert_eq!(look.path_cost, STRAIGHT_COST);
    }
}
