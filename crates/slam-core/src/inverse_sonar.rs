//! The cone-shaped inverse sonar model: how one reading changes the log-odds of the cells in the
//! sensor's cone (the shape of Probabilistic Robotics Table 9.2, spread over the cone).
//!
//! Against the seed's disappearing walls (report 7.2: wide free cones absorb obstacles in long
//! runs):
//! - occupied evidence is stronger than free evidence (+0.9 against -0.4 per reading);
//! - the grid clamps log-odds to [-2, 3.5] (see [`GridConfig`](crate::GridConfig)), so a wall never
//!   sinks so deep that a wrong free cone erases it for good, and one that was erased comes back
//!   after two hits;
//! - an arc cell the map has seen free again and again gains a quarter of the occupied evidence
//!   (`known_free_arc_factor`, `known_free_log_odds`): the echo more likely came from the arc's
//!   other cells, so an oblique wall's wide arc does not paint a band of occupied cells into the
//!   free space in front of it;
//! - the occupied band lies behind the measured range, `[z, z + depth]` (`arc_before_range_m`,
//!   default 0; PR Table 9.2 centres it on `z`): the echo comes from the nearest surface in the
//!   cone, and a centred band marks the free cell in front of it occupied whenever that cell's
//!   centre lies within `depth / 2` of the surface, so every wall was drawn a cell into the room;
//! - a no-echo reading clears only `no_echo_clear_m` (1 m): it may be a dropout in front of a wall.
//!   A sonar's second no-echo in a row may clear farther (`confirmed_no_echo_clear_m`, unset by
//!   default): walking past an open door to a deep room, the cone hears nothing through it for
//!   several steps, while the echoes from the door's frames draw arcs across it;
//! - walls the map is sure of may shield the free part of the cone behind them
//!   (`shadow_log_odds`, unset by default), so that a random echo or a dropout's clearing does
//!   not open free space on the far side of a wall;
//! - free updates can be limited to the cone's axis (`free_cone_fraction`), for sonars that miss
//!   walls seen at a glancing angle (specular reflection). The default clears the whole cone: the
//!   simulated sonar returns the nearest echo inside its cone, so everything short of it is free.
//!
//! Measured on the loop world, 2560 steps (four laps), 100 particles: symmetric, unclamped evidence
//! like the seed's (+0.4/-0.4) ends with a map F1 of 0.34 and recall 0.30 on seed 1 (walls erased,
//! ATE 0.90 m), +0.9/-0.4 with the clamps (every arc cell alike) with F1 0.54, recall 0.58 (ATE
//! 0.18 m); medians over seeds 1-3: F1 0.34 against 0.67. `scripts/wall_erasure_figure.py` draws
//! both maps into `docs/figures/wall-erasure.png`. The weaker arc evidence for known-free cells
//! costs some of that on these long runs (seed 1: F1 0.24, ATE 0.50 m; 16 seeds: median F1 0.51
//! against 0.57, mean ATE unchanged) and gains in exploration (`docs/experiments.md`, "Arc
//! evidence for known-free cells").

use crate::cell::Cell;
use crate::occupancy_grid::{DeltaSwitch, OccupancyGrid, TileLine};
use crate::pose::Pose2;
use crate::sensors::{SonarMount, SonarReading};
use crate::tile::{TILE_SHIFT, TILE_SIDE, TilePool, log_odds_to_steps, steps_to_log_odds};
use serde::{Deserialize, Serialize};

/// Parameters of the inverse sonar model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InverseSonarConfig {
    /// Log-odds added to cells on the arc at the measured range (default 0.9, p = 0.71).
    pub occupied_log_odds: f64,
    /// Log-odds added to cells short of the measured range (default -0.4, p = 0.40).
    pub free_log_odds: f64,
    /// Depth of the occupied band in metres (default 0.08).
    pub obstacle_depth_m: f64,
    /// How far short of the measured range `z` the occupied band begins, metres
    /// (0..=`obstacle_depth_m`). Default 0: the band is `[z, z + depth]`, because the echo comes
    /// from the nearest surface in the cone and the obstacle lies at and beyond it; `depth / 2`
    /// centres the band on `z` as PR Table 9.2 does, which also covers the free cell in front of
    /// the surface whenever its centre lies within `depth / 2` of it and draws walls thick into
    /// the free space. Over 36 loop explorations: +0.035 explored (SE 0.011) against the centred
    /// band (`docs/experiments.md`, "The occupied band behind the echo").
    pub arc_before_range_m: f64,
    /// Share of the half opening, around the axis, that receives free updates (0..=1, default 1).
    pub free_cone_fraction: f64,
    /// How far a no-echo reading clears along the axis, in metres (default 1.0; 0 disables).
    pub no_echo_clear_m: f64,
    /// How far a no-echo reading clears when the same sonar heard no echo on the step before as
    /// well, metres, capped at the sonar's range (default: unset, as far as `no_echo_clear_m`). A
    /// lone no-echo may be a dropout in front of a wall, and clearing far would open the wall and
    /// the space behind it. Walking past an open door to a room deeper than the range, a cone that
    /// fits through the door hears nothing for several steps in a row, while the echoes from the
    /// door's frames draw arcs across it. The second of two may still be a dropout (2 % of the
    /// simulated readings, independently): where a cone moves from an opening onto a wall, or
    /// turns from open space to one. Leave it unset for sonars whose misses come in runs
    /// (specular walls).
    pub confirmed_no_echo_clear_m: Option<f64>,
    /// Share of `occupied_log_odds` that an arc cell gains when the map already holds it for
    /// free, below `known_free_log_odds` (0..=1, default 0.25; 1 gives every arc cell the same).
    /// The echo came from somewhere on the arc; a cell seen free again and again is the least
    /// likely place, so the evidence goes mostly to the arc's unknown and occupied cells, and an
    /// oblique wall's arc does not paint occupied cells into the free space in front of it. Over
    /// 36 loop explorations: +0.059 explored (SE 0.015), median ATE 0.248 m against 0.275 m
    /// (`docs/experiments.md`, "Arc evidence for known-free cells").
    pub known_free_arc_factor: f64,
    /// Log-odds below which an arc cell counts as known free for `known_free_arc_factor`
    /// (default -1.6, p = 0.17: four free readings from unknown, 4 x -410 = -1640 fixed-point
    /// steps, fall below its -1638). A wall cell cleared by a stray reading or two stays above it
    /// and is restored at the full rate. At or below the grid's `min_log_odds` the rule never acts
    /// (refused by the filter's validation).
    pub known_free_log_odds: f64,
    /// Share of `free_log_odds` that a cell in the free part of the cone gains when the map holds
    /// it for occupied, above `known_occupied_log_odds` (0..=1, default 1: every cell alike). For
    /// mapping runs that pass the same walls again and again: 0.25 keeps the likelihood field's
    /// map F1 over four laps of the loop (0.593 against 0.509), but in exploration it maps less
    /// (-0.036 over 36 seeds, more collisions), so it is off by default (`docs/experiments.md`).
    pub known_occupied_free_factor: f64,
    /// Log-odds above which a cell in the free part of the cone shields the cells behind it from
    /// the free evidence (default: unset, nothing shields): a wall the map is sure of stops the
    /// clearing of a reading, as it stops a ray, so a random echo longer than the room or a
    /// dropout's no-echo clearing does not open free space behind it. The nearest such cell of a
    /// bearing takes the reading's evidence as before, so a wrong wall (an arc drawn across a
    /// door) still wears down, a layer of cells at a time, and then lets the cones through.
    /// Behind means farther than the shielding cell by more than half a cell on a bearing it
    /// covers (its width seen from the sensor, rounded out to whole bins of 64 across the cone);
    /// arcs are never shielded. Cones wider than a half plane are not shielded. Must be positive
    /// and below the grid's `max_log_odds` by more than one fixed-point step (validated). On the
    /// same readings of the Intel building, 3.4 cuts the free space mapped more than 1 m beyond
    /// the walls by 93 % and maps as much true free space. Exploring Intel with it (8 seeds, a
    /// calibrated gyro) ends as far as without it, but on the loop it explores less (mean 0.903
    /// against 0.920), and it costs 68 to 79 % more per step, so it is off by default
    /// (`docs/experiments.md`, "Walls that shadow the cone").
    pub shadow_log_odds: Option<f64>,
    /// Log-odds above which a cell counts as known occupied for `known_occupied_free_factor`
    /// (default 2.0, p = 0.88); below the grid's `max_log_odds` (validated).
    pub known_occupied_log_odds: f64,
}

impl InverseSonarConfig {
    /// How far beyond the measured range the occupied band's centre lies, metres
    /// (`depth / 2 - arc_before_range_m`): where the likelihood field takes its endpoints.
    pub fn band_centre_beyond_range_m(&self) -> f64 {
        0.5 * self.obstacle_depth_m - self.arc_before_range_m
    }
}

impl Default for InverseSonarConfig {
    fn default() -> Self {
        Self {
            occupied_log_odds: 0.9,
            free_log_odds: -0.4,
            obstacle_depth_m: 0.08,
            arc_before_range_m: 0.0,
            free_cone_fraction: 1.0,
            no_echo_clear_m: 1.0,
            confirmed_no_echo_clear_m: None,
            known_free_arc_factor: 0.25,
            known_free_log_odds: -1.6,
            known_occupied_free_factor: 1.0,
            known_occupied_log_odds: 2.0,
            shadow_log_odds: None,
        }
    }
}

/// The inverse sonar model with its increments ready in the grid's fixed-point steps.
#[derive(Debug, Clone)]
pub struct InverseSonarModel {
    occupied: i16,
    /// The arc's increment for cells known free.
    arc_switch: DeltaSwitch,
    free: i16,
    /// The free increment for cells known occupied.
    free_switch: DeltaSwitch,
    /// The occupied band begins this far short of the measured range.
    arc_before_m: f64,
    /// The occupied band ends this far beyond the measured range (depth - `arc_before_m`).
    arc_beyond_m: f64,
    free_cone_fraction: f64,
    no_echo_clear_m: f64,
    confirmed_no_echo_clear_m: f64,
    /// Cells above this (fixed-point steps) shield the free part of the cone behind them.
    shadow_above_steps: Option<i16>,
}

impl InverseSonarModel {
    /// How far a no-echo reading clears: farther when the sonar heard none before it either.
    fn no_echo_reach_m(&self, no_echo_before: bool) -> f64 {
        if no_echo_before { self.confirmed_no_echo_clear_m } else { self.no_echo_clear_m }
    }

    /// Builds the model from its configuration.
    pub fn new(config: &InverseSonarConfig) -> Self {
        Self {
            occupied: log_odds_to_steps(config.occupied_log_odds as f32),
            arc_switch: DeltaSwitch {
                min_steps: i16::MIN,
                max_steps: log_odds_to_steps(config.known_free_log_odds as f32).saturating_sub(1),
                delta_steps: log_odds_to_steps(
                    (config.occupied_log_odds * config.known_free_arc_factor.clamp(0.0, 1.0)) as f32,
                ),
            },
            free: log_odds_to_steps(config.free_log_odds as f32),
            free_switch: DeltaSwitch {
                min_steps: log_odds_to_steps(config.known_occupied_log_odds as f32).saturating_add(1),
                max_steps: i16::MAX,
                delta_steps: log_odds_to_steps(
                    (config.free_log_odds * config.known_occupied_free_factor.clamp(0.0, 1.0)) as f32,
                ),
            },
            arc_before_m: config.arc_before_range_m,
            arc_beyond_m: config.obstacle_depth_m - config.arc_before_range_m,
            free_cone_fraction: config.free_cone_fraction.clamp(0.0, 1.0),
            no_echo_clear_m: config.no_echo_clear_m,
            confirmed_no_echo_clear_m: config.confirmed_no_echo_clear_m.unwrap_or(config.no_echo_clear_m),
            shadow_above_steps: config.shadow_log_odds.map(|v| log_odds_to_steps(v as f32)),
        }
    }

    /// Integrates one reading taken by a sensor at `world_from_sensor` into `grid`.
    ///
    /// Every cell whose centre lies inside the cone is considered once: on the arc
    /// `z - before <= r <= z - before + depth` it gains `occupied_log_odds` (times `known_free_arc_factor` when it
    /// held less than `known_free_log_odds` before this reading); short of it (`r < z - before`)
    /// and within the free part of the cone it gains `free_log_odds` (times
    /// `known_occupied_free_factor` when it held more than `known_occupied_log_odds`); beyond the
    /// arc nothing changes, and with `shadow_log_odds` set the free cells behind a cell held above
    /// it gain nothing either. A no-echo reading only clears, up to `no_echo_clear_m`. The
    /// thresholds hold in the grid's fixed-point steps.
    pub fn integrate(
        &self,
        grid: &mut OccupancyGrid,
        world_from_sensor: &Pose2,
        mount: &SonarMount,
        reading: SonarReading,
        pool: &TilePool,
    ) {
        self.integrate_after(grid, world_from_sensor, mount, reading, false, pool);
    }

    /// [`InverseSonarModel::integrate`] for a sonar whose previous reading is known:
    /// `no_echo_before` is whether that reading was no echo ([`SonarReading::is_no_echo`]); if
    /// so, a no-echo reading clears up to `confirmed_no_echo_clear_m` (capped at the range)
    /// instead of `no_echo_clear_m`.
    pub fn integrate_after(
        &self,
        grid: &mut OccupancyGrid,
        world_from_sensor: &Pose2,
        mount: &SonarMount,
        reading: SonarReading,
        no_echo_before: bool,
        pool: &TilePool,
    ) {
        let echo_m = reading.echo_within_m(mount.max_range_m);
        let reach_m = match echo_m {
            Some(z) => z + self.arc_beyond_m,
            None => self.no_echo_reach_m(no_echo_before).min(mount.max_range_m),
        };
        let pose_is_finite =
            [world_from_sensor.x_m, world_from_sensor.y_m, world_from_sensor.yaw_rad].iter().all(|v| v.is_finite());
        if !(reach_m > 0.0 && pose_is_finite) {
            return;
        }
        let half = mount.half_opening_rad();
        let tan_half = half.tan();
        let tan_free = (half * self.free_cone_fraction).tan();
        let (s, c) = world_from_sensor.yaw_rad.sin_cos();
        let (sin_half, cos_half) = half.sin_cos();
        let (ox, oy) = (world_from_sensor.x_m, world_from_sensor.y_m);

        // Bounding box of the cone: apex, both arc ends, and the arc's extremes along the world
        // axes that fall inside the cone (without them an arc crossing an axis direction was cut;
        // a direction on the edge, within rounding, counts as inside: a larger box only adds
        // cells the per-cell test leaves alone).
        let mut lo = (ox, oy);
        let mut hi = (ox, oy);
        let mut extend = |ca: f64, sa: f64| {
            let (x, y) = (ox + reach_m * ca, oy + reach_m * sa);
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        };
        extend(c * cos_half - s * sin_half, s * cos_half + c * sin_half);
        extend(c * cos_half + s * sin_half, s * cos_half - c * sin_half);
        for (ca, sa) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)] {
            if ca * c + sa * s >= cos_half - 1e-9 {
                extend(ca, sa);
            }
        }
        let geometry = *grid.geometry();
        let min = geometry.cell_of(lo.0, lo.1);
        let max = geometry.cell_of(hi.0, hi.1);
        grid.reserve_cells(min, max);

        // Runs go along the grid axis nearer the cone's axis: fewer lines cross the cone and its
        // runs are longer (cut into rows, a cone along y had a row, and six run ends, per cell of
        // its length).
        let frame = LineFrame { transposed: s.abs() > c.abs() };
        let (run_origin_m, line_origin_m) = frame.swap(ox, oy);
        let (sin, cos) = frame.swap(s, c);
        let (run_min, line_min) = frame.swap(min.ix, min.iy);
        let (run_max, line_max) = frame.swap(max.ix, max.iy);
        let arc_start_m = echo_m.map_or(f64::INFINITY, |z| z - self.arc_before_m);
        let test = ConeCellTest {
            run_origin_m,
            across_sign: if frame.transposed { -1.0 } else { 1.0 },
            sin,
            cos,
            tan_half,
            tan_free,
            resolution_m: geometry.resolution_m(),
            reach_sq: reach_m * reach_m,
            arc_start_sq: if arc_start_m <= 0.0 { -1.0 } else { arc_start_m * arc_start_m },
            occupied: self.occupied,
            arc_switch: self.arc_switch,
            free: self.free,
            free_switch: self.free_switch,
        };
        // Cones narrower than a half plane (every sonar) are cut into runs line by line; wider
        // ones go cell by cell, as do the rare lines the cut cannot decide (`ConeRows::runs`).
        let rows = (half < ConeRows::MAX_HALF_OPENING_RAD).then(|| {
            let free_half = (self.free_cone_fraction < 1.0).then(|| (half * self.free_cone_fraction).sin_cos());
            ConeRows::new(&test, (sin_half, cos_half), free_half, (run_min, run_max))
        });
        // Walls the map is sure of, in the free part, shield the cells behind them: read before
        // anything of this reading is written.
        let shadow = match (self.shadow_above_steps, rows.as_ref()) {
            (Some(above), Some(rows)) => ShadowProfile::scan(
                grid,
                &test,
                rows,
                ShadowScan { frame, lines: (line_min, line_max), line_origin_m, above_steps: above },
            ),
            _ => None,
        };
        let shields = |i: i32, d: f64| shadow.as_ref().is_some_and(|p| p.shields_cell(&test, i, d));
        for line_tile in (line_min >> TILE_SHIFT)..=(line_max >> TILE_SHIFT) {
            let line0 = line_tile << TILE_SHIFT;
            // The non-empty runs of the lines of this band of tiles, with their line in the band.
            let mut band = [(0usize, CellRun::EMPTY, 0.0f64); 3 * TILE_SIDE as usize];
            let mut band_len = 0;
            for line in line_min.max(line0)..=line_max.min(line0 + TILE_SIDE - 1) {
                let (cx, cy) = geometry.center_of(frame.cell(0, line));
                let d = frame.swap(cx, cy).1 - line_origin_m;
                match rows.as_ref().and_then(|r| r.runs(d)) {
                    Some(runs) => {
                        for run in runs.into_iter().filter(|r| r.first <= r.last) {
                            band[band_len] = ((line - line0) as usize, run, d);
                            band_len += 1;
                        }
                    }
                    None => {
                        for i in run_min..=run_max {
                            let (delta, switch) = test.delta(i, d);
                            if delta != 0 && !(shadow.is_some() && test.in_free_part(i, d) && shields(i, d)) {
                                let cell = frame.cell(i, line);
                                let delta = switch.delta_for(log_odds_to_steps(grid.log_odds(cell)), delta);
                                grid.add_log_odds(cell, steps_to_log_odds(delta), pool);
                            }
                        }
                    }
                }
            }
            let band = &band[..band_len];
            let Some(runs_lo) = band.iter().map(|(_, r, _)| r.first).min() else {
                continue;
            };
            let runs_hi = band.iter().map(|(_, r, _)| r.last).max().unwrap_or(runs_lo);
            for run_tile in (runs_lo >> TILE_SHIFT)..=(runs_hi >> TILE_SHIFT) {
                let (first0, last0) = (run_tile << TILE_SHIFT, (run_tile << TILE_SHIFT) + TILE_SIDE - 1);
                // Only tiles a run reaches are written (and so copied when shared).
                if !band.iter().any(|(_, r, _)| r.first <= last0 && r.last >= first0) {
                    continue;
                }
                let (tile_x, tile_y) = frame.swap(run_tile, line_tile);
                let Some(mut tile) = grid.tile_writer(tile_x, tile_y, pool) else {
                    continue;
                };
                for &(line, run, d) in band {
                    if run.first <= last0 && run.last >= first0 {
                        let (first, last) = (run.first.max(first0) - first0, run.last.min(last0) - first0);
                        let (first, last) = (first as usize, last as usize);
                        let line = frame.tile_line(line);
                        let keep = match &shadow {
                            Some(profile) if run.free => profile.keep_mask(&test, first0, (first, last), d),
                            _ => u16::MAX,
                        };
                        if keep != u16::MAX {
                            tile.add_run_masked(line, first, last, run.delta, run.switch, keep);
                        } else if run.switch.delta_steps == run.delta {
                            // Runs whose switch changes nothing (the free runs by default) skip
                            // the per-cell choice.
                            tile.add_run(line, first, last, run.delta);
                        } else {
                            tile.add_run_switched(line, first, last, run.delta, run.switch);
                        }
                    }
                }
            }
        }
    }
}

/// The grid seen with its runs along x (rows, as stored) or along y (columns: the grid
/// transposed). Cells are addressed by their index `i` along the run and the index of their line;
/// every formula of the cone stays the same with x and y swapped, to the bit: the products and
/// sums of the per-cell test only trade places (`a + b = b + a` holds in floating point, and
/// the across offset only changes sign).
#[derive(Debug, Clone, Copy)]
struct LineFrame {
    /// Runs along y.
    transposed: bool,
}

impl LineFrame {
    /// `(along the runs, across them)` from `(x, y)`, and back.
    #[inline]
    fn swap<T>(self, a: T, b: T) -> (T, T) {
        if self.transposed { (b, a) } else { (a, b) }
    }

    /// The cell at index `i` along line `line`.
    #[inline]
    fn cell(self, i: i32, line: i32) -> Cell {
        let (ix, iy) = self.swap(i, line);
        Cell::new(ix, iy)
    }

    /// Line `local` of a tile.
    #[inline]
    fn tile_line(self, local: usize) -> TileLine {
        if self.transposed { TileLine::Column(local) } else { TileLine::Row(local) }
    }
}

/// The model's per-cell test: a cell whose centre lies inside the cone (`along > 0`,
/// `across <= along * tan(half)`, `r <= reach`) gains `occupied` on the arc (`z - before <= r <= z - before + depth`)
/// and `free` short of it when near the axis (`across <= along * tan(free part)`). Distances are
/// compared squared (`r^2` against squared thresholds): the same test in exact arithmetic, and
/// without a square root per cell. Coordinates are those of a [`LineFrame`]: along the runs and
/// across them.
struct ConeCellTest {
    /// The apex's coordinate along the runs.
    run_origin_m: f64,
    /// -1 in a transposed frame, where the across offset changes sign, else 1: the signed across
    /// offsets of [`signed_offsets`](Self::signed_offsets) are the world frame's in both.
    across_sign: f64,
    /// The sine and cosine of the cone's axis against the run direction.
    sin: f64,
    cos: f64,
    tan_half: f64,
    tan_free: f64,
    resolution_m: f64,
    /// `reach^2`.
    reach_sq: f64,
    /// `(z - before)^2` where the arc starts; infinite without an echo (no arc), negative when the
    /// arc reaches back to the sensor.
    arc_start_sq: f64,
    occupied: i16,
    /// The arc's increment for cells known free.
    arc_switch: DeltaSwitch,
    free: i16,
    /// The free increment for cells known occupied.
    free_switch: DeltaSwitch,
}

impl ConeCellTest {
    /// The offsets of cell `ix`'s centre from the apex along and across the axis, and squared,
    /// in a line whose centres lie `dy` from the apex across the runs (in a row, `ix` and `dy` are
    /// the cell's x index and the row's y offset; in a column, its y index and the column's x
    /// offset).
    #[inline]
    fn offsets(&self, ix: i32, dy: f64) -> (f64, f64, f64) {
        let (along, across, r_sq) = self.signed_offsets(ix, dy);
        (along, across.abs(), r_sq)
    }

    /// Like [`offsets`](Self::offsets), with the across offset signed (positive left of the axis
    /// in the world frame, in both line frames: the same number to the bit).
    #[inline]
    fn signed_offsets(&self, ix: i32, dy: f64) -> (f64, f64, f64) {
        let dx = (ix as f64 + 0.5) * self.resolution_m - self.run_origin_m;
        let along = self.cos * dx + self.sin * dy;
        let across = self.across_sign * (-self.sin * dx + self.cos * dy);
        (along, across, dx * dx + dy * dy)
    }

    /// The part of the cone cell `ix`'s centre lies in, in the row `dy` above the apex.
    #[inline]
    fn part(&self, ix: i32, dy: f64) -> ConePart {
        let (along, across, r_sq) = self.offsets(ix, dy);
        if !(along > 0.0 && across <= along * self.tan_half && r_sq <= self.reach_sq) {
            ConePart::Outside
        } else if r_sq >= self.arc_start_sq {
            ConePart::Arc
        } else if across <= along * self.tan_free {
            ConePart::Free
        } else {
            ConePart::Outside
        }
    }

    /// Whether the centre lies in the free part of the cone, where [`delta`](Self::delta) gives
    /// the free increment.
    #[inline]
    fn in_free_part(&self, ix: i32, dy: f64) -> bool {
        self.part(ix, dy) == ConePart::Free
    }

    /// Whether the centre lies in the cone's wedge (ignoring its radius).
    #[inline]
    fn in_wedge(&self, ix: i32, dy: f64) -> bool {
        let (along, across, _) = self.offsets(ix, dy);
        along > 0.0 && across <= along * self.tan_half
    }

    /// Whether the centre lies within the cone's reach.
    #[inline]
    fn in_reach(&self, ix: i32, dy: f64) -> bool {
        self.offsets(ix, dy).2 <= self.reach_sq
    }

    /// Whether the centre lies short of the arc.
    #[inline]
    fn short_of_arc(&self, ix: i32, dy: f64) -> bool {
        self.offsets(ix, dy).2 < self.arc_start_sq
    }

    /// Whether the centre lies in the free part of the cone's wedge.
    #[inline]
    fn in_free_wedge(&self, ix: i32, dy: f64) -> bool {
        let (along, across, _) = self.offsets(ix, dy);
        across <= along * self.tan_free
    }

    /// The increment of cell `ix` in the row `dy` above the apex, in fixed-point steps (0 for
    /// untouched cells), with the switch for the cells the map is sure of.
    #[inline]
    fn delta(&self, ix: i32, dy: f64) -> (i16, DeltaSwitch) {
        match self.part(ix, dy) {
            ConePart::Arc => (self.occupied, self.arc_switch),
            ConePart::Free => (self.free, self.free_switch),
            ConePart::Outside => (0, DeltaSwitch::NONE),
        }
    }
}

/// Where a cell centre lies in a reading's cone ([`ConeCellTest::part`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ConePart {
    /// Outside the cone, beyond its reach, or outside the free wedge short of the arc: untouched.
    Outside,
    /// On the arc: occupied evidence.
    Arc,
    /// Short of the arc in the free wedge: free evidence (unless a wall shields it).
    Free,
}

/// Cells `first..=last` of a row that gain `delta` fixed-point steps (empty when `first > last`).
#[derive(Debug, Clone, Copy)]
struct CellRun {
    first: i32,
    last: i32,
    delta: i16,
    /// The increment of the cells the map is sure of.
    switch: DeltaSwitch,
    /// A run of the free part (which walls may shield), not of the arc.
    free: bool,
}

impl CellRun {
    const EMPTY: Self = Self { first: 0, last: -1, delta: 0, switch: DeltaSwitch::NONE, free: false };

    /// An arc run: occupied evidence, less of it for cells known free.
    fn arc(test: &ConeCellTest, first: i32, last: i32) -> Self {
        Self { first, last, delta: test.occupied, switch: test.arc_switch, free: false }
    }

    /// A free run: free evidence, less of it for cells known occupied.
    fn free(test: &ConeCellTest, first: i32, last: i32) -> Self {
        Self { first, last, delta: test.free, switch: test.free_switch, free: true }
    }
}

/// Where [`ShadowProfile::scan`] looks: the lines of the cone's bounding box in a [`LineFrame`],
/// the apex's coordinate across the lines, and the threshold of a shielding cell.
#[derive(Debug, Clone, Copy)]
struct ShadowScan {
    frame: LineFrame,
    lines: (i32, i32),
    line_origin_m: f64,
    above_steps: i16,
}

/// The nearest shielding cell of a cone per bearing (`shadow_log_odds`): the free part's cells
/// the map holds above the threshold, each covering the bearings of its width (a disc of half a
/// cell's diagonal). A cell farther than the nearest shielding cell of its bearing by more than
/// half a cell gains no free evidence. Bearings are binned by the tangent of their angle to the
/// axis, which a division gives without a trigonometric call, over `[-tan(half), tan(half)]`.
struct ShadowProfile {
    /// Per bin, the squared distance beyond which cells are shielded (infinite where nothing
    /// shields).
    beyond_sq: [f64; Self::BINS],
    /// The smallest of `beyond_sq`: nearer cells are never shielded.
    nearest_sq: f64,
    tan_half: f64,
    /// Bins per unit of tangent.
    bins_per_tan: f64,
    resolution_m: f64,
}

impl ShadowProfile {
    /// Bins across the cone: a 30-degree sonar's are 0.47 degrees wide, 3.3 cm at 4 m.
    const BINS: usize = 64;

    fn new(tan_half: f64, resolution_m: f64) -> Self {
        Self {
            beyond_sq: [f64::INFINITY; Self::BINS],
            nearest_sq: f64::INFINITY,
            tan_half,
            bins_per_tan: Self::BINS as f64 / (2.0 * tan_half),
            resolution_m,
        }
    }

    /// The bin of the bearing whose tangent is `u`, clamped to the cone (a cast: no libm floor).
    #[inline]
    fn bin(&self, u: f64) -> usize {
        let b = (u + self.tan_half) * self.bins_per_tan;
        if b > 0.0 { (b as usize).min(Self::BINS - 1) } else { 0 }
    }

    /// Adds a shielding cell whose centre lies `along` and `across` (signed) from the apex,
    /// `r_sq` squared.
    fn add(&mut self, along: f64, across: f64, r_sq: f64) {
        let r = r_sq.sqrt();
        let u = across / along;
        // Half the cell's diagonal seen from the apex, as a tangent: d(tan) = (1 + u^2) d(angle).
        let w = (1.0 + u * u) * std::f64::consts::FRAC_1_SQRT_2 * self.resolution_m / r;
        let beyond = r + 0.5 * self.resolution_m;
        let beyond_sq = beyond * beyond;
        for b in self.bin(u - w)..=self.bin(u + w) {
            self.beyond_sq[b] = self.beyond_sq[b].min(beyond_sq);
        }
        self.nearest_sq = self.nearest_sq.min(beyond_sq);
    }

    /// Whether a cell centre `along` and `across` (signed) from the apex, `r_sq` squared, lies in
    /// a shadow.
    #[inline]
    fn shields(&self, along: f64, across: f64, r_sq: f64) -> bool {
        r_sq > self.nearest_sq && r_sq > self.beyond_sq[self.bin(across / along)]
    }

    /// Whether cell `i` of the line `d` from the apex (in the test's frame) lies in a shadow.
    #[inline]
    fn shields_cell(&self, test: &ConeCellTest, i: i32, d: f64) -> bool {
        let (along, across, r_sq) = test.signed_offsets(i, d);
        self.shields(along, across, r_sq)
    }

    /// The cells `first..=last` (in the tile whose first cell along the line is `first0`) of the
    /// line `d` from the apex that no wall shields, as bits `1 << k`; all bits when none is.
    fn keep_mask(&self, test: &ConeCellTest, first0: i32, (first, last): (usize, usize), d: f64) -> u16 {
        let r_sq = |k: usize| test.offsets(first0 + k as i32, d).2;
        // Along a line the distance to the apex is largest at an end of the run.
        if r_sq(first).max(r_sq(last)) <= self.nearest_sq {
            return u16::MAX;
        }
        let mut keep = u16::MAX;
        for k in first..=last {
            if self.shields_cell(test, first0 + k as i32, d) {
                keep &= !(1 << k);
            }
        }
        keep
    }

    /// The profile of the cells of the free part the map holds above `scan.above_steps`, read from
    /// `grid` line by line over the runs `rows` cuts (per cell where it cannot); `None` when no
    /// cell shields.
    fn scan(grid: &OccupancyGrid, test: &ConeCellTest, rows: &ConeRows, scan: ShadowScan) -> Option<Self> {
        let geometry = *grid.geometry();
        let frame = scan.frame;
        let mut profile = Self::new(test.tan_half, test.resolution_m);
        for line in scan.lines.0..=scan.lines.1 {
            let (cx, cy) = geometry.center_of(frame.cell(0, line));
            let d = frame.swap(cx, cy).1 - scan.line_origin_m;
            let (first, last, per_cell) = match rows.runs(d) {
                Some(runs) => (runs[1].first, runs[1].last, false),
                None => (rows.ix_range.0, rows.ix_range.1, true),
            };
            let mut i = first;
            while i <= last {
                let tile_i = i >> TILE_SHIFT;
                let end = last.min((tile_i << TILE_SHIFT) + TILE_SIDE - 1);
                let (tile_x, tile_y) = frame.swap(tile_i, line >> TILE_SHIFT);
                let cells = grid.tile_steps(tile_x, tile_y);
                for j in i..=end {
                    let (ix, iy) = frame.swap(j, line);
                    let local = ((iy & (TILE_SIDE - 1)) * TILE_SIDE + (ix & (TILE_SIDE - 1))) as usize;
                    if cells[local] > scan.above_steps && (!per_cell || test.in_free_part(j, d)) {
                        let (along, across, r_sq) = test.signed_offsets(j, d);
                        profile.add(along, across, r_sq);
                    }
                }
                i = end + 1;
            }
        }
        profile.nearest_sq.is_finite().then_some(profile)
    }
}

/// Cuts a row of a cone narrower than a half plane into at most three runs (occupied, free,
/// occupied) without testing every cell. "Row" is meant in the [`LineFrame`] of the test: a line
/// of cells along the runs, a column of the grid when the frame is transposed. Along a row the wedge, the reach disc, the disc short of
/// the arc and the free wedge are each an interval, whose ends follow from the geometry (a chord, an
/// edge crossing). Hand-written because this is the map update's hot path (three quarters of a
/// filter step), and a per-cell test was most of it.
///
/// The runs equal the per-cell test's ([`ConeCellTest::delta`]) exactly: an end that falls within
/// `1e-3` cells of a cell centre is decided by the per-cell test itself, and every other centre is
/// so far from the boundary (`1e-3` cells, against rounding errors of at most a few `1e-6` cells,
/// the worst in a chord near tangency, where the square root amplifies them) that both agree; rows
/// where an edge runs nearly along the row are left to the per-cell test. A property test compares
/// the grids bit for bit.
struct ConeRows<'a> {
    test: &'a ConeCellTest,
    /// The wedge's edges as half-planes `a * dx >= b * dy`, one `(a, b)` per edge.
    wedge: [(f64, f64); 2],
    /// The free part's edges, when it is narrower than the wedge.
    free_wedge: Option<[(f64, f64); 2]>,
    ix_range: (i32, i32),
    inv_resolution: f64,
}

impl<'a> ConeRows<'a> {
    /// Cones at least this wide (half opening) are not cut into runs: two half-planes describe the
    /// wedge only when it is narrower than a half plane.
    const MAX_HALF_OPENING_RAD: f64 = 0.49 * std::f64::consts::PI;
    /// How close (in cells) a run's end may come to a cell centre before the per-cell test decides.
    const TIE_CELLS: f64 = 1e-3;
    /// Edges closer than this (as the sine of their angle to the row) to the row direction are left
    /// to the per-cell test.
    const MIN_EDGE_SINE: f64 = 1e-6;
    /// Rows whose squared half chord is below minus this (in m^2) miss the disc for sure.
    const CHORD_SLACK_M2: f64 = 1e-9;

    /// `half` and `free_half` are the sine and cosine of the half openings of the wedge and of its
    /// free part (when narrower); `ix_range` bounds the cells considered (the cone's bounding box).
    fn new(test: &'a ConeCellTest, half: (f64, f64), free_half: Option<(f64, f64)>, ix_range: (i32, i32)) -> Self {
        Self {
            test,
            wedge: Self::edges(test, half),
            free_wedge: free_half.map(|h| Self::edges(test, h)),
            ix_range,
            inv_resolution: 1.0 / test.resolution_m,
        }
    }

    /// The half-planes of the wedge whose half opening has sine and cosine `(sh, ch)`, around the
    /// test's axis: a point `d` lies inside when it is right of the left edge `e1`
    /// (`e1y * dx >= e1x * dy`) and left of the right edge `e2` (`-e2y * dx >= -e2x * dy`). The
    /// edges' directions come from the sums of angles (a rounding apart from `sin_cos` of the
    /// edge's angle: the ends they give are checked near ties, see [`ConeRows`]).
    fn edges(test: &ConeCellTest, (sh, ch): (f64, f64)) -> [(f64, f64); 2] {
        let (s, c) = (test.sin, test.cos);
        let (s1, c1) = (s * ch + c * sh, c * ch - s * sh);
        let (s2, c2) = (s * ch - c * sh, c * ch + s * sh);
        [(s1, c1), (-s2, -c2)]
    }

    /// The runs of the row whose centres lie `dy` above the apex; `None` when the row must go cell
    /// by cell (an edge nearly along the row).
    fn runs(&self, dy: f64) -> Option<[CellRun; 3]> {
        let t = self.test;
        let (w0, w1) = self.wedge_cells(&self.wedge, dy, |ix| t.in_wedge(ix, dy))?;
        let (r0, r1) = self.chord_cells(t.reach_sq, dy, |ix| t.in_reach(ix, dy));
        let (i0, i1) = (w0.max(r0).max(self.ix_range.0), w1.min(r1).min(self.ix_range.1));
        let mut runs = [CellRun::EMPTY; 3];
        if i0 > i1 {
            return Some(runs);
        }
        let (k0, k1) = self.chord_cells(t.arc_start_sq, dy, |ix| t.short_of_arc(ix, dy));
        if k0 > k1 {
            runs[0] = CellRun::arc(t, i0, i1);
            return Some(runs);
        }
        let (f0, f1) = match &self.free_wedge {
            Some(edges) => self.wedge_cells(edges, dy, |ix| t.in_free_wedge(ix, dy))?,
            None => (i0, i1),
        };
        runs[0] = CellRun::arc(t, i0, i1.min(k0 - 1));
        runs[1] = CellRun::free(t, i0.max(k0).max(f0), i1.min(k1).min(f1));
        runs[2] = CellRun::arc(t, i0.max(k1 + 1), i1);
        Some(runs)
    }

    /// The cells between a wedge's two edges; `None` when an edge runs nearly along the row.
    fn wedge_cells(&self, edges: &[(f64, f64); 2], dy: f64, inside: impl Fn(i32) -> bool) -> Option<(i32, i32)> {
        let (mut lo, mut hi) = (self.ix_range.0, self.ix_range.1);
        for &(a, b) in edges {
            // a * dx >= b * dy: a lower bound on dx when a > 0, an upper bound when a < 0.
            if a >= Self::MIN_EDGE_SINE {
                lo = lo.max(self.boundary_cell(b * dy / a, 1, &inside));
            } else if a <= -Self::MIN_EDGE_SINE {
                hi = hi.min(self.boundary_cell(b * dy / a, -1, &inside));
            } else {
                return None;
            }
        }
        Some((lo, hi))
    }

    /// The cells of the row inside the disc of squared radius `radius_sq` around the apex (empty
    /// when the row misses it, all for an infinite radius).
    fn chord_cells(&self, radius_sq: f64, dy: f64, inside: impl Fn(i32) -> bool) -> (i32, i32) {
        let half_chord_sq = radius_sq - dy * dy;
        if half_chord_sq < -Self::CHORD_SLACK_M2 {
            return (1, 0);
        }
        let half_chord = half_chord_sq.max(0.0).sqrt();
        (self.boundary_cell(-half_chord, 1, &inside), self.boundary_cell(half_chord, -1, &inside))
    }

    /// The position (in cells: cell `ix`'s centre is at `ix`) of the point `dx` right of the apex,
    /// clamped to just outside the considered cells.
    #[inline]
    fn position(&self, dx: f64) -> f64 {
        let (lo, hi) = (self.ix_range.0 as f64 - 1.5, self.ix_range.1 as f64 + 1.5);
        ((self.test.run_origin_m + dx) * self.inv_resolution - 0.5).clamp(lo, hi)
    }

    /// The cell next to the point `dx` right of the apex on the side `toward`: +1 gives the first
    /// cell whose centre lies at or right of it, -1 the last at or left of it. A centre on the point
    /// (within `TIE_CELLS`) is decided by `inside`.
    #[inline]
    fn boundary_cell(&self, dx: f64, toward: i32, inside: impl Fn(i32) -> bool) -> i32 {
        let u = self.position(dx);
        let nearest = round_to_integer(u);
        let n = nearest as i32;
        if (u - nearest).abs() <= Self::TIE_CELLS {
            if inside(n) { n } else { n + toward }
        } else if (nearest - u) * toward as f64 > 0.0 {
            n
        } else {
            n + toward
        }
    }
}

/// The integer nearest to `u` (ties to even), for `|u| < 2^51`: adding and subtracting 1.5 * 2^52
/// leaves no fraction bits. Written out because `f64::round` and `floor` are libm calls on the x86-64
/// baseline these builds target (no SSE4.1), and this is the map update's inner loop.
#[inline]
fn round_to_integer(u: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    (u + SHIFT) - SHIFT
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::CellGeometry;
    use crate::occupancy_grid::GridConfig;

    /// The model of the hand-computed tests.
    fn setup_config() -> InverseSonarConfig {
        InverseSonarConfig {
            occupied_log_odds: 1.0,
            free_log_odds: -0.5,
            obstacle_depth_m: 0.1,
            arc_before_range_m: 0.05,
            free_cone_fraction: 0.5,
            no_echo_clear_m: 0.6,
            confirmed_no_echo_clear_m: Some(1.0),
            known_free_arc_factor: 0.25,
            known_free_log_odds: -0.8,
            known_occupied_free_factor: 0.5,
            known_occupied_log_odds: 1.5,
            shadow_log_odds: None,
        }
    }

    fn setup() -> (OccupancyGrid, InverseSonarModel, SonarMount, TilePool) {
        let grid = OccupancyGrid::new(&GridConfig { resolution_m: 0.1, ..GridConfig::default() });
        let model = InverseSonarModel::new(&setup_config());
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

    /// The same reading with the band beginning at the range (the default; the hand-computed
    /// tests above centre it on the range): the arc is `0.55 <= r <= 0.65`, so cells 0..=4 (r <= 0.45) are free, cells 5 and 6 (r = 0.55, 0.65) on
    /// the arc, cell 7 (r = 0.75) untouched. With an echo at 0.58 instead, cell 5 (0.55 < 0.58) is
    /// short of the arc and free: a centred band (0.53..0.63) would have marked it occupied.
    #[test]
    fn a_shifted_band_lies_beyond_the_range() {
        let (mut g, _, mount, pool) = setup();
        let model = InverseSonarModel::new(&InverseSonarConfig { arc_before_range_m: 0.0, ..setup_config() });
        let pose = Pose2::new(0.0, 0.05, 0.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.55 }, &pool);
        let row: Vec<f32> = (0..=7).map(|ix| g.log_odds(Cell::new(ix, 0))).collect();
        assert_eq!(row, [-0.5, -0.5, -0.5, -0.5, -0.5, 1.0, 1.0, 0.0]);
        let (mut g, _, _, _) = setup();
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.58 }, &pool);
        let row: Vec<f32> = (0..=7).map(|ix| g.log_odds(Cell::new(ix, 0))).collect();
        assert_eq!(row, [-0.5, -0.5, -0.5, -0.5, -0.5, -0.5, 1.0, 0.0]);
        let centred = InverseSonarModel::new(&setup_config());
        let (mut g, _, _, _) = setup();
        centred.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.58 }, &pool);
        assert_eq!(g.log_odds(Cell::new(5, 0)), 1.0);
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

    /// The grid of `setup` after echoes at `ranges_m`, in turn, from (0, 0.05) facing +x.
    fn after_echoes(ranges_m: &[f64]) -> OccupancyGrid {
        after_echoes_with(&setup_config(), ranges_m)
    }

    /// Like [`after_echoes`] with another model.
    fn after_echoes_with(config: &InverseSonarConfig, ranges_m: &[f64]) -> OccupancyGrid {
        let (mut g, _, mount, pool) = setup();
        let model = InverseSonarModel::new(config);
        for &range_m in ranges_m {
            model.integrate(&mut g, &Pose2::new(0.0, 0.05, 0.0), &mount, SonarReading::Echo { range_m }, &pool);
        }
        g
    }

    /// `known_free_arc_factor` 0.25 below -0.8 in `setup`: an arc cell known free gains 0.25
    /// instead of 1.0. Two readings at 1.05 m clear the axis cells 0..=9 to -1.0 (below -0.8);
    /// then an echo at 0.55 m puts cell 5 on the arc: -1.0 + 0.25 = -0.75. One clearing pass
    /// leaves cell 5 at -0.5, not known free, so the arc adds the full 1.0 (0.5).
    #[test]
    fn arc_cells_known_free_gain_less() {
        assert_eq!(after_echoes(&[1.05, 1.05]).log_odds(Cell::new(5, 0)), -1.0);
        let g = after_echoes(&[1.05, 1.05, 0.55]);
        assert_eq!(g.log_odds(Cell::new(5, 0)), -0.75);
        assert_eq!(g.log_odds(Cell::new(4, 0)), -1.5, "short of the arc: free evidence as always");
        assert_eq!(after_echoes(&[1.05, 0.55]).log_odds(Cell::new(5, 0)), 0.5);
    }

    /// `known_occupied_free_factor` 0.5 above 1.5 in `setup`: a cell the map holds for occupied
    /// loses half the free evidence. Two echoes at 0.55 m put cell 5 at 2.0 (above 1.5); an echo
    /// at 1.05 m then clears it by 0.25 to 1.75, while cell 4 (at -1.0) loses the full 0.5. After
    /// one echo at 0.55 m cell 5 holds 1.0, not known occupied: 1.0 - 0.5 = 0.5.
    #[test]
    fn free_cells_known_occupied_lose_less() {
        assert_eq!(after_echoes(&[0.55, 0.55]).log_odds(Cell::new(5, 0)), 2.0);
        let g = after_echoes(&[0.55, 0.55, 1.05]);
        assert_eq!(g.log_odds(Cell::new(5, 0)), 1.75);
        assert_eq!(g.log_odds(Cell::new(4, 0)), -1.5);
        assert_eq!(after_echoes(&[0.55, 1.05]).log_odds(Cell::new(5, 0)), 0.5);
    }

    /// On the thresholds themselves neither rule acts: with `known_free_log_odds` -1.0, cell 5 at
    /// exactly -1.0 (two clearing readings) gains the full 1.0 on the arc (0.0); with
    /// `known_occupied_log_odds` 2.0, cell 5 at exactly 2.0 (two echoes) loses the full 0.5 (1.5).
    #[test]
    fn cells_on_a_threshold_get_the_full_evidence() {
        let config = InverseSonarConfig { known_free_log_odds: -1.0, known_occupied_log_odds: 2.0, ..setup_config() };
        let cell_5_after = |ranges_m: &[f64]| after_echoes_with(&config, ranges_m).log_odds(Cell::new(5, 0));
        assert_eq!(cell_5_after(&[1.05, 1.05, 0.55]), 0.0);
        assert_eq!(cell_5_after(&[0.55, 0.55, 1.05]), 1.5);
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

    /// Sensor at (0, 0.05) facing +x, 0.1 m cells: after a no-echo reading a second one clears
    /// the axis cells to `confirmed_no_echo_clear_m` (1.0: centres 0.05 to 0.95 m), not 0.6 m,
    /// capped at the sonar's range (0.8 m: centres to 0.75 m); an echo ignores the flag.
    #[test]
    fn a_no_echo_after_a_no_echo_clears_to_the_confirmed_distance() {
        let (_, model, mount, pool) = setup();
        let pose = Pose2::new(0.0, 0.05, 0.0);
        let axis_after = |mount: &SonarMount, reading: SonarReading, before: bool| {
            let mut g = OccupancyGrid::new(&GridConfig { resolution_m: 0.1, ..GridConfig::default() });
            model.integrate_after(&mut g, &pose, mount, reading, before, &pool);
            (0..12).map(|ix| g.log_odds(Cell::new(ix, 0))).collect::<Vec<_>>()
        };
        let cleared = |n: usize| (0..12).map(|ix| if ix < n { -0.5 } else { 0.0 }).collect::<Vec<f32>>();
        assert_eq!(axis_after(&mount, SonarReading::NoEcho, false), cleared(6));
        assert_eq!(axis_after(&mount, SonarReading::NoEcho, true), cleared(10));
        let short = SonarMount { max_range_m: 0.8, ..mount };
        assert_eq!(axis_after(&short, SonarReading::NoEcho, true), cleared(8));
        let echo = SonarReading::Echo { range_m: 0.55 };
        assert_eq!(axis_after(&mount, echo, true), axis_after(&mount, echo, false));
        // An echo beyond the range clears as a no-echo does.
        assert_eq!(axis_after(&short, SonarReading::Echo { range_m: 0.9 }, true), cleared(8));
        // Unset, a second no-echo clears as far as a lone one.
        let unset = InverseSonarModel::new(&InverseSonarConfig { confirmed_no_echo_clear_m: None, ..setup_config() });
        let mut g = OccupancyGrid::new(&GridConfig { resolution_m: 0.1, ..GridConfig::default() });
        unset.integrate_after(&mut g, &pose, &mount, SonarReading::NoEcho, true, &pool);
        assert_eq!((0..12).map(|ix| g.log_odds(Cell::new(ix, 0))).collect::<Vec<_>>(), cleared(6));
        // An echo at or beyond the range is no echo.
        assert!(SonarReading::Echo { range_m: 4.0 }.is_no_echo(4.0));
        assert!(!SonarReading::Echo { range_m: 3.99 }.is_no_echo(4.0));
        assert!(SonarReading::NoEcho.is_no_echo(4.0));
    }

    /// The model's definition, cell by cell over a square around the sensor: the bounding box,
    /// the row spans and the tile-wise writes must give the very same grid.
    #[allow(clippy::too_many_arguments)]
    fn reference_integrate(
        config: &InverseSonarConfig,
        model: &InverseSonarModel,
        grid: &mut OccupancyGrid,
        pose: &Pose2,
        mount: &SonarMount,
        reading: SonarReading,
        no_echo_before: bool,
        pool: &TilePool,
    ) {
        let echo_m = reading.range_m().filter(|&z| z < mount.max_range_m);
        let clear_m = match config.confirmed_no_echo_clear_m {
            Some(confirmed) if no_echo_before => confirmed,
            _ => config.no_echo_clear_m,
        };
        let reach_m = match echo_m {
            Some(z) => z + model.arc_beyond_m,
            None => clear_m.min(mount.max_range_m),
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
        // The thresholds hold in the grid's fixed-point steps.
        let known_free = steps_to_log_odds(log_odds_to_steps(config.known_free_log_odds as f32));
        let known_occupied = steps_to_log_odds(log_odds_to_steps(config.known_occupied_log_odds as f32));
        let scaled = |log_odds: f64, factor: f64| log_odds_to_steps((log_odds * factor) as f32);
        let arc_start_m = echo_m.map(|z| z - model.arc_before_m);
        let on_arc = |r_sq: f64| arc_start_m.is_some_and(|start| start <= 0.0 || r_sq >= start * start);
        let cells = || (min.iy..=max.iy).flat_map(move |iy| (min.ix..=max.ix).map(move |ix| Cell::new(ix, iy)));
        // The cell's offsets along and across (signed, left positive) the axis and squared
        // distance, when its centre lies in the cone.
        let in_cone = |cell: Cell| {
            let (cx, cy) = geometry.center_of(cell);
            let (dx, dy) = (cx - pose.x_m, cy - pose.y_m);
            let along = c * dx + s * dy;
            let across = -s * dx + c * dy;
            let r_sq = dx * dx + dy * dy;
            (along > 0.0 && across.abs() <= along * tan_half && r_sq <= reach_m * reach_m)
                .then_some((along, across, r_sq))
        };
        // Every cell of the free part held above the threshold before this reading shields.
        let mut shadow = None;
        if let Some(above) = config.shadow_log_odds.filter(|_| half < ConeRows::MAX_HALF_OPENING_RAD) {
            let above = steps_to_log_odds(log_odds_to_steps(above as f32));
            let mut profile = ShadowProfile::new(tan_half, geometry.resolution_m());
            for cell in cells() {
                if let Some((along, across, r_sq)) = in_cone(cell)
                    && !on_arc(r_sq)
                    && across.abs() <= along * tan_free
                    && grid.log_odds(cell) > above
                {
                    profile.add(along, across, r_sq);
                }
            }
            shadow = Some(profile);
        }
        for cell in cells() {
            {
                let Some((along, across, r_sq)) = in_cone(cell) else {
                    continue;
                };
                // On the arc: z - before <= r (r <= z - before + depth = reach holds already).
                let value = grid.log_odds(cell);
                let delta = match arc_start_m {
                    _ if on_arc(r_sq) => {
                        if value < known_free {
                            scaled(config.occupied_log_odds, config.known_free_arc_factor)
                        } else {
                            model.occupied
                        }
                    }
                    _ if across.abs() <= along * tan_free => {
                        if shadow.as_ref().is_some_and(|p| p.shields(along, across, r_sq)) {
                            continue;
                        }
                        if value > known_occupied {
                            scaled(config.free_log_odds, config.known_occupied_free_factor)
                        } else {
                            model.free
                        }
                    }
                    _ => continue,
                };
                grid.add_log_odds(cell, steps_to_log_odds(delta), pool);
            }
        }
    }

    /// Integrates `readings` in turn `passes` times into two grids, by `integrate` and by the
    /// reference, and compares them bit for bit over a square of 5 m around the sensor.
    fn integrate_equals_the_reference(
        model_config: &InverseSonarConfig,
        pose: &Pose2,
        mount: &SonarMount,
        readings: &[SonarReading],
        resolution_m: f64,
        passes: usize,
    ) -> Result<(), proptest::test_runner::TestCaseError> {
        let model = InverseSonarModel::new(model_config);
        let config = GridConfig { resolution_m, ..GridConfig::default() };
        let pool = TilePool::new(64);
        let (mut fast, mut slow) = (OccupancyGrid::new(&config), OccupancyGrid::new(&config));
        for _ in 0..passes {
            let mut no_echo_before = false;
            for &reading in readings {
                model.integrate_after(&mut fast, pose, mount, reading, no_echo_before, &pool);
                reference_integrate(model_config, &model, &mut slow, pose, mount, reading, no_echo_before, &pool);
                no_echo_before = reading.is_no_echo(mount.max_range_m);
            }
        }
        let g = CellGeometry::new(resolution_m);
        let (lo, hi) = (g.cell_of(pose.x_m - 5.0, pose.y_m - 5.0), g.cell_of(pose.x_m + 5.0, pose.y_m + 5.0));
        for iy in lo.iy..=hi.iy {
            for ix in lo.ix..=hi.ix {
                let cell = Cell::new(ix, iy);
                proptest::prop_assert_eq!(
                    fast.log_odds(cell).to_bits(),
                    slow.log_odds(cell).to_bits(),
                    "cell {:?}",
                    cell
                );
            }
        }
        Ok(())
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]
        #[test]
        fn runs_match_the_cell_by_cell_definition(
            x in -3.0f64..3.0, y in -3.0f64..3.0, yaw in -7.0f64..7.0,
            range in 0.0f64..4.5, no_echo in proptest::bool::ANY, longer_first_m in 0.0f64..1.0,
            opening_deg in 5.0f64..200.0, fraction in 0.0f64..=1.0, depth in 0.0f64..0.3,
            before_share in 0.0f64..=1.0,
            clear in 0.0f64..3.0, confirmed_clear in proptest::option::of(0.0f64..4.5), passes in 1usize..=6, known_free in 0.0f64..=1.0,
            known_free_below in -2.5f64..0.5, known_occupied in 0.0f64..=1.0,
            known_occupied_above in -0.5f64..4.0, shadow in proptest::option::of(0.1f64..3.4),
            resolution in proptest::sample::select(vec![0.025, 0.05, 0.1]),
        ) {
            let config = InverseSonarConfig {
                free_cone_fraction: fraction,
                obstacle_depth_m: depth,
                arc_before_range_m: depth * before_share,
                no_echo_clear_m: clear,
                confirmed_no_echo_clear_m: confirmed_clear,
                known_free_arc_factor: known_free,
                known_free_log_odds: known_free_below,
                known_occupied_free_factor: known_occupied,
                known_occupied_log_odds: known_occupied_above,
                shadow_log_odds: shadow,
                ..InverseSonarConfig::default()
            };
            let mount = SonarMount { opening_rad: opening_deg.to_radians(), max_range_m: 4.0, ..SonarMount::default() };
            let reading = if no_echo { SonarReading::NoEcho } else { SonarReading::Echo { range_m: range } };
            // A longer echo first clears cells that the reading's arc then finds free (where
            // `known_free_arc_factor` acts), and in the next pass clears the arcs the reading left
            // (where `known_occupied_free_factor` acts). Up to six passes: 6 x 0.9 and 6 x -0.4 pass
            // the clamp limits 3.5 and -2. Openings of 180 degrees and more bound the rows by the
            // disc alone.
            // A no-echo reading comes twice: the second is confirmed.
            let readings = [SonarReading::Echo { range_m: range + longer_first_m }, reading, reading];
            integrate_equals_the_reference(&config, &Pose2::new(x, y, yaw), &mount, &readings, resolution, passes)?;
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]
        /// Poses that put the run ends exactly on cell centres: the sensor on a cell centre or
        /// corner, yaws along the grid, its diagonals, or with an edge along the rows, and ranges of
        /// whole half cells, so that ties and the rows left to the per-cell test are exercised.
        #[test]
        fn runs_match_the_definition_on_grid_aligned_poses(
            kx in -8i32..8, ky in -8i32..8, quarter in -8i32..8,
            edge_along_row in proptest::sample::select(vec![-1.0, 0.0, 1.0]),
            opening_deg in proptest::sample::select(vec![5.0, 15.0, 30.0, 90.0, 170.0]),
            half_cells in 0i32..60, no_echo in proptest::bool::ANY,
            fraction in proptest::sample::select(vec![0.0, 0.5, 1.0]),
            resolution in proptest::sample::select(vec![0.025, 0.05, 0.1]),
            centred in proptest::bool::ANY, shadow in proptest::option::of(0.1f64..3.4),
            longer_first_half_cells in 0i32..20, passes in 1usize..=3,
        ) {
            let half = 0.5 * f64::to_radians(opening_deg);
            let yaw = quarter as f64 * std::f64::consts::FRAC_PI_4 + edge_along_row * half;
            // The default band `[z, z + depth]`, or the centred one that replays of older
            // recordings use.
            let arc_before_range_m = if centred { 0.04 } else { 0.0 };
            let config = InverseSonarConfig {
                free_cone_fraction: fraction,
                arc_before_range_m,
                shadow_log_odds: shadow,
                ..InverseSonarConfig::default()
            };
            let mount = SonarMount { opening_rad: opening_deg.to_radians(), max_range_m: 4.0, ..SonarMount::default() };
            let range = half_cells as f64 * 0.5 * resolution;
            let reading = if no_echo { SonarReading::NoEcho } else { SonarReading::Echo { range_m: range } };
            let pose = Pose2::new(kx as f64 * 0.5 * resolution, ky as f64 * 0.5 * resolution, yaw);
            // A longer echo before the reading, over passes: the reading's arcs and the longer
            // one's lie in each other's free parts, so walls shield, in the rows left to the
            // per-cell test too.
            let longer = SonarReading::Echo { range_m: range + longer_first_half_cells as f64 * 0.5 * resolution };
            integrate_equals_the_reference(&config, &pose, &mount, &[longer, reading, reading], resolution, passes)?;
        }
    }

    /// The setup with a model shielding behind cells above 2.0 and cell (3, 0) (centre 0.35 m ahead
    /// of the sensor, on the axis) at `wall_log_odds`; the sensor at (0, 0.05) facing +x.
    fn wall_in_cell_3(
        free_cone_fraction: f64,
        wall_log_odds: f32,
    ) -> (OccupancyGrid, InverseSonarModel, SonarMount, TilePool, Pose2) {
        let (mut g, _, mount, pool) = setup();
        let model = InverseSonarModel::new(&InverseSonarConfig {
            shadow_log_odds: Some(2.0),
            free_cone_fraction,
            ..setup_config()
        });
        g.reserve_cells(Cell::new(0, 0), Cell::new(3, 0));
        assert!(g.add_log_odds(Cell::new(3, 0), wall_log_odds, &pool));
        (g, model, mount, pool, Pose2::new(0.0, 0.05, 0.0))
    }

    /// Sensor at (0, 0.05) facing +x, echo at 0.75 m: the arc is 0.70 <= r <= 0.80, so on the axis
    /// row cells 0..=6 are free and cell 7 is on the arc. A wall the map holds at 3.0 in cell 3
    /// (r = 0.35) shields the cells beyond 0.40: cells 4..=6 keep their 0. The wall takes the free
    /// evidence a known occupied cell gets (-0.5 x 0.5), the arc its +1.
    #[test]
    fn a_sure_wall_shields_the_free_cells_behind_it() {
        let (mut g, model, mount, pool, pose) = wall_in_cell_3(0.5, 3.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.75 }, &pool);
        for ix in 0..=2 {
            assert_eq!(g.log_odds(Cell::new(ix, 0)), -0.5, "cell {ix}");
        }
        assert_eq!(g.log_odds(Cell::new(3, 0)), 2.75);
        for ix in 4..=6 {
            assert_eq!(g.log_odds(Cell::new(ix, 0)), 0.0, "cell {ix}");
        }
        assert_eq!(g.log_odds(Cell::new(7, 0)), 1.0);
    }

    /// The shadow covers the bearings of the wall's width only. With the whole cone free and an
    /// echo at 1.55 m, the wall in cell 3 (centre 0.35 m ahead on the axis) covers the tangents
    /// within 0.1 x 0.707 / 0.35 = 0.202 of the axis. Cell (7, 2), centre (0.75, 0.25), lies at
    /// 0.20 / 0.75 = 0.267 (inside the 15-degree cone, tan = 0.268): it is cleared. Cells (10, 0)
    /// and (10, 1), at tangents 0 and 0.095 and 1.05 m, are shielded.
    #[test]
    fn the_shadow_covers_only_the_walls_bearings() {
        let (mut g, model, mount, pool, pose) = wall_in_cell_3(1.0, 3.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 1.55 }, &pool);
        assert_eq!(g.log_odds(Cell::new(7, 2)), -0.5);
        assert_eq!(g.log_odds(Cell::new(10, 0)), 0.0);
        assert_eq!(g.log_odds(Cell::new(10, 1)), 0.0);
        // Nearer than the wall on its bearings: cleared.
        assert_eq!(g.log_odds(Cell::new(2, 0)), -0.5);
    }

    /// A wall at or below the threshold shields nothing: with it at 2.0 (not above 2.0) the cells
    /// behind it are cleared as without the option.
    #[test]
    fn a_wall_at_the_threshold_shields_nothing() {
        let (mut g, model, mount, pool, pose) = wall_in_cell_3(0.5, 2.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.75 }, &pool);
        assert_eq!(g.log_odds(Cell::new(3, 0)), 1.75);
        for ix in 4..=6 {
            assert_eq!(g.log_odds(Cell::new(ix, 0)), -0.5, "cell {ix}");
        }
    }

    /// A wrong wall wears down: at 2.25 it shields the first reading and falls to 2.0, so the
    /// second reading clears behind it (and takes it to 1.75).
    #[test]
    fn a_wall_worn_below_the_threshold_lets_the_cone_through() {
        let (mut g, model, mount, pool, pose) = wall_in_cell_3(0.5, 2.25);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.75 }, &pool);
        assert_eq!(g.log_odds(Cell::new(3, 0)), 2.0);
        assert_eq!(g.log_odds(Cell::new(5, 0)), 0.0);
        model.integrate(&mut g, &pose, &mount, SonarReading::Echo { range_m: 0.75 }, &pool);
        assert_eq!(g.log_odds(Cell::new(3, 0)), 1.75);
        for ix in 4..=6 {
            assert_eq!(g.log_odds(Cell::new(ix, 0)), -0.5, "cell {ix}");
        }
    }

    /// A no-echo reading is shielded too: a confirmed no-echo clears to 1.0 m, but not behind a
    /// wall at 0.35 m.
    #[test]
    fn a_sure_wall_stops_the_clearing_of_a_no_echo() {
        let (mut g, model, mount, pool, pose) = wall_in_cell_3(0.5, 3.0);
        model.integrate_after(&mut g, &pose, &mount, SonarReading::NoEcho, true, &pool);
        assert_eq!(g.log_odds(Cell::new(2, 0)), -0.5);
        for ix in 4..=9 {
            assert_eq!(g.log_odds(Cell::new(ix, 0)), 0.0, "cell {ix}");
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
