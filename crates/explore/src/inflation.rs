//! Obstacle inflation by the robot's radius plus a safety margin, and the way out of an inflated
//! obstacle.
//!
//! The robot is planned as a point on the inflated grid: a cell is *traversable* when it is known
//! free and no occupied cell's centre lies within `radius_cells` of its centre (a disc, Euclidean,
//! centre to centre, boundary included). By default unknown cells are not traversable: frontiers
//! border them, but nothing plans through them; [`InflatedGrid::with_unknown`] plans through them
//! optimistically. The disc is stamped around every occupied cell from a
//! precomputed offset table, which is exact and costs `O(occupied cells x disc area)`.
//!
//! When the estimated pose falls inside an inflated obstacle (pose error, or a wall mapped after the
//! robot got close), [`nearest_traversable`] finds the way out over cells whose evidence leans free (report 5.4:
//! "it is not searched for the next frontier but instead for the next path to free space").

use crate::grid_window::{DIAGONAL_COST, GridWindow, STRAIGHT_COST, disc_offsets};
use crate::nav_grid::{NavCell, NavGrid};
use slam_core::Cell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The inflation radius in cells for a robot of `robot_radius_m` with `margin_m` of clearance on a
/// grid of `resolution_m`.
pub fn inflation_radius_cells(robot_radius_m: f64, margin_m: f64, resolution_m: f64) -> f64 {
    ((robot_radius_m + margin_m) / resolution_m).max(0.0)
}

/// Traversability of a [`NavGrid`] after obstacle inflation.
#[derive(Debug, Clone, PartialEq)]
pub struct InflatedGrid {
    window: GridWindow,
    radius_cells: f64,
    traversable: Vec<bool>,
    inflated: Vec<bool>,
}

impl InflatedGrid {
    /// Inflates every occupied cell of `nav` by a disc of `radius_cells`; only cells whose evidence leans
    /// free (free or tentative) are
    /// traversable.
    pub fn new(nav: &NavGrid, radius_cells: f64) -> Self {
        Self::with_unknown(nav, radius_cells, false)
    }

    /// Like [`InflatedGrid::new`]; with `unknown_traversable` unknown cells outside the inflation
    /// are traversable too (optimistic planning, as the seed's D* cost map did: only obstacles
    /// block). Sonar maps are sparse, narrow cones of free space that an inflated robot cannot fit
    /// through, so exploring with them needs it.
    pub fn with_unknown(nav: &NavGrid, radius_cells: f64, unknown_traversable: bool) -> Self {
        let window = *nav.window();
        let offsets = disc_offsets(radius_cells);
        let mut inflated = vec![false; window.len()];
        for (i, _) in nav.cells().iter().enumerate().filter(|(_, c)| **c == NavCell::Occupied) {
            for &(dx, dy) in &offsets {
                if let Some(j) = window.step(i, dx, dy) {
                    inflated[j] = true;
                }
            }
        }
        let traversable = nav
            .cells()
            .iter()
            .zip(&inflated)
            .map(|(c, inf)| !inf && (c.leans_free() || (unknown_traversable && *c == NavCell::Unknown)))
            .collect();
        Self { window, radius_cells, traversable, inflated }
    }

    /// The rectangle of cells covered (the nav grid's).
    pub fn window(&self) -> &GridWindow {
        &self.window
    }

    /// The inflation radius in cells.
    pub fn radius_cells(&self) -> f64 {
        self.radius_cells
    }

    /// Row-major traversability (see [`GridWindow`]).
    pub fn traversable(&self) -> &[bool] {
        &self.traversable
    }

    /// True when the robot's centre may stand on the cell (false outside the window).
    #[inline]
    pub fn is_traversable(&self, cell: Cell) -> bool {
        self.window.index(cell).is_some_and(|i| self.traversable[i])
    }

    /// True when the cell is occupied or within the inflation radius of an occupied cell.
    pub fn is_inflated(&self, cell: Cell) -> bool {
        self.window.index(cell).is_some_and(|i| self.inflated[i])
    }

    /// Makes `cells` traversable whatever the map says now (cells outside the window are
    /// ignored): the robot stood there ([`crate::trail::Trail`]). Their inflation is kept, so
    /// [`is_inflated`](Self::is_inflated) still tells that a mapped obstacle is near.
    pub fn mark_traversable(&mut self, cells: impl IntoIterator<Item = Cell>) {
        for cell in cells {
            if let Some(i) = self.window.index(cell) {
                self.traversable[i] = true;
            }
        }
    }
}

/// The shortest way (8-connected, integer costs 10 / 14, no corner cutting) from `start` to the
/// nearest traversable cell, moving over cells that lean free only (inflated or not: the robot is
/// already inside the inflation and must leave it, but never through a wall or the unknown).
///
/// Returns the path from `start` (first) to the traversable cell (last); just `[start]` when
/// `start` is already traversable; `None` when no traversable cell can be reached, or `start` lies
/// outside the grid. `start` itself may be in any state (the pose estimate may even sit on a
/// mapped wall).
pub fn nearest_traversable(nav: &NavGrid, inflated: &InflatedGrid, start: Cell) -> Option<Vec<Cell>> {
    nearest_traversable_through_footprint(nav, inflated, start, 0.0, &[])
}

/// Like [`nearest_traversable`], with every cell within `footprint_radius_cells` of `start`
/// (centre to centre, boundary included) passable too, whatever the map says, except the cells of
/// `blocked` (e.g. echoes the sonars hear now): the robot stands there, so a wall mapped under its
/// body is the map's error or the estimate's. For the robot whose estimate sits on a wall drawn
/// through open space, where the cells that lean free around it form a pocket inside the
/// inflation.
pub fn nearest_traversable_through_footprint(
    nav: &NavGrid,
    inflated: &InflatedGrid,
    start: Cell,
    footprint_radius_cells: f64,
    blocked: &[Cell],
) -> Option<Vec<Cell>> {
    let window = *nav.window();
    let s = window.index(start)?;
    let mut passable: Vec<bool> = nav.cells().iter().map(|c| c.leans_free()).collect();
    passable[s] = true;
    for (dx, dy) in disc_offsets(footprint_radius_cells) {
        if let Some(i) = window.step(s, dx, dy) {
            passable[i] = true;
        }
    }
    for i in blocked.iter().filter_map(|&cell| window.index(cell)).filter(|&i| i != s) {
        passable[i] = false;
    }
    let mut dist = vec![u32::MAX; window.len()];
    let mut parent = vec![usize::MAX; window.len()];
    let mut heap = BinaryHeap::new();
    dist[s] = 0;
    heap.push(Reverse((0u32, s)));
    while let Some(Reverse((d, u))) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        if inflated.traversable[u] {
            let mut path = vec![window.cell_at(u)];
            let mut v = u;
            while v != s {
                v = parent[v];
                path.push(window.cell_at(v));
            }
            path.reverse();
            return Some(path);
        }
        for (n, diagonal) in window.moves(u, &passable) {
            let nd = d + if diagonal { DIAGONAL_COST } else { STRAIGHT_COST };
            if nd < dist[n] {
                dist[n] = nd;
                parent[n] = u;
                heap.push(Reverse((nd, n)));
            }
        }
    }
    None
}
