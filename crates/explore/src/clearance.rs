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
use crate::grid_window::disc_offsets;
use crate::inflation::InflatedGrid;
use crate::nav_grid::{NavCell, NavGrid};

/// The largest extra weight a cell takes: with it a path would rather walk this many times as far
/// than brush a wall. Far below the planner's integer range (it sums path lengths in units of
/// 10^9 per cell in `u64`).
pub const MAX_EXTRA_WEIGHT: CellCost = 100;

/// The planner's cell weights ([`crate::DStarLite::with_costs`]) for `inflated`: [`BLOCKED`] where
/// it is not traversable; otherwise `1 + round(extra_weight * (1 - (d - r) / clearance_cells))`
/// for a cell whose centre lies `d` cells (Euclidean, centre to centre) from the nearest occupied
/// cell of `nav` with `r < d < r + clearance_cells` (`r` the inflation radius), and 1 farther away.
/// Traversable cells within the inflation (the trail, [`InflatedGrid::mark_traversable`]) take the
/// full weight. `clearance_cells <= 0` or `extra_weight == 0` gives weight 1 to every traversable
/// cell. `extra_weight` is capped at [`MAX_EXTRA_WEIGHT`].
pub fn clearance_costs(
    nav: &NavGrid,
    inflated: &InflatedGrid,
    clearance_cells: f64,
    extra_weight: CellCost,
) -> Vec<CellCost> {
    let window = *nav.window();
    let traversable = inflated.traversable();
    let mut costs: Vec<CellCost> = traversable.iter().map(|&t| if t { 1 } else { BLOCKED }).collect();
    let extra = f64::from(extra_weight.min(MAX_EXTRA_WEIGHT));
    if clearance_cells.is_nan() || clearance_cells <= 0.0 || extra == 0.0 {
        return costs;
    }
    let r = inflated.radius_cells();
    let reach = r + clearance_cells;
    // Squared distance to the nearest occupied cell, for cells within `reach` of one.
    let mut nearest_sq = vec![u32::MAX; window.len()];
    let offsets: Vec<(i32, i32, u32)> =
        disc_offsets(reach).into_iter().map(|(dx, dy)| (dx, dy, (dx * dx + dy * dy) as u32)).collect();
    for (i, _) in nav.cells().iter().enumerate().filter(|(_, c)| **c == NavCell::Occupied) {
        for &(dx, dy, d_sq) in &offsets {
            if let Some(j) = window.step(i, dx, dy)
                && d_sq < nearest_sq[j]
            {
                nearest_sq[j] = d_sq;
            }
        }
    }
    for (cost, &d_sq) in costs.iter_mut().zip(&nearest_sq) {
        if *cost == BLOCKED || d_sq == u32::MAX {
            continue;
        }
        let beyond = (f64::from(d_sq).sqrt() - r).max(0.0);
        let share = (1.0 - beyond / clearance_cells).max(0.0);
        *cost = 1 + (extra * share).round() as CellCost;
    }
    costs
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

    #[test]
    fn trail_cells_inside_the_inflation_take_the_full_weight() {
        let nav = strip();
        let mut inflated = InflatedGrid::with_unknown(&nav, 1.0, false);
        inflated.mark_traversable([Cell::new(4, 1)]);
        let costs = clearance_costs(&nav, &inflated, 3.0, 500);
        assert_eq!(cost_at(&nav, &costs, 4, 1), 1 + MAX_EXTRA_WEIGHT);
    }
}
