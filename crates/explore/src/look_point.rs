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
//! The opposite happens too: a random echo or a dropout clears its cone through a wall, and the
//! free strip it leaves leads from a gap in the mapped wall to frontiers out in the solid rock (the
//! outside of a building, with the whole unexplored rest of the map behind it). The frontier may lie
//! metres from the wall, but the gap is where a look helps: from close by, the cones hear the wall
//! and their arcs draw the gap shut, and the strip is cut off from the robot's space (an isolated
//! patch, which does not keep the run from stopping "explored"). So a frontier's look targets are its
//! own cells and its passage: the free cells the robot cannot reach that join them
//! ([`GridWindow::moves`]).
//!
//! [`closest_look_point`] picks the cell to look from: among the frontiers given, those with a
//! look target within `max_gap_cells` (straight line, through anything) of a cell the robot can
//! reach, the one whose nearest such cell is the shortest walk away.

use crate::frontier::Frontier;
use crate::grid_window::{DIAGONAL_COST, GridWindow, STRAIGHT_COST, disc_offsets};
use crate::inflation::InflatedGrid;
use crate::nav_grid::{NavCell, NavGrid};
use slam_core::Cell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The cell to look at a frontier from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookPoint {
    /// Index of the frontier in the slice given to [`closest_look_point`].
    pub frontier: usize,
    /// The reachable cell nearest to the frontier's look targets: where to stand and look.
    pub look_from: Cell,
    /// The look target nearest to `look_from`: a cell of the frontier, or of its passage.
    pub target_cell: Cell,
    /// The frontier's cell that the flood reached `target_cell` from (`target_cell` itself when it is
    /// one of the frontier's cells).
    pub frontier_cell: Cell,
    /// Straight-line distance from `look_from` to `target_cell`, in cells.
    pub gap_cells: f64,
    /// Path cost from the robot to `look_from` in tenths of a cell (10 per straight move, 14 per
    /// diagonal), over traversable cells without cutting corners.
    pub path_cost: u32,
}

/// The look point of the frontier whose nearest reachable cell, within `max_gap_cells` of one of
/// its look targets (its cells and its passage, see the module doc), is the shortest walk from
/// `robot`; `None` when the robot's cell is not traversable or no frontier's targets lie that
/// close to the space it can reach. Ties go to the lower index.
pub fn closest_look_point(
    nav: &NavGrid,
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
    let mut passage = Passage::new(nav, &dist);
    let mut best: Option<LookPoint> = None;
    for (k, frontier) in frontiers.iter().enumerate() {
        if let Some(look) = passage.nearest_look(&frontier.cells, &disc, &dist)
            && best.is_none_or(|b| look.path_cost < b.path_cost)
        {
            best = Some(LookPoint { frontier: k, ..look });
        }
    }
    best
}

/// The breadth-first flood over a frontier's passage (see the module doc): the free cells the
/// robot cannot reach, joined to the frontier's cells by moves over such cells. Reuses its buffers
/// from one frontier to the next.
struct Passage {
    window: GridWindow,
    /// Free by the map and not reachable by the robot: what a passage is made of.
    passable: Vec<bool>,
    /// Per cell, the number of the flood that last reached it (0: none yet).
    stamp: Vec<u32>,
    flood: u32,
    /// The cells of the current flood's level and of the next, each with the frontier cell it was
    /// reached from.
    level: Vec<(Cell, Cell)>,
    next: Vec<(Cell, Cell)>,
}

impl Passage {
    /// A flood over `nav`'s free cells that `dist` (path costs of the robot's Dijkstra,
    /// `u32::MAX` where unreached) does not reach.
    fn new(nav: &NavGrid, dist: &[u32]) -> Self {
        let window = *nav.window();
        let passable = nav.cells().iter().zip(dist).map(|(c, &d)| *c == NavCell::Free && d == u32::MAX).collect();
        Self { window, passable, stamp: vec![0; window.len()], flood: 0, level: Vec::new(), next: Vec::new() }
    }

    /// The look point of a frontier with these cells (its `frontier` index left 0): the flood
    /// goes out from the cells one move at a time, and stops at the first level with a cell the
    /// robot can reach within the `disc` of offsets; of that level, the pair of a target and a
    /// reachable cell with the smallest gap, then the shortest walk, wins. Stopping there keeps a
    /// strip's look at its mouth: beyond it the flood would run on along the free cells that the
    /// inflation takes from the robot's own space, next to every wall.
    fn nearest_look(&mut self, cells: &[Cell], disc: &[(i32, i32)], dist: &[u32]) -> Option<LookPoint> {
        self.flood += 1;
        self.level.clear();
        for &cell in cells {
            if let Some(i) = self.window.index(cell) {
                self.stamp[i] = self.flood;
            }
            self.level.push((cell, cell));
        }
        while !self.level.is_empty() {
            let mut nearest: Option<(i32, u32, Cell, Cell, Cell)> = None;
            for &(target, origin) in &self.level {
                for &(dx, dy) in disc {
                    let look = Cell::new(target.ix + dx, target.iy + dy);
                    let Some(i) = self.window.index(look) else { continue };
                    if dist[i] == u32::MAX {
                        continue;
                    }
                    let gap2 = dx * dx + dy * dy;
                    if nearest.is_none_or(|(g, c, ..)| (gap2, dist[i]) < (g, c)) {
                        nearest = Some((gap2, dist[i], look, target, origin));
                    }
                }
            }
            if let Some((gap2, path_cost, look_from, target_cell, frontier_cell)) = nearest {
                let gap_cells = f64::from(gap2).sqrt();
                return Some(LookPoint { frontier: 0, look_from, target_cell, frontier_cell, gap_cells, path_cost });
            }
            self.next.clear();
            for &(cell, origin) in &self.level {
                // A frontier cell that is not part of a passage (the robot reaches it, or the map
                // does not call it free) leads nowhere.
                let Some(i) = self.window.index(cell).filter(|&i| self.passable[i]) else { continue };
                for (n, _) in self.window.moves(i, &self.passable) {
                    if self.stamp[n] != self.flood {
                        self.stamp[n] = self.flood;
                        self.next.push((self.window.cell_at(n), origin));
                    }
                }
            }
            std::mem::swap(&mut self.level, &mut self.next);
        }
        None
    }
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
        let look = closest_look_point(&nav, &inflated, &frontiers, robot, 6.0).expect("within 6 cells");
        assert_eq!(look.frontier, 0);
        assert_eq!(look.look_from.ix, 11);
        assert_eq!((look.target_cell.ix, look.frontier_cell.ix), (16, 16), "the frontier's own cells come first");
        assert_eq!(look.gap_cells, 5.0);
        // On the robot's row: the look point straight east is 8 straight moves away, and so is the
        // frontier cell on the same row.
        assert_eq!((look.look_from.iy, look.frontier_cell.iy), (5, 5));
        assert_eq!(look.path_cost, 8 * STRAIGHT_COST);
        // Within 4 cells: the free column ix = 15 behind the wall is the frontier's passage (free,
        // and the robot cannot reach it), 4 cells from ix = 11.
        let look = closest_look_point(&nav, &inflated, &frontiers, robot, 4.0).expect("the passage within 4 cells");
        assert_eq!((look.look_from, look.target_cell), (Cell::new(11, 5), Cell::new(15, 5)));
        assert_eq!(look.frontier_cell.ix, 16);
        assert_eq!(look.gap_cells, 4.0);
        // Nothing within 3 cells: the wall (ix = 14) is no passage, and the free cells the
        // inflation takes west of it (ix = 12, 13) do not join the frontier.
        assert_eq!(closest_look_point(&nav, &inflated, &frontiers, robot, 3.9), None);
        // A robot inside the inflation gets none either (it must escape first).
        assert_eq!(closest_look_point(&nav, &inflated, &frontiers, Cell::new(13, 5), 6.0), None);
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
        let look = closest_look_point(&nav, &inflated, &two, Cell::new(4, 5), 6.0).expect("both within reach");
        assert_eq!(look.frontier, 1);
        assert_eq!(look.frontier_cell, Cell::new(1, 5));
        assert_eq!(look.look_from, Cell::new(3, 5), "the reachable cell nearest to (1, 5)");
        assert_eq!(look.path_cost, STRAIGHT_COST);
    }

    /// A random echo cleared its cone through the wall at ix = 14: a one-cell gap at iy = 5 and a
    /// free strip (iy 4 to 6, walled on both sides) out to a frontier at ix = 25, with unknown
    /// beyond. The frontier is 14 cells from the nearest reachable cell; its passage leads to the
    /// gap.
    fn leaked_strip() -> NavGrid {
        NavGrid::from_fn(GridWindow::new(Cell::new(0, 0), 30, 12), 0.05, |c| match (c.ix, c.iy) {
            (0, _) | (_, 0 | 11) => NavCell::Occupied,
            (14, 5) => NavCell::Free,
            (14, _) => NavCell::Occupied,
            (1..=13, _) => NavCell::Free,
            (15..=25, 4..=6) => NavCell::Free,
            (15..=25, 3 | 7) => NavCell::Occupied,
            _ => NavCell::Unknown,
        })
    }

    #[test]
    fn a_strip_leaked_through_a_wall_is_looked_at_from_its_gap() {
        let nav = leaked_strip();
        let inflated = InflatedGrid::new(&nav, 2.0);
        let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
        assert_eq!(frontiers.len(), 1, "{frontiers:?}");
        assert!(frontiers[0].cells.iter().all(|c| c.ix == 25), "{:?}", frontiers[0].cells);
        let robot = Cell::new(3, 5);
        // The inflation by 2 cells takes the gap and (13, 5) next to it, but not (12, 5), which is
        // sqrt(5) cells from the wall cells (14, 4) and (14, 6). Flooding west along the strip one
        // column per level, the first cell within 3 cells of it is the strip's mouth (15, 5).
        let look = closest_look_point(&nav, &inflated, &frontiers, robot, 3.0).expect("the mouth within 3 cells");
        assert_eq!((look.look_from, look.target_cell), (Cell::new(12, 5), Cell::new(15, 5)));
        assert_eq!(look.frontier_cell.ix, 25, "the frontier cell the strip leads to");
        assert_eq!(look.gap_cells, 3.0);
        assert_eq!(look.path_cost, 9 * STRAIGHT_COST);
        // With 6 cells, the flood stops earlier, at ix = 18 in the strip.
        let look = closest_look_point(&nav, &inflated, &frontiers, robot, 6.0).expect("within 6 cells");
        assert_eq!((look.look_from, look.target_cell, look.gap_cells), (Cell::new(12, 5), Cell::new(18, 5), 6.0));
        // Walled shut (the gap mapped occupied), the strip is no passage: no look point.
        let mut shut = nav.clone();
        shut.set(Cell::new(14, 5), NavCell::Occupied);
        let inflated = InflatedGrid::new(&shut, 2.0);
        assert_eq!(closest_look_point(&shut, &inflated, &frontiers, robot, 3.0), None);
    }
}
