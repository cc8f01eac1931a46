//! Solid shapes of a world and their exact rasterization onto square cells.
//!
//! A cell is solid when the shape overlaps the cell's square by more than a touch: for a thick
//! segment (a capsule of radius `thickness_m / 2`) that is `distance(segment, square) < radius`,
//! for a circle `distance(centre, square) < radius`, for a filled box an overlap of positive area.
//! Because every point of a segment lies in some cell whose distance to it is zero, a wall is
//! always at least one cell thick and 4-connected (no diagonal leaks), whatever its thickness.

use slam_core::{Cell, CellGeometry};

/// Smallest capsule radius used for walls of zero thickness, in metres.
const MIN_RADIUS_M: f64 = 1e-6;
/// Overlaps thinner than this (metres) are rounding noise (e.g. `0.3 / 0.1` is not 3), not contact.
const EPS_M: f64 = 1e-9;

/// A solid shape in the world frame (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A wall: the segment from (x0, y0) to (x1, y1) thickened to `thickness_m` (round caps).
    Segment {
        /// Start x in metres.
        x0_m: f64,
        /// Start y in metres.
        y0_m: f64,
        /// End x in metres.
        x1_m: f64,
        /// End y in metres.
        y1_m: f64,
        /// Full wall thickness in metres.
        thickness_m: f64,
    },
    /// A filled axis-aligned box.
    Box {
        /// Lower-left x in metres.
        x_min_m: f64,
        /// Lower-left y in metres.
        y_min_m: f64,
        /// Upper-right x in metres.
        x_max_m: f64,
        /// Upper-right y in metres.
        y_max_m: f64,
    },
    /// A filled disk.
    Circle {
        /// Centre x in metres.
        x_m: f64,
        /// Centre y in metres.
        y_m: f64,
        /// Radius in metres.
        radius_m: f64,
    },
}

impl Shape {
    /// Axis-aligned bounds `(x_min, y_min, x_max, y_max)` in metres.
    pub fn bounds_m(&self) -> (f64, f64, f64, f64) {
        match *self {
            Shape::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
                let r = 0.5 * thickness_m;
                (x0_m.min(x1_m) - r, y0_m.min(y1_m) - r, x0_m.max(x1_m) + r, y0_m.max(y1_m) + r)
            }
            Shape::Box { x_min_m, y_min_m, x_max_m, y_max_m } => (x_min_m, y_min_m, x_max_m, y_max_m),
            Shape::Circle { x_m, y_m, radius_m } => (x_m - radius_m, y_m - radius_m, x_m + radius_m, y_m + radius_m),
        }
    }

    /// Whether the shape covers the square of `cell` (see the module doc for the rule).
    pub fn covers(&self, geometry: &CellGeometry, cell: Cell) -> bool {
        let res = geometry.resolution_m();
        let sq = Square {
            x0: cell.ix as f64 * res,
            y0: cell.iy as f64 * res,
            x1: (cell.ix + 1) as f64 * res,
            y1: (cell.iy + 1) as f64 * res,
        };
        match *self {
            Shape::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
                let r = (0.5 * thickness_m).max(MIN_RADIUS_M);
                sq.distance_to_segment(x0_m, y0_m, x1_m, y1_m) < r - EPS_M
            }
            Shape::Box { x_min_m, y_min_m, x_max_m, y_max_m } => {
                x_min_m + EPS_M < sq.x1 && sq.x0 < x_max_m - EPS_M && y_min_m + EPS_M < sq.y1 && sq.y0 < y_max_m - EPS_M
            }
            Shape::Circle { x_m, y_m, radius_m } => sq.distance_to_point(x_m, y_m) < radius_m - EPS_M,
        }
    }

    /// All cells the shape covers.
    pub fn cells(&self, geometry: &CellGeometry) -> Vec<Cell> {
        let (x0, y0, x1, y1) = self.bounds_m();
        let lo = geometry.cell_of(x0, y0);
        let hi = geometry.cell_of(x1, y1);
        let mut out = Vec::new();
        for iy in lo.iy - 1..=hi.iy + 1 {
            for ix in lo.ix - 1..=hi.ix + 1 {
                let c = Cell::new(ix, iy);
                if self.covers(geometry, c) {
                    out.push(c);
                }
            }
        }
        out
    }

    /// The same shape moved so that its centre is at (x, y).
    pub fn centred_at(&self, x_m: f64, y_m: f64) -> Shape {
        let (bx0, by0, bx1, by1) = self.bounds_m();
        let (dx, dy) = (x_m - 0.5 * (bx0 + bx1), y_m - 0.5 * (by0 + by1));
        match *self {
            Shape::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
                Shape::Segment { x0_m: x0_m + dx, y0_m: y0_m + dy, x1_m: x1_m + dx, y1_m: y1_m + dy, thickness_m }
            }
            Shape::Box { x_min_m, y_min_m, x_max_m, y_max_m } => Shape::Box {
                x_min_m: x_min_m + dx,
                y_min_m: y_min_m + dy,
                x_max_m: x_max_m + dx,
                y_max_m: y_max_m + dy,
            },
            Shape::Circle { radius_m, .. } => Shape::Circle { x_m, y_m, radius_m },
        }
    }
}

/// A closed axis-aligned square (a cell) in metres.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Square {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Square {
    /// Euclidean distance from a point to the square (0 inside).
    pub fn distance_to_point(&self, x: f64, y: f64) -> f64 {
        let dx = (self.x0 - x).max(0.0).max(x - self.x1);
        let dy = (self.y0 - y).max(0.0).max(y - self.y1);
        dx.hypot(dy)
    }

    /// Whether the segment meets the square (Liang-Barsky clipping).
    fn intersects_segment(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
        let (dx, dy) = (x1 - x0, y1 - y0);
        let mut t0 = 0.0f64;
        let mut t1 = 1.0f64;
        for (p, q) in [(-dx, x0 - self.x0), (dx, self.x1 - x0), (-dy, y0 - self.y0), (dy, self.y1 - y0)] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        t0 <= t1
    }

    /// Euclidean distance between the segment and the square (0 when they meet).
    pub fn distance_to_segment(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
        if self.intersects_segment(x0, y0, x1, y1) {
            return 0.0;
        }
        // Both convex and disjoint: the closest pair has an endpoint or a corner in it.
        let mut d = self.distance_to_point(x0, y0).min(self.distance_to_point(x1, y1));
        for (cx, cy) in [(self.x0, self.y0), (self.x1, self.y0), (self.x0, self.y1), (self.x1, self.y1)] {
            d = d.min(point_segment_distance(cx, cy, x0, y0, x1, y1));
        }
        d
    }
}

/// Distance from point (px, py) to the segment (x0, y0)-(x1, y1).
pub(crate) fn point_segment_distance(px: f64, py: f64, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
    let (dx, dy) = (x1 - x0, y1 - y0);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 { (((px - x0) * dx + (py - y0) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (px - (x0 + t * dx)).hypot(py - (y0 + t * dy))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Cell>) -> Vec<Cell> {
        v.sort();
        v
    }

    #[test]
    fn horizontal_wall_one_cell_thick() {
        let g = CellGeometry::new(0.1);
        // Centreline inside row 0, thickness below a cell: exactly row 0, columns 0..=2
        // (round caps reach 0.02 past the ends, into columns 0 and 2 only).
        let s = Shape::Segment { x0_m: 0.05, y0_m: 0.05, x1_m: 0.25, y1_m: 0.05, thickness_m: 0.02 };
        let cells = sorted(s.cells(&g));
        assert_eq!(cells, vec![Cell::new(0, 0), Cell::new(1, 0), Cell::new(2, 0)]);
    }

    #[test]
    fn wall_on_a_cell_boundary_marks_both_rows() {
        let g = CellGeometry::new(0.1);
        let s = Shape::Segment { x0_m: 0.05, y0_m: 0.0, x1_m: 0.15, y1_m: 0.0, thickness_m: 0.0 };
        let cells = sorted(s.cells(&g));
        assert_eq!(cells, vec![Cell::new(0, -1), Cell::new(0, 0), Cell::new(1, -1), Cell::new(1, 0)]);
    }

    #[test]
    fn diagonal_wall_is_four_connected() {
        let g = CellGeometry::new(0.05);
        let s = Shape::Segment { x0_m: 0.01, y0_m: 0.02, x1_m: 1.03, y1_m: 0.97, thickness_m: 0.0 };
        let cells: std::collections::HashSet<Cell> = s.cells(&g).into_iter().collect();
        // Walk the centreline finely: every sample's cell is covered, and consecutive samples'
        // cells share an edge or are linked through a covered cell that shares edges with both.
        let n = 10_000;
        let mut prev = g.cell_of(0.01, 0.02);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let c = g.cell_of(0.01 + t * 1.02, 0.02 + t * 0.95);
            assert!(cells.contains(&c));
            if c != prev && (c.ix - prev.ix).abs() + (c.iy - prev.iy).abs() == 2 {
                let a = Cell::new(c.ix, prev.iy);
                let b = Cell::new(prev.ix, c.iy);
                assert!(cells.contains(&a) || cells.contains(&b), "leak at {c:?}");
            }
            prev = c;
        }
    }

    #[test]
    fn box_and_circle_cell_by_cell() {
        let g = CellGeometry::new(1.0);
        let b = Shape::Box { x_min_m: -1.0, y_min_m: 0.0, x_max_m: 1.0, y_max_m: 0.5 };
        assert_eq!(sorted(b.cells(&g)), vec![Cell::new(-1, 0), Cell::new(0, 0)]);
        let c = Shape::Circle { x_m: 0.5, y_m: 0.5, radius_m: 0.6 };
        // The centre cell plus its 4 edge neighbours (distance 0.5 < 0.6), not the corners
        // (distance 0.707).
        assert_eq!(
            sorted(c.cells(&g)),
            vec![Cell::new(-1, 0), Cell::new(0, -1), Cell::new(0, 0), Cell::new(0, 1), Cell::new(1, 0)]
        );
    }
}
