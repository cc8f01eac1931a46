//! A dense snapshot of the occupancy grid for planning.
//!
//! The tiled [`OccupancyGrid`] is built for cheap copy-on-write between particles, not for the
//! millions of neighbour look-ups a search makes. `NavGrid` reads it once, over its written bounds
//! plus a margin, into a flat array of three-valued cells.

use crate::grid_window::{GridWindow, disc_offsets};
use slam_core::{Cell, CellState, OccupancyGrid};

/// What the planner believes about a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NavCell {
    /// Not observed enough to say; what frontiers border.
    Unknown,
    /// The evidence leans free, but the map does not call it free yet (log-odds below zero, above
    /// the map's free threshold: typically one free reading). Free for planning; unexplored for
    /// frontiers, so one stray sonar cone makes no frontier, and the explorer keeps going until
    /// the map itself calls the space free.
    Tentative,
    /// Free by the map's own threshold.
    Free,
    /// Observed occupied: an obstacle to inflate.
    Occupied,
}

impl NavCell {
    /// True for cells the planner may treat as free space: [`Free`](NavCell::Free) and
    /// [`Tentative`](NavCell::Tentative).
    #[inline]
    pub fn leans_free(self) -> bool {
        matches!(self, NavCell::Free | NavCell::Tentative)
    }

    /// True for cells a frontier can border: [`Unknown`](NavCell::Unknown) and
    /// [`Tentative`](NavCell::Tentative).
    #[inline]
    pub fn is_unexplored(self) -> bool {
        matches!(self, NavCell::Unknown | NavCell::Tentative)
    }
}

/// A map cell's class for planning (see [`NavGrid::from_map`]).
fn planning_class(map: &OccupancyGrid, cell: Cell) -> NavCell {
    match map.state(cell) {
        CellState::Occupied => NavCell::Occupied,
        CellState::Free => NavCell::Free,
        _ if map.log_odds(cell) < 0.0 => NavCell::Tentative,
        _ => NavCell::Unknown,
    }
}

impl From<CellState> for NavCell {
    fn from(state: CellState) -> Self {
        match state {
            CellState::Unknown => NavCell::Unknown,
            CellState::Free => NavCell::Free,
            CellState::Occupied => NavCell::Occupied,
        }
    }
}

/// A dense, rectangular, three-valued copy of (part of) a map.
#[derive(Debug, Clone, PartialEq)]
pub struct NavGrid {
    window: GridWindow,
    resolution_m: f64,
    cells: Vec<NavCell>,
}

impl NavGrid {
    /// Snapshots `map` over its written bounds, grown to contain every cell of `include` (e.g. the
    /// robot's cell), plus `margin_cells` of unknown on every side (so that frontiers on the edge of
    /// the written area still border unknown cells inside the array).
    ///
    /// Cells are classified by the map's thresholds (occupied, free), with one class in between:
    /// [`NavCell::Tentative`] when the evidence leans free (log-odds below zero, i.e. one free
    /// reading) without reaching the free threshold (two readings with the defaults). Planning
    /// treats tentative cells as free (a sonar clears a cell once per pass; a plan that waited for
    /// the threshold would not fit through the narrow cones of a fresh map), frontiers treat them
    /// as unexplored (a single stray cone then makes no frontier).
    pub fn from_map(map: &OccupancyGrid, include: &[Cell], margin_cells: u32) -> Self {
        let mut lo = (i32::MAX, i32::MAX);
        let mut hi = (i32::MIN, i32::MIN);
        let bounds = map.written_bounds();
        for c in bounds.iter().flat_map(|(a, b)| [*a, *b]).chain(include.iter().copied()) {
            lo = (lo.0.min(c.ix), lo.1.min(c.iy));
            hi = (hi.0.max(c.ix), hi.1.max(c.iy));
        }
        if lo.0 == i32::MAX {
            lo = (0, 0);
            hi = (0, 0);
        }
        let m = margin_cells as i32;
        let window = GridWindow::from_corners(Cell::new(lo.0 - m, lo.1 - m), Cell::new(hi.0 + m, hi.1 + m));
        let cells = (0..window.len()).map(|i| planning_class(map, window.cell_at(i))).collect();
        Self { window, resolution_m: map.geometry().resolution_m(), cells }
    }

    /// A grid from a function of the cell, for tests and synthetic maps.
    pub fn from_fn(window: GridWindow, resolution_m: f64, f: impl Fn(Cell) -> NavCell) -> Self {
        let cells = (0..window.len()).map(|i| f(window.cell_at(i))).collect();
        Self { window, resolution_m, cells }
    }

    /// A grid from text rows, for hand-made test maps: `#` occupied, `.` free, `,` tentative,
    /// anything else unknown. The first row is the *top* (highest `iy`), as a map is drawn; the lower-left
    /// character is cell `origin`. All rows must have the same length.
    pub fn from_rows(origin: Cell, resolution_m: f64, rows: &[&str]) -> Self {
        let height = rows.len();
        let width = rows.first().map_or(0, |r| r.chars().count());
        let window = GridWindow::new(origin, width, height);
        let grid: Vec<Vec<char>> = rows.iter().map(|r| r.chars().collect()).collect();
        Self::from_fn(window, resolution_m, |c| {
            let row = height - 1 - (c.iy - origin.iy) as usize;
            match grid[row].get((c.ix - origin.ix) as usize) {
                Some('#') => NavCell::Occupied,
                Some('.') => NavCell::Free,
                Some(',') => NavCell::Tentative,
                _ => NavCell::Unknown,
            }
        })
    }

    /// The rectangle of cells covered.
    pub fn window(&self) -> &GridWindow {
        &self.window
    }

    /// Side length of a cell in metres.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// The cells in row-major order (see [`GridWindow`]).
    pub fn cells(&self) -> &[NavCell] {
        &self.cells
    }

    /// The state of a cell; unknown outside the window.
    #[inline]
    pub fn get(&self, cell: Cell) -> NavCell {
        self.window.index(cell).map_or(NavCell::Unknown, |i| self.cells[i])
    }

    /// Overwrites a cell inside the window (ignored outside).
    pub fn set(&mut self, cell: Cell, value: NavCell) {
        if let Some(i) = self.window.index(cell) {
            self.cells[i] = value;
        }
    }

    /// Marks the unknown and tentative cells whose centres lie within `radius_cells` of `center` as free: the
    /// robot stands there, so its footprint is free space even before a sonar has seen it (the
    /// crawler's sonars start at its rim and never observe the cells under it). Occupied cells are
    /// left alone.
    pub fn mark_footprint_free(&mut self, center: Cell, radius_cells: f64) {
        for (dx, dy) in disc_offsets(radius_cells) {
            let c = Cell::new(center.ix + dx, center.iy + dy);
            if self.get(c).is_unexplored() {
                self.set(c, NavCell::Free);
            }
        }
    }

    /// The centre of a cell in metres (map frame).
    pub fn center_m(&self, cell: Cell) -> (f64, f64) {
        ((cell.ix as f64 + 0.5) * self.resolution_m, (cell.iy as f64 + 0.5) * self.resolution_m)
    }

    /// The cell containing a point in metres (map frame).
    pub fn cell_of(&self, x_m: f64, y_m: f64) -> Cell {
        Cell::new((x_m / self.resolution_m).floor() as i32, (y_m / self.resolution_m).floor() as i32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::GridConfig;
    use slam_core::tile::TilePool;

    #[test]
    fn snapshot_of_a_map_with_margin() {
        let pool = TilePool::new(4);
        let mut map = OccupancyGrid::new(&GridConfig::default());
        map.set_log_odds(Cell::new(3, 4), 3.0, &pool);
        map.set_log_odds(Cell::new(4, 4), -2.0, &pool);
        map.set_log_odds(Cell::new(4, 5), -0.4, &pool);
        let robot = Cell::new(-20, 2);
        let nav = NavGrid::from_map(&map, &[robot], 2);
        let (lo, hi) = map.written_bounds().unwrap();
        assert!(nav.window().contains(robot));
        assert!(nav.window().contains(Cell::new(lo.ix - 2, lo.iy - 2)));
        assert!(nav.window().contains(Cell::new(hi.ix + 2, hi.iy + 2)));
        assert!(!nav.window().contains(Cell::new(hi.ix + 3, hi.iy)));
        assert_eq!(nav.get(Cell::new(3, 4)), NavCell::Occupied);
        assert_eq!(nav.get(Cell::new(4, 4)), NavCell::Free);
        assert_eq!(nav.get(Cell::new(4, 5)), NavCell::Tentative);
        assert_eq!(nav.get(Cell::new(5, 4)), NavCell::Unknown);
        assert_eq!(nav.get(Cell::new(1000, 4)), NavCell::Unknown);
    }

    #[test]
    fn rows_are_drawn_top_down() {
        let nav = NavGrid::from_rows(Cell::new(10, 20), 0.05, &["#..", "..?"]);
        assert_eq!(nav.get(Cell::new(10, 21)), NavCell::Occupied);
        assert_eq!(nav.get(Cell::new(12, 20)), NavCell::Unknown);
        assert_eq!(nav.get(Cell::new(10, 20)), NavCell::Free);
    }

    #[test]
    fn footprint_marking_keeps_walls() {
        let mut nav = NavGrid::from_rows(Cell::new(0, 0), 0.05, &["???", "?#?", "???"]);
        nav.mark_footprint_free(Cell::new(1, 1), 1.0);
        assert_eq!(nav.get(Cell::new(1, 1)), NavCell::Occupied);
        assert_eq!(nav.get(Cell::new(0, 1)), NavCell::Free);
        assert_eq!(nav.get(Cell::new(0, 0)), NavCell::Unknown);
    }
}
