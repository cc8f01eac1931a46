//! Ray casting on a static dense bitmap, specialised for throughput: the map is padded with a
//! one-cell border of obstacles, so the traversal needs no bounds checks, it steps a linear index
//! instead of computing one per cell, and it tests the range once per 16 cells. Same
//! Amanatides-Woo traversal and the same distances as [`cast_ray`](crate::raycast::cast_ray)
//! (tested, bit for bit), for static maps (a simulator's world, a benchmark map); particle maps
//! change every step and use the tiled grid.

use crate::cell::{Cell, CellGeometry};
use crate::raycast::axis_start;

/// A static occupancy bitmap padded with a border of obstacles.
pub struct DenseOccupancy {
    geometry: CellGeometry,
    width: i32,
    height: i32,
    /// `(width + 2) x (height + 2)` bytes, row-major, 1 = blocks rays.
    padded: Vec<u8>,
}

impl DenseOccupancy {
    /// A `width x height` bitmap of cells of `resolution_m`; cell (0, 0) is at the origin and
    /// `blocked(cell)` tells which cells stop rays. Outside it everything blocks.
    pub fn new(resolution_m: f64, width: i32, height: i32, blocked: impl Fn(Cell) -> bool) -> Self {
        let (w, h) = (width.max(0), height.max(0));
        let stride = (w + 2) as usize;
        let mut padded = vec![1u8; stride * (h + 2) as usize];
        for iy in 0..h {
            for ix in 0..w {
                padded[(iy + 1) as usize * stride + (ix + 1) as usize] = u8::from(blocked(Cell::new(ix, iy)));
            }
        }
        Self { geometry: CellGeometry::new(resolution_m), width: w, height: h, padded }
    }

    /// Width and height in cells.
    pub fn size(&self) -> (i32, i32) {
        (self.width, self.height)
    }

    /// Whether a cell blocks rays (cells outside the bitmap do).
    pub fn is_blocked(&self, cell: Cell) -> bool {
        if cell.ix < 0 || cell.iy < 0 || cell.ix >= self.width || cell.iy >= self.height {
            return true;
        }
        self.padded[self.index(cell)] != 0
    }

    fn index(&self, cell: Cell) -> usize {
        (cell.iy + 1) as usize * (self.width + 2) as usize + (cell.ix + 1) as usize
    }

    /// The distance in metres from (x, y) along `angle_rad` to the first blocking cell, or
    /// `max_range_m`; 0 when starting in (or outside the bitmap, at) a blocking cell.
    #[inline]
    pub fn cast_ray(&self, x_m: f64, y_m: f64, angle_rad: f64, max_range_m: f64) -> f64 {
        let cell = self.geometry.cell_of(x_m, y_m);
        if self.is_blocked(cell) {
            return 0.0;
        }
        let res = self.geometry.resolution_m();
        let (dir_y, dir_x) = angle_rad.sin_cos();
        let stride = (self.width + 2) as isize;
        let (step_x, mut t_max_x, t_delta_x) = axis_start(x_m, cell.ix, dir_x, res);
        let (step_y, mut t_max_y, t_delta_y) = axis_start(y_m, cell.iy, dir_y, res);
        let (di_x, di_y) = (step_x as isize, step_y as isize * stride);
        let mut i = self.index(cell) as isize;
        loop {
            // The range is tested once per RANGE_TEST_EVERY steps, not every step: the steps' t
            // never decrease, so a blocked cell entered at t < max_range_m had no step at or past
            // the range before it (the distance is t), one entered at t >= max_range_m had (the
            // walk gives max_range_m), and a run of steps without a blocked cell ends within range
            // exactly when its last t does. Same distances, with one compare and branch less on
            // most steps.
            let mut t = 0.0;
            for _ in 0..RANGE_TEST_EVERY {
                t = if t_max_x < t_max_y {
                    i += di_x;
                    let t = t_max_x;
                    t_max_x += t_delta_x;
                    t
                } else {
                    i += di_y;
                    let t = t_max_y;
                    t_max_y += t_delta_y;
                    t
                };
                // The border of obstacles stops every ray before the index can leave the array.
                if self.padded[i as usize] != 0 {
                    return if t >= max_range_m { max_range_m } else { t.max(0.0) };
                }
            }
            if t >= max_range_m {
                return max_range_m;
            }
        }
    }
}

/// Steps of [`DenseOccupancy::cast_ray`] between two range tests.
const RANGE_TEST_EVERY: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raycast::{OccupancyLookup, cast_ray};
    use proptest::prelude::*;

    struct Same<'a>(&'a DenseOccupancy);
    impl OccupancyLookup for Same<'_> {
        fn cell_geometry(&self) -> &CellGeometry {
            &self.0.geometry
        }
        fn blocks_ray(&self, c: Cell) -> bool {
            self.0.is_blocked(c)
        }
    }

    fn room() -> DenseOccupancy {
        // 40 x 30 cells with a post; the border of the bitmap is open, so rays stop at the padding.
        DenseOccupancy::new(0.1, 40, 30, |c| (c.ix - 20).abs() <= 1 && (c.iy - 15).abs() <= 1)
    }

    #[test]
    fn by_hand() {
        let m = room();
        // From (1.05, 1.55) east: the post starts at x = 1.9.
        assert!((m.cast_ray(1.05, 1.55, 0.0, 10.0) - 0.85).abs() < 1e-9);
        // West: leaves the bitmap at x = 0.
        assert!((m.cast_ray(1.05, 1.55, std::f64::consts::PI, 10.0) - 1.05).abs() < 1e-9);
        assert_eq!(m.cast_ray(1.05, 1.55, 0.0, 0.5), 0.5);
        assert_eq!(m.cast_ray(2.05, 1.55, 0.0, 10.0), 0.0);
        assert_eq!(m.cast_ray(-1.0, 1.55, 0.0, 10.0), 0.0);
    }

    /// 61 x 47 cells of 0.1 m with posts at pseudo-random cells (seeded), `per_mille` of them.
    fn scattered(seed: u64, per_mille: u64) -> DenseOccupancy {
        DenseOccupancy::new(0.1, 61, 47, |c| {
            let h =
                ((c.ix as u64 * 73_856_093) ^ (c.iy as u64 * 19_349_663) ^ seed).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            (h >> 40) % 1000 < per_mille
        })
    }

    proptest! {
        /// Bit-identical to the generic traversal on maps from empty to cluttered, from starts
        /// inside blocked cells, outside the bitmap and on cell edges, with ranges that end short
        /// of a hit, inside the bitmap or beyond it (where the range test, made once per 16 steps,
        /// has to give the same answer as one per step).
        #[test]
        fn equals_the_generic_traversal_anywhere(
            seed in 0u64..1000, per_mille in prop_oneof![Just(0u64), 1u64..10, 10u64..300],
            x in prop_oneof![-0.5f64..6.6, (-5i32..66).prop_map(|k| k as f64 * 0.1)],
            y in prop_oneof![-0.5f64..5.2, (-5i32..52).prop_map(|k| k as f64 * 0.1)],
            a in prop_oneof![-4.0f64..4.0, (-8i32..8).prop_map(|k| k as f64 * std::f64::consts::FRAC_PI_4)],
            r in prop_oneof![0.0f64..12.0, (0i32..40).prop_map(|k| k as f64 * 0.1)],
        ) {
            let m = scattered(seed, per_mille);
            prop_assert_eq!(m.cast_ray(x, y, a, r).to_bits(), cast_ray(&Same(&m), x, y, a, r).to_bits());
        }

        /// The specialised traversal gives exactly the generic one's distances.
        #[test]
        fn equals_the_generic_traversal(x in 0.0f64..4.0, y in 0.0f64..3.0, a in -4.0f64..4.0, r in 0.1f64..8.0) {
            let m = room();
            prop_assert_eq!(m.cast_ray(x, y, a, r), cast_ray(&Same(&m), x, y, a, r));
        }
    }
}
