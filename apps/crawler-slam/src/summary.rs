//! The sweep's summary: one row per (world, filter, seed), and per (world, filter) the median and
//! interquartile range over seeds. Written as `summary.csv` (rows), `aggregate.csv` and
//! `summary.json` (both), and printed as a table.
//!
//! Every filter of a run sees the same readings, so each filter after the first is also compared
//! with the first run by run ([`PairedAte`]): the spread of one filter's ATE over seeds is mostly
//! the seeds' (the paths and worlds differ), and the run-by-run difference takes it out. In
//! exploration only the first filter drives, so the others ride along on its path.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

use crate::report::RunReport;

/// One (world, filter, seed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Position of the run in the full sweep.
    pub run: usize,
    /// The world as given.
    pub world: String,
    /// Position of the filter in the sweep's list.
    pub filter_index: usize,
    /// The filter spec.
    pub filter: String,
    /// The seed.
    pub seed: u64,
    /// Steps run.
    pub steps: usize,
    /// Moves that ended against an obstacle.
    pub collisions: usize,
    /// Dead reckoning's ATE RMSE in the same run, metres.
    pub dr_ate_rmse_m: f64,
    /// ATE RMSE, metres.
    pub ate_rmse_m: f64,
    /// Final position error, metres.
    pub final_error_m: f64,
    /// MSE in x, m^2.
    pub mse_x_m2: f64,
    /// MSE in y, m^2.
    pub mse_y_m2: f64,
    /// RMS heading error, radians (empty with position-only truth).
    pub heading_rmse_rad: Option<f64>,
    /// Sum of position errors over steps, metres.
    pub cumulative_error_m: f64,
    /// The first step from which the running ATE stays below dead reckoning's (empty when it does
    /// not end below, and in summaries made before it).
    #[serde(default)]
    pub ate_below_dr_from_step: Option<usize>,
    /// RPE over 1 step, translation, metres.
    pub rpe1_m: Option<f64>,
    /// RPE over 1 step, rotation, radians.
    pub rpe1_rad: Option<f64>,
    /// RPE over 10 steps, translation, metres.
    pub rpe10_m: Option<f64>,
    /// RPE over 10 steps, rotation, radians.
    pub rpe10_rad: Option<f64>,
    /// Map precision.
    pub map_precision: f64,
    /// Map recall.
    pub map_recall: f64,
    /// Map F1.
    pub map_f1: f64,
    /// Share of reachable free space mapped free.
    pub free_space_mapped: Option<f64>,
    /// Mean N_eff.
    pub mean_n_eff: f64,
    /// The IMU bias estimated by the end, radians per step (0 in summaries made before it).
    #[serde(default)]
    pub imu_bias_rad_per_step: f64,
    /// Mean milliseconds per filter step (timing).
    pub ms_per_step: f64,
}

impl SummaryRow {
    /// The rows of one run's report.
    pub fn from_report(run: usize, world: &str, report: &RunReport) -> Vec<SummaryRow> {
        report
            .filters
            .iter()
            .enumerate()
            .map(|(i, f)| SummaryRow {
                run,
                world: world.to_string(),
                filter_index: i,
                filter: f.name.clone(),
                seed: report.seed,
                steps: report.steps,
                collisions: report.collisions,
                dr_ate_rmse_m: report.dead_reckoning.ate_rmse_m,
                ate_rmse_m: f.ate_rmse_m,
                final_error_m: f.final_error_m,
                mse_x_m2: f.mse_x_m2,
                mse_y_m2: f.mse_y_m2,
                heading_rmse_rad: f.heading_rmse_rad,
                cumulative_error_m: f.cumulative_error_m,
                ate_below_dr_from_step: f.ate_below_dead_reckoning_from_step,
                rpe1_m: f.rpe1_m,
                rpe1_rad: f.rpe1_rad,
                rpe10_m: f.rpe10_m,
                rpe10_rad: f.rpe10_rad,
                map_precision: f.map_precision,
                map_recall: f.map_recall,
                map_f1: f.map_f1,
                free_space_mapped: f.free_space_mapped,
                mean_n_eff: f.mean_n_eff,
                imu_bias_rad_per_step: f.imu_bias_rad_per_step,
                ms_per_step: f.ms_per_step,
            })
            .collect()
    }

    /// The metrics that are aggregated, by name.
    fn metrics(&self) -> [(&'static str, Option<f64>); 17] {
        [
            ("dr_ate_rmse_m", Some(self.dr_ate_rmse_m)),
            ("ate_rmse_m", Some(self.ate_rmse_m)),
            ("final_error_m", Some(self.final_error_m)),
            ("mse_x_m2", Some(self.mse_x_m2)),
            ("mse_y_m2", Some(self.mse_y_m2)),
            ("heading_rmse_rad", self.heading_rmse_rad),
            ("rpe1_m", self.rpe1_m),
            ("rpe1_rad", self.rpe1_rad),
            ("rpe10_m", self.rpe10_m),
            ("rpe10_rad", self.rpe10_rad),
            ("map_f1", Some(self.map_f1)),
            ("map_precision", Some(self.map_precision)),
            ("map_recall", Some(self.map_recall)),
            ("free_space_mapped", self.free_space_mapped),
            ("mean_n_eff", Some(self.mean_n_eff)),
            ("imu_bias_rad_per_step", Some(self.imu_bias_rad_per_step)),
            ("ms_per_step", Some(self.ms_per_step)),
        ]
    }
}

/// Median and interquartile range of one metric over seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// The median.
    pub median: f64,
    /// Third minus first quartile (linear interpolation between order statistics).
    pub iqr: f64,
}

/// ATE differences of this size or smaller count as ties in [`PairedAte`], metres.
pub const PAIRED_TIE_M: f64 = 0.01;

/// Rounding slack of the tie line, metres: a difference of two ATEs that differ by exactly
/// [`PAIRED_TIE_M`] in their printed digits (1.21 - 1.20 is 0.010000000000000009) is still a tie.
const PAIRED_TIE_SLACK_M: f64 = 1e-9;

/// A filter's ATE against the sweep's first filter in the same runs (identical readings).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairedAte {
    /// Runs in which both filters have a finite ATE.
    pub pairs: usize,
    /// Mean of this filter's ATE minus the first filter's, metres (negative: this one is better).
    pub mean_difference_m: f64,
    /// Standard error of that mean: the differences' sample standard deviation over
    /// `sqrt(pairs)` (0 with a single pair).
    pub standard_error_m: f64,
    /// Runs in which this filter's ATE is lower by more than [`PAIRED_TIE_M`].
    pub better: usize,
    /// Runs in which it is higher by more than [`PAIRED_TIE_M`].
    pub worse: usize,
}

impl PairedAte {
    /// The comparison of run-by-run differences (this filter's ATE minus the first's); `None`
    /// without any.
    pub fn from_differences(differences: &[f64]) -> Option<Self> {
        let n = differences.len();
        if n == 0 {
            return None;
        }
        let mean = differences.iter().sum::<f64>() / n as f64;
        let standard_error_m = if n > 1 {
            let variance = differences.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            (variance / n as f64).sqrt()
        } else {
            0.0
        };
        Some(Self {
            pairs: n,
            mean_difference_m: mean,
            standard_error_m,
            better: differences.iter().filter(|&&d| d < -(PAIRED_TIE_M + PAIRED_TIE_SLACK_M)).count(),
            worse: differences.iter().filter(|&&d| d > PAIRED_TIE_M + PAIRED_TIE_SLACK_M).count(),
        })
    }
}

/// The aggregate of one (world, filter) over its seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AggregateRow {
    /// The world.
    pub world: String,
    /// The filter spec.
    pub filter: String,
    /// Number of seeds.
    pub seeds: usize,
    /// Median and IQR per metric, by metric name (metrics without values are left out).
    pub metrics: Vec<(String, Spread)>,
    /// The ATE against the sweep's first filter, run by run; `None` for the first filter itself
    /// and when no run holds both (absent in summaries made before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paired_ate_vs_first: Option<PairedAte>,
}

impl AggregateRow {
    /// The spread of a metric, if it had values.
    pub fn get(&self, name: &str) -> Option<Spread> {
        self.metrics.iter().find(|(n, _)| n == name).map(|(_, s)| *s)
    }
}

/// The `q` quantile of sorted values, linear interpolation (type 7, as numpy's default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// Aggregates rows per (world, filter), in the rows' order of first appearance.
pub fn aggregate(rows: &[SummaryRow]) -> Vec<AggregateRow> {
    let mut keys: Vec<(String, usize, String)> = Vec::new();
    for r in rows {
        let k = (r.world.clone(), r.filter_index, r.filter.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(world, filter_index, filter)| {
            let group: Vec<&SummaryRow> =
                rows.iter().filter(|r| r.world == world && r.filter_index == filter_index).collect();
            let names = group[0].metrics().map(|(n, _)| n);
            let metrics = names
                .iter()
                .enumerate()
                .filter_map(|(i, name)| {
                    let mut v: Vec<f64> =
                        group.iter().filter_map(|r| r.metrics()[i].1).filter(|x| x.is_finite()).collect();
                    if v.is_empty() {
                        return None;
                    }
                    v.sort_by(f64::total_cmp);
                    let spread = Spread { median: quantile(&v, 0.5), iqr: quantile(&v, 0.75) - quantile(&v, 0.25) };
                    Some((name.to_string(), spread))
                })
                .collect();
            let paired_ate_vs_first = (filter_index > 0).then(|| paired_ate(rows, &group)).flatten();
            AggregateRow { world, filter, seeds: group.len(), metrics, paired_ate_vs_first }
        })
        .collect()
}

/// The group's ATE against the first filter's (`filter_index` 0) in the same runs and world.
fn paired_ate(rows: &[SummaryRow], group: &[&SummaryRow]) -> Option<PairedAte> {
    let differences: Vec<f64> = group
        .iter()
        .filter_map(|r| {
            let first = rows.iter().find(|f| f.run == r.run && f.world == r.world && f.filter_index == 0)?;
            let d = r.ate_rmse_m - first.ate_rmse_m;
            d.is_finite().then_some(d)
        })
        .collect();
    PairedAte::from_differences(&differences)
}

/// Both tables, as `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// One row per (world, filter, seed), in sweep order.
    pub runs: Vec<SummaryRow>,
    /// One row per (world, filter).
    pub aggregate: Vec<AggregateRow>,
}

impl Summary {
    /// Sorts rows into sweep order and aggregates them.
    pub fn new(mut runs: Vec<SummaryRow>) -> Self {
        runs.sort_by_key(|r| (r.run, r.filter_index));
        let aggregate = aggregate(&runs);
        Self { runs, aggregate }
    }

    /// Writes `summary.csv`, `aggregate.csv` and `summary.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let mut w = csv::Writer::from_path(dir.join("summary.csv")).context("writing summary.csv")?;
        for r in &self.runs {
            w.serialize(r)?;
        }
        w.flush()?;
        let mut a = String::from("world,filter,seeds,metric,median,iqr\n");
        for g in &self.aggregate {
            for (name, s) in &g.metrics {
                let _ = writeln!(
                    a,
                    "{},{},{},{name},{},{}",
                    csv_field(&g.world),
                    csv_field(&g.filter),
                    g.seeds,
                    s.median,
                    s.iqr
                );
            }
        }
        std::fs::write(dir.join("aggregate.csv"), a).context("writing aggregate.csv")?;
        std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(self)? + "\n")
            .context("writing summary.json")?;
        Ok(())
    }

    /// Reads `summary.json` from a sweep folder.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }

    /// The aggregate as a terminal table. The last column is [`PairedAte`]: the mean ATE
    /// difference against the first filter, its standard error, and the runs better / worse.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<28} {:<34} {:>5} {:>15} {:>15} {:>13} {:>9} {:>9} {:>26}\n",
            "world",
            "filter",
            "seeds",
            "ATE m [IQR]",
            "final m [IQR]",
            "map F1",
            "DR ATE m",
            "ms/step",
            "ATE - 1st m (SE) b/w"
        );
        let cell = |s: Option<Spread>, digits: usize| {
            s.map_or("-".to_string(), |s| format!("{:.d$} [{:.d$}]", s.median, s.iqr, d = digits))
        };
        for g in &self.aggregate {
            let world = Path::new(&g.world).file_name().map_or(g.world.clone(), |f| f.to_string_lossy().into_owned());
            let _ = writeln!(
                out,
                "{:<28} {:<34} {:>5} {:>15} {:>15} {:>13} {:>9} {:>9} {:>26}",
                world,
                g.filter,
                g.seeds,
                cell(g.get("ate_rmse_m"), 3),
                cell(g.get("final_error_m"), 3),
                cell(g.get("map_f1"), 2),
                g.get("dr_ate_rmse_m").map_or("-".into(), |s| format!("{:.3}", s.median)),
                g.get("ms_per_step").map_or("-".into(), |s| format!("{:.2}", s.median)),
                g.paired_ate_vs_first.map_or("-".into(), |p| format!(
                    "{:+.3} ({:.3}) {}/{}",
                    p.mean_difference_m, p.standard_error_m, p.better, p.worse
                )),
            );
        }
        out
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_hand() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&v, 0.25), 1.75);
        assert_eq!(quantile(&v, 0.75), 3.25);
        assert_eq!(quantile(&[5.0], 0.75), 5.0);
    }

    fn row(run: usize, filter_index: usize, seed: u64, ate: f64) -> SummaryRow {
        SummaryRow {
            run,
            world: "w.toml".into(),
            filter_index,
            filter: format!("f{filter_index}"),
            seed,
            steps: 10,
            collisions: 0,
            dr_ate_rmse_m: 1.0,
            ate_rmse_m: ate,
            final_error_m: ate,
            mse_x_m2: 0.0,
            mse_y_m2: 0.0,
            heading_rmse_rad: None,
            cumulative_error_m: 0.0,
            ate_below_dr_from_step: Some(1),
            rpe1_m: None,
            rpe1_rad: None,
            rpe10_m: None,
            rpe10_rad: None,
            map_precision: 0.5,
            map_recall: 0.5,
            map_f1: 0.5,
            free_space_mapped: None,
            mean_n_eff: 10.0,
            imu_bias_rad_per_step: 0.0,
            ms_per_step: 1.0,
        }
    }

    #[test]
    fn aggregate_groups_per_world_and_filter_and_skips_missing_metrics() {
        let rows = vec![row(1, 0, 2, 0.3), row(0, 0, 1, 0.1), row(0, 1, 1, 2.0), row(2, 0, 3, 0.2)];
        let s = Summary::new(rows);
        assert_eq!(
            s.runs.iter().map(|r| (r.run, r.filter_index)).collect::<Vec<_>>(),
            vec![(0, 0), (0, 1), (1, 0), (2, 0)]
        );
        assert_eq!(s.aggregate.len(), 2);
        let f0 = &s.aggregate[0];
        assert_eq!((f0.filter.as_str(), f0.seeds), ("f0", 3));
        assert!((f0.get("ate_rmse_m").unwrap().median - 0.2).abs() < 1e-12);
        assert!((f0.get("ate_rmse_m").unwrap().iqr - 0.1).abs() < 1e-12);
        assert!(f0.get("heading_rmse_rad").is_none());
        assert_eq!(f0.paired_ate_vs_first, None);
        // f1 ran in run 0 only: 2.0 - 0.1, a single pair.
        let p = s.aggregate[1].paired_ate_vs_first.unwrap();
        assert_eq!((p.pairs, p.better, p.worse, p.standard_error_m), (1, 0, 1, 0.0));
        assert!((p.mean_difference_m - 1.9).abs() < 1e-12);
        let dir = tempfile::tempdir().unwrap();
        s.write(dir.path()).unwrap();
        assert_eq!(Summary::read(dir.path()).unwrap(), s);
        let csv = std::fs::read_to_string(dir.path().join("summary.csv")).unwrap();
        assert!(csv.starts_with("run,world,filter_index,filter,seed,"));
        assert_eq!(csv.lines().count(), 5);
    }

    #[test]
    fn later_filters_are_compared_with_the_first_run_by_run() {
        let mut rows = Vec::new();
        for (run, (first, second)) in [(1.0, 0.6), (2.0, 2.0), (3.0, 3.2)].into_iter().enumerate() {
            rows.push(row(run, 0, run as u64, first));
            rows.push(row(run, 1, run as u64, second));
        }
        // Not pairs: a run of another world with the same index, a run without the first filter,
        // and an ATE that is not finite.
        let mut other_world = row(0, 1, 9, 0.0);
        other_world.world = "other.toml".into();
        rows.extend([other_world, row(3, 1, 3, 0.0), row(4, 0, 4, 1.0), row(4, 1, 4, f64::NAN)]);
        let s = Summary::new(rows);
        let p = s.aggregate.iter().find(|g| g.filter == "f1" && g.world == "w.toml").unwrap().paired_ate_vs_first;
        let p = p.unwrap();
        // Differences -0.4, 0 and +0.2: mean -1/15; deviations -1/3, 1/15, 4/15, whose squares sum
        // to 0.18667, so the variance is 0.09333 and the standard error sqrt(0.09333 / 3) = 0.17638.
        assert_eq!((p.pairs, p.better, p.worse), (3, 1, 1));
        assert!((p.mean_difference_m + 1.0 / 15.0).abs() < 1e-12, "{p:?}");
        assert!((p.standard_error_m - 0.176383).abs() < 1e-6, "{p:?}");
        // The other world's f1 has no first filter to compare with.
        let other = s.aggregate.iter().find(|g| g.world == "other.toml").unwrap();
        assert_eq!(other.paired_ate_vs_first, None);
        let table = s.table();
        assert!(table.contains("ATE - 1st m (SE) b/w") && table.contains("-0.067 (0.176) 1/1"), "{table}");
        // A tie within 1 cm counts neither way, also when the subtraction rounds just past it.
        let q = PairedAte::from_differences(&[0.01, -0.01, 0.0100001, 1.21 - 1.20, 0.30 - 0.31]).unwrap();
        assert_eq!((q.better, q.worse), (0, 1));
        assert_eq!(PairedAte::from_differences(&[]), None);
    }

    #[test]
    fn summaries_written_before_the_paired_comparison_still_read() {
        let json = r#"{"world": "w", "filter": "f", "seeds": 1, "metrics": []}"#;
        let row: AggregateRow = serde_json::from_str(json).unwrap();
        assert_eq!(row.paired_ate_vs_first, None);
    }
}
