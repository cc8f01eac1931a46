//! Square tiles of log-odds cells, and the pool that recycles them so that copy-on-write in the
//! filter's steady state does not touch the heap.

use crossbeam_queue::ArrayQueue;
use std::sync::Arc;

/// log2 of the tile side in cells.
pub const TILE_SHIFT: i32 = 4;
/// Tile side in cells (16): small tiles keep copy-on-write copies cheap (1 KiB each).
pub const TILE_SIDE: i32 = 1 << TILE_SHIFT;
/// Cells per tile.
pub const TILE_CELLS: usize = (TILE_SIDE * TILE_SIDE) as usize;

/// A block of `TILE_SIDE x TILE_SIDE` log-odds values, row-major (index `ly * TILE_SIDE + lx`).
#[derive(Clone)]
pub struct Tile {
    /// Log-odds of each cell; 0 is the prior (unknown).
    pub log_odds: [f32; TILE_CELLS],
}

impl Tile {
    /// A tile of unknown cells.
    pub fn unknown() -> Self {
        Self { log_odds: [0.0; TILE_CELLS] }
    }
}

/// A bounded, thread-safe stash of spare tiles.
///
/// Resampling drops many particle maps; their uniquely owned tiles go here instead of back to the
/// allocator, and copy-on-write takes them out again. A lock-free bounded queue is used (rather than
/// a `Mutex<Vec>`) because particles copy tiles from many rayon workers at once, and its fixed
/// capacity means pushing never allocates.
pub struct TilePool {
    spare: ArrayQueue<Arc<Tile>>,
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
    pub fn recycle(&self, tile: Arc<Tile>) {
        if Arc::strong_count(&tile) == 1 {
            let _ = self.spare.push(tile);
        }
    }

    /// Adds a tile if there is room; `false` when the pool is full.
    pub fn try_add(&self, tile: Arc<Tile>) -> bool {
        self.spare.push(tile).is_ok()
    }

    /// A uniquely owned tile holding a copy of `source`, from the pool when it has one.
    pub fn copy_of(&self, source: &Tile) -> Arc<Tile> {
        match self.spare.pop() {
            Some(mut tile) => {
                // Only unique tiles enter the pool, and nothing else can reach them there.
                if let Some(t) = Arc::get_mut(&mut tile) {
                    t.log_odds.copy_from_slice(&source.log_odds);
                    return tile;
                }
                Arc::new(source.clone())
            }
            None => Arc::new(source.clone()),
        }
    }

    /// A uniquely owned tile of unknown cells, from the pool when it has one.
    pub fn unknown(&self) -> Arc<Tile> {
        match self.spare.pop() {
            Some(mut tile) => {
                if let Some(t) = Arc::get_mut(&mut tile) {
                    t.log_odds.fill(0.0);
                    return tile;
                }
                Arc::new(Tile::unknown())
            }
            None => Arc::new(Tile::unknown()),
        }
    }
}
