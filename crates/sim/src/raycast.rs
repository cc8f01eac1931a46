//! Exact ray casting through the world's cells (Amanatides-Woo traversal).

use crate::world::World;
use slam_core::Cell;

/// Where a ray first met a solid cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance from the ray's origin to the cell's boundary, in metres (0 if it starts inside).
    pub range_m: f64,
    /// The solid cell that was hit.
    pub cell: Cell,
}

impl World {
    /// Casts a ray from (x, y) along `angle_rad` and returns the first solid cell within
    /// `max_range_m`, or `None` if the ray stays in free space that far.
    pub fn raycast(&self, x_m: f64, y_m: f64, angle_rad: f64, max_range_m: f64) -> Option<RayHit> {
        let g = self.geometry();
        let res = g.resolution_m();
        let (dy, dx) = angle_rad.sin_cos();
        let mut cell = g.cell_of(x_m, y_m);
        if self.is_occupied(cell) {
            return Some(RayHit { range_m: 0.0, cell });
        }
        let step_x = if dx > 0.0 { 1 } else { -1 };
        let step_y = if dy > 0.0 { 1 } else { -1 };
        let next_boundary = |i: i32, step: i32| (if step > 0 { i + 1 } else { i }) as f64 * res;
        let t_for = |p: f64, d: f64, b: f64| if d == 0.0 { f64::INFINITY } else { (b - p) / d };
        let mut t_max_x = t_for(x_m, dx, next_boundary(cell.ix, step_x));
        let mut t_max_y = t_for(y_m, dy, next_boundary(cell.iy, step_y));
        let t_dx = if dx == 0.0 { f64::INFINITY } else { res / dx.abs() };
        let t_dy = if dy == 0.0 { f64::INFINITY } else { res / dy.abs() };
        loop {
            let t = if t_max_x < t_max_y {
                cell.ix += step_x;
                let t = t_max_x;
                t_max_x += t_dx;
                t
            } else {
                cell.iy += step_y;
                let t = t_max_y;
                t_max_y += t_dy;
                t
            };
            if t > max_range_m {
                return None;
            }
            if self.is_occupied(cell) {
                return Some(RayHit { range_m: t.max(0.0), cell });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::world::{CellBounds, CellKind, World};
    use slam_core::Cell;

    #[test]
    fn ray_hits_wall_at_known_distance() {
        let mut w =
            World::new_filled(0.1, CellBounds { min: Cell::new(-20, -20), width: 40, height: 40 }, CellKind::Free);
        for iy in -20..20 {
            w.set_kind(Cell::new(10, iy), CellKind::Occupied); // x = 1.0
        }
        let h = w.raycast(0.0, 0.0, 0.0, 4.0).unwrap();
        assert!((h.range_m - 1.0).abs() < 1e-9 && h.cell == Cell::new(10, 0));
        let h = w.raycast(0.0, 0.0, 60f64.to_radians(), 4.0).unwrap();
        assert!((h.range_m - 2.0).abs() < 1e-9, "{h:?}");
        assert!(w.raycast(0.0, 0.0, 0.0, 0.9).is_none());
        // Westward the ray leaves the raster at x = -2.0, which is solid.
        let h = w.raycast(0.05, 0.05, std::f64::consts::PI, 4.0).unwrap();
        assert!((h.range_m - 2.05).abs() < 1e-9, "{h:?}");
    }
}
