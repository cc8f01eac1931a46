//! The crawler's footprint against the world: a disk must not overlap solid cells.

use crate::shapes::Square;
use crate::world::World;
use slam_core::Cell;

impl World {
    /// Whether a disk of `radius_m` centred at (x, y) overlaps any solid cell (or leaves the
    /// raster). Touching a cell's edge is not an overlap.
    pub fn disk_collides(&self, x_m: f64, y_m: f64, radius_m: f64) -> bool {
        let g = self.geometry();
        let res = g.resolution_m();
        let lo = g.cell_of(x_m - radius_m, y_m - radius_m);
        let hi = g.cell_of(x_m + radius_m, y_m + radius_m);
        for iy in lo.iy..=hi.iy {
            for ix in lo.ix..=hi.ix {
                let c = Cell::new(ix, iy);
                if !self.is_occupied(c) {
                    continue;
                }
                let sq = Square {
                    x0: ix as f64 * res,
                    y0: iy as f64 * res,
                    x1: (ix + 1) as f64 * res,
                    y1: (iy + 1) as f64 * res,
                };
                if sq.distance_to_point(x_m, y_m) < radius_m {
                    return true;
                }
            }
        }
        false
    }

    /// A mask over [`World::bounds`] (row-major): `true` where a disk of `radius_m` centred
    /// anywhere in the cell stays clear of solid cells. Checked conservatively at the cell centre
    /// with the radius grown by half the cell diagonal.
    pub fn drivable_mask(&self, radius_m: f64) -> Vec<bool> {
        let b = self.bounds();
        let grown = radius_m + self.resolution_m() * std::f64::consts::FRAC_1_SQRT_2;
        (0..b.len())
            .map(|i| {
                let c = b.cell_at(i);
                let (x, y) = self.geometry().center_of(c);
                !self.is_occupied(c) && !self.disk_collides(x, y, grown)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::world::{CellBounds, CellKind, World};
    use slam_core::Cell;

    #[test]
    fn disk_against_one_cell() {
        let mut w =
            World::new_filled(0.1, CellBounds { min: Cell::new(-10, -10), width: 20, height: 20 }, CellKind::Free);
        w.set_kind(Cell::new(5, 0), CellKind::Occupied); // x in [0.5, 0.6)
        assert!(!w.disk_collides(0.35, 0.05, 0.15)); // touches x = 0.5 exactly
        assert!(w.disk_collides(0.36, 0.05, 0.15));
        assert!(w.disk_collides(0.9, 0.9, 0.2)); // leaves the raster at y = 1.0
    }
}
