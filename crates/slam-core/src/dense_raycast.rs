//! Ray casting on a static dense bitmap, specialised for throughput: the map is padded with a
//! one-cell border of obstacles, so the traversal needs no bounds checks, and it steps a linear
//! index instead of computing one per cell. Same Amanatides-Woo traversal and the same distances
//! as [`cast_ray`](crate::raycast::cast_ray) (tested), for static maps (a simulator's world, a
//! benchmark map); particle maps change every step and use the tiled grid.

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
            let t = if t_max_x < t_max_y {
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
            if t >= max_range_m {
                return max_range_m;
            }
            // The border of obstacles stops every ray before the index can leave the array.
            if self.padded[i as usize] != 0 {
                return t.max(0.0);
            }
        }
    }

    /// [`Self::cast_ray`] for every `(x_m, y_m, angle_rad)` of `queries`, into `out` (same length;
    /// panics otherwise), [`LANES`] rays at a time. Same distances as one `cast_ray` per query.
    ///
    /// Each lane steps without a branch on the x-or-y choice (selects instead): one ray alone is
    /// then bound by the select's dependency chain, but the lanes' chains are independent and
    /// overlap, and no lane pays a mispredicted branch.
    pub fn cast_rays(&self, queries: &[(f64, f64, f64)], max_range_m: f64, out: &mut [f64]) {
        assert_eq!(queries.len(), out.len(), "one output per query");
        let mut next = 0;
        let mut lanes = [Lane::IDLE; LANES];
        for lane in &mut lanes {
            match self.start_lane(queries, &mut next, out) {
                Some(l) => *lane = l,
                None => break,
            }
        }
        let mut alive = lanes.map(|l| l.query != usize::MAX);
        if alive.iter().all(|&a| a) {
            'all: loop {
                let mut done = [false; LANES];
                let mut result = [0.0; LANES];
                for k in 0..LANES {
                    let l = &mut lanes[k];
                    let take_x = l.t_max_x < l.t_max_y;
                    let t = if take_x { l.t_max_x } else { l.t_max_y };
                    l.t_max_x = if take_x { l.t_max_x + l.t_delta_x } else { l.t_max_x };
                    l.t_max_y = if take_x { l.t_max_y } else { l.t_max_y + l.t_delta_y };
                    l.i += if take_x { l.di_x } else { l.di_y };
                    let out_of_range = t >= max_range_m;
                    done[k] = out_of_range | (self.padded[l.i as usize] != 0);
                    result[k] = if out_of_range { max_range_m } else { t.max(0.0) };
                }
                if done.iter().any(|&d| d) {
                    let mut used_up = false;
                    for k in 0..LANES {
                        if done[k] {
                            out[lanes[k].query] = result[k];
                            match self.start_lane(queries, &mut next, out) {
                                Some(l) => lanes[k] = l,
                                None => {
                                    alive[k] = false;
                                    used_up = true;
                                }
                            }
                        }
                    }
                    if used_up {
                        break 'all;
                    }
                }
            }
        }
        // The queries are used up: finish the lanes still walking one by one.
        for (lane, _) in lanes.iter_mut().zip(alive).filter(|(_, a)| *a) {
            out[lane.query] = loop {
                if let Some(d) = self.step_lane(lane, max_range_m) {
                    break d;
                }
            };
        }
    }

    /// The walk of the next query that does not end at its start (those are written to `out`
    /// directly), or `None` when the queries are used up.
    #[inline]
    fn start_lane(&self, queries: &[(f64, f64, f64)], next: &mut usize, out: &mut [f64]) -> Option<Lane> {
        while let Some(&(x_m, y_m, angle_rad)) = queries.get(*next) {
            let query = *next;
            *next += 1;
            let cell = self.geometry.cell_of(x_m, y_m);
            if self.is_blocked(cell) {
                out[query] = 0.0;
                continue;
            }
            let res = self.geometry.resolution_m();
            let (dir_y, dir_x) = angle_rad.sin_cos();
            let stride = (self.width + 2) as isize;
            let (step_x, t_max_x, t_delta_x) = axis_start(x_m, cell.ix, dir_x, res);
            let (step_y, t_max_y, t_delta_y) = axis_start(y_m, cell.iy, dir_y, res);
            return Some(Lane {
                query,
                i: self.index(cell) as isize,
                di_x: step_x as isize,
                di_y: step_y as isize * stride,
                t_max_x,
                t_max_y,
                t_delta_x,
                t_delta_y,
            });
        }
        None
    }

    /// One cell of a lane's walk, as in [`Self::cast_ray`]: the distance when the ray ends.
    #[inline(always)]
    fn step_lane(&self, lane: &mut Lane, max_range_m: f64) -> Option<f64> {
        let t = if lane.t_max_x < lane.t_max_y {
            lane.i += lane.di_x;
            let t = lane.t_max_x;
            lane.t_max_x += lane.t_delta_x;
            t
        } else {
            lane.i += lane.di_y;
            let t = lane.t_max_y;
            lane.t_max_y += lane.t_delta_y;
            t
        };
        if t >= max_range_m {
            return Some(max_range_m);
        }
        if self.padded[lane.i as usize] != 0 {
            return Some(t.max(0.0));
        }
        None
    }
}

/// Rays walked at once by [`DenseOccupancy::cast_rays`].
pub const LANES: usize = 4;

/// One ray's walk in [`DenseOccupancy::cast_rays`].
#[derive(Clone, Copy)]
struct Lane {
    query: usize,
    i: isize,
    di_x: isize,
    di_y: isize,
    t_max_x: f64,
    t_max_y: f64,
    t_delta_x: f64,
    t_delta_y: f64,
}

impl Lane {
    /// A lane without a ray (`query` out of range).
    const IDLE: Lane =
        Lane { query: usize::MAX, i: 0, di_x: 0, di_y: 0, t_max_x: 0.0, t_max_y: 0.0, t_delta_x: 0.0, t_delta_y: 0.0 };
}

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

    proptest! {
        /// The specialised traversal gives exactly the generic one's distances.
        #[test]
        fn equals_the_generic_traversal(x in 0.0f64..4.0, y in 0.0f64..3.0, a in -4.0f64..4.0, r in 0.1f64..8.0) {
            let m = room();
            prop_assert_eq!(m.cast_ray(x, y, a, r), cast_ray(&Same(&m), x, y, a, r));
        }

        /// The batch gives each query the single ray's distance, whatever the mix of rays that
        /// end at once (blocked starts), soon or late.
        #[test]
        fn batch_equals_single_rays(queries in proptest::collection::vec((-0.5f64..4.5, -0.5f64..3.5, -4.0f64..4.0), 0..40),
                                    r in 0.0f64..8.0) {
            let m = room();
            let mut out = vec![f64::NAN; queries.len()];
            m.cast_rays(&queries, r, &mut out);
            for (&(x, y, a), d) in queries.iter().zip(&out) {
                prop_assert_eq!(d.to_bits(), m.cast_ray(x, y, a, r).to_bits());
            }
        }
    }
}
