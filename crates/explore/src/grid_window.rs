//! The rectangle of cells a dense planning array covers, and the 8-connected move set on it.
//!
//! Every dense array in this crate (the [`NavGrid`](crate::NavGrid), the
//! [`InflatedGrid`](crate::InflatedGrid), the [`DStarLite`](crate::DStarLite) planner) is indexed
//! row-major through a `GridWindow`: index `i = (iy - origin.iy) * width + (ix - origin.ix)`.
//! Cells keep their global map coordinates (`slam_core::Cell`), so results never need translating.

use slam_core::Cell;

/// The eight moves of the 8-connected grid as `(dx, dy)`, orthogonal moves first.
pub const MOVES: [(i32, i32); 8] = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)];

/// Integer cost of an orthogonal move in tenths of a cell (used by the integer Dijkstra searches).
pub const STRAIGHT_COST: u32 = 10;
/// Integer cost of a diagonal move in tenths of a cell (14 ~ 10 * sqrt 2).
pub const DIAGONAL_COST: u32 = 14;

/// A rectangle of `width x height` cells whose lowest corner is `origin`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct GridWindow {
    /// The cell with the smallest `ix` and `iy` in the window.
    pub origin: Cell,
    /// Number of columns (along map x).
    pub width: usize,
    /// Number of rows (along map y).
    pub height: usize,
}

impl GridWindow {
    /// A window from its lowest corner and size.
    pub fn new(origin: Cell, width: usize, height: usize) -> Self {
        Self { origin, width, height }
    }

    /// The window covering `min..=max` (inclusive corners).
    pub fn from_corners(min: Cell, max: Cell) -> Self {
        let width = (max.ix - min.ix + 1).max(0) as usize;
        let height = (max.iy - min.iy + 1).max(0) as usize;
        Self::new(min, width, height)
    }

    /// Number of cells in the window.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True for a window without cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True when the cell lies inside the window.
    #[inline]
    pub fn contains(&self, cell: Cell) -> bool {
        self.index(cell).is_some()
    }

    /// The row-major index of a cell, or `None` outside the window.
    #[inline]
    pub fn index(&self, cell: Cell) -> Option<usize> {
        let dx = cell.ix as i64 - self.origin.ix as i64;
        let dy = cell.iy as i64 - self.origin.iy as i64;
        if dx < 0 || dy < 0 || dx >= self.width as i64 || dy >= self.height as i64 {
            None
        } else {
            Some(dy as usize * self.width + dx as usize)
        }
    }

    /// The cell at a row-major index (which must be below [`len`](Self::len)).
    #[inline]
    pub fn cell_at(&self, index: usize) -> Cell {
        Cell::new(self.origin.ix + (index % self.width) as i32, self.origin.iy + (index / self.width) as i32)
    }

    /// The index of the neighbour of cell `index` reached by `(dx, dy)`, or `None` outside.
    #[inline]
    pub fn step(&self, index: usize, dx: i32, dy: i32) -> Option<usize> {
        let x = (index % self.width) as i64 + dx as i64;
        let y = (index / self.width) as i64 + dy as i64;
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            None
        } else {
            Some(y as usize * self.width + x as usize)
        }
    }

    /// The 8-connected moves out of `index` that stay on cells where `passable` holds, without
    /// cutting corners: a diagonal move needs both orthogonal cells it brushes to be passable.
    ///
    /// Yields `(neighbour index, is_diagonal)`. The rule is symmetric, so the graph is undirected.
    pub fn moves<'a>(&'a self, index: usize, passable: &'a [bool]) -> impl Iterator<Item = (usize, bool)> + 'a {
        MOVES.iter().filter_map(move |&(dx, dy)| {
            let n = self.step(index, dx, dy)?;
            if !passable[n] {
                return None;
            }
            let diagonal = dx != 0 && dy != 0;
            if diagonal {
                let a = self.step(index, dx, 0)?;
                let b = self.step(index, 0, dy)?;
                if !passable[a] || !passable[b] {
                    return None;
                }
            }
            Some((n, diagonal))
        })
    }
}

/// Offsets `(dx, dy)` of all cells whose centre lies within `radius_cells` of the centre cell
/// (inclusive), the centre included: a disc for stamping.
pub fn disc_offsets(radius_cells: f64) -> Vec<(i32, i32)> {
    let r = radius_cells.max(0.0);
    let reach = r.floor() as i32;
    let mut offsets = Vec::new();
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            if ((dx * dx + dy * dy) as f64) <= r * r + 1e-9 {
                offsets.push((dx, dy));
            }
        }
    }
    offsets
}

/// Octile distance between two cells in cells (moves of cost 1 and sqrt 2).
pub fn octile_distance(a: Cell, b: Cell) -> f64 {
    let dx = (a.ix - b.ix).unsigned_abs() as f64;
    let dy = (a.iy - b.iy).unsigned_abs() as f64;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + std::f64::consts::SQRT_2 * lo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_roundtrip_and_bounds() {
        let w = GridWindow::new(Cell::new(-3, 5), 4, 3);
        for i in 0..w.len() {
            assert_eq!(w.index(w.cell_at(i)), Some(i));
        }
        assert_eq!(w.index(Cell::new(-4, 5)), None);
        assert_eq!(w.index(Cell::new(1, 5)), None);
        assert_eq!(w.index(Cell::new(0, 8)), None);
    }

    #[test]
    fn no_corner_cutting() {
        let w = GridWindow::new(Cell::new(0, 0), 2, 2);
        // (1,0) blocked: the diagonal from (0,0) to (1,1) brushes it.
        let passable = [true, false, true, true];
        let moves: Vec<_> = w.moves(0, &passable).collect();
        assert_eq!(moves, vec![(2, false)]);
    }

    #[test]
    fn disc_of_radius_one_and_a_half() {
        assert_eq!(disc_offsets(0.0), vec![(0, 0)]);
        assert_eq!(disc_offsets(1.0).len(), 5);
        assert_eq!(disc_offsets(1.5).len(), 9);
        assert_eq!(disc_offsets(2.0).len(), 13);
    }
}
