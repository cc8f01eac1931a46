//! Trajectories (truth, dead reckoning, each filter) over the estimated map, equal aspect in metres.

use super::Series;
use super::style::{self, font};
use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use slam_core::{Cell, CellState, OccupancyGrid, Pose2};
use std::path::Path;

/// Size of the trajectory plot in pixels.
pub const SIZE: (u32, u32) = (1000, 800);
const MARGIN: u32 = 15;
const X_LABEL_AREA: u32 = 55;
const Y_LABEL_AREA: u32 = 70;

/// Plots the true, dead-reckoning and estimated trajectories over `map` (when given) to the PNG
/// file `path`.
///
/// The map is a greyscale raster of its cell states (occupied black, free white, unknown light
/// grey); axes are x and y in metres with equal aspect, covering the map's known cells and every
/// finite pose. Truth is red (drawn widest, underneath), dead reckoning grey dashed, and the
/// filters blue, orange, green, ... in the order given; a ring marks the start and a dot the end of
/// each line. The legend goes into the corner with the fewest poses.
pub fn plot_trajectories(
    path: &Path,
    title: &str,
    map: Option<&OccupancyGrid>,
    truth: &[Pose2],
    dead_reckoning: &[Pose2],
    filters: &[Series],
) -> Result<()> {
    style::ensure_fonts()?;
    style::check_output(path)?;
    draw(path, title, map, truth, dead_reckoning, filters)
        .with_context(|| format!("plotting trajectories to {}", path.display()))
}

/// One line of the plot.
struct Track<'a> {
    label: &'a str,
    poses: &'a [Pose2],
    color: RGBColor,
    width: u32,
    dashed: bool,
}

fn draw(
    path: &Path,
    title: &str,
    map: Option<&OccupancyGrid>,
    truth: &[Pose2],
    dead_reckoning: &[Pose2],
    filters: &[Series],
) -> Result<()> {
    let mut tracks = vec![
        Track { label: "truth", poses: truth, color: style::TRUTH, width: 4, dashed: false },
        Track { label: "dead reckoning", poses: dead_reckoning, color: style::DEAD_RECKONING, width: 2, dashed: true },
    ];
    tracks.extend(filters.iter().enumerate().map(|(i, s)| Track {
        label: s.label,
        poses: s.poses,
        color: style::filter_color(i),
        width: 2,
        dashed: false,
    }));
    // Empty inputs get no legend entry (no truth for a real run, no dead reckoning, ...).
    tracks.retain(|t| !t.poses.is_empty());

    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let area = style::titled(&root, title)?;

    // Extent: the known part of the map and every finite pose.
    let all_poses = || tracks.iter().flat_map(|t| t.poses.iter());
    let map_extent = map.and_then(known_extent_m);
    let x = style::finite_range(all_poses().map(|p| p.x_m).chain(map_extent.iter().flat_map(|e| [e.0.0, e.0.1])));
    let y = style::finite_range(all_poses().map(|p| p.y_m).chain(map_extent.iter().flat_map(|e| [e.1.0, e.1.1])));
    let has_data = x.is_some() || map_extent.is_some();
    let (w, h) = area.dim_in_pixel();
    let plot_px = (w.saturating_sub(2 * MARGIN + Y_LABEL_AREA), h.saturating_sub(2 * MARGIN + X_LABEL_AREA));
    let (x, y) = style::equal_aspect(style::padded(x, 0.04, 1.0), style::padded(y, 0.04, 1.0), plot_px.0, plot_px.1);

    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;

    if let Some(map) = map {
        draw_raster(&chart.plotting_area().strip_coord_spec(), map, x, y)?;
    }
    let mut mesh = chart.configure_mesh();
    mesh.x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(font(style::TICK_SIZE))
        .axis_desc_style(font(style::AXIS_DESC_SIZE));
    if map.is_some() {
        // Faint major lines only, so the map stays readable.
        mesh.light_line_style(TRANSPARENT).bold_line_style(BLUE.mix(0.12));
    }
    mesh.draw()?;

    for track in &tracks {
        let runs = style::finite_runs(track.poses.iter().map(|p| (p.x_m, p.y_m)));
        let line = track.color.stroke_width(track.width);
        let (color, dashed, width) = (track.color, track.dashed, track.width);
        let label =
            if runs.is_empty() { format!("{} (no finite poses)", track.label) } else { track.label.to_string() };
        // The legend entry hangs on an empty series, so a line broken by NaN is listed once.
        chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?.label(label).legend(move |(lx, ly)| {
            let points = vec![(lx, ly), (lx + 24, ly)];
            let style = color.stroke_width(width);
            if dashed {
                DashedPathElement::new(points, 7, 4, style).into_dyn()
            } else {
                PathElement::new(points, style).into_dyn()
            }
        });
        for run in &runs {
            if track.dashed {
                chart.draw_series(DashedLineSeries::new(run.iter().copied(), 10, 6, line))?;
            } else {
                chart.draw_series(LineSeries::new(run.iter().copied(), line))?;
            }
        }
        if let Some(&end) = runs.last().and_then(|r| r.last()) {
            chart.draw_series(std::iter::once(Circle::new(end, 5, color.filled())))?;
        }
    }
    // The start: a ring at the first finite true pose (else the first pose of any line).
    let start = tracks
        .iter()
        .flat_map(|t| t.poses.iter())
        .map(|p| (p.x_m, p.y_m))
        .find(|(px, py)| px.is_finite() && py.is_finite());
    if let Some(start) = start {
        chart
            .draw_series(std::iter::once(Circle::new(start, 8, BLACK.stroke_width(3))))?
            .label("start")
            .legend(|(lx, ly)| Circle::new((lx + 10, ly), 6, BLACK.stroke_width(2)));
    }
    if map.is_some() {
        for (label, color) in
            [("occupied", style::MAP_OCCUPIED), ("free", style::MAP_FREE), ("unknown", style::MAP_UNKNOWN)]
        {
            chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?.label(label).legend(move |(lx, ly)| {
                // A filled square with a thin outline.
                EmptyElement::at((lx, ly))
                    + Rectangle::new([(4, -7), (18, 7)], color.filled())
                    + Rectangle::new([(4, -7), (18, 7)], BLACK.stroke_width(1))
            });
        }
    }

    let legend_corner = emptiest_corner(&tracks, x, y);
    chart
        .configure_series_labels()
        .position(legend_corner)
        .margin(12)
        .label_font(font(style::LEGEND_SIZE))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;

    if !has_data {
        style::draw_note(&chart.plotting_area().strip_coord_spec(), "no trajectory data")?;
    }
    root.present()?;
    Ok(())
}

/// The extent in metres ((x_min, x_max), (y_min, y_max)) of the map's known (free or occupied)
/// cells, or `None` when it has none.
fn known_extent_m(map: &OccupancyGrid) -> Option<((f64, f64), (f64, f64))> {
    let (lo, hi) = map.written_bounds()?;
    let mut min = (i32::MAX, i32::MAX);
    let mut max = (i32::MIN, i32::MIN);
    for iy in lo.iy..=hi.iy {
        for ix in lo.ix..=hi.ix {
            if map.state(Cell::new(ix, iy)) != CellState::Unknown {
                min = (min.0.min(ix), min.1.min(iy));
                max = (max.0.max(ix), max.1.max(iy));
            }
        }
    }
    if min.0 > max.0 {
        return None;
    }
    let res = map.geometry().resolution_m();
    Some(((min.0 as f64 * res, (max.0 + 1) as f64 * res), (min.1 as f64 * res, (max.1 + 1) as f64 * res)))
}

/// Paints every pixel of the plotting area with the state of the map cell under its centre.
fn draw_raster(
    pixels: &DrawingArea<BitMapBackend, Shift>,
    map: &OccupancyGrid,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<()> {
    let (w, h) = pixels.dim_in_pixel();
    let geometry = map.geometry();
    for py in 0..h {
        let wy = y.1 - (py as f64 + 0.5) / h as f64 * (y.1 - y.0);
        for px in 0..w {
            let wx = x.0 + (px as f64 + 0.5) / w as f64 * (x.1 - x.0);
            let color = match map.state(geometry.cell_of(wx, wy)) {
                CellState::Occupied => style::MAP_OCCUPIED,
                CellState::Free => style::MAP_FREE,
                CellState::Unknown => style::MAP_UNKNOWN,
            };
            pixels.draw_pixel((px as i32, py as i32), &color)?;
        }
    }
    Ok(())
}

/// The corner of the plot (a third of each side) that holds the fewest poses.
fn emptiest_corner(tracks: &[Track], x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let (fx, fy) = ((x.1 - x.0) / 3.0, (y.1 - y.0) / 3.0);
    let count = |left: bool, top: bool| {
        tracks
            .iter()
            .flat_map(|t| t.poses.iter())
            .filter(|p| {
                let in_x = if left { p.x_m < x.0 + fx } else { p.x_m > x.1 - fx };
                let in_y = if top { p.y_m > y.1 - fy } else { p.y_m < y.0 + fy };
                in_x && in_y
            })
            .count()
    };
    [
        (count(false, true), SeriesLabelPosition::UpperRight),
        (count(true, true), SeriesLabelPosition::UpperLeft),
        (count(false, false), SeriesLabelPosition::LowerRight),
        (count(true, false), SeriesLabelPosition::LowerLeft),
    ]
    .into_iter()
    .min_by_key(|(n, _)| *n)
    .map(|(_, corner)| corner)
    .unwrap_or(SeriesLabelPosition::UpperRight)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{load, pixels_of};
    use super::*;
    use slam_core::GridConfig;
    use slam_core::tile::TilePool;

    /// A 4 m x 3 m box of walls, free inside.
    fn box_map() -> OccupancyGrid {
        let mut map = OccupancyGrid::new(&GridConfig::default());
        let pool = TilePool::new(64);
        for iy in 0..60 {
            for ix in 0..80 {
                let wall = ix == 0 || iy == 0 || ix == 79 || iy == 59;
                map.set_log_odds(Cell::new(ix, iy), if wall { 3.0 } else { -1.5 }, &pool);
            }
        }
        map
    }

    fn square_path(offset_m: f64) -> Vec<Pose2> {
        (0..200)
            .map(|i| {
                let t = i as f64 / 200.0 * std::f64::consts::TAU;
                Pose2::new(2.0 + 1.2 * t.cos() + offset_m, 1.5 + 1.0 * t.sin(), t)
            })
            .collect()
    }

    #[test]
    fn trajectories_png_has_truth_filter_and_map() {
        let dir = tempfile::tempdir().unwrap();
        let with_map = dir.path().join("with_map.png");
        let without_map = dir.path().join("without_map.png");
        let truth = square_path(0.0);
        let dr = square_path(0.3);
        let est = square_path(0.1);
        let filters = [Series { label: "likelihood-field:100", poses: &est }];
        let map = box_map();
        plot_trajectories(&with_map, "loop", Some(&map), &truth, &dr, &filters).unwrap();
        plot_trajectories(&without_map, "loop", None, &truth, &dr, &filters).unwrap();

        let image = load(&with_map);
        assert_eq!(image.dimensions(), SIZE);
        assert!(pixels_of(&image, style::TRUTH).len() > 300, "truth in red");
        assert!(pixels_of(&image, style::filter_color(0)).len() > 300, "filter in blue");
        assert!(pixels_of(&image, style::DEAD_RECKONING).len() > 100, "dead reckoning");
        let black_with = pixels_of(&image, style::MAP_OCCUPIED).len();
        let black_without = pixels_of(&load(&without_map), style::MAP_OCCUPIED).len();
        assert!(black_with > black_without + 1000, "walls drawn black: {black_with} vs {black_without} without map");
        assert!(pixels_of(&image, style::MAP_UNKNOWN).len() > 1000, "unknown grey");
    }

    #[test]
    fn trajectories_survive_empty_and_nan_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let empty = dir.path().join("empty.png");
        plot_trajectories(&empty, "nothing", None, &[], &[], &[]).unwrap();
        assert_eq!(load(&empty).dimensions(), SIZE);

        let mut truth = square_path(0.0);
        truth[50].x_m = f64::NAN;
        truth[51].y_m = f64::INFINITY;
        let all_nan = vec![Pose2::new(f64::NAN, f64::NAN, 0.0); 3];
        let filters = [Series { label: "nan", poses: &all_nan }];
        let nan = dir.path().join("nan.png");
        let empty_map = OccupancyGrid::new(&GridConfig::default());
        plot_trajectories(&nan, "nan", Some(&empty_map), &truth, &[], &filters).unwrap();
        let image = load(&nan);
        assert!(pixels_of(&image, style::TRUTH).len() > 300);
    }

    #[test]
    fn trajectories_report_a_missing_folder() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("t.png");
        let err = plot_trajectories(&path, "t", None, &square_path(0.0), &[], &[]).unwrap_err();
        assert!(format!("{err:#}").contains("missing"), "{err:#}");
    }
}
