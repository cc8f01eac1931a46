//! End-to-end tests of `crawler-slam sim` through the real binary.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crawler-slam"))
}

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(path)
}

/// Runs the binary; `sim` runs get `--no-record` unless they record somewhere themselves, so that
/// tests do not fill `runs/`.
fn run(args: &[&str]) -> Output {
    bin().args(args).args(no_record(args)).output().expect("the binary runs")
}

fn no_record(args: &[&str]) -> Vec<&'static str> {
    if args.first() == Some(&"sim") && !args.contains(&"--record") { vec!["--no-record"] } else { vec![] }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn report(args: &[&str], env_threads: Option<&str>) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.json");
    let mut cmd = bin();
    cmd.args(args).args(no_record(args)).arg("--report").arg(&path);
    if let Some(t) = env_threads {
        cmd.env("RAYON_NUM_THREADS", t);
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn without_timings(mut v: serde_json::Value) -> serde_json::Value {
    for f in v["filters"].as_array_mut().unwrap() {
        f.as_object_mut().unwrap().remove("ms_per_step");
    }
    v
}

#[test]
fn report_has_the_documented_fields_and_is_reproducible_across_thread_counts() {
    let args = [
        "sim",
        "--headless",
        "--steps",
        "120",
        "--seed",
        "3",
        "--filter",
        "likelihood-field:30",
        "--filter",
        "beam:20,rays=3",
    ];
    let one = report(&args, Some("1"));
    let two = report(&args, Some("2"));
    for key in ["world", "seed", "steps", "dead_reckoning", "filters"] {
        assert!(one.get(key).is_some(), "missing {key}");
    }
    assert_eq!(one["steps"], 120);
    let f = &one["filters"][1];
    for key in [
        "name",
        "model",
        "particles",
        "ate_rmse_m",
        "final_error_m",
        "mse_x_m2",
        "mse_y_m2",
        "heading_rmse_rad",
        "ate_below_dead_reckoning_from_step",
        "map_f1",
        "imu_bias_rad_per_step",
        "ms_per_step",
    ] {
        assert!(f.get(key).is_some(), "missing filters[].{key}");
    }
    assert_eq!(f["model"], "beam");
    assert_eq!(f["particles"], 20);
    assert_eq!(without_timings(one), without_timings(two));
}

#[test]
fn the_imu_bias_estimate_is_set_by_the_spec_and_reported() {
    // With the estimate on, the filter's corrections move it (within its bound, one
    // `yaw_sigma_rad` per step); off (the default), it reports 0. Whether it settles on the
    // simulated IMU's 1e-4 rad per step takes thousands of steps (docs/experiments.md).
    let args = |spec: &'static str| ["sim", "--headless", "--steps", "200", "--seed", "2", "--filter", spec];
    let on = report(&args("likelihood-field:30,imu_bias_gain=0.01"), None);
    let bias = on["filters"][0]["imu_bias_rad_per_step"].as_f64().unwrap();
    assert!(bias != 0.0 && bias.abs() <= 0.002, "{bias}");
    let off = report(&args("likelihood-field:30"), None);
    assert_eq!(off["filters"][0]["imu_bias_rad_per_step"].as_f64(), Some(0.0));
}

#[test]
fn bad_input_fails_with_a_clear_message() {
    let o = run(&["sim", "--headless", "--world", "no/such/world.toml"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no/such/world.toml"), "{}", stderr(&o));

    let o = run(&["sim", "--headless", "--filter", "beam:10,bogus=1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown key `bogus`"), "{}", stderr(&o));

    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "resolution_m = 0.05\n[start\nx_m = 1\n").unwrap();
    let o = run(&["sim", "--headless", "--world", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("bad.toml:2:") || (e.contains("bad.toml") && e.contains("line 2")), "{e}");

    let cfg = dir.path().join("cfg.toml");
    std::fs::write(&cfg, "[crawler]\nsonar_dropout = 0.5\n").unwrap();
    let o = run(&["sim", "--headless", "--config", cfg.to_str().unwrap(), "--steps", "1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("sonar_dropout") && stderr(&o).contains("line 2"), "{}", stderr(&o));

    let o = run(&["sim", "--headless", "--report", "/no/such/dir/r.json", "--steps", "1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));

    let o = run(&["sim", "--headless", "--start", "1,2"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("X,Y,YAW"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn intel_building_runs() {
    let intel = repo("../shared/worlds/intel.yaml");
    if !intel.exists() {
        eprintln!("skipped: {} not present", intel.display());
        return;
    }
    let r = report(
        &["sim", "--headless", "--world", intel.to_str().unwrap(), "--steps", "60", "--filter", "likelihood-field:20"],
        None,
    );
    assert_eq!(r["steps"], 60);
    assert!(r["filters"][0]["ate_rmse_m"].as_f64().unwrap().is_finite());
}

#[test]
fn saved_maps_open_as_map_server_maps() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&[
        "sim",
        "--headless",
        "--steps",
        "50",
        "--filter",
        "likelihood-field:10",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let yaml = std::fs::read_to_string(dir.path().join("map-0-likelihood-field_10.yaml")).unwrap();
    assert!(yaml.contains("image: map-0-likelihood-field_10.pgm"));
    let pgm = std::fs::read(dir.path().join("map-0-likelihood-field_10.pgm")).unwrap();
    assert!(pgm.starts_with(b"P5\n"));
    assert!(pgm.contains(&0) && pgm.contains(&254) && pgm.contains(&205), "occupied, free and unknown pixels");
    assert!(std::fs::read_to_string(dir.path().join("config.toml")).unwrap().contains("[filter.beam]"));
}

/// Issue 2's acceptance run: on the loop world, 900 steps, seed 1, the likelihood-field filter's
/// ATE is at most half of dead reckoning's.
#[test]
fn likelihood_field_halves_dead_reckoning_on_the_loop() {
    let world = repo("worlds/loop.toml");
    let r = report(
        &[
            "sim",
            "--headless",
            "--world",
            world.to_str().unwrap(),
            "--steps",
            "900",
            "--seed",
            "1",
            "--filter",
            "likelihood-field:100",
            "--filter",
            "beam:100",
        ],
        None,
    );
    let dr = r["dead_reckoning"]["ate_rmse_m"].as_f64().unwrap();
    let lf = r["filters"][0]["ate_rmse_m"].as_f64().unwrap();
    assert_eq!(r["collisions"], 0);
    assert!(lf <= 0.5 * dr, "likelihood field ATE {lf:.3} m vs dead reckoning {dr:.3} m");
}

/// Issue 4: `sim --record a.mcap` then `replay a.mcap --report r.json` reproduces the sim report's
/// estimates; a default `sim` archives its run under `runs/`.
#[test]
fn a_recorded_sim_run_replays_to_the_same_report() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("a.mcap");
    let (sim_report, replay_report) = (dir.path().join("s.json"), dir.path().join("r.json"));
    let world = repo("worlds/loop.toml");
    let o = bin()
        .args(["sim", "--headless", "--world", world.to_str().unwrap(), "--steps", "150", "--seed", "5"])
        .args(["--filter", "likelihood-field:40", "--filter", "beam:20,rays=3"])
        .args(["--record", rec.to_str().unwrap(), "--report", sim_report.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["replay", "--headless", rec.to_str().unwrap(), "--report", replay_report.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |p: &PathBuf| without_timings(serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap());
    assert_eq!(read(&sim_report), read(&replay_report));
    // Another filter on the same data runs too.
    let o = run(&["replay", "--headless", rec.to_str().unwrap(), "--filter", "likelihood-field:10"]);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("likelihood-field:10"), "{}", stderr(&o));

    // Without --record or --no-record the run is archived in runs/ of the working directory.
    let o = bin().current_dir(dir.path()).args(["sim", "--headless", "--steps", "20"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let runs: Vec<PathBuf> = std::fs::read_dir(dir.path().join("runs")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(runs.len(), 1);
    for f in ["record.mcap", "report.json", "readings.csv", "trajectories.png"] {
        assert!(runs[0].join(f).is_file(), "the archive lacks {f}");
    }
}

/// Per step from the 100th on, the running ATE (RMSE of the position error up to that step) of the
/// first filter and of dead reckoning, from a run folder's `trajectories.csv`.
fn running_ate(run_dir: &std::path::Path) -> Vec<(usize, f64, f64)> {
    let (mut sum_f, mut sum_dr) = (0.0, 0.0);
    let mut running = Vec::new();
    for (k, (f, dr)) in squared_errors(run_dir).into_iter().enumerate() {
        sum_f += f;
        sum_dr += dr;
        let n = (k + 1) as f64;
        if k + 1 >= 100 {
            running.push((k + 1, (sum_f / n).sqrt(), (sum_dr / n).sqrt()));
        }
    }
    running
}

/// Per step of `trajectories.csv`, the squared position errors of the first filter and of dead
/// reckoning, m^2.
fn squared_errors(run_dir: &std::path::Path) -> Vec<(f64, f64)> {
    let csv = std::fs::read_to_string(run_dir.join("trajectories.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (tx, ty, dx, dy, fx, fy) =
        (col("true_x_m"), col("true_y_m"), col("dr_x_m"), col("dr_y_m"), col("f0_x_m"), col("f0_y_m"));
    lines
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
            ((v[fx] - v[tx]).powi(2) + (v[fy] - v[ty]).powi(2), (v[dx] - v[tx]).powi(2) + (v[dy] - v[ty]).powi(2))
        })
        .collect()
}

/// `sim --goal X,Y` drives straight at the point on the estimate: it arrives across open floor, and
/// a wall in the way ends the drive at the sonar stop (before the stop, the blocked drive pushed
/// against the central block for 36 collisions while its estimate slid on to "arrived"). The wall
/// is met at 30 degrees: the line to the goal passes west of the block's south-west corner and
/// meets its west face (x = 1.3) near y = 1.78, so the face lies in the blind sector between the
/// front and the right cone, and the front sonar's nearest echo overstates the clearance of the
/// body's front-right. The drive may bump it once before the stop: measured over seeds 1-10, one
/// bump in 6 runs (seed 7: two), none in 4; with the occupied band centred on the echo (the
/// estimate differs), one in 4 runs.
#[test]
fn a_goal_drive_arrives_or_stops_short_of_a_wall_in_the_way() {
    let world = repo("worlds/loop.toml");
    let drive = |goal: &str| {
        let goal = format!("--goal={goal}");
        let r = report(&["sim", "--headless", "--world", world.to_str().unwrap(), goal.as_str(), "--seed", "1"], None);
        r["exploration"].clone()
    };
    let open = drive("1.5,0.65");
    assert!(open["stop_reason"].as_str().unwrap().starts_with("arrived"), "{open}");
    assert_eq!(open["collisions"], 0, "{open}");
    // From (0.65, 0.65) to the west room: the block's west face lies in the way, met obliquely.
    let walled = drive("2.0,3.0");
    assert!(walled["stop_reason"].as_str().unwrap().starts_with("blocked"), "{walled}");
    assert!(walled["collisions"].as_u64().unwrap() <= 1, "{walled}");
    assert!(walled["steps"].as_u64().unwrap() < 100, "{walled}");
}

/// Issue 5's acceptance run on the loop world: `sim --explore --steps 6000 --seed 1`. Returns the
/// report and the running ATE of the filter and of dead reckoning ([`running_ate`]).
fn explore_loop_seed_1() -> (serde_json::Value, Vec<(usize, f64, f64)>) {
    let dir = tempfile::tempdir().unwrap();
    let world = repo("worlds/loop.toml");
    let out = dir.path().join("run");
    let r = report(
        &[
            "sim",
            "--headless",
            "--explore",
            "--world",
            world.to_str().unwrap(),
            "--steps",
            "6000",
            "--seed",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        None,
    );
    let from_step = ate_below_dead_reckoning_from_step(&out);
    assert_eq!(
        r["filters"][0]["ate_below_dead_reckoning_from_step"].as_u64().map(|s| s as usize),
        from_step,
        "the report's step agrees with trajectories.csv"
    );
    (r, running_ate(&out))
}

/// The first step from which the first filter's running ATE stays below dead reckoning's to the
/// end, from `trajectories.csv` (as the report's `ate_below_dead_reckoning_from_step`).
fn ate_below_dead_reckoning_from_step(run_dir: &std::path::Path) -> Option<usize> {
    let (mut sum_f, mut sum_dr, mut from) = (0.0, 0.0, None);
    for (k, (f, dr)) in squared_errors(run_dir).into_iter().enumerate() {
        sum_f += f;
        sum_dr += dr;
        from = if sum_f < sum_dr { from.or(Some(k + 1)) } else { None };
    }
    from
}

/// Issue 5, check 2, as `docs/experiments.md` states it ("Walls that shadow the cone"): the Intel
/// building, seed 1, the tight spec with a calibrated gyro and the shadow option, a budget of 60000
/// steps. It stops "explored" (measured after 33665 steps, at 0.912), with no collision, an ATE
/// below dead reckoning's (0.182 against 25.81 m) and a running ATE below it from step 500 on at
/// the latest, as the multi-seed loop test has it (measured: from step 214; over the loop's 36
/// seeds with the defaults, from steps 8 to 406). Ignored: it takes several minutes even optimised
/// (`cargo test -p crawler-slam --test cli_sim -- --ignored issue_5_check_2`).
#[test]
#[ignore = "a 33665-step Intel exploration, several minutes; run with --ignored"]
fn issue_5_check_2_intel_is_explored_to_90_percent() {
    let intel = repo("../shared/worlds/intel.yaml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let spec = "likelihood-field:100,imu.initial_bias_rad_per_step=0.000097,imu.yaw_sigma_rad=0.0003,\
                motion.translation_sigma_per_m=0.05,motion.translation_sigma_floor_m=0.001,\
                inverse_sonar.shadow_log_odds=3.4";
    let r = report(
        &[
            "sim",
            "--headless",
            "--explore",
            "--world",
            intel.to_str().unwrap(),
            "--steps",
            "60000",
            "--seed",
            "1",
            "--filter",
            spec,
            "--out",
            out.to_str().unwrap(),
        ],
        None,
    );
    let e = &r["exploration"];
    assert!(e["stop_reason"].as_str().unwrap().starts_with("explored"), "{e}");
    assert!(e["explored_fraction"].as_f64().unwrap() >= 0.9, "{e}");
    assert_eq!(e["collisions"], 0, "{e}");
    let f = &r["filters"][0];
    assert!(f["ate_rmse_m"].as_f64().unwrap() < r["dead_reckoning"]["ate_rmse_m"].as_f64().unwrap(), "{r}");
    let from_step = f["ate_below_dead_reckoning_from_step"].as_u64().expect("below at the end");
    assert!(from_step <= 500, "{from_step}");
    assert_eq!(ate_below_dead_reckoning_from_step(&out), Some(from_step as usize));
}

/// Issue 5, what holds today on the loop world, over seeds 1-8 (one run is a chaotic closed loop:
/// any change of one command changes the rest of the run, so a single seed says little; measured
/// over 36 seeds in `docs/experiments.md`): at most one of the runs uses up the 6000-step budget
/// (measured: none; seed 8 did, at 0.827, before the sonar stop), the others stop by themselves;
/// the filter's ATE is below dead reckoning's over every run and, running, at every step from the
/// 500th on (measured: from step 406 on in all eight, seed 6's filter up to 6.4 mm worse before;
/// from step 184 on with the occupied band centred on the echo; seed 1's was up to 5.9 cm worse
/// until step 454 before the known-free arc rule); at most one of the 8 runs ends on a collision
/// (measured: none; 1 before the sonar stop, seed 6; 5 without the clearance costs); and half of
/// them map at least 88 % of the reachable free space (measured 2026-12-21 with the look points:
/// the fifth of eight 0.918, best 0.928, seed 3 0.928 where it stopped at 0.764 with frontiers
/// unreachable before them; earlier the fifth of eight 0.907, 0.898 with the centred band, 0.849
/// before the known-free arc rule, 0.853 before the sonar stop; with the trail of the last 1000
/// commands only, 0.798).
#[test]
fn exploring_the_loop_mostly_stops_by_itself_and_without_collisions() {
    let dir = tempfile::tempdir().unwrap();
    let world = repo("worlds/loop.toml");
    let out = dir.path().join("sweep");
    let o = run(&[
        "batch",
        "--explore",
        "--world",
        world.to_str().unwrap(),
        "--steps",
        "6000",
        "--seeds",
        "1..8",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut runs: Vec<PathBuf> = std::fs::read_dir(out.join("runs")).unwrap().map(|e| e.unwrap().path()).collect();
    runs.sort();
    assert_eq!(runs.len(), 8);
    let (mut collided, mut fractions, mut over_budget, mut sonar_stops) = (0, Vec::new(), 0, 0);
    for run_dir in &runs {
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run_dir.join("report.json")).unwrap()).unwrap();
        let e = &r["exploration"];
        let stop = e["stop_reason"].as_str().unwrap();
        // The budget is the only stop that is not the explorer's own, and it is stated.
        let budget = stop.starts_with("step budget");
        assert_eq!(budget, e["steps"].as_u64().unwrap() == 6000, "{e}");
        over_budget += usize::from(budget);
        // Reported, and a part of the commands.
        assert!(e["steps_over_trail"].as_u64().unwrap() < e["steps"].as_u64().unwrap(), "{e}");
        sonar_stops += e["sonar_stops"].as_u64().unwrap();
        collided += usize::from(e["collisions"].as_u64().unwrap() > 0);
        fractions.push(e["explored_fraction"].as_f64().unwrap());
        // In the first few hundred steps dead reckoning can be as good or better, by up to 6.4 mm
        // (seed 6, until step 405); from step 500 on the filter must stay below it (a margin for
        // these chaotic runs).
        for (k, lf, dr) in running_ate(run_dir).into_iter().filter(|&(k, _, _)| k >= 500) {
            assert!(lf < dr, "{}: step {k}: running ATE {lf:.3} m, dead reckoning {dr:.3} m", run_dir.display());
        }
        let (lf, dr) =
            (r["filters"][0]["ate_rmse_m"].as_f64().unwrap(), r["dead_reckoning"]["ate_rmse_m"].as_f64().unwrap());
        assert!(lf < dr, "{}: ATE {lf} m, dead reckoning {dr} m", run_dir.display());
    }
    fractions.sort_by(f64::total_cmp);
    assert!(over_budget <= 1, "{over_budget} of 8 runs used up the step budget");
    assert!(collided <= 1, "{collided} of 8 runs collided");
    // The sonar stop is wired in: it refuses steps in some runs (seed 6 walked into a wall before).
    assert!(sonar_stops > 0, "the sonar stop never acted");
    assert!(fractions[4] >= 0.88, "explored fractions {fractions:?}");
}

/// Issue 5's full check 1: `sim --explore --steps 6000 --seed 1` on the loop stops with
/// `explored`, at least 90 % of the reachable free space mapped and no collision, and the filter's
/// running ATE stays below dead reckoning's at every step from the 100th on. Measured: explored
/// 0.9004 after 3590 steps, LF ATE 0.290 m against 6.67 m, with the remembered echoes of the sonar
/// stop (before them: 0.950 after 3384 steps; 0.898 with the occupied band centred on the echo,
/// before 2026-12-21). Of 36 seeds, 22 meet the stop, coverage, collision and final ATE terms (17
/// before the look points; the running ATE was last counted before the remembered echoes: 8 of
/// 16; `docs/experiments.md`).
#[test]
fn issue_5_check_1_loop_is_explored_to_90_percent() {
    let (r, running) = explore_loop_seed_1();
    let e = &r["exploration"];
    assert!(e["stop_reason"].as_str().unwrap().starts_with("explored"), "{e}");
    assert!(e["explored_fraction"].as_f64().unwrap() >= 0.9, "{e}");
    assert_eq!(e["collisions"], 0, "{e}");
    assert!(running.iter().all(|&(_, lf, dr)| lf < dr));
    let from_step = r["filters"][0]["ate_below_dead_reckoning_from_step"].as_u64().expect("below at the end");
    assert!(from_step <= 100, "{from_step}");
    // An "explored" stop leaves at most isolated patches and pockets among its frontiers.
    let left = e["frontiers_left"].as_array().expect("the report lists the frontiers left");
    assert!(left.iter().all(|f| matches!(f["status"].as_str(), Some("isolated" | "pocket"))), "{e}");
}
