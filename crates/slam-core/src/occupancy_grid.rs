//! The tiled log-odds occupancy grid: unbounded, growing as the robot explores, with tiles shared
//! copy-on-write between particles.

use crate::cell::{Cell, CellGeometry};
use crate::tile::{
    SharedTile, TILE_CELLS, TILE_SHIFT, TILE_SIDE, Tile, TilePool, log_odds_to_steps, steps_to_log_odds,
};
use serde::{Deserialize, Serialize};

/// Configuration of an occupancy grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridConfig {
    /// Side length of a cell in metres (default 0.05).
    pub resolution_m: f64,
    /// A cell whose occupancy probability is above this is occupied (default 0.65, as map_server).
    pub occupied_probability: f64,
    /// A cell whose occupancy probability is below this is free (default 0.35).
    pub free_probability: f64,
    /// Lower clamp of a cell's log-odds (default -2.0, p = 0.12): a free cell can become a wall again
    /// after a couple of hits. Cells hold log-odds in steps of 1/1024 in 16 bits, so the clamp range
    /// must lie within +-31.
    pub min_log_odds: f64,
    /// Upper clamp of a cell's log-odds (default 3.5, p = 0.97).
    pub max_log_odds: f64,
}

impl Default for GridConfig {
    fn default() -> Self {
        Self {
            resolution_m: 0.05,
            occupied_probability: 0.65,
            free_probability: 0.35,
            min_log_odds: -2.0,
            max_log_odds: 3.5,
        }
    }
}

/// The log-odds of a probability: `ln(p / (1 - p))`.
pub fn log_odds(probability: f64) -> f64 {
    (probability / (1.0 - probability)).ln()
}

/// The probability of a log-odds value: `1 - 1 / (1 + exp(l))` (report eq. 2).
pub fn probability(log_odds: f64) -> f64 {
    1.0 - 1.0 / (1.0 + log_odds.exp())
}

/// What the map believes about a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellState {
    /// Not observed enough to say (probability between the free and occupied thresholds).
    Unknown,
    /// Probability below the free threshold.
    Free,
    /// Probability above the occupied threshold.
    Occupied,
}

/// An occupancy grid in log-odds form (report 2.4) stored in 16 x 16 tiles of 16-bit fixed-point
/// cells (steps of 1/1024: values written are rounded to them).
///
/// The tiles cover a rectangle of tile coordinates that grows on demand; cells outside it, or in a
/// tile never written, read as unknown (log-odds 0). Cloning a grid (or [`assign_from`]) shares all
/// tiles; the first write to a shared tile copies just that tile.
///
/// [`assign_from`]: OccupancyGrid::assign_from
#[derive(Clone)]
pub struct OccupancyGrid {
    geometry: CellGeometry,
    occupied_above: f32,
    /// `occupied_above` in fixed-point steps ([`occupied_above_steps`]), for [`OccupiedCells`].
    occupied_above_steps: i32,
    free_below: f32,
    /// The clamp range in fixed-point steps.
    min_steps: i16,
    max_steps: i16,
    /// Tile coordinates of `tiles[0]`.
    tile_x0: i32,
    tile_y0: i32,
    /// Size of the tile rectangle in tiles.
    tiles_w: i32,
    tiles_h: i32,
    tiles: Vec<Option<SharedTile>>,
}

/// A second increment for the cells of a run whose value (in fixed-point steps) lies in
/// `min_steps..=max_steps`: the inverse sonar model gives cells the map is sure of less evidence
/// against what it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeltaSwitch {
    /// Lowest value selected.
    pub min_steps: i16,
    /// Highest value selected.
    pub max_steps: i16,
    /// The increment of the selected cells.
    pub delta_steps: i16,
}

impl DeltaSwitch {
    /// Selects no cell.
    pub const NONE: Self = Self { min_steps: 1, max_steps: 0, delta_steps: 0 };

    /// The increment of a cell holding `value`: the switch's when selected, else `default_steps`.
    #[inline]
    pub fn delta_for(&self, value: i16, default_steps: i16) -> i16 {
        if value >= self.min_steps && value <= self.max_steps { self.delta_steps } else { default_steps }
    }
}

/// A line of a tile's cells, in local coordinates (`0..TILE_SIDE`): the direction of a run that
/// [`TileWriter`] adds to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TileLine {
    /// Row `ly`: the run's cells go along x (contiguous in memory).
    Row(usize),
    /// Column `lx`: the run's cells go along y (one row apart in memory).
    Column(usize),
}

/// Writes to one tile of a grid, already made the grid's own (see
/// [`OccupancyGrid::tile_writer`]).
pub struct TileWriter<'a> {
    log_odds_steps: &'a mut [i16; TILE_CELLS],
    min_steps: i16,
    max_steps: i16,
}

impl TileWriter<'_> {
    /// Adds `delta_steps` (log-odds in fixed-point steps, see [`log_odds_to_steps`]) to the cells
    /// `first..=last` of `line` (local coordinates in the tile, `0..TILE_SIDE`: columns of a row,
    /// rows of a column), clamped like [`OccupancyGrid::add_log_odds`]; the part of the run outside
    /// the tile is ignored.
    #[inline]
    pub fn add_run(&mut self, line: TileLine, first: usize, last: usize, delta_steps: i16) {
        self.add_run_by(line, first, last, |_| delta_steps);
    }

    /// Like [`add_run`](Self::add_run), but the cells whose value `switch` selects gain its
    /// increment instead.
    #[inline]
    pub fn add_run_switched(
        &mut self,
        line: TileLine,
        first: usize,
        last: usize,
        delta_steps: i16,
        switch: DeltaSwitch,
    ) {
        self.add_run_by(line, first, last, |v| switch.delta_for(v, delta_steps));
    }

    /// Like [`add_run_switched`](Self::add_run_switched), for the cells `k` of the run whose bit
    /// `1 << k` is set in `keep`; the others stay as they are.
    #[inline]
    pub fn add_run_masked(
        &mut self,
        line: TileLine,
        first: usize,
        last: usize,
        delta_steps: i16,
        switch: DeltaSwitch,
        keep: u16,
    ) {
        self.add_run_by_cell(
            line,
            first,
            last,
            |k, v| {
                if keep >> k & 1 == 1 { switch.delta_for(v, delta_steps) } else { 0 }
            },
        );
    }

    /// Adds `delta_of(cell value)` to each cell of the run, clamped.
    #[inline]
    fn add_run_by(&mut self, line: TileLine, first: usize, last: usize, delta_of: impl Fn(i16) -> i16) {
        self.add_run_by_cell(line, first, last, |_, v| delta_of(v));
    }

    /// Adds `delta_of(k, cell value)` to each cell `k` (its index along the line) of the run,
    /// clamped.
    #[inline]
    fn add_run_by_cell(&mut self, line: TileLine, first: usize, last: usize, delta_of: impl Fn(usize, i16) -> i16) {
        let side = TILE_SIDE as usize;
        let last = last.min(side - 1);
        let index = match line {
            TileLine::Row(i) | TileLine::Column(i) => i,
        };
        if index >= side || first > last {
            return;
        }
        let (lo, hi) = (self.min_steps, self.max_steps);
        let updated = |k: usize, v: i16| v.saturating_add(delta_of(k, v)).max(lo).min(hi);
        match line {
            TileLine::Row(row) => {
                // The whole row, the cells outside the run selected unchanged: a fixed 16-lane
                // loop the compiler turns into a few vector instructions, where a run of four
                // cells on average went cell by cell.
                let (first, last) = (first as i16, last as i16);
                let cells = &mut self.log_odds_steps[row * side..(row + 1) * side];
                for (k, v) in (0i16..).zip(cells.iter_mut()) {
                    let inside = k >= first && k <= last;
                    *v = if inside { updated(k as usize, *v) } else { *v };
                }
            }
            TileLine::Column(col) => {
                // Each chunk starts with a cell of the column (`step_by` cost three times as much).
                let cells = &mut self.log_odds_steps[first * side + col..=last * side + col];
                cells.chunks_mut(side).zip(first..).for_each(|(row, k)| row[0] = updated(k, row[0]));
            }
        }
    }
}

/// Answers [`OccupancyGrid::is_occupied`] for cell after cell, looking a tile up only when a cell
/// lies in another tile than the cell before it. Ray casts and the likelihood field's nearest-wall
/// search read runs of neighbouring cells, mostly in one tile (a ray crosses a tile boundary about
/// once per 16 cells), where `is_occupied` finds the tile of every cell: in the beam model's
/// weighting that lookup was about half the instructions.
pub struct OccupiedCells<'a> {
    grid: &'a OccupancyGrid,
    above_steps: i32,
    /// The tile of the last cell asked about, and its cells ([`UNKNOWN_CELLS`] where never
    /// written or outside the tile rectangle).
    tile_xy: Option<(i32, i32)>,
    cells: &'a [i16; TILE_CELLS],
}

/// The cells of a tile never written: unknown, 0 steps, as [`OccupancyGrid::log_odds`] reads them.
/// A tile to point at keeps the cursor's read free of a branch for the missing tile.
static UNKNOWN_CELLS: [i16; TILE_CELLS] = [0; TILE_CELLS];

impl OccupiedCells<'_> {
    /// True when the cell's probability is above the grid's occupied threshold, as
    /// [`OccupancyGrid::is_occupied`] decides, compared in fixed-point steps.
    #[inline]
    pub fn is_occupied(&mut self, cell: Cell) -> bool {
        let xy = (cell.ix >> TILE_SHIFT, cell.iy >> TILE_SHIFT);
        if self.tile_xy != Some(xy) {
            self.tile_xy = Some(xy);
            let grid = self.grid;
            self.cells = grid
                .slot_of(Cell::new(xy.0 << TILE_SHIFT, xy.1 << TILE_SHIFT))
                .and_then(|(slot, _)| grid.tiles[slot].as_ref())
                .map_or(&UNKNOWN_CELLS, |t| &t.log_odds_steps);
        }
        let local = ((cell.iy & (TILE_SIDE - 1)) << TILE_SHIFT) | (cell.ix & (TILE_SIDE - 1));
        i32::from(self.cells[local as usize]) > self.above_steps
    }
}

/// The occupied threshold `occupied_above` (log-odds) in fixed-point steps: a cell is occupied
/// ([`OccupancyGrid::is_occupied`]) exactly when its steps exceed this (cells of tiles never
/// written, or outside the tile rectangle, count as 0 steps). (`steps / 1024 > t` is
/// `steps > 1024 t` without rounding, both scalings being by a power of two, and for whole `steps`
/// that is `steps > floor(1024 t)`; a NaN threshold occupies nothing.) Computed once per grid: the
/// floor is a library call on the x86-64 baseline, and the cursor is made once per ray.
fn occupied_above_steps(occupied_above: f32) -> i32 {
    let scaled = (f64::from(occupied_above) * f64::from(crate::tile::LOG_ODDS_STEPS_PER_UNIT)).floor();
    if scaled.is_nan() { i32::MAX } else { scaled.clamp(-65536.0, 65536.0) as i32 }
}

/// Tiles added on each side when the grid grows, so that growth is rare.
const GROWTH_MARGIN_TILES: i32 = 4;

impl OccupancyGrid {
    /// An empty (all unknown) grid.
    pub fn new(config: &GridConfig) -> Self {
        Self {
            geometry: CellGeometry::new(config.resolution_m),
            occupied_above: log_odds(config.occupied_probability) as f32,
            occupied_above_steps: occupied_above_steps(log_odds(config.occupied_probability) as f32),
            free_below: log_odds(config.free_probability) as f32,
            min_steps: log_odds_to_steps(config.min_log_odds as f32).min(0),
            max_steps: log_odds_to_steps(config.max_log_odds as f32).max(0),
            tile_x0: 0,
            tile_y0: 0,
            tiles_w: 0,
            tiles_h: 0,
            tiles: Vec::new(),
        }
    }

    /// The cell geometry (resolution and conversions).
    pub fn geometry(&self) -> &CellGeometry {
        &self.geometry
    }

    /// Log-odds above which a cell counts as occupied.
    pub fn occupied_threshold_log_odds(&self) -> f32 {
        self.occupied_above
    }

    #[inline]
    fn slot_of(&self, cell: Cell) -> Option<(usize, usize)> {
        let tx = (cell.ix >> TILE_SHIFT) - self.tile_x0;
        let ty = (cell.iy >> TILE_SHIFT) - self.tile_y0;
        if tx < 0 || ty < 0 || tx >= self.tiles_w || ty >= self.tiles_h {
            return None;
        }
        let local = ((cell.iy & (TILE_SIDE - 1)) * TILE_SIDE + (cell.ix & (TILE_SIDE - 1))) as usize;
        Some(((ty * self.tiles_w + tx) as usize, local))
    }

    /// The log-odds of a cell (0 where nothing was ever written).
    #[inline]
    pub fn log_odds(&self, cell: Cell) -> f32 {
        match self.slot_of(cell) {
            Some((slot, local)) => match &self.tiles[slot] {
                Some(tile) => steps_to_log_odds(tile.log_odds_steps[local]),
                None => 0.0,
            },
            None => 0.0,
        }
    }

    /// The cells of tile `(tile_x, tile_y)` (tile coordinates, `ix >> TILE_SHIFT`) in fixed-point
    /// steps, row-major; all unknown (0) where the tile was never written.
    #[inline]
    pub fn tile_steps(&self, tile_x: i32, tile_y: i32) -> &[i16; TILE_CELLS] {
        match self.slot_of(Cell::new(tile_x << TILE_SHIFT, tile_y << TILE_SHIFT)) {
            Some((slot, _)) => self.tiles[slot].as_ref().map_or(&UNKNOWN_CELLS, |tile| &tile.log_odds_steps),
            None => &UNKNOWN_CELLS,
        }
    }

    /// A reader of [`is_occupied`](Self::is_occupied) for runs of nearby cells.
    pub fn occupied_cells(&self) -> OccupiedCells<'_> {
        OccupiedCells { grid: self, above_steps: self.occupied_above_steps, tile_xy: None, cells: &UNKNOWN_CELLS }
    }

    /// True when the cell's probability is above the occupied threshold.
    #[inline]
    pub fn is_occupied(&self, cell: Cell) -> bool {
        self.log_odds(cell) > self.occupied_above
    }

    /// The state of a cell under the configured thresholds.
    pub fn state(&self, cell: Cell) -> CellState {
        let l = self.log_odds(cell);
        if l > self.occupied_above {
            CellState::Occupied
        } else if l < self.free_below {
            CellState::Free
        } else {
            CellState::Unknown
        }
    }

    /// Makes sure the tile rectangle covers the cells from `min` to `max` (inclusive). This is the
    /// only place the grid allocates, and only when the map grows.
    pub fn reserve_cells(&mut self, min: Cell, max: Cell) {
        let (tx_lo, ty_lo) = (min.ix >> TILE_SHIFT, min.iy >> TILE_SHIFT);
        let (tx_hi, ty_hi) = (max.ix >> TILE_SHIFT, max.iy >> TILE_SHIFT);
        let covered = self.tiles_w > 0
            && tx_lo >= self.tile_x0
            && ty_lo >= self.tile_y0
            && tx_hi < self.tile_x0 + self.tiles_w
            && ty_hi < self.tile_y0 + self.tiles_h;
        if covered {
            return;
        }
        let (mut nx0, mut ny0, mut nx1, mut ny1) = (
            tx_lo - GROWTH_MARGIN_TILES,
            ty_lo - GROWTH_MARGIN_TILES,
            tx_hi + GROWTH_MARGIN_TILES + 1,
            ty_hi + GROWTH_MARGIN_TILES + 1,
        );
        if self.tiles_w > 0 {
            nx0 = nx0.min(self.tile_x0);
            ny0 = ny0.min(self.tile_y0);
            nx1 = nx1.max(self.tile_x0 + self.tiles_w);
            ny1 = ny1.max(self.tile_y0 + self.tiles_h);
        }
        let (nw, nh) = (nx1 - nx0, ny1 - ny0);
        let mut tiles = vec![None; (nw * nh) as usize];
        for ty in 0..self.tiles_h {
            for tx in 0..self.tiles_w {
                let old = (ty * self.tiles_w + tx) as usize;
                let new = ((ty + self.tile_y0 - ny0) * nw + (tx + self.tile_x0 - nx0)) as usize;
                tiles[new] = self.tiles[old].take();
            }
        }
        self.tiles = tiles;
        self.tile_x0 = nx0;
        self.tile_y0 = ny0;
        self.tiles_w = nw;
        self.tiles_h = nh;
    }

    /// The tile in `entry`, made this grid's own: a fresh unknown tile where none was written, a
    /// copy where the tile is shared (both from `pool` when it has a spare).
    #[inline]
    fn unique_tile<'a>(entry: &'a mut Option<SharedTile>, pool: &TilePool) -> &'a mut Tile {
        let tile = entry.get_or_insert_with(|| pool.unknown());
        if SharedTile::get_mut(tile).is_none() {
            *tile = pool.copy_of(tile);
        }
        SharedTile::get_mut(tile).expect("tile is unique after copy-on-write")
    }

    /// Adds `delta` to a cell's log-odds, clamped to the configured range. The cell must lie inside
    /// a rectangle given to [`reserve_cells`](Self::reserve_cells) (else the update is dropped and
    /// `false` returned). A shared tile is copied first, from `pool` when it has a spare.
    #[inline]
    pub fn add_log_odds(&mut self, cell: Cell, delta: f32, pool: &TilePool) -> bool {
        let Some((slot, local)) = self.slot_of(cell) else {
            return false;
        };
        let tile = Self::unique_tile(&mut self.tiles[slot], pool);
        let v = &mut tile.log_odds_steps[local];
        *v = v.saturating_add(log_odds_to_steps(delta)).clamp(self.min_steps, self.max_steps);
        true
    }

    /// Write access to the cells of tile `(tile_x, tile_y)` (tile coordinates: cell
    /// `ix >> TILE_SHIFT`), made this grid's own first: a fresh unknown tile where none was written,
    /// a copy where it is shared. `None` when the tile lies outside the reserved rectangle. The tile
    /// is looked up and made unique once for all the writes that follow: that check is an atomic
    /// operation on memory shared between threads, too dear to pay per cell in the map update.
    #[inline]
    pub fn tile_writer(&mut self, tile_x: i32, tile_y: i32, pool: &TilePool) -> Option<TileWriter<'_>> {
        let (slot, _) = self.slot_of(Cell::new(tile_x << TILE_SHIFT, tile_y << TILE_SHIFT))?;
        let (min_steps, max_steps) = (self.min_steps, self.max_steps);
        let tile = Self::unique_tile(&mut self.tiles[slot], pool);
        Some(TileWriter { log_odds_steps: &mut tile.log_odds_steps, min_steps, max_steps })
    }

    /// Sets a cell's log-odds directly (clamped), growing the grid if needed. For building maps by
    /// hand in tests and for importing; the filter uses [`add_log_odds`](Self::add_log_odds).
    pub fn set_log_odds(&mut self, cell: Cell, value: f32, pool: &TilePool) {
        self.reserve_cells(cell, cell);
        let (min_steps, max_steps) = (self.min_steps, self.max_steps);
        if let Some((slot, local)) = self.slot_of(cell) {
            let tile = Self::unique_tile(&mut self.tiles[slot], pool);
            tile.log_odds_steps[local] = log_odds_to_steps(value).clamp(min_steps, max_steps);
        }
    }

    /// Makes this grid a copy of `other` that shares all its tiles, handing this grid's own tiles to
    /// `pool`. Reuses this grid's tile table, so it allocates only when `other` covers more tiles.
    pub fn assign_from(&mut self, other: &OccupancyGrid, pool: &TilePool) {
        self.release(pool);
        self.geometry = other.geometry;
        self.occupied_above = other.occupied_above;
        self.occupied_above_steps = other.occupied_above_steps;
        self.free_below = other.free_below;
        self.min_steps = other.min_steps;
        self.max_steps = other.max_steps;
        self.tile_x0 = other.tile_x0;
        self.tile_y0 = other.tile_y0;
        self.tiles_w = other.tiles_w;
        self.tiles_h = other.tiles_h;
        self.tiles.extend(other.tiles.iter().cloned());
    }

    /// Empties the grid (all unknown), handing its tiles to `pool`; keeps the tile table's memory.
    pub fn release(&mut self, pool: &TilePool) {
        for tile in self.tiles.drain(..).flatten() {
            pool.recycle(tile);
        }
        self.tiles_w = 0;
        self.tiles_h = 0;
    }

    /// The inclusive cell range covered by written tiles, or `None` for an empty grid.
    pub fn written_bounds(&self) -> Option<(Cell, Cell)> {
        let mut lo = (i32::MAX, i32::MAX);
        let mut hi = (i32::MIN, i32::MIN);
        for ty in 0..self.tiles_h {
            for tx in 0..self.tiles_w {
                if self.tiles[(ty * self.tiles_w + tx) as usize].is_some() {
                    lo = (lo.0.min(tx), lo.1.min(ty));
                    hi = (hi.0.max(tx), hi.1.max(ty));
                }
            }
        }
        if lo.0 == i32::MAX {
            return None;
        }
        let min = Cell::new((lo.0 + self.tile_x0) << TILE_SHIFT, (lo.1 + self.tile_y0) << TILE_SHIFT);
        let max =
            Cell::new(((hi.0 + self.tile_x0 + 1) << TILE_SHIFT) - 1, ((hi.1 + self.tile_y0 + 1) << TILE_SHIFT) - 1);
        Some((min, max))
    }

    /// Number of tiles holding data.
    pub fn tile_count(&self) -> usize {
        self.tiles.iter().filter(|t| t.is_some()).count()
    }

    /// True when both grids hold the very same tile (not a copy) for this cell.
    pub fn shares_tile_with(&self, other: &OccupancyGrid, cell: Cell) -> bool {
        let a = self.slot_of(cell).and_then(|(s, _)| self.tiles[s].as_ref());
        let b = other.slot_of(cell).and_then(|(s, _)| other.tiles[s].as_ref());
        matches!((a, b), (Some(a), Some(b)) if SharedTile::ptr_eq(a, b))
    }

    /// Pointers of the tiles in use, for measuring how much memory particles share.
    pub fn tile_ptrs(&self) -> impl Iterator<Item = *const Tile> + '_ {
        self.tiles.iter().flatten().map(|t| t.as_ptr())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tile::{log_odds_to_steps, steps_to_log_odds};

    fn grid() -> OccupancyGrid {
        OccupancyGrid::new(&GridConfig::default())
    }

    #[test]
    fn unknown_everywhere_at_first() {
        let g = grid();
        assert_eq!(g.log_odds(Cell::new(-100, 5)), 0.0);
        assert_eq!(g.state(Cell::new(3, 3)), CellState::Unknown);
        assert_eq!(g.written_bounds(), None);
    }

    #[test]
    fn thresholds_and_clamp() {
        let pool = TilePool::new(8);
        let mut g = grid();
        let c = Cell::new(-17, 40);
        g.reserve_cells(c, c);
        g.add_log_odds(c, 0.7, &pool);
        assert_eq!(g.state(c), CellState::Occupied); // logit(0.65) = 0.619
        g.add_log_odds(c, 100.0, &pool);
        assert_eq!(g.log_odds(c), 3.5);
        g.add_log_odds(c, -100.0, &pool);
        assert_eq!(g.log_odds(c), -2.0);
        assert_eq!(g.state(c), CellState::Free);
        assert_eq!(g.state(Cell::new(-16, 40)), CellState::Unknown);
    }

    #[test]
    fn growth_keeps_contents() {
        let pool = TilePool::new(8);
        let mut g = grid();
        g.set_log_odds(Cell::new(0, 0), 1.0, &pool);
        g.set_log_odds(Cell::new(500, -300), -1.0, &pool);
        g.set_log_odds(Cell::new(-900, 700), 2.0, &pool);
        assert_eq!(g.log_odds(Cell::new(0, 0)), 1.0);
        assert_eq!(g.log_odds(Cell::new(500, -300)), -1.0);
        assert_eq!(g.log_odds(Cell::new(-900, 700)), 2.0);
        assert_eq!(g.tile_count(), 3);
        let (lo, hi) = g.written_bounds().unwrap();
        assert!(lo.ix <= -900 && lo.iy <= -300 && hi.ix >= 500 && hi.iy >= 700);
    }

    #[test]
    fn copy_on_write_isolates_particles() {
        let pool = TilePool::new(8);
        let mut a = grid();
        let near = Cell::new(1, 1);
        let far = Cell::new(100, 100);
        a.set_log_odds(near, 1.0, &pool);
        a.set_log_odds(far, 1.0, &pool);
        let mut b = grid();
        b.assign_from(&a, &pool);
        assert!(a.shares_tile_with(&b, near) && a.shares_tile_with(&b, far));

        b.add_log_odds(near, 1.0, &pool);
        // b's write copied only the tile it touched; a is unchanged.
        assert_eq!(a.log_odds(near), 1.0);
        assert_eq!(b.log_odds(near), 2.0);
        assert!(!a.shares_tile_with(&b, near));
        assert!(a.shares_tile_with(&b, far));
        // Other cells of the copied tile came along.
        a.add_log_odds(Cell::new(2, 2), 0.5, &pool);
        assert_eq!(b.log_odds(Cell::new(2, 2)), 0.0);
    }

    #[test]
    fn released_unique_tiles_are_recycled() {
        let pool = TilePool::new(8);
        let mut a = grid();
        a.set_log_odds(Cell::new(0, 0), 1.0, &pool);
        a.set_log_odds(Cell::new(40, 0), 1.0, &pool);
        let mut b = a.clone();
        b.release(&pool);
        assert_eq!(pool.len(), 0, "shared tiles must not enter the pool");
        a.release(&pool);
        assert_eq!(pool.len(), 2);
        // A recycled tile comes back clean.
        let mut c = grid();
        c.set_log_odds(Cell::new(5, 5), 0.25, &pool);
        assert_eq!(pool.len(), 1);
        assert_eq!(c.log_odds(Cell::new(0, 0)), 0.0);
        assert_eq!(c.log_odds(Cell::new(5, 5)), 0.25);
    }

    #[test]
    fn tile_runs_equal_cell_updates() {
        let pool = TilePool::new(8);
        let mut a = grid();
        let mut b = grid();
        for g in [&mut a, &mut b] {
            g.reserve_cells(Cell::new(-40, -40), Cell::new(40, 40));
            g.set_log_odds(Cell::new(-13, -15), 3.0, &pool);
            g.set_log_odds(Cell::new(-12, -15), 3.0, &pool);
        }
        // Tile (-1, -1) holds cells -16..=-1 on both axes; local (lx, ly) = (ix + 16, iy + 16).
        let (row, column) = (TileLine::Row, TileLine::Column);
        let runs = [
            (row(1), 2, 2, 0.5),
            (row(1), 3, 4, -0.25),
            (row(15), 15, 15, -0.375),
            (row(0), 0, 15, 0.875),
            (column(6), 0, 3, 0.5),
            (column(9), 14, 15, -0.25),
        ];
        let mut w = a.tile_writer(-1, -1, &pool).expect("reserved");
        for (line, first, last, delta) in runs {
            w.add_run(line, first, last, log_odds_to_steps(delta));
            for k in first as i32..=last as i32 {
                let (lx, ly) = match line {
                    TileLine::Row(r) => (k, r as i32),
                    TileLine::Column(c) => (c as i32, k),
                };
                b.add_log_odds(Cell::new(lx - 16, ly - 16), delta, &pool);
            }
        }
        for iy in -20..4 {
            for ix in -20..4 {
                let c = Cell::new(ix, iy);
                assert_eq!(a.log_odds(c), b.log_odds(c), "cell {c:?}");
            }
        }
        // By hand: (-13, -15) is local (3, 1): 3.0 - 0.25; (-12, -15) is (4, 1): 3.0 - 0.25 too;
        // (-14, -15) is (2, 1): 0.5; row 0 gained 0.875 across; (-1, -1) is (15, 15): -0.375; (-15, -15)
        // is (1, 1): untouched.
        assert_eq!(a.log_odds(Cell::new(-13, -15)), 2.75);
        assert_eq!(a.log_odds(Cell::new(-12, -15)), 2.75);
        assert_eq!(a.log_odds(Cell::new(-14, -15)), 0.5);
        assert_eq!(a.log_odds(Cell::new(-15, -15)), 0.0);
        assert_eq!(a.log_odds(Cell::new(-7, -16)), 0.875);
        assert_eq!(a.log_odds(Cell::new(-1, -1)), -0.375);
        // Column 6 (ix = -10), rows 0..=3: row 0 had 0.875, rows 1..=3 nothing; row 4 untouched.
        assert_eq!(a.log_odds(Cell::new(-10, -16)), 1.375);
        assert_eq!(a.log_odds(Cell::new(-10, -13)), 0.5);
        assert_eq!(a.log_odds(Cell::new(-10, -12)), 0.0);
        assert_eq!(a.log_odds(Cell::new(-7, -1)), -0.25);
        assert_eq!(a.tile_count(), b.tile_count());
        // Clamped at the top (3.0 + 0.875 -> 3.5); a run past the tile's side is cut, a run of a row
        // past it or reversed is ignored.
        let mut c = grid();
        c.set_log_odds(Cell::new(2, 0), 3.0, &pool);
        let mut w = c.tile_writer(0, 0, &pool).expect("reserved");
        w.add_run(TileLine::Row(0), 1, 3, log_odds_to_steps(0.875));
        w.add_run(TileLine::Row(1), 14, 40, log_odds_to_steps(0.5));
        w.add_run(TileLine::Row(16), 0, 3, log_odds_to_steps(0.5));
        w.add_run(TileLine::Row(2), 5, 4, log_odds_to_steps(0.5));
        w.add_run(TileLine::Row(3), 20, 30, log_odds_to_steps(0.5));
        // The same for columns: cut at the tile's side, past it or reversed ignored.
        w.add_run(TileLine::Column(8), 14, 40, log_odds_to_steps(0.5));
        w.add_run(TileLine::Column(16), 0, 3, log_odds_to_steps(0.5));
        w.add_run(TileLine::Column(9), 5, 4, log_odds_to_steps(0.5));
        assert_eq!(
            (c.log_odds(Cell::new(0, 0)), c.log_odds(Cell::new(1, 0)), c.log_odds(Cell::new(2, 0))),
            (0.0, 0.875, 3.5)
        );
        assert_eq!(c.log_odds(Cell::new(4, 0)), 0.0);
        assert_eq!((c.log_odds(Cell::new(13, 1)), c.log_odds(Cell::new(15, 1))), (0.0, 0.5));
        assert_eq!(c.log_odds(Cell::new(16, 1)), 0.0, "the next tile is not written");
        assert_eq!(
            (c.log_odds(Cell::new(8, 13)), c.log_odds(Cell::new(8, 14)), c.log_odds(Cell::new(8, 15))),
            (0.0, 0.5, 0.5)
        );
        assert_eq!(c.log_odds(Cell::new(8, 16)), 0.0, "the next tile is not written");
        let others = (0..16).flat_map(|ix| [2, 3].map(|iy| c.log_odds(Cell::new(ix, iy))));
        assert!(others.into_iter().all(|v| v == 0.0));
        assert!((0..16).all(|iy| c.log_odds(Cell::new(9, iy)) == 0.0), "a reversed column run is ignored");
        // Outside the reserved rectangle: no writer.
        assert!(a.tile_writer(400, 0, &pool).is_none());
    }

    #[test]
    fn a_tile_writer_copies_a_shared_tile_and_leaves_the_original() {
        let pool = TilePool::new(8);
        let mut a = grid();
        a.set_log_odds(Cell::new(1, 1), 1.0, &pool);
        let mut b = grid();
        b.assign_from(&a, &pool);
        b.tile_writer(0, 0, &pool).expect("reserved").add_run(TileLine::Row(1), 0, 1, log_odds_to_steps(0.5));
        assert_eq!(a.log_odds(Cell::new(1, 1)), 1.0);
        assert_eq!(a.log_odds(Cell::new(0, 1)), 0.0);
        assert_eq!(b.log_odds(Cell::new(1, 1)), 1.5);
        assert_eq!(b.log_odds(Cell::new(0, 1)), 0.5);
        assert!(!a.shares_tile_with(&b, Cell::new(0, 1)));
    }

    /// Cells hold log-odds in steps of 1/1024: values are rounded to the nearest step, saturate at
    /// the 16-bit range and are clamped to the configured range in steps.
    #[test]
    fn cells_hold_log_odds_in_steps_of_1_1024() {
        assert_eq!(log_odds_to_steps(0.9), 922); // 921.6
        assert_eq!(log_odds_to_steps(-0.4), -410); // -409.6
        assert_eq!(log_odds_to_steps(0.5 / 1024.0), 1); // a half step rounds away from zero
        assert_eq!(log_odds_to_steps(-0.5 / 1024.0), -1);
        assert_eq!(log_odds_to_steps(100.0), i16::MAX);
        assert_eq!(log_odds_to_steps(-100.0), i16::MIN);
        assert_eq!(log_odds_to_steps(f32::NAN), 0);
        assert_eq!(steps_to_log_odds(922), 922.0 / 1024.0);
        let pool = TilePool::new(8);
        let mut g = grid();
        let c = Cell::new(3, 4);
        g.reserve_cells(c, c);
        g.add_log_odds(c, 0.9, &pool);
        g.add_log_odds(c, 0.9, &pool);
        assert_eq!(g.log_odds(c), 1844.0 / 1024.0);
        g.add_log_odds(c, -0.4, &pool);
        assert_eq!(g.log_odds(c), 1434.0 / 1024.0);
        // The default clamp range, -2 and 3.5, is whole steps.
        for _ in 0..5 {
            g.add_log_odds(c, 0.9, &pool);
        }
        assert_eq!(g.log_odds(c), 3.5);
        g.set_log_odds(c, -7.0, &pool);
        assert_eq!(g.log_odds(c), -2.0);
        g.set_log_odds(c, 0.3, &pool);
        assert_eq!(g.log_odds(c), 307.0 / 1024.0);
    }

    proptest::proptest! {
        /// `OccupiedCells` answers as `is_occupied` for cells asked in any order: within a tile and
        /// across tiles, in tiles never written, outside the tile rectangle, at negative
        /// coordinates, with cells one step either side of the threshold and on it, and for
        /// thresholds below 0 (where unknown cells count as occupied) as well as above. Asked
        /// cells come in runs along x, so that most find the tile of the cell before them.
        #[test]
        fn occupied_cells_answer_as_is_occupied(
            occupied_probability in 0.1f64..0.97,
            written in proptest::collection::vec((-40i32..40, -40i32..40, -1i32..=1), 0..150),
            asked in proptest::collection::vec((-60i32..60, -60i32..60, 1i32..20), 1..40),
        ) {
            let mut g = OccupancyGrid::new(&GridConfig { occupied_probability, ..GridConfig::default() });
            let pool = TilePool::new(4);
            let threshold = i32::from(log_odds_to_steps(g.occupied_threshold_log_odds()));
            for &(ix, iy, near) in &written {
                g.set_log_odds(Cell::new(ix, iy), steps_to_log_odds((threshold + near) as i16), &pool);
            }
            let mut cells = g.occupied_cells();
            for &(ix, iy, run) in &asked {
                for cell in (ix..ix + run).map(|x| Cell::new(x, iy)) {
                    proptest::prop_assert_eq!(cells.is_occupied(cell), g.is_occupied(cell), "{:?}", cell);
                }
            }
        }
    }

    #[test]
    fn probability_and_log_odds_are_inverse() {
        for p in [0.1, 0.35, 0.5, 0.65, 0.9] {
            assert!((probability(log_odds(p)) - p).abs() < 1e-12);
        }
    }
}
