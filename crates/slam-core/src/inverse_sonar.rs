//! The cone-shaped inverse sonar model: how one reading changes the log-odds of the cells in the
//! sensor's cone (the shape of Probabilistic Robotics Table 9.2, spread over the cone).
//!
//! Against the seed's disappearing walls (report 7.2: wide free cones absorb obstacles in long
//! runs):
//! - occupied evidence is stronger than free evidence (+0.9 against -0.4 per reading);
//! - the grid clamps log-odds to [-2, 3.5] (see [`GridConfig`](crate::GridConfig)), so a wall never
//!   sinks so deep that a wrong free cone erases it for good, and one that was erased comes back
//!   after two hits;
//! - free updates can be limited to the cone's axis (`free_cone_fraction`), for sonars that miss
//!   walls seen at a glancing angle (specular reflection). The default clears the whole cone: the
//!   simulated sonar returns the nearest echo inside its cone, so everything short of it is free.
//!
//! Measured on the loop world, 2560 steps (four laps), 100 particles: symmetric, unclamped evidence
//! like the seed's (+0.4/-0.4) ends with a map F1 of 0.34 and recall 0.30 on seed 1 (walls erased,
//! ATE 0.90 m), these defaults with F1 0.54, recall 0.58 (ATE 0.18 m); medians over seeds 1-3:
//! F1 0.34 against 0.67. `scripts/wall_erasure_figure.py` draws both maps into
//! `docs/figures/wall-erasure.png`.

use crate::angle::angle_diff_rad;
use crate::cell::Cell;
use crate::occupancy_grid::OccupancyGrid;
use crate::pose::Pose2;
use crate::sensors::{SonarMount, SonarReading};
use crate::tile::{TILE_CELLS, TILE_SHIFT, TILE_SIDE, TilePool};
use serde::{Deserialize, Serialize};

/// Parameters of the inverse sonar model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InverseSonarConfig {
    /// Log-odds added to cells on the arc at the measured range (default 0.9, p = 0.71).
    pub occupied_log_odds: f64,
    /// Log-odds added to cells short of the measured range (default -0.4, p = 0.40).
    pub free_log_odds: f64,
    /// Depth of the occupied band in metres, centred on the measured range (default 0.08).
    pub obstacle_depth_m: f64,
    /// Share of the half opening, around the axis, that receives free updates (0..=1, default 1).
    pub free_cone_fraction: f64,
    /// How far a no-echo reading clears along the axis, in metres (default 1.0; 0 disables).
    pub no_echo_clear_m: f64,
}

impl Default for InverseSonarConfig {
    fn default() -> Self {
        Self {
            occupied_log_odds: 0.9,
            free_log_odds: -0.4,
            obstacle_depth_m: 0.08,
            free_cone_fraction: 1.0,
            no_echo_clear_m: 1.0,
        }
    }
}

/// The inverse sonar model with its increments ready in `f32`.
#[derive(Debug, Clone)]
pub struct InverseSonarModel {
    occupied: f32,
    free: f32,
    half_depth_m: f64,
    free_cone_fraction: f64,
    no_echo_clear_m: f64,
}

impl InverseSonarModel {
    /// Builds the model from its configuration.
    pub fn new(config: &InverseSonarConfig) -> Self {
        Self {
            occupied: config.occupied_log_odds as f32,
            free: config.free_log_odds as f32,
            half_depth_m: 0.5 * config.obstacle_depth_m,
            free_cone_fraction: config.free_cone_fraction.clamp(0.0, 1.0),
            no_echo_clear_m: config.no_echo_clear_m,
        }
    }

    /// Integrates one reading taken by a sensor at `world_from_sensor` into `grid`.
    ///
    /// Every cell whose centre lies inside the cone is considered once: on the arc
    /// `|r - z| <= depth/2` it gains `occupied_log_odds`; short of it (`r < z - depth/2`) and within
    /// the free part of the cone it gains `free_log_odds`; beyond the arc nothing changes. A no-echo
    /// reading only clears, up to `no_echo_clear_m`.
    pub fn integrate(
        &self,
        grid: &mut OccupancyGrid,
        world_from_sensor: &Pose2,
        mount: &SonarMount,
        reading: SonarReading,
        pool: &TilePool,
    ) {
        let echo_m = reading.range_m().filter(|&z| z < mount.max_range_m);
        let reach_m = match echo_m {
            Some(z) => z + self.half_depth_m,
            None => self.no_echo_clear_m.min(mount.max_range_m),
        };
        if reach_m <= 0.0 {
            return;
        }
        let half = mount.half_opening_rad();
        let tan_half = half.tan();
        let tan_free = (half * self.free_cone_fraction).tan();
        let (s, c) = world_from_sensor.yaw_rad.sin_cos();
        let (ox, oy) = (world_from_sensor.x_m, world_from_sensor.y_m);

        // Bounding box of the cone: apex, both arc ends, and the arc's extremes along the world
        // axes that fall inside the cone (without them an arc crossing an axis direction was cut).
        let mut lo = (ox, oy);
        let mut hi = (ox, oy);
        let mut extend = |sa: f64, ca: f64| {
            let (x, y) = (ox + reach_m * ca, oy + reach_m * sa);
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        };
        for a in [-half, half] {
            let (sa, ca) = (world_from_sensor.yaw_rad + a).sin_cos();
            extend(sa, ca);
        }
        for (sa, ca) in [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)] {
            if angle_diff_rad(f64::atan2(sa, ca), world_from_sensor.yaw_rad).abs() <= half {
                extend(sa, ca);
            }
        }
        let geometry = *grid.geometry();
        let min = geometry.cell_of(lo.0, lo.1);
        let max = geometry.cell_of(hi.0, hi.1);
        grid.reserve_cells(min, max);

        let arc_start_m = echo_m.map_or(f64::INFINITY, |z| z - self.half_depth_m);
        let test = ConeCellTest {
            ox,
            sin: s,
            cos: c,
            tan_half,
            tan_free,
            resolution_m: geometry.resolution_m(),
            reach_sq: reach_m * reach_m,
            arc_start_sq: if arc_start_m <= 0.0 { -1.0 } else { arc_start_m * arc_start_m },
            occupied: self.occupied,
            free: self.free,
        };
        let span = ConeRowSpan::new(world_from_sensor.yaw_rad, half, reach_m, geometry.resolution_m());
        // Tile by tile, and within a tile only over the cells of each row the cone can reach: the
        // per-cell test below is the model's definition; the spans only skip cells it would reject,
        // and the tiles batch the lookup and copy-on-write (once per tile, not per cell).
        let mut deltas = [0.0f32; TILE_CELLS];
        let side = TILE_SIDE as usize;
        for tile_y in (min.iy >> TILE_SHIFT)..=(max.iy >> TILE_SHIFT) {
            let row0 = tile_y << TILE_SHIFT;
            let mut spans = [None; TILE_SIDE as usize];
            let (mut cols_lo, mut cols_hi) = (i32::MAX, i32::MIN);
            for iy in min.iy.max(row0)..=max.iy.min(row0 + TILE_SIDE - 1) {
                let dy = geometry.center_of(Cell::new(0, iy)).1 - oy;
                let cells = span.cells(ox, dy, min.ix, max.ix);
                if let Some((lo, hi)) = cells {
                    (cols_lo, cols_hi) = (cols_lo.min(lo), cols_hi.max(hi));
                    spans[(iy - row0) as usize] = Some((dy, lo, hi));
                }
            }
            if cols_lo > cols_hi {
                continue;
            }
            for tile_x in (cols_lo >> TILE_SHIFT)..=(cols_hi >> TILE_SHIFT) {
                let col0 = tile_x << TILE_SHIFT;
                // The rows of this tile the cone touches: only those are written back.
                let (mut first_row, mut last_row) = (side, 0);
                for (ly, row_span) in spans.iter().enumerate() {
                    let Some((dy, lo, hi)) = *row_span else {
                        continue;
                    };
                    let (lo, hi) = (lo.max(col0), hi.min(col0 + TILE_SIDE - 1));
                    if lo <= hi {
                        let row = ly * side + (lo - col0) as usize;
                        if test.row(lo, dy, &mut deltas[row..row + (hi - lo + 1) as usize]) {
                            (first_row, last_row) = (first_row.min(ly), ly);
                        }
                    }
                }
                if first_row <= last_row {
                    let rows = &mut deltas[first_row * side..(last_row + 1) * side];
                    grid.add_log_odds_tile_rows(tile_x, tile_y, first_row, rows, pool);
                    rows.fill(0.0);
                }
            }
        }
    }
}

/// The model's per-cell test: a cell whose centre lies inside the cone (`along > 0`,
/// `across <= along * tan(half)`, `r <= reach`) gains `occupied` on the arc (`|r - z| <= depth/2`)
/// and `free` short of it when near the axis (`across <= along * tan(free part)`). Distances are
/// compared squared (`r^2` against squared thresholds): the same test in exact arithmetic, and
/// without a square root per cell (a per-cell `hypot` was 10 % of a filter step).
struct ConeCellTest {
    ox: f64,
    sin: f64,
    cos: f64,
    tan_half: f64,
    tan_free: f64,
    resolution_m: f64,
    /// `reach^2`.
    reach_sq: f64,
    /// `(z - depth/2)^2` where the arc starts; infinite without an echo (no arc), negative when the
    /// arc reaches back to the sensor.
    arc_start_sq: f64,
    occupied: f32,
    free: f32,
}

impl ConeCellTest {
    /// Writes the increments of the cells `ix_lo ..` of the row whose centres lie `dy` above the
    /// apex into `out` (one per cell, 0 for untouched cells); true when any is non-zero. The loop
    /// has no branches, so that it vectorizes.
    #[inline]
    fn row(&self, ix_lo: i32, dy: f64, out: &mut [f32]) -> bool {
        let mut any = false;
        for (k, out) in out.iter_mut().enumerate() {
            let dx = ((ix_lo + k as i32) as f64 + 0.5) * self.resolution_m - self.ox;
            let along = self.cos * dx + self.sin * dy;
            let across = (-self.sin * dx + self.cos * dy).abs();
            let r_sq = dx * dx + dy * dy;
            let inside = (along > 0.0) & (across <= along * self.tan_half) & (r_sq <= self.reach_sq);
            let delta = if r_sq >= self.arc_start_sq {
                self.occupied
            } else if across <= along * self.tan_free {
                self.free
            } else {
                0.0
            };
            *out = if inside { delta } else { 0.0 };
            any |= *out != 0.0;
        }
        any
    }
}

/// The cells of one grid row whose centres may lie inside a cone (apex at the sensor, half opening
/// `half`, radius `reach`): the row's chord through the disc, narrowed by the cone's two edges. It
/// is conservative (one cell wider on each side than the exact chord), never exact: cells in the
/// span still go through the per-cell test.
struct ConeRowSpan {
    /// The cone's two edges as half-planes `a * dx >= b * dy`, one `(a, b)` per edge.
    edges: [(f64, f64); 2],
    /// False for cones of 180 degrees or more, where only the disc bounds the row.
    use_edges: bool,
    reach_sq: f64,
    inv_resolution: f64,
}

impl ConeRowSpan {
    fn new(yaw_rad: f64, half_rad: f64, reach_m: f64, resolution_m: f64) -> Self {
        // A point d lies between the edges when it is right of the left edge e1 (cross(e1, d) <= 0,
        // i.e. e1y * dx >= e1x * dy) and left of the right edge e2 (cross(e2, d) >= 0, i.e.
        // -e2y * dx >= -e2x * dy). Stored as (a, b) for a * dx >= b * dy.
        let (s1, c1) = (yaw_rad + half_rad).sin_cos();
        let (s2, c2) = (yaw_rad - half_rad).sin_cos();
        Self {
            edges: [(s1, c1), (-s2, -c2)],
            // Two half-planes describe the cone only when it is narrower than a half plane.
            use_edges: half_rad < 0.49 * std::f64::consts::PI,
            reach_sq: reach_m * reach_m,
            inv_resolution: 1.0 / resolution_m,
        }
    }

    /// The inclusive column range, within `[ix_min, ix_max]`, of the row whose centres are `dy`
    /// above the apex at x = `ox`; `None` when the row misses the cone.
    fn cells(&self, ox: f64, dy: f64, ix_min: i32, ix_max: i32) -> Option<(i32, i32)> {
        // A margin of one cell in metres, squared, keeps rows the disc only grazes.
        let margin = 1.0 / self.inv_resolution;
        let half_chord_sq = self.reach_sq - dy * dy + 2.0 * margin * self.reach_sq.sqrt();
        if half_chord_sq < 0.0 {
            return None;
        }
        let half_chord = half_chord_sq.sqrt();
        let (mut lo, mut hi) = (-half_chord, half_chord);
        if self.use_edges {
            for &(a, b) in &self.edges {
                // a * dx >= b * dy: a lower bound on dx when a > 0, an upper bound when a < 0; an
                // edge nearly parallel to the row gives no usable bound (the disc's chord does).
                if a > 1e-9 {
                    lo = lo.max(b * dy / a);
                } else if a < -1e-9 {
                    hi = hi.min(b * dy / a);
                }
            }
        }
        if lo > hi + 2.0 * margin {
            return None;
        }
        // Centre (ix + 0.5) * res - ox within [lo, hi], widened by a cell on each side.
        let ix_lo = ((ox + lo) * self.inv_resolution - 1.5).floor().max(ix_min as f64);
        let ix_hi = ((ox + hi) * self.inv_resolution + 0.5).ceil().min(ix_max as f64);
        (ix_lo <= ix_hi).then_some((ix_lo as i32, ix_hi as i32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::CellGeometry;
    use crate::occupancy_grid::GridConfig;

    fn setup() -> (OccupancyGrid, InverseSonarModel, SonarMount, TilePool) {
        let grid = OccupancyGrid::new(&GridConfig { resolution_m: 0.1, ..GridConfig::default() });
        let model = InverseSonarModel::new(&InverseSonarConfig {
            occupied_log_odds: 1.0,
            free_log_odds: -0.5,
            obstacle_depth_m: 0.1,
            free_cone_fraction: 0.5,
            no_echo_clear_m: 0.6,
        });
        let mount = SonarMount { opening_rad: 30f64.to_radians(), max_range_m: 4.0, ..SonarMount::default() };
        (grid, model, mount, TilePool::new(16))
    }

    /// Sensor at (0, 0.05) facing +x, echo at 0.55 m, 0.1 m cells. Cell centres on the axis row
    /// (iy = 0) are at x = 0.05, 0.15, ...: cells 0..=4 (r <= 0.45 < 0.5) are free, cell 5
    /// (r = 0.55) is on the arc, cell 6 (r = 0.65 > 0.6) is beyond and untouched.
    #[test]
    fn axis_cells_free_then_occupied_then_untouched() {
        let (mut g, model, mount, pool) = setup();
        let pose = Pose2::new(0.0, 0.05, 0.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.55 }, &pool);
        for ix in 0..=4 {
            assert_eq!(g.log_odds(Cell::new(ix, 0)), -0.5, "cell {ix}");
        }
        assert_eq!(g.log_odds(Cell::new(5, 0)), 1.0);
        assert_eq!(g.log_odds(Cell::new(6, 0)), 0.0);
        // Behind the sensor: untouched.
        assert_eq!(g.log_odds(Cell::new(-1, 0)), 0.0);
    }

    /// Off-axis cells: row iy = 1 (centre y = 0.15, 0.1 m off the axis). The cone's half opening is
    /// 15 deg (tan = 0.268), the free part 7.5 deg (tan = 0.132).
    /// Cell (5, 1): along 0.55, across 0.1 -> inside the cone (0.1 <= 0.147), r = 0.559 within the
    /// arc band -> occupied. Cell (3, 1): along 0.35, across 0.1 -> inside the cone (<= 0.094? no:
    /// 0.1 > 0.0938) -> outside, untouched. Cell (4, 1): along 0.45, across 0.1 <= 0.12 inside the
    /// cone, but not near the axis (0.1 > 0.059) -> no free update.
    #[test]
    fn off_axis_cells_follow_the_cone_and_free_fraction() {
        let (mut g, model, mount, pool) = setup();
        let pose = Pose2::new(0.0, 0.05, 0.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.55 }, &pool);
        assert_eq!(g.log_odds(Cell::new(5, 1)), 1.0);
        assert_eq!(g.log_odds(Cell::new(5, -1)), 1.0);
        assert_eq!(g.log_odds(Cell::new(3, 1)), 0.0);
        assert_eq!(g.log_odds(Cell::new(4, 1)), 0.0);
    }

    #[test]
    fn no_echo_only_clears_up_to_its_distance() {
        let (mut g, model, mount, pool) = setup();
        let pose = Pose2::new(0.0, 0.05, 0.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::NoEcho, &pool);
        for ix in 0..=5 {
            assert_eq!(g.log_odds(Cell::new(ix, 0)), -0.5, "cell {ix}");
        }
        assert_eq!(g.log_odds(Cell::new(6, 0)), 0.0);
        let marked = (-10..20)
            .flat_map(|ix| (-10..10).map(move |iy| Cell::new(ix, iy)))
            .filter(|&c| g.log_odds(c) > 0.0)
            .count();
        assert_eq!(marked, 0, "a no-echo reading never marks a wall");
    }

    /// The model's definition, cell by cell over a square around the sensor: the bounding box,
    /// the row spans and the tile-wise writes must give the very same grid.
    fn reference_integrate(
        model: &InverseSonarModel,
        grid: &mut OccupancyGrid,
        pose: &Pose2,
        mount: &SonarMount,
        reading: SonarReading,
        pool: &TilePool,
    ) {
        let echo_m = reading.range_m().filter(|&z| z < mount.max_range_m);
        let reach_m = match echo_m {
            Some(z) => z + model.half_depth_m,
            None => model.no_echo_clear_m.min(mount.max_range_m),
        };
        if reach_m <= 0.0 {
            return;
        }
        let half = mount.half_opening_rad();
        let (tan_half, tan_free) = (half.tan(), (half * model.free_cone_fraction).tan());
        let (s, c) = pose.yaw_rad.sin_cos();
        let geometry = *grid.geometry();
        let min = geometry.cell_of(pose.x_m - reach_m, pose.y_m - reach_m);
        let max = geometry.cell_of(pose.x_m + reach_m, pose.y_m + reach_m);
        grid.reserve_cells(min, max);
        for iy in min.iy..=max.iy {
            for ix in min.ix..=max.ix {
                let cell = Cell::new(ix, iy);
                let (cx, cy) = geometry.center_of(cell);
                let (dx, dy) = (cx - pose.x_m, cy - pose.y_m);
                let along = c * dx + s * dy;
                let across = (-s * dx + c * dy).abs();
                let r_sq = dx * dx + dy * dy;
                if along <= 0.0 || across > along * tan_half || r_sq > reach_m * reach_m {
                    continue;
                }
                // On the arc: z - depth/2 <= r (r <= z + depth/2 = reach holds already).
                let delta = match echo_m.map(|z| z - model.half_depth_m) {
                    Some(start) if start <= 0.0 || r_sq >= start * start => model.occupied,
                    _ if across <= along * tan_free => model.free,
                    _ => continue,
                };
                grid.add_log_odds(cell, delta, pool);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]
        #[test]
        fn row_spans_match_the_cell_by_cell_definition(
            x in -3.0f64..3.0, y in -3.0f64..3.0, yaw in -7.0f64..7.0,
            range in 0.0f64..4.5, no_echo in proptest::bool::ANY,
            opening_deg in 5.0f64..200.0, fraction in 0.0f64..=1.0, depth in 0.0f64..0.3,
            clear in 0.0f64..3.0, passes in 1usize..=6,
            resolution in proptest::sample::select(vec![0.025, 0.05, 0.1]),
        ) {
            let model = InverseSonarModel::new(&InverseSonarConfig {
                free_cone_fraction: fraction,
                obstacle_depth_m: depth,
                no_echo_clear_m: clear,
                ..InverseSonarConfig::default()
            });
            let mount = SonarMount { opening_rad: opening_deg.to_radians(), max_range_m: 4.0, ..SonarMount::default() };
            let reading = if no_echo { SonarReading::NoEcho } else { SonarReading::Echo { range_m: range } };
            let config = GridConfig { resolution_m: resolution, ..GridConfig::default() };
            let pool = TilePool::new(64);
            let pose = Pose2::new(x, y, yaw);
            let (mut fast, mut slow) = (OccupancyGrid::new(&config), OccupancyGrid::new(&config));
            // Up to six passes: 6 x 0.9 and 6 x -0.4 pass the clamp limits 3.5 and -2. Openings of
            // 180 degrees and more bound the rows by the disc alone.
            for _ in 0..passes {
                model.integrate(&mut fast, &pose, &mount, reading, &pool);
                reference_integrate(&model, &mut slow, &pose, &mount, reading, &pool);
            }
            let g = CellGeometry::new(resolution);
            let (lo, hi) = (g.cell_of(x - 5.0, y - 5.0), g.cell_of(x + 5.0, y + 5.0));
            for iy in lo.iy..=hi.iy {
                for ix in lo.ix..=hi.ix {
                    let cell = Cell::new(ix, iy);
                    proptest::prop_assert_eq!(fast.log_odds(cell).to_bits(), slow.log_odds(cell).to_bits(), "cell {:?}", cell);
                }
            }
        }
    }

    #[test]
    fn rotated_sensor_marks_along_its_axis() {
        let (mut g, model, mount, pool) = setup();
        // Facing +y from (0.05, 0): the arc at 0.55 is cell (0, 5).
        let pose = Pose2::new(0.05, 0.0, std::f64::consts::FRAC_PI_2);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.55 }, &pool);
        assert_eq!(g.log_odds(Cell::new(0, 5)), 1.0);
        assert_eq!(g.log_odds(Cell::new(0, 2)), -0.5);
        assert_eq!(g.log_odds(Cell::new(5, 0)), 0.0);
    }
}
