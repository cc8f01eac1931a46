//! Errors over time: x, y, yaw and position error per step, and the cumulative position error, for
//! dead reckoning and each filter, in stacked panels sharing the step axis.

use super::Series;
use super::style::{self, font};
use anyhow::{Context, Result};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use slam_core::Pose2;
use slam_core::angle::angle_diff_rad;
use std::path::Path;

/// Size of the error plot in pixels (five panels of about 240 pixels each).
pub const SIZE: (u32, u32) = (1000, 1250);

/// Plots the errors of dead reckoning and each filter against `truth` over the steps to the PNG
/// file `path`.
///
/// Panels from top to bottom: x error and y error in metres and yaw error in degrees (each
/// estimate minus truth; the yaw error wrapped to [-180, 180) with `angle_diff_rad`), the
/// position error in metres, and the cumulative position error (the running sum of the position
/// errors, in metres). The yaw panel is left out when `with_heading` is false (position-only
/// ground truth). Element `i` of each trajectory is compared with `truth[i]`; a comparison stops
/// at the shorter sequence, and steps with a non-finite error are left out (they break the line
/// and add nothing to the cumulative error).
pub fn plot_errors(
    path: &Path,
    title: &str,
    truth: &[Pose2],
    dead_reckoning: &[Pose2],
    filters: &[Series],
    with_heading: bool,
) -> Result<()> {
    style::ensure_fonts()?;
    style::check_output(path)?;
    draw(path, title, truth, dead_reckoning, filters, with_heading)
        .with_context(|| format!("plotting errors to {}", path.display()))
}

/// The per-step errors of one trajectory.
struct Errors {
    label: String,
    color: RGBColor,
    dashed: bool,
    /// One row per step: x (m), y (m), yaw (deg), position (m), cumulative position (m).
    rows: Vec<[f64; 5]>,
}

impl Errors {
    fn new(label: &str, color: RGBColor, dashed: bool, poses: &[Pose2], truth: &[Pose2]) -> Self {
        let mut cumulative = 0.0;
        let rows = poses
            .iter()
            .zip(truth)
            .map(|(p, t)| {
                let (ex, ey) = (p.x_m - t.x_m, p.y_m - t.y_m);
                let position = ex.hypot(ey);
                let cum = if position.is_finite() {
                    cumulative += position;
                    cumulative
                } else {
                    f64::NAN
                };
                let yaw_deg = angle_diff_rad(p.yaw_rad, t.yaw_rad).to_degrees();
                [ex, ey, yaw_deg, position, cum]
            })
            .collect();
        Self { label: label.to_string(), color, dashed, rows }
    }
}

/// One panel: which column it shows, its caption, the y axis description and the smallest span
/// of its y axis.
struct Panel {
    column: usize,
    caption: &'static str,
    y_desc: &'static str,
    min_span: f64,
}

const PANELS: [Panel; 5] = [
    Panel { column: 0, caption: "x error (estimate - truth)", y_desc: "x error (m)", min_span: 0.02 },
    Panel { column: 1, caption: "y error (estimate - truth)", y_desc: "y error (m)", min_span: 0.02 },
    Panel { column: 2, caption: "yaw error (estimate - truth)", y_desc: "yaw error (deg)", min_span: 1.0 },
    Panel { column: 3, caption: "position error", y_desc: "error (m)", min_span: 0.02 },
    Panel { column: 4, caption: "cumulative position error (sum over steps)", y_desc: "cumulative (m)", min_span: 0.1 },
];

fn draw(
    path: &Path,
    title: &str,
    truth: &[Pose2],
    dead_reckoning: &[Pose2],
    filters: &[Series],
    with_heading: bool,
) -> Result<()> {
    let mut tracks = Vec::new();
    if !dead_reckoning.is_empty() {
        tracks.push(Errors::new("dead reckoning", style::DEAD_RECKONING, true, dead_reckoning, truth));
    }
    for (i, s) in filters.iter().enumerate() {
        tracks.push(Errors::new(s.label, style::filter_color(i), false, s.poses, truth));
    }
    let steps = tracks.iter().map(|t| t.rows.len()).max().unwrap_or(0);
    let x_range = 0.0..(steps.max(2) - 1) as f64;
    let panels: Vec<&Panel> = PANELS.iter().filter(|p| with_heading || p.column != 2).collect();

    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let area = style::titled(&root, title)?;
    let areas = area.split_evenly((panels.len(), 1));
    let mut any_data = false;
    for (k, (panel, panel_area)) in panels.iter().zip(&areas).enumerate() {
        let last = k + 1 == panels.len();
        let values = || tracks.iter().flat_map(|t| t.rows.iter().map(|r| r[panel.column]));
        let y_data = style::finite_range(values());
        any_data |= y_data.is_some();
        // Keep zero in view: errors are read against it.
        let y_range = y_data.map(|(lo, hi)| (lo.min(0.0), hi.max(0.0)));
        let (y_lo, y_hi) = style::padded(y_range, 0.06, panel.min_span);
        let mut chart = ChartBuilder::on(panel_area)
            .caption(panel.caption, font(style::AXIS_DESC_SIZE))
            .margin_left(15)
            .margin_right(25)
            .margin_top(5)
            .x_label_area_size(if last { 50 } else { 28 })
            .y_label_area_size(85)
            .build_cartesian_2d(x_range.clone(), y_lo..y_hi)?;
        let y_ticks = style::tick_formatter(y_hi - y_lo, 6);
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(panel.y_desc)
            .y_label_formatter(&y_ticks)
            .x_label_formatter(&style::step_label)
            .y_labels(6)
            .label_style(font(style::TICK_SIZE))
            .axis_desc_style(font(style::TICK_SIZE + 2))
            .light_line_style(RGBColor(238, 238, 238));
        if last {
            mesh.x_desc("step");
        }
        mesh.draw()?;
        if y_lo < 0.0 && y_hi > 0.0 {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x_range.start, 0.0), (x_range.end, 0.0)],
                BLACK.mix(0.5).stroke_width(1),
            )))?;
        }
        for track in &tracks {
            let runs = style::finite_runs(track.rows.iter().enumerate().map(|(i, r)| (i as f64, r[panel.column])));
            let line = track.color.stroke_width(2);
            for run in runs {
                if track.dashed {
                    chart.draw_series(DashedLineSeries::new(run, 8, 5, line))?;
                } else {
                    chart.draw_series(LineSeries::new(run, line))?;
                }
            }
            if last {
                let (color, dashed) = (track.color, track.dashed);
                chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?.label(track.label.as_str()).legend(
                    move |(x, y)| {
                        let points = vec![(x, y), (x + 24, y)];
                        if dashed {
                            DashedPathElement::new(points, 7, 4, color.stroke_width(2)).into_dyn()
                        } else {
                            PathElement::new(points, color.stroke_width(2)).into_dyn()
                        }
                    },
                );
            }
        }
        if last && !tracks.is_empty() {
            // The cumulative error grows from zero, so its upper left stays empty.
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .margin(10)
                .label_font(font(style::LEGEND_SIZE))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
    }
    if !any_data {
        let note =
            if truth.is_empty() { "no ground truth: errors cannot be computed" } else { "no finite errors to plot" };
        style::draw_note(&area, note)?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{load, pixels_of};
    use super::*;

    fn line(n: usize, drift_per_step_m: f64, yaw_drift_rad: f64) -> Vec<Pose2> {
        (0..n)
            .map(|i| {
                let i = i as f64;
                Pose2::new(0.05 * i + drift_per_step_m * i, 0.3 * drift_per_step_m * i, yaw_drift_rad * i)
            })
            .collect()
    }

    #[test]
    fn errors_png_has_filter_and_dead_reckoning() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("errors.png");
        let truth = line(300, 0.0, 0.0);
        let dr = line(300, 0.002, 0.003);
        let est = line(300, 0.0004, -0.0005);
        let filters = [Series { label: "beam:100", poses: &est }];
        plot_errors(&path, "errors", &truth, &dr, &filters, true).unwrap();
        let image = load(&path);
        assert_eq!(image.dimensions(), SIZE);
        let blue = pixels_of(&image, style::filter_color(0));
        assert!(blue.len() > 500, "filter in blue: {}", blue.len());
        assert!(pixels_of(&image, style::DEAD_RECKONING).len() > 300);
        // Blue appears in every one of the five panels.
        let panel_h = SIZE.1 / 5;
        for k in 0..5 {
            let band = (k * panel_h + 40)..((k + 1) * panel_h);
            assert!(blue.iter().any(|&(_, y)| band.contains(&y)), "blue line in panel {k}");
        }
    }

    #[test]
    fn errors_without_heading_have_four_panels() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("errors.png");
        let truth = line(100, 0.0, 0.0);
        let est = line(100, 0.001, 0.0);
        let filters = [Series { label: "f", poses: &est }];
        plot_errors(&path, "position only", &truth, &[], &filters, false).unwrap();
        assert_eq!(load(&path).dimensions(), SIZE);
    }

    #[test]
    fn errors_survive_empty_and_nan_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("empty.png");
        plot_errors(&path, "empty", &[], &[], &[], true).unwrap();
        assert_eq!(load(&path).dimensions(), SIZE);

        let truth = line(50, 0.0, 0.0);
        let mut est = line(60, 0.001, 0.001);
        est[10].x_m = f64::NAN;
        est[11].yaw_rad = f64::NAN;
        let filters = [Series { label: "nan", poses: &est }];
        let path = dir.path().join("nan.png");
        plot_errors(&path, "nan", &truth, &[], &filters, true).unwrap();
        assert!(pixels_of(&load(&path), style::filter_color(0)).len() > 200);
    }
}
