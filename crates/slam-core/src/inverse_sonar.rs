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

use crate::cell::Cell;
use crate::occupancy_grid::OccupancyGrid;
use crate::pose::Pose2;
use crate::sensors::{SonarMount, SonarReading};
use crate::tile::TilePool;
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

        // Bounding box of the cone: apex, both arc ends and the arc's middle.
        let mut lo = (ox, oy);
        let mut hi = (ox, oy);
        for a in [-half, 0.0, half] {
            let (sa, ca) = (world_from_sensor.yaw_rad + a).sin_cos();
            let (x, y) = (ox + reach_m * ca, oy + reach_m * sa);
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let geometry = *grid.geometry();
        let min = geometry.cell_of(lo.0, lo.1);
        let max = geometry.cell_of(hi.0, hi.1);
        grid.reserve_cells(min, max);

        for iy in min.iy..=max.iy {
            for ix in min.ix..=max.ix {
                let cell = Cell::new(ix, iy);
                let (cx, cy) = geometry.center_of(cell);
                let (dx, dy) = (cx - ox, cy - oy);
                // Coordinates in the sensor frame: along the axis and across it.
                let along = c * dx + s * dy;
                let across = (-s * dx + c * dy).abs();
                if along <= 0.0 || across > along * tan_half {
                    continue;
                }
                let r = dx.hypot(dy);
                if r > reach_m {
                    continue;
                }
                let near_axis = across <= along * tan_free;
                let delta = match echo_m {
                    Some(z) if (r - z).abs() <= self.half_depth_m => self.occupied,
                    Some(_) | None if near_axis => self.free,
                    _ => continue,
                };
                grid.add_log_odds(cell, delta, pool);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
