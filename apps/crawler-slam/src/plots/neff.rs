//! The effective sample size N_eff of each filter over the steps.

use super::style::{self, font};
use anyhow::{Context, Result};
use plotters::prelude::*;
use std::path::Path;

/// Size of the N_eff plot in pixels.
pub const SIZE: (u32, u32) = (1000, 700);

/// Plots N_eff (in particles) per step for each `(label, n_eff)` series to the PNG file `path`.
///
/// Filters are coloured in the order given (blue first, as in the other plots); the legend shows
/// each filter's mean N_eff over its finite values. N_eff jumps at every resampling, so on runs
/// longer than 80 steps the raw values are drawn faint under a bold centred moving mean (window
/// of a fortieth of the run, at most 25 steps; the plot says which). Use [`plot_neff_fraction`] to compare filters
/// with different particle counts.
pub fn plot_neff(path: &Path, title: &str, series: &[(&str, &[f64])]) -> Result<()> {
    let series: Vec<(String, Vec<f64>)> =
        series.iter().map(|(label, values)| (label.to_string(), values.to_vec())).collect();
    plot(path, title, &series, "N_eff (particles)", None)
}

/// Plots N_eff as a fraction of the particle count (from 0 to 1) per step for each
/// `(label, n_eff, particle_count)` series to the PNG file `path`, so filters with 10 and 1000
/// particles share one readable axis. A particle count of zero gives no finite values.
pub fn plot_neff_fraction(path: &Path, title: &str, series: &[(&str, &[f64], usize)]) -> Result<()> {
    let series: Vec<(String, Vec<f64>)> = series
        .iter()
        .map(|&(label, values, particles)| {
            let n = particles as f64;
            let fractions = values.iter().map(|v| if particles > 0 { v / n } else { f64::NAN }).collect();
            (label.to_string(), fractions)
        })
        .collect();
    plot(path, title, &series, "N_eff / particle count", Some(1.0))
}

fn plot(path: &Path, title: &str, series: &[(String, Vec<f64>)], y_desc: &str, y_max: Option<f64>) -> Result<()> {
    style::ensure_fonts()?;
    style::check_output(path)?;
    draw(path, title, series, y_desc, y_max).with_context(|| format!("plotting N_eff to {}", path.display()))
}

fn draw(path: &Path, title: &str, series: &[(String, Vec<f64>)], y_desc: &str, y_max: Option<f64>) -> Result<()> {
    let steps = series.iter().map(|(_, v)| v.len()).max().unwrap_or(0);
    let data_max = style::finite_range(series.iter().flat_map(|(_, v)| v.iter().copied())).map(|(_, hi)| hi.max(0.0));
    let data_top = y_max.or(data_max).filter(|t| *t > 0.0).unwrap_or(1.0) * 1.05;
    // Headroom above the data for the legend, so it never hides a line.
    let legend_px = (26 * series.len() + 30) as f64;
    let plot_px = (SIZE.1 - 150) as f64;
    let top = data_top / (1.0 - (legend_px / plot_px).min(0.5));
    let window = smoothing_window(steps);

    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let area = style::titled(&root, title)?;
    let mut chart = ChartBuilder::on(&area)
        .margin(15)
        .margin_right(30)
        .x_label_area_size(55)
        .y_label_area_size(85)
        .build_cartesian_2d(0.0..(steps.max(2) - 1) as f64, 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("step")
        .x_label_formatter(&style::step_label)
        .y_desc(y_desc)
        .label_style(font(style::TICK_SIZE))
        .axis_desc_style(font(style::AXIS_DESC_SIZE))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;

    for (i, (label, values)) in series.iter().enumerate() {
        let color = style::filter_color(i);
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let legend = if finite.is_empty() {
            format!("{label} (no data)")
        } else {
            let mean = finite.iter().sum::<f64>() / finite.len() as f64;
            format!("{label} (mean {})", format_mean(mean))
        };
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
            .label(legend)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
        let raw = style::finite_runs(values.iter().enumerate().map(|(i, v)| (i as f64, *v)));
        if window > 1 {
            for run in raw {
                chart.draw_series(LineSeries::new(run, color.mix(0.3).stroke_width(1)))?;
            }
            let smooth = moving_mean(values, window);
            for run in style::finite_runs(smooth.into_iter().enumerate().map(|(i, v)| (i as f64, v))) {
                chart.draw_series(LineSeries::new(run, color.stroke_width(3)))?;
            }
        } else {
            for run in raw {
                chart.draw_series(LineSeries::new(run, color.stroke_width(2)))?;
            }
        }
    }
    if window > 1 && !series.is_empty() {
        let note = format!("faint: per step; bold: centred moving mean over {window} steps");
        chart.plotting_area().strip_coord_spec().draw(&Text::new(
            note,
            (12, 12),
            font(style::TICK_SIZE).color(&style::DEAD_RECKONING),
        ))?;
    }
    if !series.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(12)
            .label_font(font(style::LEGEND_SIZE))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    if steps == 0 {
        style::draw_note(&chart.plotting_area().strip_coord_spec(), "no N_eff data")?;
    }
    root.present()?;
    Ok(())
}

/// The width of the moving mean drawn over the raw values: about a fortieth of the run, from 1
/// (no smoothing, for short runs) to 25 steps.
fn smoothing_window(steps: usize) -> usize {
    (steps / 40).clamp(1, 25)
}

/// The centred moving mean of the finite values within `window` steps (NaN where there are none).
fn moving_mean(values: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    (0..values.len())
        .map(|i| {
            let slice = &values[i.saturating_sub(half)..(i + half + 1).min(values.len())];
            let (sum, n) = slice.iter().filter(|v| v.is_finite()).fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
            if n == 0 { f64::NAN } else { sum / n as f64 }
        })
        .collect()
}

/// A mean with two or three significant digits: `812`, `63.2`, `7.31`, `0.412`.
fn format_mean(mean: f64) -> String {
    if mean.abs() >= 100.0 {
        format!("{mean:.0}")
    } else if mean.abs() >= 10.0 {
        format!("{mean:.1}")
    } else if mean.abs() >= 1.0 {
        format!("{mean:.2}")
    } else {
        format!("{mean:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{load, pixels_of};
    use super::*;

    fn wave(n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|i| scale * (0.6 + 0.3 * (i as f64 * 0.1 + scale).sin())).collect()
    }

    #[test]
    fn moving_mean_is_centred_and_skips_nan() {
        let m = moving_mean(&[1.0, 2.0, f64::NAN, 4.0, 5.0], 3);
        assert_eq!(m, vec![1.5, 1.5, 3.0, 4.5, 4.5]);
        assert!(moving_mean(&[f64::NAN], 3)[0].is_nan());
        assert_eq!(smoothing_window(30), 1);
        assert_eq!(smoothing_window(4000), 25);
    }

    #[test]
    fn neff_png_draws_each_filter() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("neff.png");
        let a = wave(400, 100.0);
        let b = wave(300, 80.0);
        plot_neff(&path, "N_eff", &[("lf:100", &a), ("beam:100", &b)]).unwrap();
        let image = load(&path);
        assert_eq!(image.dimensions(), SIZE);
        assert!(pixels_of(&image, style::filter_color(0)).len() > 500);
        assert!(pixels_of(&image, style::filter_color(1)).len() > 500);
    }

    #[test]
    fn neff_fraction_puts_different_particle_counts_on_one_axis() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("neff_fraction.png");
        let small = wave(200, 10.0);
        let large = wave(200, 1000.0);
        plot_neff_fraction(
            &path,
            "N_eff fraction",
            &[("lf:10", &small, 10), ("lf:1000", &large, 1000), ("none", &[], 0)],
        )
        .unwrap();
        let image = load(&path);
        assert!(pixels_of(&image, style::filter_color(0)).len() > 300);
        assert!(pixels_of(&image, style::filter_color(1)).len() > 300);
    }

    #[test]
    fn neff_survives_empty_and_nan_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("empty.png");
        plot_neff(&path, "empty", &[]).unwrap();
        assert_eq!(load(&path).dimensions(), SIZE);
        let nan = [f64::NAN, 3.0, f64::INFINITY, 4.0, 5.0];
        plot_neff(&path, "nan", &[("nan", &nan), ("empty", &[])]).unwrap();
        assert_eq!(load(&path).dimensions(), SIZE);
    }
}
