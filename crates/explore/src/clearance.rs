//! Clearance costs: paths kept away from mapped walls where there is room.
//!
//! The inflation ([`crate::inflation`]) only forbids what the robot's disc would touch, so a
//! shortest path runs along every wall and through every door at exactly radius + margin from the
//! mapped obstacles. The map is off by the pose error (0.1 m and more in long runs), and the sonars
//! do not see obstacles between their cones, so a path at the margin is where the crawler hits
//! walls. As a costmap's inflation gradient does (ROS `costmap_2d`: a cost falling with the
//! distance beyond the inscribed radius), each traversable cell within `clearance_cells` beyond the
//! inflation radius costs more to cross, most at the inflation's edge and falling linearly to
//! nothing; a door still lets the path through (it pays the cost), a room or a corridor keeps it in
//! the middle.

use crate::dstar_lite::{BLOCKED, CellCost};
use crate::grid_window::GridWindow;
use crate::inflation::InflatedGrid;
use crate::nav_grid::{NavCell, NavGrid};

/// The largest extra weight a cell takes: with it a path would rather walk this many times as far
/// than brush a wall. Far below the planner's integer range (it sums path lengths in units of
/// 10^9 per cell in `u64`).
pub const MAX_EXTRA_WEIGHT: CellCost = 100;

/// The planner's cell weights ([`crate::DStarLite::with_costs`]) for `inflated`: [`BLOCKED`] where
/// it is not traversable; otherwise `1 + round(extra_weight * (1 - (d - r) / clearance_cells))`
/// for a cell whose centre lies `d` cells from the nearest occupied cell of `nav`
/// ([`obstacle_distance`]) with `r < d < r + clearance_cells` (`r` the inflation radius), and 1
/// farther away. Traversable cells within the inflation (the trail,
/// [`InflatedGrid::mark_traversable`]) take the full weight. `clearance_cells` that is not a
/// positive number, or `extra_weight == 0`, gives weight 1 to every traversable cell.
/// `extra_weight` is capped at [`MAX_EXTRA_WEIGHT`].
pub fn clearance_costs(
    nav: &NavGrid,
    inflated: &InflatedGrid,
    clearance_cells: f64,
    extra_weight: CellCost,
) -> Vec<CellCost> {
    let traversable = inflated.traversable();
    let mut costs: Vec<CellCost> = traversable.iter().map(|&t| if t { 1 } else { BLOCKED }).collect();
    let extra = f64::from(extra_weight.min(MAX_EXTRA_WEIGHT));
    if clearance_cells.is_nan() || clearance_cells <= 0.0 || extra == 0.0 {
        return costs;
    }
    let r = inflated.radius_cells();
    let distance = obstacle_distance(nav);
    for (cost, &d) in costs.iter_mut().zip(&distance) {
        if *cost == BLOCKED {
            continue;
        }
        let beyond = (f64::from(d) - r).max(0.0);
        let share = (1.0 - beyond / clearance_cells).max(0.0);
        *cost = 1 + (extra * share).round() as CellCost;
    }
    costs
}

/// The distance in cells from each cell's centre to the nearest occupied cell's centre (row-major
/// over `nav`'s window; infinite where no cell is occupied), by a two-pass chamfer transform with
/// steps 1 and sqrt 2: exact along rows, columns and diagonals and at most 8 % above the Euclidean
/// distance in between. Two sweeps over the window whatever the number of obstacles; stamping a
/// disc around every occupied cell (the first version) grew with their number, to 93 ms a search
/// on an 812 x 773 grid (the intel building's size) with 275,000 occupied cells.
pub fn obstacle_distance(nav: &NavGrid) -> Vec<f32> {
    let window: GridWindow = *nav.window();
    let (w, h) = (window.width, window.height);
    let mut d: Vec<f32> =
        nav.cells().iter().map(|c| if *c == NavCell::Occupied { 0.0 } else { f32::INFINITY }).collect();
    let diagonal = std::f32::consts::SQRT_2;
    // Forward: from the west, south-west, south and south-east neighbours (rows already swept).
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let mut best = d[i];
            if x > 0 {
                best = best.min(d[i - 1] + 1.0);
            }
            if y > 0 {
                best = best.min(d[i - w] + 1.0);
                if x > 0 {
                    best = best.min(d[i - w - 1] + diagonal);
                }
                if x + 1 < w {
                    best = best.min(d[i - w + 1] + diagonal);
                }
            }
            d[i] = best;
        }
    }
    // Backward: from the east, north-east, north and north-west neighbours.
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let i = y * w + x;
            let mut best = d[i];
            if x + 1 < w {
                best = best.min(d[i + 1] + 1.0);
            }
            if y + 1 < h {
                best = best.min(d[i + w] + 1.0);
                if x + 1 < w {
                    best = best.min(d[i + w + 1] + diagonal);
                }
                if x > 0 {
                    best = best.min(d[i + w - 1] + diagonal);
                }
            }
            d[i] = best;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::Cell;

    /// A 9-cell-wide strip with a wall along its south row (`iy = 0`; the first row is the top).
    fn strip() -> NavGrid {
        let rows = [".........", ".........", ".........", ".........", ".........", "#########"];
        NavGrid::from_rows(Cell::new(0, 0), 0.05, &rows)
    }

    fn cost_at(nav: &NavGrid, costs: &[CellCost], ix: i32, iy: i32) -> CellCost {
        costs[nav.window().index(Cell::new(ix, iy)).unwrap()]
    }

    #[test]
    fn weights_fall_linearly_beyond_the_inflation() {
        let nav = strip();
        let inflated = InflatedGrid::with_unknown(&nav, 1.0, false);
        let costs = clearance_costs(&nav, &inflated, 3.0, 30);
        let at = |iy: i32| cost_at(&nav, &costs, 4, iy);
        // d = 1: inflated (blocked); d = 2, 3, 4: 1 + 30 * (1 - (d - 1) / 3) = 21, 11, 1; d = 5: 1.
        assert_eq!([at(0), at(1), at(2), at(3), at(4), at(5)], [BLOCKED, BLOCKED, 21, 11, 1, 1]);
        // Off: every traversable cell weighs 1.
        let flat = clearance_costs(&nav, &inflated, 0.0, 30);
        assert_eq!(cost_at(&nav, &flat, 4, 2), 1);
        assert_eq!(cost_at(&nav, &flat, 4, 1), BLOCKED);
    }

    /// Random obstacles: the chamfer distance is never below the Euclidean distance to the nearest
    /// occupied cell, at most 8.3 % above it, and exact along the axes.
    #[test]
    fn chamfer_distance_bounds_the_euclidean_distance() {
        let mut state = 12345u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 33) as u32
        };
        let window = GridWindow::new(Cell::new(-5, 3), 23, 17);
        let occupied: Vec<bool> = (0..window.len()).map(|_| next() % 40 == 0).collect();
        let nav = NavGrid::from_fn(window, 0.05, |c| {
            if occupied[window.index(c).unwrap()] { NavCell::Occupied } else { NavCell::Free }
        });
        let d = obstacle_distance(&nav);
        for (i, &got) in d.iter().enumerate() {
            let c = window.cell_at(i);
            let exact = (0..window.len())
                .filter(|&j| occupied[j])
                .map(|j| {
                    let o = window.cell_at(j);
                    f64::from(o.ix - c.ix).hypot(f64::from(o.iy - c.iy))
                })
                .fold(f64::INFINITY, f64::min);
            let got = f64::from(got);
            assert!(got >= exact - 1e-4 && got <= exact * 1.083 + 1e-4, "{c:?}: {got} vs {exact}");
        }
        // A single obstacle: exact along its row and column.
        let one =
            NavGrid::from_fn(window, 0.05, |c| if c == Cell::new(0, 10) { NavCell::Occupied } else { NavCell::Free });
        let d = obstacle_distance(&one);
        assert_eq!(d[window.index(Cell::new(7, 10)).unwrap()], 7.0);
        assert_eq!(d[window.index(Cell::new(0, 3)).unwrap()], 7.0);
    }

    #[test]
    fn trail_cells_inside_the_inflation_take_the_full_weight() {
        let nav = strip();
        let mut inflated = InflatedGrid::with_unknown(&nav, 1.0, false);
        inflated.mark_traversable([Cell::new(4, 1)]);
        let costs = clearance_costs(&nav, &inflated, 3.0, 500);
        assert_eq!(cost_at(&nav, &costs, 4, 1), 1 + MAX_EXTRA_WEIGHT);
    }
}
