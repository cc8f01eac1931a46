//! Exact ray casting that jumps over empty blocks of cells.
//!
//! The bitmap is padded with a one-cell border of obstacles (as in
//! [`dense_raycast`](crate::dense_raycast)) and divided into square blocks of 32 x 32 and 8 x 8 cells;
//! each block keeps a count of its blocking cells. While a ray is in a block without any, it jumps to
//! the cell where it leaves the block instead of visiting every cell on the way.
//!
//! The jump is exact, not approximate: the per-cell traversal accumulates the ray parameter of the
//! next x and y boundary by repeated addition, and closed forms (`t0 + k * dt`) would round
//! differently, which can change which cell is entered near a corner. So the jump performs the same
//! additions, only without the memory load, the range test and the hard-to-predict x-or-y branch of
//! every cell: it accumulates each axis's boundaries up to the block's edge as two independent
//! chains, decides the exit axis by one comparison, and counts the other axis's boundaries crossed
//! before it. Two non-decreasing sequences merged by "take x when `t_x < t_y`, else y" put `X[i]`
//! before `Y[j]` exactly when `X[i] < Y[j]`, so the exit cell and both next-boundary values are the
//! ones the per-cell walk would reach, bit for bit; the distances equal
//! [`cast_ray`](crate::raycast::cast_ray)'s (tested).
//!
//! Unlike a distance transform (range_libc's ray marching), the block counts stay valid when the map
//! changes: [`BlockSkipOccupancy::set_blocked`] updates one cell and its block's count in O(1).

use crate::cell::{Cell, CellGeometry};
use crate::raycast::axis_start;
use crate::repeated_sum::AdditionChain;

/// Log2 of the block sides in cells, coarse and fine.
const BLOCK_SHIFTS: [i32; 1] = [3];

/// An occupancy bitmap padded with a border of obstacles, with a count of blocking cells per block.
pub struct BlockSkipOccupancy {
    geometry: CellGeometry,
    width: i32,
    height: i32,
    /// Row stride of `padded`: `width + 2`.
    stride: i32,
    /// `(width + 2) x (height + 2)` bytes, row-major, 1 = blocks rays.
    padded: Vec<u8>,
    /// Blocking-cell counts of the coarse blocks, then of the fine ones.
    levels: [BlockLevel; BLOCK_SHIFTS.len()],
}

/// Square blocks of `2^shift` padded cells and the number of blocking cells in each (border cells
/// included, so a block that reaches past the bitmap's edge is never empty and a jump never leaves
/// the array).
struct BlockLevel {
    shift: i32,
    blocks_per_row: i32,
    counts: Vec<u16>,
}

impl BlockLevel {
    fn new(shift: i32, padded_width: i32, padded_height: i32) -> Self {
        let mask = (1 << shift) - 1;
        let blocks_per_row = (padded_width + mask) >> shift;
        Self { shift, blocks_per_row, counts: vec![0; (blocks_per_row * ((padded_height + mask) >> shift)) as usize] }
    }

    /// Index in `counts` of the block holding padded cell (px, py).
    #[inline]
    fn block_of(&self, px: i32, py: i32) -> usize {
        ((py >> self.shift) * self.blocks_per_row + (px >> self.shift)) as usize
    }
}

impl BlockSkipOccupancy {
    /// A `width x height` bitmap of cells of `resolution_m`; cell (0, 0) is at the origin and
    /// `blocked(cell)` tells which cells stop rays. Outside it everything blocks.
    pub fn new(resolution_m: f64, width: i32, height: i32, blocked: impl Fn(Cell) -> bool) -> Self {
        let (w, h) = (width.max(0), height.max(0));
        let stride = w + 2;
        let mut map = Self {
            geometry: CellGeometry::new(resolution_m),
            width: w,
            height: h,
            stride,
            padded: vec![1u8; (stride * (h + 2)) as usize],
            levels: BLOCK_SHIFTS.map(|shift| BlockLevel::new(shift, stride, h + 2)),
        };
        for py in 0..h + 2 {
            for px in 0..stride {
                let inside = px >= 1 && py >= 1 && px <= w && py <= h;
                let b = u8::from(!inside || blocked(Cell::new(px - 1, py - 1)));
                map.padded[(py * stride + px) as usize] = b;
                for level in &mut map.levels {
                    let block = level.block_of(px, py);
                    level.counts[block] += u16::from(b);
                }
            }
        }
        map
    }

    /// Width and height in cells.
    pub fn size(&self) -> (i32, i32) {
        (self.width, self.height)
    }

    /// Whether a cell blocks rays (cells outside the bitmap do).
    pub fn is_blocked(&self, cell: Cell) -> bool {
        if !self.contains(cell) {
            return true;
        }
        self.padded[self.index(cell.ix + 1, cell.iy + 1)] != 0
    }

    /// Marks a cell inside the bitmap as blocking rays or not, in O(1) (its block's count follows);
    /// cells outside the bitmap always block and are ignored.
    pub fn set_blocked(&mut self, cell: Cell, blocked: bool) {
        if !self.contains(cell) {
            return;
        }
        let (px, py) = (cell.ix + 1, cell.iy + 1);
        let i = self.index(px, py);
        let (old, new) = (self.padded[i], u8::from(blocked));
        self.padded[i] = new;
        for level in &mut self.levels {
            let b = level.block_of(px, py);
            level.counts[b] = level.counts[b] + u16::from(new) - u16::from(old);
        }
    }

    fn contains(&self, cell: Cell) -> bool {
        cell.ix >= 0 && cell.iy >= 0 && cell.ix < self.width && cell.iy < self.height
    }

    /// Linear index of padded cell (px, py).
    fn index(&self, px: i32, py: i32) -> usize {
        (py * self.stride + px) as usize
    }

    /// The distance in metres from (x, y) along `angle_rad` to where the ray enters the first
    /// blocking cell, or `max_range_m`; 0 when starting in (or outside the bitmap, at) a blocking
    /// cell. Bit-identical to [`cast_ray`](crate::raycast::cast_ray) on the same cells.
    #[inline]
    pub fn cast_ray(&self, x_m: f64, y_m: f64, angle_rad: f64, max_range_m: f64) -> f64 {
        let cell = self.geometry.cell_of(x_m, y_m);
        if self.is_blocked(cell) {
            return 0.0;
        }
        let res = self.geometry.resolution_m();
        let (dir_y, dir_x) = angle_rad.sin_cos();
        let (step_x, t_max_x, t_delta_x) = axis_start(x_m, cell.ix, dir_x, res);
        let (step_y, t_max_y, t_delta_y) = axis_start(y_m, cell.iy, dir_y, res);
        // The next x and y boundary, accumulated exactly as the per-cell walk does.
        let mut tx = AdditionChain::new(t_max_x, t_delta_x);
        let mut ty = AdditionChain::new(t_max_y, t_delta_y);
        let (mut px, mut py) = (cell.ix + 1, cell.iy + 1);
        let mut i = self.index(px, py) as isize;
        let (di_x, di_y) = (step_x as isize, (step_y * self.stride) as isize);
        // After a look-ahead crossed a binade, the walk goes cell by cell until both chains are
        // at these values.
        let (mut retry_x, mut retry_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        loop {
            let t;
            let mut jump = None;
            if tx.value >= retry_x && ty.value >= retry_y {
                // The largest empty block the cell is in, coarse level first.
                for level in &self.levels {
                    if level.counts[level.block_of(px, py)] != 0 {
                        continue;
                    }
                    // x (y) steps until the cell leaves the block along x (y): 1 ..= block side.
                    let (side, mask) = (1 << level.shift, (1 << level.shift) - 1);
                    let ax = if step_x > 0 { side - (px & mask) } else { (px & mask) + 1 };
                    let ay = if step_y > 0 { side - (py & mask) } else { (py & mask) + 1 };
                    // The boundaries at the block's edge.
                    match (tx.ahead(ax as u32 - 1), ty.ahead(ay as u32 - 1)) {
                        (Some(x_exit), Some(y_exit)) => {
                            jump = Some((ax, ay, x_exit, y_exit));
                            break;
                        }
                        (x_exit, y_exit) => {
                            // Crossing a binade: a smaller block may still fit; else walk past it.
                            if x_exit.is_none() {
                                retry_x = tx.retry_at();
                            }
                            if y_exit.is_none() {
                                retry_y = ty.retry_at();
                            }
                        }
                    }
                }
            }
            if let Some((ax, ay, x_exit, y_exit)) = jump {
                if x_exit < y_exit {
                    // Leaves through an x boundary; before it, the walk took every y boundary
                    // `<= x_exit` (ties go to y): fewer than ay of them, as y_exit > x_exit.
                    let (ny, y_next) = ty.count_before(ay as u32 - 1, x_exit, true);
                    t = x_exit;
                    tx.value = x_exit + tx.step();
                    ty.value = y_next;
                    px += step_x * ax;
                    py += step_y * ny as i32;
                    i += di_x * ax as isize + di_y * ny as isize;
                } else {
                    // Leaves through a y boundary; before it, every x boundary `< y_exit`.
                    let (nx, x_next) = tx.count_before(ax as u32 - 1, y_exit, false);
                    t = y_exit;
                    ty.value = y_exit + ty.step();
                    tx.value = x_next;
                    px += step_x * nx as i32;
                    py += step_y * ay;
                    i += di_x * nx as isize + di_y * ay as isize;
                }
            } else if tx.value < ty.value {
                i += di_x;
                px += step_x;
                t = tx.value;
                tx.add();
            } else {
                i += di_y;
                py += step_y;
                t = ty.value;
                ty.add();
            }
            // Every cell skipped had a t no larger than this one, so the range test here is the
            // per-cell walk's first failing one, if any.
            if t >= max_range_m {
                return max_range_m;
            }
            // The border of obstacles stops every ray before the index can leave the array.
            if self.padded[i as usize] != 0 {
                return t.max(0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raycast::{OccupancyLookup, cast_ray};
    use proptest::prelude::*;

    struct Same<'a>(&'a BlockSkipOccupancy);
    impl OccupancyLookup for Same<'_> {
        fn cell_geometry(&self) -> &CellGeometry {
            &self.0.geometry
        }
        fn blocks_ray(&self, c: Cell) -> bool {
            self.0.is_blocked(c)
        }
    }

    /// 61 x 47 cells of 0.1 m (sizes not multiples of the block, so edge blocks are partial) with
    /// posts at pseudo-random cells (seeded): some blocks empty, some not.
    fn scattered(seed: u64, per_mille: u64) -> BlockSkipOccupancy {
        BlockSkipOccupancy::new(0.1, 61, 47, |c| {
            let h = (c.ix as u64 * 73_856_093 ^ c.iy as u64 * 19_349_663 ^ seed).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            (h >> 40) % 1000 < per_mille
        })
    }

    #[test]
    fn by_hand() {
        // 40 x 30 cells, a post at x in [1.9, 2.2); the bitmap's edge is open, so rays stop at the padding.
        let m = BlockSkipOccupancy::new(0.1, 40, 30, |c| (c.ix - 20).abs() <= 1 && (c.iy - 15).abs() <= 1);
        assert!((m.cast_ray(1.05, 1.55, 0.0, 10.0) - 0.85).abs() < 1e-9);
        assert!((m.cast_ray(1.05, 1.55, std::f64::consts::PI, 10.0) - 1.05).abs() < 1e-9);
        // Leaves the bitmap at x = 4.0 going east along a row without posts.
        assert!((m.cast_ray(0.05, 0.55, 0.0, 10.0) - 3.95).abs() < 1e-9);
        assert_eq!(m.cast_ray(1.05, 1.55, 0.0, 0.5), 0.5);
        assert_eq!(m.cast_ray(2.05, 1.55, 0.0, 10.0), 0.0);
        assert_eq!(m.cast_ray(-1.0, 1.55, 0.0, 10.0), 0.0);
    }

    #[test]
    fn set_blocked_keeps_block_counts() {
        let mut m = scattered(3, 20);
        let cells: Vec<Cell> = (0..200).map(|k| Cell::new((k * 37) % 61, (k * 11) % 47)).collect();
        for (k, &c) in cells.iter().enumerate() {
            m.set_blocked(c, k % 3 != 0);
        }
        m.set_blocked(Cell::new(-1, 5), false); // outside: ignored
        let fresh = BlockSkipOccupancy::new(0.1, 61, 47, |c| m.is_blocked(c));
        for (a, b) in m.levels.iter().zip(&fresh.levels) {
            assert_eq!(a.counts, b.counts);
        }
        assert_eq!(m.padded, fresh.padded);
        assert!(m.is_blocked(Cell::new(-1, 5)));
    }

    proptest! {
        /// The jumping traversal gives exactly the generic one's distances: sparse and denser
        /// posts, starts anywhere (inside blocked cells, outside the bitmap, on block edges),
        /// ranges that end inside or beyond the bitmap.
        #[test]
        fn equals_the_generic_traversal(
            seed in 0u64..1000, per_mille in prop_oneof![Just(0u64), 1u64..10, 10u64..200],
            x in -0.5f64..6.6, y in -0.5f64..5.2, a in -4.0f64..4.0, r in 0.0f64..12.0,
        ) {
            let m = scattered(seed, per_mille);
            prop_assert_eq!(m.cast_ray(x, y, a, r).to_bits(), cast_ray(&Same(&m), x, y, a, r).to_bits());
        }

        /// Rays along and near the axes and diagonals, from block corners and edges, where the
        /// jump's tie rule (y on equal boundaries) decides the exit cell.
        #[test]
        fn equals_the_generic_traversal_on_edges_and_diagonals(
            seed in 0u64..1000, bx in 0i32..8, by in 0i32..6, ox in prop_oneof![Just(0.0f64), 0.0f64..0.8],
            oy in prop_oneof![Just(0.0f64), 0.0f64..0.8], k in 0i32..8, jitter in prop_oneof![Just(0.0f64), -1e-9f64..1e-9],
            r in 0.0f64..12.0,
        ) {
            let m = scattered(seed, 4);
            // Padded cell p is bitmap cell p - 1, so block edges lie at bitmap x = 8k - 1 cells.
            let (x, y) = ((bx * 8 - 1) as f64 * 0.1 + ox, (by * 8 - 1) as f64 * 0.1 + oy);
            let a = k as f64 * std::f64::consts::FRAC_PI_4 + jitter;
            prop_assert_eq!(m.cast_ray(x, y, a, r).to_bits(), cast_ray(&Same(&m), x, y, a, r).to_bits());
        }
    }
}
