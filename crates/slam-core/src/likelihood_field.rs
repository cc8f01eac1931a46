//! The likelihood-field range-finder model (Probabilistic Robotics Table 6.3; report 5.2).
//!
//! The reading's endpoint is projected along the sensor's axis; `d` is the distance from it to the
//! nearest occupied cell of the particle's own map within `search_radius_m`, and
//! `p = z_hit N(d; 0, sigma) + z_rand / z_max`. An endpoint in unexplored space scores `1 / z_max`;
//! no-echo readings carry no information here and are skipped.
//!
//! "Unexplored" means: the endpoint's cell is unknown *and* no occupied cell lies within the search
//! radius. An unknown endpoint next to a mapped wall is scored by its distance to that wall: a sonar
//! maps a wall a cone-width at a time, so the endpoint of a robot that moved on often falls just
//! past the mapped part of the wall; scoring it `1 / z_max` (24 times less than a hit with the
//! defaults) would favour particles that lag behind in already-mapped space, and did so in tests.
//!
//! The map changes every step, so a precomputed distance transform is not an option; instead the
//! model holds, built once, the cell offsets of the search disc sorted by distance, with the
//! log-likelihood of each distance: a lookup walks outwards and stops at the first occupied cell.
//!
//! Documented extension: with `arc_points > 1` the endpoint is taken on several bearings across the
//! cone (the echo may come from anywhere on its arc) and the best of them is used. The default is 3:
//! with one endpoint on the axis, a sonar that maps a wall a cone-width at a time scores a particle
//! that lags behind higher than the true pose; on the loop world (perfect map along the true path,
//! posterior mean over a 9 x 9 x 9 grid of pose offsets, 576 steps) the lag was 6.2 mm per 5 cm step
//! with 1 endpoint and 0.8 mm with 3; with the occupied band behind the echo and the endpoints at
//! its centre (2026-12-21), 4.9 mm and 0.7 mm (`cargo test --release -p sim --test lf_lag_bias --
//! --ignored --nocapture`). Set it to 1 for the textbook model.

use crate::cell::Cell;
use crate::occupancy_grid::{CellState, OccupancyGrid};
use crate::pose::Pose2;
use crate::sensors::{SonarMount, SonarReading};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Parameters of the likelihood-field model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LikelihoodFieldConfig {
    /// Weight of the Gaussian around the nearest obstacle (default 0.9).
    pub z_hit: f64,
    /// Weight of uniform random readings (default 0.1).
    pub z_rand: f64,
    /// Standard deviation of the endpoint's distance to an obstacle, in metres (default 0.06).
    pub sigma_hit_m: f64,
    /// Radius of the nearest-obstacle search in metres (default 0.3); farther obstacles count as
    /// being at this distance.
    pub search_radius_m: f64,
    /// Endpoints tried across the cone, the best one counts (default 3: axis and both edges; 1 is
    /// the textbook model).
    pub arc_points: usize,
}

impl Default for LikelihoodFieldConfig {
    fn default() -> Self {
        Self { z_hit: 0.9, z_rand: 0.1, sigma_hit_m: 0.06, search_radius_m: 0.3, arc_points: 3 }
    }
}

/// The likelihood-field model with its search table.
#[derive(Debug, Clone)]
pub struct LikelihoodField {
    /// Cell offsets within the search radius, nearest first.
    offsets: Vec<(i32, i32)>,
    /// `ln(z_hit N(d; 0, sigma) + z_rand / z_max)` per offset, for a sensor with `z_max` =
    /// `table_max_range_m`; the last entry is for "nothing within the radius".
    log_p: Vec<f64>,
    z_hit: f64,
    z_rand: f64,
    sigma_hit_m: f64,
    search_radius_m: f64,
    arc_points: usize,
    resolution_m: f64,
    table_max_range_m: f64,
    /// How far beyond the measured range the endpoint is taken, metres ([`Self::with_endpoint_offset_m`]).
    endpoint_offset_m: f64,
}

impl LikelihoodField {
    /// Builds the search table for a grid of `resolution_m` and sensors of `max_range_m`.
    pub fn new(config: &LikelihoodFieldConfig, resolution_m: f64, max_range_m: f64) -> Self {
        let sum = config.z_hit + config.z_rand;
        let r_cells = (config.search_radius_m / resolution_m).ceil() as i32;
        let mut offsets: Vec<(i32, i32)> = (-r_cells..=r_cells)
            .flat_map(|dy| (-r_cells..=r_cells).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f64).sqrt() * resolution_m <= config.search_radius_m + 1e-9)
            .collect();
        offsets.sort_by_key(|&(dx, dy)| (dx * dx + dy * dy, dy, dx));
        let mut model = Self {
            offsets,
            log_p: Vec::new(),
            z_hit: config.z_hit / sum,
            z_rand: config.z_rand / sum,
            sigma_hit_m: config.sigma_hit_m,
            search_radius_m: config.search_radius_m,
            arc_points: config.arc_points.max(1),
            resolution_m,
            table_max_range_m: max_range_m,
            endpoint_offset_m: 0.0,
        };
        let mut log_p: Vec<f64> = model
            .offsets
            .iter()
            .map(|&(dx, dy)| {
                model.likelihood_at_distance(((dx * dx + dy * dy) as f64).sqrt() * resolution_m, max_range_m).ln()
            })
            .collect();
        log_p.push(model.likelihood_at_distance(config.search_radius_m, max_range_m).ln());
        model.log_p = log_p;
        model
    }

    /// Takes each endpoint `offset_m` beyond the measured range. The filter sets it to where the
    /// inverse sonar model centres an echo's occupied band
    /// ([`InverseSonarConfig::band_centre_beyond_range_m`](crate::inverse_sonar::InverseSonarConfig::band_centre_beyond_range_m);
    /// 0.04 m by default, where the band begins at the range): an endpoint at the band's centre
    /// scores a pose without pulling it towards the wall. At the measured range itself, with the
    /// band behind it, a pose up to the band's depth nearer the wall puts the endpoint inside the
    /// band, at distance 0, and scores as well as the true one (measured: the likelihood field's
    /// median ATE over 36 loop trajectories 0.265 m that way, 0.176 m with the endpoint at the
    /// centre, 0.214 m with the centred band of PR Table 9.2).
    pub fn with_endpoint_offset_m(mut self, offset_m: f64) -> Self {
        self.endpoint_offset_m = offset_m;
        self
    }

    /// How far beyond the measured range the endpoints are taken, metres.
    pub fn endpoint_offset_m(&self) -> f64 {
        self.endpoint_offset_m
    }

    /// `z_hit N(d; 0, sigma) + z_rand / z_max` for an endpoint `d` metres from the nearest obstacle.
    pub fn likelihood_at_distance(&self, d_m: f64, max_range_m: f64) -> f64 {
        let s = self.sigma_hit_m;
        let gauss = (-0.5 * (d_m / s).powi(2)).exp() / (s * (2.0 * PI).sqrt());
        self.z_hit * gauss + self.z_rand / max_range_m
    }

    /// Index into the offset table of the nearest occupied cell around `cell`, if any.
    fn nearest_occupied(&self, grid: &OccupancyGrid, cell: Cell) -> Option<usize> {
        let mut cells = grid.occupied_cells();
        self.offsets.iter().position(|&(dx, dy)| cells.is_occupied(Cell::new(cell.ix + dx, cell.iy + dy)))
    }

    /// Distance in metres from the centre of `cell` to the nearest occupied cell centre, capped at
    /// the search radius.
    pub fn nearest_distance_m(&self, grid: &OccupancyGrid, cell: Cell) -> f64 {
        match self.nearest_occupied(grid, cell) {
            Some(i) => {
                let (dx, dy) = self.offsets[i];
                ((dx * dx + dy * dy) as f64).sqrt() * self.resolution_m
            }
            None => self.search_radius_m,
        }
    }

    /// Log-likelihood of one endpoint cell: from the distance to the nearest occupied cell, or
    /// `ln(1 / z_max)` when the endpoint is in unexplored space (its cell unknown and no occupied
    /// cell within the search radius).
    fn endpoint_log_likelihood(&self, grid: &OccupancyGrid, cell: Cell, max_range_m: f64) -> f64 {
        let nearest = self.nearest_occupied(grid, cell);
        if nearest.is_none() && grid.state(cell) == CellState::Unknown {
            return -max_range_m.ln();
        }
        let index = nearest.unwrap_or(self.offsets.len());
        if (max_range_m - self.table_max_range_m).abs() < 1e-12 {
            return self.log_p[index];
        }
        let d = self
            .offsets
            .get(index)
            .map_or(self.search_radius_m, |&(dx, dy)| ((dx * dx + dy * dy) as f64).sqrt() * self.resolution_m);
        self.likelihood_at_distance(d, max_range_m).ln()
    }

    /// Log-likelihood of one reading of a sensor at `world_from_sensor`; 0 for a no-echo reading.
    pub fn log_likelihood(
        &self,
        grid: &OccupancyGrid,
        world_from_sensor: &Pose2,
        mount: &SonarMount,
        reading: SonarReading,
    ) -> f64 {
        let Some(z) = reading.range_m().filter(|&z| z < mount.max_range_m) else {
            return 0.0;
        };
        let z = z + self.endpoint_offset_m;
        let geometry = grid.geometry();
        let mut best = f64::NEG_INFINITY;
        for k in 0..self.arc_points {
            let offset = if self.arc_points == 1 {
                0.0
            } else {
                mount.opening_rad * (k as f64 / (self.arc_points - 1) as f64 - 0.5)
            };
            let (s, c) = (world_from_sensor.yaw_rad + offset).sin_cos();
            let cell = geometry.cell_of(world_from_sensor.x_m + z * c, world_from_sensor.y_m + z * s);
            best = best.max(self.endpoint_log_likelihood(grid, cell, mount.max_range_m));
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::occupancy_grid::GridConfig;
    use crate::tile::TilePool;

    fn setup() -> (OccupancyGrid, LikelihoodField, SonarMount, TilePool) {
        let grid = OccupancyGrid::new(&GridConfig { resolution_m: 0.1, ..GridConfig::default() });
        let config =
            LikelihoodFieldConfig { z_hit: 0.8, z_rand: 0.2, sigma_hit_m: 0.1, search_radius_m: 0.5, arc_points: 1 };
        (grid, LikelihoodField::new(&config, 0.1, 4.0), SonarMount::default(), TilePool::new(16))
    }

    /// A wall cell at (10, 0); free cells in front of it. The sensor at (0.05, 0.05) faces +x.
    fn mapped(grid: &mut OccupancyGrid, pool: &TilePool) {
        grid.set_log_odds(Cell::new(10, 0), 3.0, pool);
        for ix in 0..10 {
            grid.set_log_odds(Cell::new(ix, 0), -1.0, pool);
        }
    }

    /// Endpoint on the wall: d = 0, p = 0.8 / (0.1 sqrt(2 pi)) + 0.2 / 4 = 3.191538 + 0.05.
    #[test]
    fn endpoint_on_the_wall() {
        let (mut g, lf, mount, pool) = setup();
        mapped(&mut g, &pool);
        let pose = Pose2::new(0.05, 0.05, 0.0);
        let l = lf.log_likelihood(&g, &pose, &mount, SonarReading::Echo { range_m: 1.0 });
        assert!((l - (3.191538f64 + 0.05).ln()).abs() < 1e-5, "{l}");
    }

    /// With the endpoint taken 0.05 m beyond the range, an echo at 0.95 m lands on the wall cell
    /// (x = 1.05 m, cell 10): the same score as an echo at 1.0 without the offset; an echo at 1.0
    /// lands at 1.10 m, cell 11, one cell (0.1 m) beyond the wall: p = 3.191538 exp(-0.5) + 0.05.
    #[test]
    fn the_endpoint_offset_moves_the_endpoint_beyond_the_range() {
        let (mut g, lf, mount, pool) = setup();
        let lf = lf.with_endpoint_offset_m(0.05);
        mapped(&mut g, &pool);
        let pose = Pose2::new(0.05, 0.05, 0.0);
        let l = lf.log_likelihood(&g, &pose, &mount, SonarReading::Echo { range_m: 0.95 });
        assert!((l - (3.191538f64 + 0.05).ln()).abs() < 1e-5, "{l}");
        let l = lf.log_likelihood(&g, &pose, &mount, SonarReading::Echo { range_m: 1.0 });
        assert!((l - (3.191538f64 * (-0.5f64).exp() + 0.05).ln()).abs() < 1e-5, "{l}");
    }

    /// Endpoint 0.2 m short of the wall, in a free cell (8, 0): d = 0.2,
    /// p = 3.191538 * exp(-2) + 0.05 = 0.481925.
    #[test]
    fn endpoint_short_of_the_wall() {
        let (mut g, lf, mount, pool) = setup();
        mapped(&mut g, &pool);
        let pose = Pose2::new(0.05, 0.05, 0.0);
        let l = lf.log_likelihood(&g, &pose, &mount, SonarReading::Echo { range_m: 0.8 });
        assert!((l - 0.481925f64.ln()).abs() < 1e-5, "{l}");
        assert!((lf.nearest_distance_m(&g, Cell::new(8, 0)) - 0.2).abs() < 1e-12);
        // Diagonal neighbour: sqrt(2) cells.
        assert!((lf.nearest_distance_m(&g, Cell::new(9, 1)) - 0.1 * 2f64.sqrt()).abs() < 1e-12);
    }

    /// Free endpoint with no wall within the search radius: d is capped at 0.5 m,
    /// p = 3.191538 * exp(-12.5) + 0.05.
    #[test]
    fn nothing_within_the_radius() {
        let (mut g, lf, mount, pool) = setup();
        mapped(&mut g, &pool);
        let pose = Pose2::new(0.05, 0.05, 0.0);
        let l = lf.log_likelihood(&g, &pose, &mount, SonarReading::Echo { range_m: 0.3 });
        let p = 3.191538f64 * (-12.5f64).exp() + 0.05;
        assert!((l - p.ln()).abs() < 1e-6, "{l}");
    }

    /// An unknown endpoint cell one cell from a mapped wall is scored by distance, not as unexplored:
    /// d = 0.1, p = 3.191538 * exp(-0.5) + 0.05.
    #[test]
    fn unknown_endpoint_next_to_a_wall_is_scored_by_distance() {
        let (mut g, lf, mount, pool) = setup();
        mapped(&mut g, &pool);
        let pose = Pose2::new(0.05, 0.15, 0.0); // row 1 is unknown; the wall cell (10, 0) is diagonal
        let l = lf.log_likelihood(&g, &pose, &mount, SonarReading::Echo { range_m: 0.9 });
        let p = 3.191538f64 * (-0.5f64 * 2.0).exp() + 0.05; // d = sqrt(2) * 0.1, d^2 / sigma^2 = 2
        assert!((l - p.ln()).abs() < 1e-5, "{l}");
    }

    #[test]
    fn unexplored_endpoint_scores_one_over_max_range_and_no_echo_is_skipped() {
        let (mut g, lf, mount, pool) = setup();
        mapped(&mut g, &pool);
        let pose = Pose2::new(0.05, 0.05, std::f64::consts::FRAC_PI_2);
        let l = lf.log_likelihood(&g, &pose, &mount, SonarReading::Echo { range_m: 1.0 });
        assert!((l - 0.25f64.ln()).abs() < 1e-12);
        assert_eq!(lf.log_likelihood(&g, &pose, &mount, SonarReading::NoEcho), 0.0);
    }

    #[test]
    fn offsets_are_sorted_by_distance() {
        let (_, lf, _, _) = setup();
        let d: Vec<i32> = lf.offsets.iter().map(|&(x, y)| x * x + y * y).collect();
        assert!(d.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(lf.offsets[0], (0, 0));
        assert_eq!(lf.offsets.len(), lf.log_p.len() - 1);
    }
}
