//! World <-> cell arithmetic for a grid of square cells anchored at the world origin.

use serde::{Deserialize, Serialize};

/// Integer coordinates of a grid cell. Cell `(ix, iy)` covers
/// `[ix * res, (ix + 1) * res) x [iy * res, (iy + 1) * res)` in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    /// Column index (along map x).
    pub ix: i32,
    /// Row index (along map y).
    pub iy: i32,
}

impl Cell {
    /// A cell from its indices.
    pub const fn new(ix: i32, iy: i32) -> Self {
        Self { ix, iy }
    }
}

/// The resolution of a grid and the conversions between metres and cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellGeometry {
    resolution_m: f64,
    inv_resolution: f64,
}

impl CellGeometry {
    /// A geometry with square cells of `resolution_m` metres; panics on a non-positive resolution
    /// (configs are validated before they get here).
    pub fn new(resolution_m: f64) -> Self {
        assert!(resolution_m > 0.0 && resolution_m.is_finite(), "resolution must be positive");
        Self { resolution_m, inv_resolution: 1.0 / resolution_m }
    }

    /// Side length of a cell in metres.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// The cell that contains the point (x, y) in metres.
    #[inline]
    pub fn cell_of(&self, x_m: f64, y_m: f64) -> Cell {
        Cell::new((x_m * self.inv_resolution).floor() as i32, (y_m * self.inv_resolution).floor() as i32)
    }

    /// The centre of a cell in metres.
    #[inline]
    pub fn center_of(&self, cell: Cell) -> (f64, f64) {
        ((cell.ix as f64 + 0.5) * self.resolution_m, (cell.iy as f64 + 0.5) * self.resolution_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn negative_coordinates_floor() {
        let g = CellGeometry::new(0.05);
        assert_eq!(g.cell_of(-0.01, 0.01), Cell::new(-1, 0));
        assert_eq!(g.cell_of(0.0, -0.05), Cell::new(0, -1));
        assert_eq!(g.cell_of(0.099, 0.1001), Cell::new(1, 2));
    }

    proptest! {
        #[test]
        fn centre_lies_in_its_cell(ix in -10_000i32..10_000, iy in -10_000i32..10_000, r in 0.01f64..1.0) {
            let g = CellGeometry::new(r);
            let c = Cell::new(ix, iy);
            let (x, y) = g.center_of(c);
            prop_assert_eq!(g.cell_of(x, y), c);
        }
    }
}
