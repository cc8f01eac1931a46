//! Frontier detection: known-free cells that border unknown cells, grouped into frontiers.
//!
//! The seed finds frontiers as the cells where the gradient of a {obstacle -10, free 1, unknown 0}
//! map lies in (0, 1), i.e. free cells next to unknown ones (report 5.4). Here that is direct: a
//! free cell is a frontier cell when one of its 4 (or, by configuration, 8) neighbours is unknown.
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
}

impl Frontier {
    /// Number of cells.
    pub fn size(&self) -> usize {
        self.cells.len()
    }
}

/// True when `cell` is free and has an unknown neighbour under `adjacency`.
pub fn is_frontier_cell(nav: &NavGrid, cell: Cell, adjacency: Adjacency) -> bool {
    if nav.get(cell) != NavCell::Free {
        return false;
    }
    let n = match adjacency {
        Adjacency::Four => 4,
        Adjacency::Eight => 8,
    };
    MOVES[..n].iter().any(|&(dx, dy)| nav.get(Cell::new(cell.ix + dx, cell.iy + dy)) == NavCell::Unknown)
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
    let mut seen = vec![false; window.len()];
    let mut frontiers = Vec::new();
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
        frontiers.push(Frontier { cells, centroid_m: (sx / n, sy / n) });
    }
    frontiers
}
