//! Exact grid traversal (Amanatides & Woo 1987) to the first occupied cell along a ray.
//!
//! Written by hand because it is the beam model's hot path: it visits every cell the ray crosses,
//! exactly once and in order, with two comparisons and one addition per cell.

use crate::cell::{Cell, CellGeometry};
use crate::occupancy_grid::OccupancyGrid;

/// Anything a ray can be cast through: answers "is this cell an obstacle?".
pub trait OccupancyLookup {
    /// The grid's cell geometry.
    fn cell_geometry(&self) -> &CellGeometry;
    /// True when the cell stops a ray.
    fn blocks_ray(&self, cell: Cell) -> bool;
    /// The ray cast of [`cast_ray`], by the traversal of this module asking
    /// [`blocks_ray`](Self::blocks_ray) cell by cell. A lookup may override it with a faster
    /// way of answering for the cells of one ray, giving the same distance bit for bit.
    #[inline]
    fn cast(&self, x_m: f64, y_m: f64, angle_rad: f64, max_range_m: f64) -> f64 {
        traverse(self.cell_geometry(), x_m, y_m, angle_rad, max_range_m, |cell| self.blocks_ray(cell))
    }
}

impl OccupancyLookup for OccupancyGrid {
    #[inline]
    fn cell_geometry(&self) -> &CellGeometry {
        self.geometry()
    }
    #[inline]
    fn blocks_ray(&self, cell: Cell) -> bool {
        self.is_occupied(cell)
    }
    /// The traversal reading cells through [`OccupancyGrid::occupied_cells`], which looks a tile
    /// up only when the ray enters it.
    #[inline]
    fn cast(&self, x_m: f64, y_m: f64, angle_rad: f64, max_range_m: f64) -> f64 {
        let mut cells = self.occupied_cells();
        traverse(self.geometry(), x_m, y_m, angle_rad, max_range_m, |cell| cells.is_occupied(cell))
    }
}

/// The distance in metres from (x, y) along `angle_rad` to where the ray enters the first blocking
/// cell, or `max_range_m` when there is none within range. A start inside a blocking cell gives 0.
#[inline]
pub fn cast_ray<G: OccupancyLookup + ?Sized>(grid: &G, x_m: f64, y_m: f64, angle_rad: f64, max_range_m: f64) -> f64 {
    grid.cast(x_m, y_m, angle_rad, max_range_m)
}

/// The traversal behind [`cast_ray`], asking `blocks` about each cell the ray enters, in order.
#[inline]
pub(crate) fn traverse(
    geometry: &CellGeometry,
    x_m: f64,
    y_m: f64,
    angle_rad: f64,
    max_range_m: f64,
    mut blocks: impl FnMut(Cell) -> bool,
) -> f64 {
    let res = geometry.resolution_m();
    let mut cell = geometry.cell_of(x_m, y_m);
    if blocks(cell) {
        return 0.0;
    }
    let (dir_y, dir_x) = angle_rad.sin_cos();
    let (step_x, mut t_max_x, t_delta_x) = axis_start(x_m, cell.ix, dir_x, res);
    let (step_y, mut t_max_y, t_delta_y) = axis_start(y_m, cell.iy, dir_y, res);
    loop {
        let t = if t_max_x < t_max_y {
            cell.ix += step_x;
            let t = t_max_x;
            t_max_x += t_delta_x;
            t
        } else {
            cell.iy += step_y;
            let t = t_max_y;
            t_max_y += t_delta_y;
            t
        };
        if t >= max_range_m {
            return max_range_m;
        }
        if blocks(cell) {
            return t.max(0.0);
        }
    }
}

/// The traversal's start along one axis: the step direction (+1 or -1), the ray parameter `t`
/// (metres along the ray) of the first cell boundary crossed, and the growth of `t` per cell.
#[inline]
pub(crate) fn axis_start(pos_m: f64, cell_index: i32, dir: f64, res: f64) -> (i32, f64, f64) {
    let step = if dir > 0.0 { 1 } else { -1 };
    if dir.abs() < 1e-12 {
        return (step, f64::INFINITY, f64::INFINITY);
    }
    let boundary = (cell_index + i32::from(step > 0)) as f64 * res;
    (step, (boundary - pos_m) / dir, res / dir.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashSet;

    /// A dense test grid: a set of blocked cells.
    struct SetGrid(CellGeometry, HashSet<Cell>);
    impl OccupancyLookup for SetGrid {
        fn cell_geometry(&self) -> &CellGeometry {
            &self.0
        }
        fn blocks_ray(&self, cell: Cell) -> bool {
            self.1.contains(&cell)
        }
    }

    fn wall_at_x(ix: i32) -> SetGrid {
        SetGrid(CellGeometry::new(0.1), (-50..50).map(|iy| Cell::new(ix, iy)).collect())
    }

    #[test]
    fn straight_and_diagonal_by_hand() {
        let g = wall_at_x(10); // wall occupies x in [1.0, 1.1)
        assert!((cast_ray(&g, 0.05, 0.05, 0.0, 4.0) - 0.95).abs() < 1e-9);
        // At 60 degrees the ray reaches x = 1.0 after 0.95 / cos(60) = 1.9 m.
        let d = cast_ray(&g, 0.05, 0.05, 60f64.to_radians(), 4.0);
        assert!((d - 1.9).abs() < 1e-9, "{d}");
        // Facing away: nothing within range.
        assert_eq!(cast_ray(&g, 0.05, 0.05, std::f64::consts::PI, 4.0), 4.0);
        assert_eq!(cast_ray(&g, 0.05, 0.05, 0.0, 0.5), 0.5);
        // Starting inside the wall.
        assert_eq!(cast_ray(&g, 1.05, 0.05, 0.0, 4.0), 0.0);
    }

    proptest! {
        /// The traversal never skips a blocked cell: a wall of any direction at any distance is
        /// found at the analytic distance.
        #[test]
        fn finds_vertical_walls_at_any_angle(x0 in 0.0f64..0.99, y0 in -1.0f64..1.0, a in -1.2f64..1.2, wall in 12i32..30) {
            let g = wall_at_x(wall);
            let expected = (wall as f64 * 0.1 - x0) / a.cos();
            let d = cast_ray(&g, x0, y0, a, 100.0);
            let hits_wall_rows = (y0 + expected * a.sin()).abs() < 4.9;
            if hits_wall_rows {
                prop_assert!((d - expected).abs() < 1e-6, "d {} expected {}", d, expected);
            }
        }

        /// The tiled grid's own traversal, which holds on to the tile it is in and compares
        /// fixed-point steps, gives the distance of the cell-by-cell traversal through
        /// `blocks_ray`, bit for bit: cells right at the occupied threshold, tiles never written,
        /// starts outside the grid's tiles and inside blocked cells, rays that end short of a hit.
        #[test]
        fn the_tiled_cast_equals_the_cell_by_cell_one(
            occupied_probability in 0.1f64..0.95,
            resolution in proptest::sample::select(vec![0.05, 0.1]),
            cells in proptest::collection::vec((-40i32..40, -40i32..40, -1i32..=1, proptest::bool::ANY), 0..200),
            rays in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0, -4.0f64..4.0, 0.0f64..6.0), 1..20),
        ) {
            use crate::occupancy_grid::GridConfig;
            use crate::tile::{TilePool, log_odds_to_steps, steps_to_log_odds};
            let config = GridConfig { resolution_m: resolution, occupied_probability, ..GridConfig::default() };
            let mut grid = OccupancyGrid::new(&config);
            let pool = TilePool::new(4);
            let above = i32::from(log_odds_to_steps(grid.occupied_threshold_log_odds()));
            for &(ix, iy, near, at_threshold) in &cells {
                // At the threshold and one step either side of it, or a firm free or wall cell.
                let steps = if at_threshold { above + near } else if near > 0 { 3000 } else { -1500 };
                grid.set_log_odds(Cell::new(ix, iy), steps_to_log_odds(steps as i16), &pool);
            }
            for &(x, y, a, max_range) in &rays {
                let by_cell = traverse(grid.geometry(), x, y, a, max_range, |c| grid.blocks_ray(c));
                prop_assert_eq!(cast_ray(&grid, x, y, a, max_range).to_bits(), by_cell.to_bits());
            }
        }

        /// Symmetric: casting the same ray mirrored in y gives the same distance.
        #[test]
        fn mirror_symmetry(a in -1.0f64..1.0, y0 in 0.01f64..0.09) {
            let g = wall_at_x(15);
            let d1 = cast_ray(&g, 0.05, y0, a, 10.0);
            let d2 = cast_ray(&g, 0.05, 0.1 - y0, -a, 10.0);
            prop_assert!((d1 - d2).abs() < 1e-9);
        }
    }
}
