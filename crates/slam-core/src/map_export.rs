//! Export of a grid as a ROS map_server map: a binary PGM and its YAML (0 occupied, 254 free,
//! 205 unknown, origin at the lower-left pixel). Pure: returns bytes and text, writes nothing.

use crate::cell::Cell;
use crate::occupancy_grid::{CellState, OccupancyGrid};

/// Pixel value of an occupied cell.
pub const PGM_OCCUPIED: u8 = 0;
/// Pixel value of a free cell.
pub const PGM_FREE: u8 = 254;
/// Pixel value of an unknown cell.
pub const PGM_UNKNOWN: u8 = 205;

/// A map rendered for map_server.
#[derive(Debug, Clone, PartialEq)]
pub struct MapServerMap {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The lower-left cell (the image's bottom row, first column).
    pub min_cell: Cell,
    /// The binary PGM (P5) file contents; the first image row is the highest y.
    pub pgm: Vec<u8>,
    /// The YAML file contents, naming `image_file` as the image.
    pub yaml: String,
}

/// Renders the written part of `grid` (or one cell of unknown for an empty grid).
pub fn to_map_server(grid: &OccupancyGrid, image_file: &str) -> MapServerMap {
    let (min, max) = grid.written_bounds().unwrap_or((Cell::new(0, 0), Cell::new(0, 0)));
    let width = (max.ix - min.ix + 1) as u32;
    let height = (max.iy - min.iy + 1) as u32;
    let mut pgm = format!("P5\n# crawler-slam occupancy grid\n{width} {height}\n255\n").into_bytes();
    pgm.reserve((width * height) as usize);
    for iy in (min.iy..=max.iy).rev() {
        for ix in min.ix..=max.ix {
            pgm.push(match grid.state(Cell::new(ix, iy)) {
                CellState::Occupied => PGM_OCCUPIED,
                CellState::Free => PGM_FREE,
                CellState::Unknown => PGM_UNKNOWN,
            });
        }
    }
    let res = grid.geometry().resolution_m();
    let yaml = format!(
        "image: {image_file}\nmode: trinary\nresolution: {res}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        min.ix as f64 * res,
        min.iy as f64 * res
    );
    MapServerMap { width, height, min_cell: min, pgm, yaml }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::occupancy_grid::GridConfig;
    use crate::tile::TilePool;

    #[test]
    fn pixels_rows_and_origin() {
        let pool = TilePool::new(4);
        let mut g = OccupancyGrid::new(&GridConfig { resolution_m: 0.1, ..GridConfig::default() });
        g.set_log_odds(Cell::new(-16, -16), 3.0, &pool); // lower-left of the tile: bottom row, first column
        g.set_log_odds(Cell::new(-1, -1), -1.0, &pool); // top-right of the tile
        let m = to_map_server(&g, "map.pgm");
        assert_eq!((m.width, m.height, m.min_cell), (16, 16, Cell::new(-16, -16)));
        let header_len = m.pgm.len() - 256;
        let px = &m.pgm[header_len..];
        assert_eq!(px[15 * 16], PGM_OCCUPIED, "bottom row, first column");
        assert_eq!(px[15], PGM_FREE, "top row, last column");
        assert_eq!(px[1], PGM_UNKNOWN);
        assert!(m.yaml.contains("origin: [-1.6, -1.6, 0.0]"), "{}", m.yaml);
        assert!(m.yaml.starts_with("image: map.pgm\n"));
    }
}
