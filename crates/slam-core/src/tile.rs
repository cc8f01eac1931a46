//! Square tiles of log-odds cells (16-bit fixed point), and the pool that recycles them so that copy-on-write in the
//! filter's steady state does not touch the heap.

use crossbeam_queue::ArrayQueue;

/// The shared handle of a tile: `triomphe`'s `Arc`, not the standard library's. The map update
/// asks every tile it writes whether it is unique (copy-on-write); `std::sync::Arc`, which
/// supports weak references, answers with a locked compare-and-swap (a full barrier), `triomphe`
/// (no weak references) with a plain load. Likelihood field, 1000 particles: 1 % to 6.5 % faster
/// on two threads in six of six alternating pairs (`docs/performance.md`).
pub type SharedTile = triomphe::Arc<Tile>;

/// log2 of the tile side in cells.
pub const TILE_SHIFT: i32 = 4;
/// Tile side in cells (16): small tiles keep copy-on-write copies cheap (512 bytes each).
pub const TILE_SIDE: i32 = 1 << TILE_SHIFT;
/// Cells per tile.
pub const TILE_CELLS: usize = (TILE_SIDE * TILE_SIDE) as usize;

/// Fixed-point steps per unit of log-odds in a tile's cells: a cell holds `round(l * 1024)` in 16
/// bits, so log-odds up to about +-32 in steps of 1/1024 (the clamp range is a few units). Half the
/// bytes of `f32` cells: the map update is limited by the memory its tiles occupy (each particle
/// has its own), and copy-on-write copies half as much. A step of 1/1024 is far below the evidence
/// of one reading (0.4 to 0.9).
pub const LOG_ODDS_STEPS_PER_UNIT: f32 = 1024.0;

/// The fixed-point steps nearest to `log_odds` (halves away from zero), saturated to `i16`.
#[inline]
pub fn log_odds_to_steps(log_odds: f32) -> i16 {
    let steps = log_odds * LOG_ODDS_STEPS_PER_UNIT;
    // Truncating `steps +- 0.5` rounds; written out because `f32::round` is a libm call on the
    // x86-64 baseline these builds target. The cast saturates (and maps NaN to 0).
    let rounded = (steps + 0.5f32.copysign(steps)) as i32;
    rounded.clamp(i16::MIN as i32, i16::MAX as i32) as i16
}

/// The log-odds of `steps` fixed-point steps (exact).
#[inline]
pub fn steps_to_log_odds(steps: i16) -> f32 {
    steps as f32 * (1.0 / LOG_ODDS_STEPS_PER_UNIT)
}

/// A block of `TILE_SIDE x TILE_SIDE` cells, row-major (index `ly * TILE_SIDE + lx`).
#[derive(Clone)]
pub struct Tile {
    /// Log-odds of each cell in fixed-point steps ([`LOG_ODDS_STEPS_PER_UNIT`]); 0 is the prior
    /// (unknown).
    pub log_odds_steps: [i16; TILE_CELLS],
}

impl Tile {
    /// A tile of unknown cells.
    pub fn unknown() -> Self {
        Self { log_odds_steps: [0; TILE_CELLS] }
    }
}

/// A bounded, thread-safe stash of spare tiles.
///
/// Resampling drops many particle maps; their uniquely owned tiles go here instead of back to the
/// allocator, and copy-on-write takes them out again. A lock-free bounded queue is used (rather than
/// a `Mutex<Vec>`) because particles copy tiles from many rayon workers at once, and its fixed
/// capacity means pushing never allocates.
pub struct TilePool {
    spare: ArrayQueue<SharedTile>,
}

impl TilePool {
    /// A pool that keeps at most `capacity` spare tiles.
    pub fn new(capacity: usize) -> Self {
        Self { spare: ArrayQueue::new(capacity.max(1)) }
    }

    /// Most spare tiles the pool keeps.
    pub fn capacity(&self) -> usize {
        self.spare.capacity()
    }

    /// Number of spare tiles held now.
    pub fn len(&self) -> usize {
        self.spare.len()
    }

    /// True when no spare tile is held.
    pub fn is_empty(&self) -> bool {
        self.spare.is_empty()
    }

    /// Gives a tile back. Shared tiles are simply released (another map still uses them); a unique
    /// tile is kept if there is room, else freed.
    pub fn recycle(&self, tile: SharedTile) {
        if SharedTile::count(&tile) == 1 {
            let _ = self.spare.push(tile);
        }
    }

    /// Adds a tile if there is room; `false` when the pool is full.
    pub fn try_add(&self, tile: SharedTile) -> bool {
        self.spare.push(tile).is_ok()
    }

    /// A uniquely owned tile holding a copy of `source`, from the pool when it has one.
    pub fn copy_of(&self, source: &Tile) -> SharedTile {
        match self.spare.pop() {
            Some(mut tile) => {
                // Only unique tiles enter the pool, and nothing else can reach them there.
                if let Some(t) = SharedTile::get_mut(&mut tile) {
                    t.log_odds_steps.copy_from_slice(&source.log_odds_steps);
                    return tile;
                }
                SharedTile::new(source.clone())
            }
            None => SharedTile::new(source.clone()),
        }
    }

    /// A uniquely owned tile of unknown cells, from the pool when it has one.
    pub fn unknown(&self) -> SharedTile {
        match self.spare.pop() {
            Some(mut tile) => {
                if let Some(t) = SharedTile::get_mut(&mut tile) {
                    t.log_odds_steps.fill(0);
                    return tile;
                }
                SharedTile::new(Tile::unknown())
            }
            None => SharedTile::new(Tile::unknown()),
        }
    }
}
