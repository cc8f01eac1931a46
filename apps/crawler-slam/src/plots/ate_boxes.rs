//! ATE per filter over seeds: a box plot per filter with the individual seeds as points.

use super::style::{self, font};
use anyhow::{Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Size of the ATE plot in pixels.
pub const SIZE: (u32, u32) = (1000, 800);
/// Half the width of a box, in slots (one slot per filter).
const BOX_HALF_WIDTH: f64 = 0.22;

/// Plots the ATE (m) of each filter over seeds as box plots side by side to the PNG file `path`,
/// one `(label, ates)` per filter, in the filters' colours (blue first).
///
/// A box spans the quartiles (linear interpolation between order statistics) with a black line at
/// the median; the whiskers reach the most extreme seeds within 1.5 interquartile ranges of the
/// box (Tukey). Every seed is also drawn as a point, spread sideways in the order given, so a
/// single seed per filter shows as one point on a flat box. Non-finite values are left out and
/// counted under the filter's name.
pub fn plot_ate_boxes(path: &Path, title: &str, per_filter: &[(&str, Vec<f64>)]) -> Result<()> {
    style::ensure_fonts()?;
    style::check_output(path)?;
    draw(path, title, per_filter).with_context(|| format!("plotting ATE to {}", path.display()))
}

/// The five numbers a box shows.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BoxStats {
    whisker_lo: f64,
    q1: f64,
    median: f64,
    q3: f64,
    whisker_hi: f64,
}

impl BoxStats {
    /// The statistics of the finite values, or `None` when there are none.
    fn of(values: &[f64]) -> Option<Self> {
        let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        if sorted.is_empty() {
            return None;
        }
        sorted.sort_by(f64::total_cmp);
        let q1 = percentile(&sorted, 0.25);
        let q3 = percentile(&sorted, 0.75);
        let fence = 1.5 * (q3 - q1);
        let whisker_lo = sorted.iter().copied().find(|&v| v >= q1 - fence).unwrap_or(q1);
        let whisker_hi = sorted.iter().rev().copied().find(|&v| v <= q3 + fence).unwrap_or(q3);
        Some(Self { whisker_lo, q1, median: percentile(&sorted, 0.5), q3, whisker_hi })
    }
}

/// The `p`-quantile of sorted, non-empty values, interpolating linearly between order statistics.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let rank = p * (sorted.len() - 1) as f64;
    let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo as f64)
}

fn draw(path: &Path, title: &str, per_filter: &[(&str, Vec<f64>)]) -> Result<()> {
    let n = per_filter.len();
    // At least three slots wide, so one or two filters do not get giant boxes.
    let slots = n.max(3) as f64;
    let centre = (n.max(1) - 1) as f64 / 2.0;
    let x_range = (centre - slots / 2.0)..(centre + slots / 2.0);
    let data_max = style::finite_range(per_filter.iter().flat_map(|(_, v)| v.iter().copied())).map(|(_, hi)| hi);
    let y_top = data_max.filter(|m| *m > 0.0).unwrap_or(0.1) * 1.15;

    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let area = style::titled(&root, title)?;
    // Long specs break after each comma, one override per line, so many filters still fit.
    let label_lines: Vec<Vec<String>> = per_filter.iter().map(|(label, _)| label_lines(label)).collect();
    let max_lines = label_lines.iter().map(Vec::len).max().unwrap_or(1) as u32;
    let mut chart = ChartBuilder::on(&area)
        .margin(15)
        .margin_right(30)
        .x_label_area_size(60 + 22 * max_lines)
        .y_label_area_size(85)
        .build_cartesian_2d(x_range.clone(), 0.0..y_top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("ATE RMSE (m)")
        .label_style(font(style::TICK_SIZE))
        .axis_desc_style(font(style::AXIS_DESC_SIZE))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;

    for (i, (_, values)) in per_filter.iter().enumerate() {
        let color = style::filter_color(i);
        let x = i as f64;
        let stats = BoxStats::of(values);
        if let Some(s) = stats {
            let (l, r) = (x - BOX_HALF_WIDTH, x + BOX_HALF_WIDTH);
            let cap = BOX_HALF_WIDTH / 2.0;
            let stroke = color.stroke_width(2);
            chart.draw_series([
                Rectangle::new([(l, s.q1), (r, s.q3)], color.mix(0.22).filled()),
                Rectangle::new([(l, s.q1), (r, s.q3)], stroke),
            ])?;
            chart.draw_series([
                PathElement::new(vec![(x, s.q3), (x, s.whisker_hi)], stroke),
                PathElement::new(vec![(x, s.q1), (x, s.whisker_lo)], stroke),
                PathElement::new(vec![(x - cap, s.whisker_hi), (x + cap, s.whisker_hi)], stroke),
                PathElement::new(vec![(x - cap, s.whisker_lo), (x + cap, s.whisker_lo)], stroke),
                PathElement::new(vec![(l, s.median), (r, s.median)], BLACK.stroke_width(3)),
            ])?;
        }
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let spread = |j: usize| {
            if finite.len() < 2 { 0.0 } else { (j as f64 / (finite.len() - 1) as f64 - 0.5) * 1.2 * BOX_HALF_WIDTH }
        };
        chart.draw_series(finite.iter().enumerate().map(|(j, &v)| {
            EmptyElement::at((x + spread(j), v))
                + Circle::new((0, 0), 5, color.filled())
                + Circle::new((0, 0), 5, BLACK.stroke_width(1))
        }))?;

        // The filter's name and a summary under the axis, centred on its slot.
        let (px, py) = chart.backend_coord(&(x, 0.0));
        let skipped = values.len() - finite.len();
        let summary = match stats {
            Some(s) => format!("median {:.3} m", s.median),
            None => "no data".to_string(),
        };
        let summary = if skipped > 0 { format!("{summary} ({skipped} non-finite)") } else { summary };
        let top_centre = Pos::new(HPos::Center, VPos::Top);
        let size = if per_filter.len() > 4 { style::TICK_SIZE } else { style::AXIS_DESC_SIZE };
        let lines = &label_lines[i];
        for (k, line) in lines.iter().enumerate() {
            root.draw(&Text::new(
                line.clone(),
                (px, py + 12 + 22 * k as i32),
                font(size).color(&BLACK).pos(top_centre),
            ))?;
        }
        root.draw(&Text::new(
            summary,
            (px, py + 16 + 22 * lines.len() as i32),
            font(style::TICK_SIZE).color(&style::DEAD_RECKONING).pos(top_centre),
        ))?;
    }
    if data_max.is_none() {
        style::draw_note(&chart.plotting_area().strip_coord_spec(), "no ATE values")?;
    }
    root.present()?;
    Ok(())
}

/// A filter spec broken after its colon and each comma: `beam:100,rays=3` -> `beam:`, `100,`,
/// `rays=3`.
fn label_lines(label: &str) -> Vec<String> {
    let mut lines = Vec::new();
    let mut current = String::new();
    for ch in label.chars() {
        current.push(ch);
        if ch == ',' || (ch == ':' && lines.is_empty()) {
            lines.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() || lines.is_empty() {
        lines.push(current);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{load, pixels_of};
    use super::*;

    #[test]
    fn labels_break_after_the_colon_and_commas() {
        assert_eq!(label_lines("beam:100,rays=3"), vec!["beam:", "100,", "rays=3"]);
        assert_eq!(label_lines("lf"), vec!["lf"]);
        assert_eq!(label_lines(""), vec![""]);
    }

    #[test]
    fn box_stats_follow_tukey() {
        let s = BoxStats::of(&[1.0, 2.0, 3.0, 4.0, 100.0, f64::NAN]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (2.0, 3.0, 4.0));
        assert_eq!((s.whisker_lo, s.whisker_hi), (1.0, 4.0), "100 is an outlier");
        let one = BoxStats::of(&[0.5]).unwrap();
        assert_eq!((one.whisker_lo, one.median, one.whisker_hi), (0.5, 0.5, 0.5));
        assert!(BoxStats::of(&[f64::NAN]).is_none());
    }

    #[test]
    fn ate_boxes_draw_three_filters_side_by_side() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ate.png");
        let per_filter = [
            ("likelihood-field:100", vec![0.08, 0.1, 0.12, 0.09, 0.11, 0.3]),
            ("beam:100", vec![0.2, 0.25, 0.22, 0.28, 0.24, 0.21]),
            ("dead reckoning", vec![0.5, 0.7, 0.6, 0.9, 0.55, 0.65]),
        ];
        plot_ate_boxes(&path, "ATE", &per_filter).unwrap();
        let image = load(&path);
        assert_eq!(image.dimensions(), SIZE);
        let extents: Vec<(u32, u32)> = (0..3)
            .map(|i| {
                let px = pixels_of(&image, style::filter_color(i));
                assert!(px.len() > 100, "filter {i} drawn");
                let xs = px.iter().map(|p| p.0);
                (xs.clone().min().unwrap(), xs.max().unwrap())
            })
            .collect();
        for pair in extents.windows(2) {
            assert!(pair[0].1 < pair[1].0, "separate regions: {extents:?}");
        }
    }

    #[test]
    fn ate_boxes_work_with_one_value_and_with_no_values() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("one.png");
        plot_ate_boxes(&path, "one seed", &[("lf:100", vec![0.1]), ("beam:100", vec![0.2])]).unwrap();
        let image = load(&path);
        assert!(pixels_of(&image, style::filter_color(0)).len() > 30);
        assert!(pixels_of(&image, style::filter_color(1)).len() > 30);

        let path = dir.path().join("none.png");
        plot_ate_boxes(&path, "none", &[]).unwrap();
        plot_ate_boxes(&path, "nan", &[("nan", vec![f64::NAN]), ("empty", vec![])]).unwrap();
        assert_eq!(load(&path).dimensions(), SIZE);
    }
}
