//! What every plot shares: the embedded font, the colours, text sizes and small helpers for
//! non-finite data, equal-aspect ranges and notes on empty plots.

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::OnceLock;

/// The font family every text of the plots uses (registered by [`ensure_fonts`]).
pub const FONT: &str = "sans-serif";

/// Title text size in pixels.
pub const TITLE_SIZE: u32 = 30;
/// Axis description ("x (m)") text size in pixels.
pub const AXIS_DESC_SIZE: u32 = 20;
/// Tick label text size in pixels.
pub const TICK_SIZE: u32 = 16;
/// Legend text size in pixels.
pub const LEGEND_SIZE: u32 = 17;

/// Ground truth: red.
pub const TRUTH: RGBColor = RGBColor(220, 20, 20);
/// Dead reckoning: dark grey, drawn dashed.
pub const DEAD_RECKONING: RGBColor = RGBColor(90, 90, 90);
/// Occupied map cells.
pub const MAP_OCCUPIED: RGBColor = RGBColor(0, 0, 0);
/// Free map cells.
pub const MAP_FREE: RGBColor = RGBColor(255, 255, 255);
/// Unknown map cells: a light grey, so the grey dead-reckoning line stays visible on it.
pub const MAP_UNKNOWN: RGBColor = RGBColor(200, 200, 200);

/// Filter colours in order: blue first (the seed's GUI drew the estimate in blue), then colours
/// that are neither red (truth) nor grey (dead reckoning) nor black/white (the map).
pub const FILTER_PALETTE: [RGBColor; 8] = [
    RGBColor(31, 90, 220),  // blue
    RGBColor(255, 127, 14), // orange
    RGBColor(30, 160, 50),  // green
    RGBColor(148, 80, 200), // purple
    RGBColor(23, 190, 207), // cyan
    RGBColor(227, 80, 190), // magenta
    RGBColor(140, 86, 40),  // brown
    RGBColor(180, 180, 20), // olive
];

/// The colour of the `index`-th filter (the palette repeats after eight filters).
pub fn filter_color(index: usize) -> RGBColor {
    FILTER_PALETTE[index % FILTER_PALETTE.len()]
}

/// Registers the embedded Ubuntu Light font (epaint's default) as the plots' font, once per
/// process, so text renders without system fonts.
pub fn ensure_fonts() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            for style in [FontStyle::Normal, FontStyle::Bold] {
                register_font(FONT, style, epaint_default_fonts::UBUNTU_LIGHT)
                    .map_err(|_| "the embedded Ubuntu Light font did not parse".to_string())?;
            }
            Ok(())
        })
        .clone()
        .map_err(|e| anyhow!(e))
}

/// A font of the plots' family at `size` pixels.
pub fn font(size: u32) -> FontDesc<'static> {
    (FONT, size).into_font()
}

/// The area below the plot's title, which is drawn centred at the top with a small margin.
pub fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.margin(8, 0, 0, 0).titled(title, font(TITLE_SIZE))
}

/// Formats a step number on an axis (no decimals).
pub fn step_label(step: &f64) -> String {
    format!("{step:.0}")
}

/// A tick label formatter for an axis spanning `span` with about `ticks` labels: as many decimals
/// as the tick spacing needs, and never "-0.0".
pub fn tick_formatter(span: f64, ticks: usize) -> impl Fn(&f64) -> String {
    let step = span.abs() / ticks.max(1) as f64;
    let decimals = if step > 0.0 && step.is_finite() { (-step.log10()).ceil().clamp(0.0, 6.0) as usize } else { 1 };
    move |v: &f64| {
        let text = format!("{v:.decimals$}");
        if text.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
            text.trim_start_matches('-').to_string()
        } else {
            text
        }
    }
}

/// Checks the output path before any drawing, so a bad path fails with a clear message.
pub fn check_output(path: &Path) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
        && !parent.is_dir()
    {
        return Err(anyhow!("output folder {} does not exist", parent.display()))
            .with_context(|| format!("writing plot {}", path.display()));
    }
    Ok(())
}

/// Splits a sequence of points into the runs of consecutive finite points, so that NaN or
/// infinite values break a line instead of drawing to a corner.
pub fn finite_runs(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            run.push((x, y));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// The range of the finite values, or `None` when there are none.
pub fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values.into_iter().filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// `range` widened by `fraction` of its span on each side; a degenerate (or missing) range becomes
/// `min_span` wide around its value (or around 0).
pub fn padded(range: Option<(f64, f64)>, fraction: f64, min_span: f64) -> (f64, f64) {
    let (lo, hi) = range.unwrap_or((0.0, 0.0));
    let span = hi - lo;
    if span < min_span {
        let mid = 0.5 * (lo + hi);
        return (mid - 0.5 * min_span, mid + 0.5 * min_span);
    }
    (lo - fraction * span, hi + fraction * span)
}

/// Widens the shorter of two ranges about its centre so that one metre spans the same number of
/// pixels along x and y on a plotting area of `width_px` x `height_px`.
pub fn equal_aspect(x: (f64, f64), y: (f64, f64), width_px: u32, height_px: u32) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (width_px.max(1) as f64, height_px.max(1) as f64);
    let (sx, sy) = ((x.1 - x.0) / w, (y.1 - y.0) / h);
    let scale = sx.max(sy);
    let widen = |r: (f64, f64), px: f64| {
        let mid = 0.5 * (r.0 + r.1);
        (mid - 0.5 * scale * px, mid + 0.5 * scale * px)
    };
    (widen(x, w), widen(y, h))
}

/// Writes `note` in the middle of `area` (used for plots without data).
pub fn draw_note<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, note: &str) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let style = font(AXIS_DESC_SIZE + 4).color(&DEAD_RECKONING).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Center,
    ));
    area.draw(&Text::new(note.to_string(), (w as i32 / 2, h as i32 / 2), style)).map_err(|e| anyhow!("{e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_runs_break_at_nan() {
        let runs = finite_runs([(0.0, 0.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(runs, vec![vec![(0.0, 0.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
        assert!(finite_runs([(f64::INFINITY, 0.0)]).is_empty());
    }

    #[test]
    fn equal_aspect_gives_equal_metres_per_pixel() {
        let (x, y) = equal_aspect((0.0, 10.0), (0.0, 2.0), 800, 600);
        let sx = (x.1 - x.0) / 800.0;
        let sy = (y.1 - y.0) / 600.0;
        assert!((sx - sy).abs() < 1e-12);
        assert!(x.0 <= 0.0 && x.1 >= 10.0 && y.0 <= 0.0 && y.1 >= 2.0);
    }

    #[test]
    fn padded_handles_degenerate_and_missing_ranges() {
        assert_eq!(padded(None, 0.1, 2.0), (-1.0, 1.0));
        assert_eq!(padded(Some((3.0, 3.0)), 0.1, 2.0), (2.0, 4.0));
        assert_eq!(padded(Some((0.0, 10.0)), 0.1, 1.0), (-1.0, 11.0));
    }

    #[test]
    fn tick_labels_have_enough_decimals_and_no_negative_zero() {
        let f = tick_formatter(0.25, 6);
        assert_eq!(f(&-0.0001), "0.00");
        assert_eq!(f(&-0.05), "-0.05");
        assert_eq!(tick_formatter(300.0, 6)(&150.0), "150");
        assert_eq!(tick_formatter(3.0, 6)(&1.5), "1.5");
    }

    #[test]
    fn fonts_register_once() {
        ensure_fonts().unwrap();
        ensure_fonts().unwrap();
    }
}
