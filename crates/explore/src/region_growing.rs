//! The closest frontier *by path*: region growing from the robot over traversable cells.
//!
//! The seed grows a region from the robot's cell over non-obstacle cells until it touches a
//! frontier (report 5.4). Plain breadth-first growth on an 8-connected grid measures distance in
//! moves, which makes a diagonal as cheap as a straight step; here the region grows as a Dijkstra
//! search with integer costs 10 (straight) and 14 (diagonal, ~10 sqrt 2), no corner cutting, so
//! "closest" means shortest path within 4 % of the Euclidean path length. Growth stops at the first
//! *goal cell*: a traversable cell within `reach_cells` of a frontier cell, measured over free cells
//! (frontier cells often lie in a wall's inflation; the seed likewise expands the frontiers before
//! the search).

use crate::dstar_lite::CellCost;
use crate::frontier::Frontier;
use crate::grid_window::{DIAGONAL_COST, STRAIGHT_COST};
use crate::inflation::InflatedGrid;
use crate::nav_grid::{NavCell, NavGrid};
use slam_core::Cell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The frontier the grown region reached first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrontierReach {
    /// Index of the frontier in the slice given to [`closest_frontier`].
    pub frontier: usize,
    /// The traversable goal cell reached (within reach of that frontier).
    pub goal: Cell,
    /// Path cost in tenths of a cell (10 per straight move, 14 per diagonal).
    pub path_cost: u32,
    /// Number of cells taken out of the queue (the grown region's size).
    pub expanded: usize,
}

impl FrontierReach {
    /// The path length in metres on a grid of `resolution_m`.
    pub fn path_length_m(&self, resolution_m: f64) -> f64 {
        self.path_cost as f64 / STRAIGHT_COST as f64 * resolution_m
    }
}

/// Why no frontier was reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoFrontierReached {
    /// There are no frontiers at all.
    NoFrontiers,
    /// The start cell is not traversable (inside an inflated obstacle, unknown, or off the grid):
    /// leave it first with [`nearest_traversable`](crate::inflation::nearest_traversable).
    StartNotTraversable,
    /// Frontiers exist, but the region stopped growing before touching any of them.
    Unreachable {
        /// Number of frontiers that exist.
        count: usize,
    },
}

/// For every cell of the grid, the index of the frontier it is a goal cell of, or `u32::MAX`:
/// traversable cells within `reach_cells` of a frontier cell, measured along 8-connected moves over
/// cells that lean free (costs 1 and 1.4, no corner cutting), so a goal never lies across a wall from its
/// frontier. Where frontiers compete, the nearest wins (ties: lower index).
pub fn goal_cells(nav: &NavGrid, inflated: &InflatedGrid, frontiers: &[Frontier], reach_cells: f64) -> Vec<u32> {
    let window = *inflated.window();
    let limit = (reach_cells.max(0.0) * STRAIGHT_COST as f64 + 1e-6) as u32;
    let free: Vec<bool> = nav.cells().iter().map(|c| c.leans_free()).collect();
    let mut label = vec![u32::MAX; window.len()];
    let mut dist = vec![u32::MAX; window.len()];
    let mut heap = BinaryHeap::new();
    for (k, frontier) in frontiers.iter().enumerate() {
        for &c in &frontier.cells {
            if let Some(i) = window.index(c)
                && dist[i] != 0
            {
                dist[i] = 0;
                label[i] = k as u32;
                heap.push(Reverse((0u32, k as u32, i)));
            }
        }
    }
    while let Some(Reverse((d, k, u))) = heap.pop() {
        if d > dist[u] || (d == dist[u] && k != label[u]) {
            continue;
        }
        for (n, diagonal) in window.moves(u, &free) {
            let nd = d + if diagonal { DIAGONAL_COST } else { STRAIGHT_COST };
            if nd <= limit && (nd, k) < (dist[n], label[n]) {
                dist[n] = nd;
                label[n] = k;
                heap.push(Reverse((nd, k, n)));
            }
        }
    }
    for (l, t) in label.iter_mut().zip(inflated.traversable()) {
        if !t {
            *l = u32::MAX;
        }
    }
    label
}

/// Grows a region from `start` over traversable cells until it reaches a goal cell of one of the
/// `frontiers` (see [`goal_cells`]); the result is the frontier closest to `start` by path.
///
/// Ties between equally distant goal cells are broken by cell index, so the result is
/// deterministic.
pub fn closest_frontier(
    nav: &NavGrid,
    inflated: &InflatedGrid,
    frontiers: &[Frontier],
    start: Cell,
    reach_cells: f64,
) -> Result<FrontierReach, NoFrontierReached> {
    closest_frontier_costed(nav, inflated, frontiers, start, reach_cells, 1, None)
}

/// [`closest_frontier`] with moves into unknown cells costing `unknown_cost_factor` times as much
/// as moves into cells whose evidence leans free (the region then grows through mapped space first,
/// and a frontier reached only across the unknown, behind an unmapped stretch of wall, comes out
/// far; a factor of 1 is plain path length), and, with `cell_weights`, a move also costing the mean
/// of its two cells' weights (row-major over the window, as the planner's:
/// [`crate::clearance_costs`]), so that the closest frontier and the progress towards it are
/// measured as the planned path is.
pub fn closest_frontier_costed(
    nav: &NavGrid,
    inflated: &InflatedGrid,
    frontiers: &[Frontier],
    start: Cell,
    reach_cells: f64,
    unknown_cost_factor: u32,
    cell_weights: Option<&[CellCost]>,
) -> Result<FrontierReach, NoFrontierReached> {
    let unknown_cost_factor = unknown_cost_factor.max(1);
    if frontiers.is_empty() {
        return Err(NoFrontierReached::NoFrontiers);
    }
    let window = *inflated.window();
    let Some(s) = window.index(start).filter(|&s| inflated.traversable()[s]) else {
        return Err(NoFrontierReached::StartNotTraversable);
    };
    let goal = goal_cells(nav, inflated, frontiers, reach_cells);
    let passable = inflated.traversable();
    let mut dist = vec![u32::MAX; window.len()];
    let mut heap = BinaryHeap::new();
    let mut expanded = 0;
    dist[s] = 0;
    heap.push(Reverse((0u32, s)));
    while let Some(Reverse((d, u))) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        expanded += 1;
        if goal[u] != u32::MAX {
            return Ok(FrontierReach { frontier: goal[u] as usize, goal: window.cell_at(u), path_cost: d, expanded });
        }
        for (n, diagonal) in window.moves(u, passable) {
            let step = if diagonal { DIAGONAL_COST } else { STRAIGHT_COST };
            let factor = if nav.cells()[n] == NavCell::Unknown { unknown_cost_factor } else { 1 };
            // Twice the mean weight, halved after the product (exact for even sums, and the step
            // costs 10 / 14 keep it an integer).
            let weight_sum = cell_weights.map_or(2, |w| u32::from(w[u]) + u32::from(w[n]));
            let nd = d.saturating_add(step * factor * weight_sum / 2);
            if nd < dist[n] {
                dist[n] = nd;
                heap.push(Reverse((nd, n)));
            }
        }
    }
    Err(NoFrontierReached::Unreachable { count: frontiers.len() })
}
