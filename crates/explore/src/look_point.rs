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
//! The opposite happens too: a random echo or a dropout clears its cone through a wall. Where the
//! cleared cells are narrower than the inflated robot, they join the robot's space to what lies
//! behind the wall (often the outside of the building, with the whole unexplored rest of the map
//! behind it, and frontiers anywhere along it) without letting the robot through. A frontier out
//! there may lie metres from any cell the robot can reach, but the gap is where a look helps: from
//! close by, the cones hear the wall and their arcs draw the gap shut, and what lies behind is cut
//! off from the robot's space (isolated patches, which do not keep a run from stopping
//! "explored"). So a frontier that no reachable cell lies near is looked at from its passage's
//! mouth: the passage is the way from the frontier to the robot's space over the cells that join
//! them ([`connected_space`](crate::connected_space)'s cells: free, or traversable) but that the
//! robot cannot reach, and its mouth is the passage's cell next to a reachable cell.
//!
//! [`closest_look_point`] picks the cell to look from: among the frontiers given, those with a
//! cell within `max_gap_cells` (straight line, through anything) of a cell the robot can reach, or
//! else with a passage, the one whose look point is the shortest walk away.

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
    /// The reachable cell nearest to the look's target: where to stand and look.
    pub look_from: Cell,
    /// What the look is at: the frontier's cell nearest to `look_from`, or the mouth of the
    /// frontier's passage.
    pub target_cell: Cell,
    /// The frontier's cell that the look is for (`target_cell` itself when that is one of the
    /// frontier's cells; else the cell its passage leads to).
    pub frontier_cell: Cell,
    /// Straight-line distance from `look_from` to `target_cell`, in cells.
    pub gap_cells: f64,
    /// Path cost from the robot to `look_from` in tenths of a cell (10 per straight move, 14 per
    /// diagonal), over traversable cells without cutting corners.
    pub path_cost: u32,
}

/// The look point that is the shortest walk from `robot`, over the frontiers whose look target is
/// not `looked_at`: a frontier's is the reachable cell nearest to one of its cells if that lies
/// within `max_gap_cells`, else the reachable cell next to its passage's mouth (see the module
/// doc). `None` when the robot's cell is not traversable or no frontier has a look point. Ties go
/// to the lower index.
pub fn closest_look_point(
    nav: &NavGrid,
    inflated: &InflatedGrid,
    frontiers: &[Frontier],
    robot: Cell,
    max_gap_cells: f64,
    looked_at: impl Fn(Cell) -> bool,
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
    let passages = Passages::new(nav, inflated, &dist);
    let mut best: Option<LookPoint> = None;
    for (k, frontier) in frontiers.iter().enumerate() {
        let look =
            nearest_look(&window, &frontier.cells, &disc, &dist).or_else(|| passages.look(&frontier.cells, &dist));
        if let Some(look) = look
            && !looked_at(look.target_cell)
            && best.is_none_or(|b| look.path_cost < b.path_cost)
        {
            best = Some(LookPoint { frontier: k, ..look });
        }
    }
    best
}

/// The look point at a frontier with these cells from the reachable cell nearest to one of them
/// within the `disc` of offsets (ties: the shorter walk), its `frontier` index left 0.
fn nearest_look(window: &GridWindow, cells: &[Cell], disc: &[(i32, i32)], dist: &[u32]) -> Option<LookPoint> {
    let mut nearest: Option<(i32, u32, Cell, Cell)> = None;
    for &cell in cells {
        for &(dx, dy) in disc {
            let look = Cell::new(cell.ix + dx, cell.iy + dy);
            let Some(i) = window.index(look) else { continue };
            if dist[i] == u32::MAX {
                continue;
            }
            let gap2 = dx * dx + dy * dy;
            if nearest.is_none_or(|(g, c, ..)| (gap2, dist[i]) < (g, c)) {
                nearest = Some((gap2, dist[i], look, cell));
            }
        }
    }
    let (gap2, path_cost, look_from, cell) = nearest?;
    let gap_cells = f64::from(gap2).sqrt();
    Some(LookPoint { frontier: 0, look_from, target_cell: cell, frontier_cell: cell, gap_cells, path_cost })
}

/// Every passage's mouth, found by one breadth-first flood out of the robot's space: over the
/// cells that join the robot's space to what lies beyond ([`connected_space`](crate::connected_space)'s
/// cells: free, or traversable) but that the robot cannot reach, starting at those of them next to
/// a reachable cell (the mouths). Each cell keeps the mouth the flood reached it from, and how
/// many moves away: the nearest mouth by moves over such cells.
struct Passages {
    window: GridWindow,
    /// Per cell, the index of its mouth and its moves from there (`u32::MAX`: no passage).
    mouth: Vec<(u32, u32)>,
}

impl Passages {
    /// The flood over `nav`, with `dist` the path costs of the robot's Dijkstra on `inflated`
    /// (`u32::MAX` where it does not reach).
    fn new(nav: &NavGrid, inflated: &InflatedGrid, dist: &[u32]) -> Self {
        let window = *nav.window();
        let passable: Vec<bool> = nav
            .cells()
            .iter()
            .zip(inflated.traversable())
            .zip(dist)
            .map(|((c, &t), &d)| (*c == NavCell::Free || t) && d == u32::MAX)
            .collect();
        let mut mouth = vec![(u32::MAX, u32::MAX); window.len()];
        let mut queue = std::collections::VecDeque::new();
        for i in (0..window.len()).filter(|&i| passable[i]) {
            let reached = |(dx, dy): (i32, i32)| window.step(i, dx, dy).is_some_and(|n| dist[n] != u32::MAX);
            if NEIGHBOURS.iter().copied().any(reached) {
                mouth[i] = (i as u32, 0);
                queue.push_back(i);
            }
        }
        while let Some(i) = queue.pop_front() {
            let (m, moves) = mouth[i];
            for (n, _) in window.moves(i, &passable) {
                if mouth[n].0 == u32::MAX {
                    mouth[n] = (m, moves + 1);
                    queue.push_back(n);
                }
            }
        }
        Self { window, mouth }
    }

    /// The look point at a frontier with these cells from its passage: the frontier cell fewest
    /// moves from a mouth, that mouth, and the reachable cell next to it that is the shortest walk
    /// (its `frontier` index left 0).
    fn look(&self, cells: &[Cell], dist: &[u32]) -> Option<LookPoint> {
        let (frontier_cell, (m, _)) = cells
            .iter()
            .filter_map(|&c| Some((c, self.mouth[self.window.index(c)?])))
            .filter(|(_, (m, _))| *m != u32::MAX)
            .min_by_key(|(_, (_, moves))| *moves)?;
        let m = m as usize;
        let (look_index, path_cost) = NEIGHBOURS
            .iter()
            .filter_map(|&(dx, dy)| self.window.step(m, dx, dy))
            .map(|n| (n, dist[n]))
            .filter(|&(_, d)| d != u32::MAX)
            .min_by_key(|&(_, d)| d)?;
        let (look_from, target_cell) = (self.window.cell_at(look_index), self.window.cell_at(m));
        let gap_cells = f64::from(look_from.ix - target_cell.ix).hypot(f64::from(look_from.iy - target_cell.iy));
        Some(LookPoint { frontier: 0, look_from, target_cell, frontier_cell, gap_cells, path_cost })
    }
}

/// The eight neighbours of a cell.
const NEIGHBOURS: [(i32, i32); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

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
        let look = closest_look_point(&nav, &inflated, &frontiers, robot, 6.0, |_| false).expect("within 6 cells");
        assert_eq!(look.frontier, 0);
        assert_eq!(look.look_from.ix, 11);
        assert_eq!((look.target_cell.ix, look.frontier_cell.ix), (16, 16));
        assert_eq!(look.gap_cells, 5.0);
        // On the robot's row: the look point straight east is 8 straight moves away, and so is the
        // frontier cell on the same row.
        assert_eq!((look.look_from.iy, look.frontier_cell.iy), (5, 5));
        assert_eq!(look.path_cost, 8 * STRAIGHT_COST);
        // Nothing within 4 cells, and no passage through the wall: no look point.
        assert_eq!(closest_look_point(&nav, &inflated, &frontiers, robot, 4.9, |_| false), None);
        // A robot inside the inflation gets none either (it must escape first).
        assert_eq!(closest_look_point(&nav, &inflated, &frontiers, Cell::new(13, 5), 6.0, |_| false), None);
        // Nor does a frontier looked at already.
        assert_eq!(closest_look_point(&nav, &inflated, &frontiers, robot, 6.0, |c| c.ix == 16), None);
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
        let look =
            closest_look_point(&nav, &inflated, &two, Cell::new(4, 5), 6.0, |_| false).expect("both within reach");
        assert_eq!(look.frontier, 1);
        assert_eq!(look.frontier_cell, Cell::new(1, 5));
        assert_eq!(look.look_from, Cell::new(3, 5), "the reachable cell nearest to (1, 5)");
        assert_eq!(look.path_cost, STRAIGHT_COST);
        // With the west one looked at, the east one.
        let look = closest_look_point(&nav, &inflated, &two, Cell::new(4, 5), 6.0, |c| c.ix == 1).expect("east");
        assert_eq!(look.frontier, 0);
    }

    /// A random echo cleared its cone through the wall at ix = 14: a one-cell gap at iy = 5 and a
    /// free strip (iy 4 to 6, walled on both sides) out to a frontier at ix = 25, with unknown
    /// beyond. The frontier is 13 cells from the nearest reachable cell; its passage leads to the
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
    fn a_strip_leaked_through_a_wall_is_looked_at_from_its_mouth() {
        let nav = leaked_strip();
        let inflated = InflatedGrid::new(&nav, 2.0);
        let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
        assert_eq!(frontiers.len(), 1, "{frontiers:?}");
        assert!(frontiers[0].cells.iter().all(|c| c.ix == 25), "{:?}", frontiers[0].cells);
        let robot = Cell::new(3, 5);
        // The inflation by 2 cells takes the gap and (13, 5) next to it, but not (12, 5), which is
        // sqrt(5) cells from the wall cells (14, 4) and (14, 6). So (13, 5) is the passage's mouth:
        // the strip, the gap and (13, 5) join the frontier to the robot's space, and (12, 5) is
        // where to look from, 9 moves from the robot.
        for max_gap in [3.0, 6.0] {
            let look = closest_look_point(&nav, &inflated, &frontiers, robot, max_gap, |_| false).expect("a passage");
            assert_eq!((look.look_from, look.target_cell), (Cell::new(12, 5), Cell::new(13, 5)));
            assert_eq!(look.frontier_cell.ix, 25, "the frontier cell the strip leads to");
            assert_eq!((look.gap_cells, look.path_cost), (1.0, 9 * STRAIGHT_COST));
        }
        // Once that mouth is looked at, none.
        assert_eq!(closest_look_point(&nav, &inflated, &frontiers, robot, 3.0, |c| c == Cell::new(13, 5)), None);
        // Walled shut (the gap mapped occupied), the strip is no passage: no look point.
        let mut shut = nav.clone();
        shut.set(Cell::new(14, 5), NavCell::Occupied);
        let inflated = InflatedGrid::new(&shut, 2.0);
        assert_eq!(closest_look_point(&shut, &inflated, &frontiers, robot, 3.0, |_| false), None);
    }

    /// The passage may run through unknown cells the planner could cross (traversable) but the
    /// robot cannot reach: out of the gap, around a wall, to a frontier far off.
    #[test]
    fn a_passage_runs_through_traversable_unknown_cells_too() {
        // The gap of `leaked_strip` and two free columns beyond it (the inflation of the wall
        // takes the unknown cells next to the gap), then unknown cells, and a free patch far off.
        let nav = NavGrid::from_fn(GridWindow::new(Cell::new(0, 0), 40, 12), 0.05, |c| match (c.ix, c.iy) {
            (0, _) | (_, 0 | 11) => NavCell::Occupied,
            (14, 5) | (15..=16, 4..=6) => NavCell::Free,
            (14, _) => NavCell::Occupied,
            (1..=13, _) => NavCell::Free,
            (34..=36, 8..=10) => NavCell::Free,
            _ => NavCell::Unknown,
        });
        let inflated = InflatedGrid::with_unknown(&nav, 2.0, true);
        let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
        let far: Vec<Frontier> = frontiers.into_iter().filter(|f| f.cells.iter().all(|c| c.ix >= 34)).collect();
        assert_eq!(far.len(), 1, "the free patch at ix 34-36: {far:?}");
        let look = closest_look_point(&nav, &inflated, &far, Cell::new(3, 5), 3.0, |_| false).expect("a passage");
        assert_eq!((look.look_from, look.target_cell), (Cell::new(12, 5), Cell::new(13, 5)));
        // Without unknown cells to cross, the patch is cut off: no look point.
        let inflated = InflatedGrid::with_unknown(&nav, 2.0, false);
        assert_eq!(closest_look_point(&nav, &inflated, &far, Cell::new(3, 5), 3.0, |_| false), None);
    }
}
