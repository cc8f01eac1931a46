//! ROS map_server maps (YAML + PGM/PNG) as worlds.
//!
//! The YAML keys follow map_server: `image` (relative to the YAML), `resolution` (m/pixel),
//! `origin: [x, y, yaw]` (the world pose of the lower-left pixel's lower-left corner), `negate`,
//! `occupied_thresh`, `free_thresh` and `mode` (only `trinary`, the default, is read; `scale`
//! and `raw` are read the same way). A pixel's occupancy is `p = (255 - v) / 255` (`v / 255` with
//! `negate`); `p > occupied_thresh` is occupied, `p < free_thresh` free, anything else unknown.
//! Unknown is solid for the simulation (never-seen space is solid) but kept apart from walls
//! ([`CellKind::Unknown`]).
//!
//! The world's raster is anchored at the world origin like every grid in the project, so each
//! world cell takes the pixel under its centre (rotated by `origin` yaw when non-zero): with an
//! origin on the cell lattice this is exact; otherwise the map shifts by less than half a cell.

use crate::error::SimError;
use crate::world::{CellBounds, CellKind, World, WorldSource};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapYaml {
    image: String,
    resolution: f64,
    origin: [f64; 3],
    #[serde(default)]
    negate: u8,
    #[serde(default = "default_occ")]
    occupied_thresh: f64,
    #[serde(default = "default_free")]
    free_thresh: f64,
    #[serde(default)]
    mode: Option<String>,
}

fn default_occ() -> f64 {
    0.65
}
fn default_free() -> f64 {
    0.196
}

/// Loads a map_server YAML and its image as a world named after the YAML's file stem.
pub(crate) fn load_map_server(path: &Path) -> Result<World, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io { path: path.to_owned(), source })?;
    let invalid = |message: String| SimError::Invalid { path: path.to_owned(), message };
    let y: MapYaml = serde_norway::from_str(&text).map_err(|e| {
        let (line, column) = e.location().map_or((1, 1), |l| (l.line(), l.column()));
        SimError::Parse { path: path.to_owned(), line, column, message: e.to_string() }
    })?;
    if !(y.resolution.is_finite() && y.resolution > 0.0) {
        return Err(invalid(format!("resolution must be positive, got {}", y.resolution)));
    }
    if !y.origin.iter().all(|v| v.is_finite() && v.abs() < 1e6) {
        return Err(invalid("origin must be finite and within 1e6 m".into()));
    }
    if let Some(m) = &y.mode
        && !matches!(m.as_str(), "trinary" | "scale" | "raw")
    {
        return Err(invalid(format!("unknown mode `{m}` (trinary, scale or raw)")));
    }
    let image_path = path.parent().unwrap_or(Path::new(".")).join(&y.image);
    let img = image::ImageReader::open(&image_path)
        .map_err(|source| SimError::Io { path: image_path.clone(), source })?
        .with_guessed_format()
        .map_err(|source| SimError::Io { path: image_path.clone(), source })?
        .decode()
        .map_err(|e| SimError::Image { path: image_path.clone(), message: e.to_string() })?
        .to_luma8();
    let (w_px, h_px) = (img.width() as usize, img.height() as usize);
    if w_px as f64 * y.resolution > 1e6 || h_px as f64 * y.resolution > 1e6 {
        return Err(invalid("the map is larger than 1e6 m".into()));
    }
    if w_px == 0 || h_px == 0 {
        return Err(SimError::Image { path: image_path, message: "the image is empty".into() });
    }
    let classify = |v: u8| {
        let v = v as f64 / 255.0;
        let p = if y.negate != 0 { v } else { 1.0 - v };
        if p > y.occupied_thresh {
            CellKind::Occupied
        } else if p < y.free_thresh {
            CellKind::Free
        } else {
            CellKind::Unknown
        }
    };
    let res = y.resolution;
    let [ox, oy, oyaw] = y.origin;
    let (s, c) = oyaw.sin_cos();
    // World bounds of the image's four corners.
    let (wm, hm) = (w_px as f64 * res, h_px as f64 * res);
    let corners = [(0.0, 0.0), (wm, 0.0), (0.0, hm), (wm, hm)].map(|(u, v)| (ox + c * u - s * v, oy + s * u + c * v));
    let xs = corners.map(|p| p.0);
    let ys = corners.map(|p| p.1);
    let fmin = |a: [f64; 4]| a.iter().copied().fold(f64::INFINITY, f64::min);
    let fmax = |a: [f64; 4]| a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let geometry = slam_core::CellGeometry::new(res);
    // Shrink by a hair so an origin on the lattice gives exactly w x h cells.
    let eps = 1e-6 * res;
    let lo = geometry.cell_of(fmin(xs) + eps, fmin(ys) + eps);
    let hi = geometry.cell_of(fmax(xs) - eps, fmax(ys) - eps);
    let bounds = CellBounds { min: lo, width: (hi.ix - lo.ix + 1) as usize, height: (hi.iy - lo.iy + 1) as usize };
    let mut world = World::new_filled(res, bounds, CellKind::Unknown);
    let mut by_kind: [Vec<slam_core::Cell>; 2] = [Vec::new(), Vec::new()];
    for i in 0..bounds.len() {
        let cell = bounds.cell_at(i);
        let (x, yv) = geometry.center_of(cell);
        // Into the image frame (u right, v up from the lower-left corner).
        let (dx, dy) = (x - ox, yv - oy);
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        let (col, row_up) = ((u / res).floor(), (v / res).floor());
        if col < 0.0 || row_up < 0.0 || col >= w_px as f64 || row_up >= h_px as f64 {
            continue;
        }
        let row = h_px - 1 - row_up as usize;
        match classify(img.get_pixel(col as u32, row as u32).0[0]) {
            CellKind::Free => by_kind[0].push(cell),
            CellKind::Occupied => by_kind[1].push(cell),
            CellKind::Unknown => {}
        }
    }
    let [free, occ] = by_kind;
    world.set_kinds(free, CellKind::Free);
    world.set_kinds(occ, CellKind::Occupied);
    world.name = path.file_stem().map_or("map".into(), |s| s.to_string_lossy().into_owned());
    world.source = WorldSource::MapServer;
    world.recommended_map_resolution_m = res;
    Ok(world)
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::Cell;

    /// A fresh scratch folder under the system temp dir.
    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("sim-test-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A 4 x 3 PGM: row 0 (top) = [0, 254, 205, 254], rows 1 and 2 all free (254).
    fn write_pgm(dir: &Path) {
        let mut bytes = b"P5\n4 3\n255\n".to_vec();
        bytes.extend_from_slice(&[0, 254, 205, 254, 254, 254, 254, 254, 254, 254, 254, 254]);
        std::fs::write(dir.join("m.pgm"), bytes).unwrap();
    }

    #[test]
    fn pgm_with_origin() {
        let d = scratch("origin");
        write_pgm(&d);
        let yaml = d.join("m.yaml");
        std::fs::write(
            &yaml,
            "image: m.pgm\nresolution: 0.5\norigin: [-1.0, -0.5, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        )
        .unwrap();
        let w = load_map_server(&yaml).unwrap();
        assert_eq!(w.bounds().min, Cell::new(-2, -1));
        assert_eq!((w.bounds().width, w.bounds().height), (4, 3));
        // Top-left pixel (col 0, row 0) is the upper-left cell: x in [-1, -0.5), y in [0.5, 1).
        assert_eq!(w.kind(Cell::new(-2, 1)), CellKind::Occupied);
        assert_eq!(w.kind(Cell::new(-1, 1)), CellKind::Free);
        assert_eq!(w.kind(Cell::new(0, 1)), CellKind::Unknown);
        assert!(w.is_occupied_at(0.2, 0.7));
        assert_eq!(w.kind(Cell::new(-2, -1)), CellKind::Free);
        assert_eq!(w.free_cells().count(), 10);
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn pgm_negated_and_errors() {
        let d = scratch("negate");
        write_pgm(&d);
        let yaml = d.join("n.yaml");
        std::fs::write(&yaml, "image: m.pgm\nresolution: 1.0\norigin: [0.0, 0.0, 0.0]\nnegate: 1\n").unwrap();
        let w = load_map_server(&yaml).unwrap();
        // With negate, black (0) is free and near-white (254) occupied.
        assert_eq!(w.kind(Cell::new(0, 2)), CellKind::Free);
        assert_eq!(w.kind(Cell::new(1, 2)), CellKind::Occupied);
        assert_eq!(w.kind(Cell::new(2, 2)), CellKind::Occupied); // 205/255 = 0.80 > 0.65
        std::fs::write(&yaml, "image: m.pgm\nresolution: 1.0\norigin: [0.0, 0.0]\n").unwrap();
        let e = load_map_server(&yaml).unwrap_err().to_string();
        assert!(e.contains("n.yaml:3:"), "{e}");
        std::fs::write(&yaml, "image: missing.pgm\nresolution: 1.0\norigin: [0.0, 0.0, 0.0]\n").unwrap();
        let e = load_map_server(&yaml).unwrap_err().to_string();
        assert!(e.contains("missing.pgm"), "{e}");
        std::fs::remove_dir_all(&d).ok();
    }
}
