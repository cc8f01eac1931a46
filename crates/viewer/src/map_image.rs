//! Occupancy rasters as RGBA images anchored in the map frame.

use slam_core::{Cell, OccupancyGrid, occupancy_grid::probability};

/// An RGBA image of square cells anchored in the map frame.
///
/// Pixel `(col, row)` is the cell `(min.ix + col, min.iy + height - 1 - row)`: row 0 is the top
/// (largest y), as images are stored.
#[derive(Debug, Clone, PartialEq)]
pub struct MapImage {
    /// Lower-left corner of the lower-left cell, metres.
    pub origin_m: [f64; 2],
    /// Side of a cell, metres.
    pub resolution_m: f64,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height * 4` bytes, row-major from the top row, unpremultiplied RGBA.
    pub rgba: Vec<u8>,
    /// Changes whenever the content changes; the viewer re-uploads the texture only then.
    pub revision: u64,
}

/// The colour of a cell with occupancy probability `p`: white free, black occupied, grey unknown.
pub fn occupancy_color(p: f64) -> [u8; 4] {
    let v = (255.0 * (1.0 - p.clamp(0.0, 1.0))).round() as u8;
    [v, v, v, 255]
}

impl MapImage {
    /// An image of `width` x `height` cells from `min` (the lower-left cell), coloured by `color`.
    pub fn from_fn(
        min: Cell,
        width: usize,
        height: usize,
        resolution_m: f64,
        revision: u64,
        mut color: impl FnMut(Cell) -> [u8; 4],
    ) -> Self {
        let mut rgba = Vec::with_capacity(width * height * 4);
        for row in 0..height {
            let iy = min.iy + (height - 1 - row) as i32;
            for col in 0..width {
                rgba.extend_from_slice(&color(Cell::new(min.ix + col as i32, iy)));
            }
        }
        Self {
            origin_m: [min.ix as f64 * resolution_m, min.iy as f64 * resolution_m],
            resolution_m,
            width,
            height,
            rgba,
            revision,
        }
    }

    /// The written part of an occupancy grid, shaded by probability ([`occupancy_color`]);
    /// `None` for an empty grid.
    pub fn from_grid(grid: &OccupancyGrid, revision: u64) -> Option<Self> {
        let (min, max) = grid.written_bounds()?;
        let width = (max.ix - min.ix + 1) as usize;
        let height = (max.iy - min.iy + 1) as usize;
        let resolution_m = grid.geometry().resolution_m();
        Some(Self::from_fn(min, width, height, resolution_m, revision, |c| {
            occupancy_color(probability(f64::from(grid.log_odds(c))))
        }))
    }

    /// The covered rectangle `(x_min, y_min, x_max, y_max)`, metres.
    pub fn bounds_m(&self) -> (f64, f64, f64, f64) {
        let [x0, y0] = self.origin_m;
        (x0, y0, x0 + self.width as f64 * self.resolution_m, y0 + self.height as f64 * self.resolution_m)
    }

    /// The RGBA of the cell at (x, y) metres, if inside.
    pub fn pixel_at(&self, x_m: f64, y_m: f64) -> Option<[u8; 4]> {
        let col = ((x_m - self.origin_m[0]) / self.resolution_m).floor();
        let up = ((y_m - self.origin_m[1]) / self.resolution_m).floor();
        if col < 0.0 || up < 0.0 || col >= self.width as f64 || up >= self.height as f64 {
            return None;
        }
        let i = ((self.height - 1 - up as usize) * self.width + col as usize) * 4;
        self.rgba.get(i..i + 4).map(|s| [s[0], s[1], s[2], s[3]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::GridConfig;
    use slam_core::tile::TilePool;

    #[test]
    fn grid_image_is_anchored_and_top_down() {
        let pool = TilePool::new(4);
        let mut grid = OccupancyGrid::new(&GridConfig::default());
        grid.set_log_odds(Cell::new(3, 5), 3.0, &pool);
        grid.set_log_odds(Cell::new(4, 5), -2.0, &pool);
        let img = MapImage::from_grid(&grid, 7).unwrap();
        let res = img.resolution_m;
        assert_eq!(img.revision, 7);
        assert_eq!(img.rgba.len(), img.width * img.height * 4);
        let occupied = img.pixel_at(3.5 * res, 5.5 * res).unwrap();
        let free = img.pixel_at(4.5 * res, 5.5 * res).unwrap();
        let unknown = img.pixel_at(0.5 * res, 0.5 * res).unwrap();
        assert!(
            occupied[0] < 20 && free[0] > 200 && (100..156).contains(&unknown[0]),
            "{occupied:?} {free:?} {unknown:?}"
        );
        let (x0, y0, x1, y1) = img.bounds_m();
        assert!(x0 <= 3.0 * res && y0 <= 5.0 * res && x1 >= 5.0 * res && y1 >= 6.0 * res);
        assert!(img.pixel_at(x1 + 1.0, y1).is_none());
    }

    #[test]
    fn empty_grid_has_no_image() {
        assert!(MapImage::from_grid(&OccupancyGrid::new(&GridConfig::default()), 0).is_none());
    }
}
