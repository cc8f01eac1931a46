//! The files of one run's folder: its report, trajectories, the commands and readings it saw,
//! each filter's best map, the effective config and plots. Formats are documented in
//! `docs/formats.md`.

use anyhow::{Context, Result};
use slam_core::map_export::to_map_server;
use slam_core::{ImuReading, Pose2, SonarReading};
use std::fmt::Write as _;
use std::path::Path;

use crate::report::RunReport;
use crate::session::{CrawlerSource, Session};
use crate::sim_run::SimRunPlan;

/// Writes the folder of a run of `plan` into `dir` (created if needed): what `session` saw and
/// estimated, and its evaluation `report`.
pub fn write_run_folder<S: CrawlerSource>(
    dir: &Path,
    plan: &SimRunPlan,
    session: &Session<S>,
    report: &RunReport,
    plots: bool,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))
    };
    write("report.json", (serde_json::to_string_pretty(report)? + "\n").as_bytes())?;
    write("config.toml", plan.effective_config().to_toml().as_bytes())?;
    write("trajectories.csv", trajectories_csv(session).as_bytes())?;
    write("readings.csv", readings_csv(session).as_bytes())?;
    for (i, track) in session.filters.iter().enumerate() {
        let stem = map_stem(i, &track.spec.name);
        let map = to_map_server(&track.filter.best_particle().map, &format!("{stem}.pgm"));
        write(&format!("{stem}.pgm"), &map.pgm)?;
        write(&format!("{stem}.yaml"), map.yaml.as_bytes())?;
    }
    if plots {
        crate::run_plots::write_run_plots(dir, session, report)?;
    }
    Ok(())
}

/// File stem of filter `index`'s map: `map-<index>-<spec with safe characters>`.
pub fn map_stem(index: usize, name: &str) -> String {
    let safe: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
    format!("map-{index}-{safe}")
}

/// One row per step: the true pose, dead reckoning and each filter's estimate (x_m, y_m, yaw_rad).
pub fn trajectories_csv<S: CrawlerSource>(session: &Session<S>) -> String {
    let mut out = String::from("step,true_x_m,true_y_m,true_yaw_rad,dr_x_m,dr_y_m,dr_yaw_rad");
    for i in 0..session.filters.len() {
        let _ = write!(out, ",f{i}_x_m,f{i}_y_m,f{i}_yaw_rad,f{i}_n_eff");
    }
    out.push('\n');
    let pose = |out: &mut String, p: &Pose2| {
        let _ = write!(out, ",{:.6},{:.6},{:.6}", p.x_m, p.y_m, p.yaw_rad);
    };
    for (k, obs) in session.observations.iter().enumerate() {
        let _ = write!(out, "{}", k + 1);
        match obs.truth {
            Some(p) => pose(&mut out, &p),
            None => out.push_str(",,,"),
        }
        pose(&mut out, &session.dead_reckoning[k]);
        for track in &session.filters {
            pose(&mut out, &track.estimates[k]);
            let _ = write!(out, ",{:.3}", track.n_eff[k]);
        }
        out.push('\n');
    }
    out
}

/// One row per step with the command sent and everything sensed after it. Sonar ranges are in
/// metres, empty for no echo; IMU readings are `a<yaw_rad>` (absolute) or `d<dyaw_rad>` (delta),
/// separated by `;`. Step 0 is the scan before the first move.
pub fn readings_csv<S: CrawlerSource>(session: &Session<S>) -> String {
    let sonars = session.source.geometry().sonars.len();
    let mut out = String::from("step,cmd_dx_m,cmd_dy_m,cmd_dyaw_rad,collided");
    for i in 0..sonars {
        let _ = write!(out, ",sonar{i}_m");
    }
    out.push_str(",imu\n");
    let row =
        |out: &mut String, step: usize, cmd: Option<&slam_core::MotionCommand>, obs: &crate::session::Observation| {
            match cmd {
                Some(c) => {
                    let _ =
                        write!(out, "{step},{:.6},{:.6},{:.6},{}", c.dx_m, c.dy_m, c.dyaw_rad, u8::from(obs.collided));
                }
                None => {
                    let _ = write!(out, "{step},,,,0");
                }
            }
            for r in &obs.sonar {
                match r {
                    SonarReading::Echo { range_m } => {
                        let _ = write!(out, ",{range_m:.4}");
                    }
                    SonarReading::NoEcho => out.push(','),
                }
            }
            out.push(',');
            let imu: Vec<String> = obs
                .imu
                .iter()
                .map(|r| match r {
                    ImuReading::AbsoluteYaw { yaw_rad } => format!("a{yaw_rad:.6}"),
                    ImuReading::DeltaYaw { dyaw_rad } => format!("d{dyaw_rad:.6}"),
                })
                .collect();
            out.push_str(&imu.join(";"));
            out.push('\n');
        };
    row(&mut out, 0, None, &session.initial);
    for (k, (cmd, obs)) in session.commands.iter().zip(&session.observations).enumerate() {
        row(&mut out, k + 1, Some(cmd), obs);
    }
    out
}
