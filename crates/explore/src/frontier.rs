//! Frontier detection: free cells that border unexplored cells, grouped into frontiers.
//!
//! The seed finds frontiers as the cells where the gradient of a {obstacle -10, free 1, unknown 0}
//! map lies in (0, 1), i.e. free cells next to unknown ones (report 5.4). Here that is direct: a
//! free cell (by the map's threshold) is a frontier cell when one of its 4 (or, by configuration,
//! 8) neighbours is unexplored: unknown, or tentative (seen free once, see
//! [`NavCell::Tentative`]). Each frontier also counts the unexplored cells behind it
//! ([`unexplored_regions`]), so that the explorer can ignore holes of a few cells.
//! Frontier cells are grouped into frontiers by 8-connectivity; frontiers with fewer cells than a
//! minimum are dropped as noise (a single unknown cell in a mapped room is not worth a trip).
//!
//! Whether a frontier can be reached is not decided here: frontier cells often lie inside the
//! inflation of a wall, so the robot aims at traversable cells *near* the frontier (see
//! [`region_growing`](crate::region_growing)).

use crate::grid_window::MOVES;
use crate::nav_grid::{NavCell, NavGrid};
use serde::{Deserialize, Serialize};
use slam_core::Cell;

/// Which neighbours of a free cell are checked for unknown ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Adjacency {
    /// The 4 edge neighbours (fewer, thinner frontiers).
    Four,
    /// All 8 neighbours.
    Eight,
}

/// A connected group of frontier cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Frontier {
    /// The frontier cells, in row-major scan order of the nav grid.
    pub cells: Vec<Cell>,
    /// Mean of the cell centres in metres (map frame), `(x_m, y_m)`.
    pub centroid_m: (f64, f64),
    /// The information behind the frontier: the number of unexplored cells (unknown or tentative)
    /// in the 4-connected unexplored regions its cells border (each region counted once; regions
    /// touching the nav grid's edge count as at least as large as the grid). A hole of a few
    /// cells in a mapped room scores low, the unexplored rest of a building high.
    pub unexplored_cells: usize,
}

impl Frontier {
    /// Number of cells.
    pub fn size(&self) -> usize {
        self.cells.len()
    }
}

/// True when `cell` is free (by the map's threshold) and has an unexplored neighbour (unknown or
/// tentative, see [`NavCell::is_unexplored`]) under `adjacency`.
pub fn is_frontier_cell(nav: &NavGrid, cell: Cell, adjacency: Adjacency) -> bool {
    if nav.get(cell) != NavCell::Free {
        return false;
    }
    let n = match adjacency {
        Adjacency::Four => 4,
        Adjacency::Eight => 8,
    };
    MOVES[..n].iter().any(|&(dx, dy)| nav.get(Cell::new(cell.ix + dx, cell.iy + dy)).is_unexplored())
}

/// The 4-connected regions of unexplored cells ([`NavCell::is_unexplored`]): per cell its region's
/// index (`u32::MAX` for explored cells), and per region its size in cells. A region that touches
/// the edge of the grid continues into the unknown beyond it, so its size is counted as at least
/// the grid's cell count.
pub fn unexplored_regions(nav: &NavGrid) -> (Vec<u32>, Vec<usize>) {
    let window = *nav.window();
    let mut region = vec![u32::MAX; window.len()];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..window.len() {
        if region[start] != u32::MAX || !nav.cells()[start].is_unexplored() {
            continue;
        }
        let id = sizes.len() as u32;
        region[start] = id;
        stack.push(start);
        let (mut size, mut open) = (0usize, false);
        while let Some(u) = stack.pop() {
            size += 1;
            for &(dx, dy) in &MOVES[..4] {
                match window.step(u, dx, dy) {
                    Some(v) if region[v] == u32::MAX && nav.cells()[v].is_unexplored() => {
                        region[v] = id;
                        stack.push(v);
                    }
                    Some(_) => {}
                    None => open = true,
                }
            }
        }
        sizes.push(if open { size.max(window.len()) } else { size });
    }
    (region, sizes)
}

/// All frontiers of `nav` with at least `min_cells` cells, ignoring frontier cells for which
/// `exclude` holds (used for frontiers set aside). Frontiers come in scan order of their first
/// cell, so the result is deterministic.
pub fn detect_frontiers(
    nav: &NavGrid,
    adjacency: Adjacency,
    min_cells: usize,
    exclude: impl Fn(Cell) -> bool,
) -> Vec<Frontier> {
    let window = *nav.window();
    let is_frontier: Vec<bool> = (0..window.len())
        .map(|i| {
            let c = window.cell_at(i);
            is_frontier_cell(nav, c, adjacency) && !exclude(c)
        })
        .collect();
    let (region, region_size) = unexplored_regions(nav);
    let n_moves = match adjacency {
        Adjacency::Four => 4,
        Adjacency::Eight => 8,
    };
    let mut seen = vec![false; window.len()];
    let mut frontiers = Vec::new();
    let mut touched = Vec::new();
    let mut stack = Vec::new();
    for start in 0..window.len() {
        if !is_frontier[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut members = Vec::new();
        while let Some(u) = stack.pop() {
            members.push(u);
            for &(dx, dy) in &MOVES {
                if let Some(n) = window.step(u, dx, dy)
                    && is_frontier[n]
                    && !seen[n]
                {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
        if members.len() < min_cells {
            continue;
        }
        members.sort_unstable();
        let cells: Vec<Cell> = members.iter().map(|&i| window.cell_at(i)).collect();
        let (sx, sy) = cells.iter().fold((0.0, 0.0), |(sx, sy), c| {
            let (x, y) = nav.center_m(*c);
            (sx + x, sy + y)
        });
        let n = cells.len() as f64;
        touched.clear();
        for &u in &members {
            for &(dx, dy) in &MOVES[..n_moves] {
                match window.step(u, dx, dy) {
                    Some(v) if region[v] != u32::MAX => touched.push(region[v]),
                    Some(_) => {}
                    // Beyond the grid lies unknown space without end.
                    None => touched.push(u32::MAX),
                }
            }
        }
        touched.sort_unstable();
        touched.dedup();
        let unexplored_cells = touched
            .iter()
            .map(|&r| if r == u32::MAX { window.len() } else { region_size[r as usize] })
            .fold(0usize, usize::saturating_add);
        frontiers.push(Frontier { cells, centroid_m: (sx / n, sy / n), unexplored_cells });
    }
    frontiers
}
