//! End-to-end tests of `crawler-slam replay` through the real binary: headless (with and without
//! `--headless`), in the viewer under Xvfb (a real window, rendered by wgpu on Mesa's software
//! rasterizer, as the viewer's own PNG snapshot test renders), and bad input.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_crawler-slam"));
    cmd.env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY");
    cmd
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Records a short simulated run with two filters into `dir/run.mcap`.
fn record(dir: &Path, steps: usize) -> PathBuf {
    let path = dir.join("run.mcap");
    let o = bin()
        .args(["sim", "--headless", "--steps", &steps.to_string(), "--seed", "2"])
        .args(["--filter", "likelihood-field:20", "--filter", "beam:10,rays=3"])
        .args(["--record", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    path
}

/// An X server of our own on a free display, stopped when dropped.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    /// Starts Xvfb, or `None` when it is not installed (CI installs it: there it must start).
    fn start() -> Option<Self> {
        let spawned = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn();
        let mut child = match spawned {
            Ok(c) => c,
            Err(e) if std::env::var_os("CI").is_none() => {
                eprintln!("skipped: Xvfb does not start here ({e}); CI installs it");
                return None;
            }
            Err(e) => panic!("Xvfb does not start: {e}"),
        };
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let number = line.trim();
        assert!(!number.is_empty() && number.chars().all(|c| c.is_ascii_digit()), "Xvfb said `{line}`");
        Some(Self { child, display: format!(":{number}") })
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs `cmd` to its end, killing it (and failing) after `timeout`.
fn output_within(mut cmd: Command, timeout: Duration) -> Output {
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > timeout {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!("still running after {timeout:?}; stderr: {}", stderr(&o));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn replay_in_the_viewer_writes_a_screenshot() {
    let Some(x) = Xvfb::start() else { return };
    let dir = tempfile::tempdir().unwrap();
    let rec = record(dir.path(), 60);
    let shot = dir.path().join("shot.png");
    let mut cmd = bin();
    cmd.env("DISPLAY", &x.display).args([
        "replay",
        rec.to_str().unwrap(),
        "--screenshot",
        shot.to_str().unwrap(),
        "--quit-after-steps",
        "25",
    ]);
    let o = output_within(cmd, Duration::from_secs(240));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("after 25 steps"), "{}", stderr(&o));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("ATE"), "the viewer ran, not the headless report");
    let image = image::open(&shot).expect("a PNG").to_rgba8();
    assert!(image.width() >= 800 && image.height() >= 500, "{} x {}", image.width(), image.height());
    // A drawn window, not a blank frame: the panels' greys, the world's black and white, paths.
    let mut colours: Vec<[u8; 4]> = image.pixels().step_by(7).map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 50, "only {} colours", colours.len());
}

/// A run in the viewer is recorded like a headless one and replays, and writes its folder (`--out`)
/// when the window closes, with the report the replay reproduces.
#[test]
fn a_run_in_the_viewer_is_recorded() {
    let Some(x) = Xvfb::start() else { return };
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("gui.mcap");
    let shot = dir.path().join("shot.png");
    let folder = dir.path().join("run");
    let mut cmd = bin();
    cmd.env("DISPLAY", &x.display).args(["sim", "--filter", "likelihood-field:20", "--quit-after-steps", "15"]);
    cmd.args(["--screenshot", shot.to_str().unwrap(), "--record", rec.to_str().unwrap()]);
    cmd.args(["--out", folder.to_str().unwrap()]);
    let o = output_within(cmd, Duration::from_secs(240));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("recorded {}", rec.display())), "{}", stderr(&o));
    for f in ["report.json", "trajectories.csv", "readings.csv", "config.toml", "trajectories.png"] {
        assert!(folder.join(f).is_file(), "the viewer's run folder lacks {f}");
    }
    let replayed = dir.path().join("replayed.json");
    let o = bin()
        .args(["replay", rec.to_str().unwrap(), "--headless", "--report", replayed.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("| 15 steps |"), "{}", String::from_utf8_lossy(&o.stdout));
    let read = |p: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        for f in v["filters"].as_array_mut().unwrap() {
            f.as_object_mut().unwrap().remove("ms_per_step");
        }
        v
    };
    assert_eq!(read(&folder.join("report.json")), read(&replayed));
}

#[test]
fn headless_replay_reproduces_the_recorded_report_and_is_the_fallback_without_a_display() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let sim_report = dir.path().join("s.json");
    let o = bin()
        .args(["sim", "--headless", "--steps", "40", "--seed", "2", "--filter", "likelihood-field:20"])
        .args(["--record", path.to_str().unwrap(), "--report", sim_report.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |p: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        for f in v["filters"].as_array_mut().unwrap() {
            f.as_object_mut().unwrap().remove("ms_per_step");
        }
        v
    };
    for (flags, note) in [(&["--headless"][..], false), (&[][..], true)] {
        let report = dir.path().join("r.json");
        let o = bin()
            .args(["replay", path.to_str().unwrap(), "--report", report.to_str().unwrap()])
            .args(flags)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(stderr(&o).contains("no display found; running headless"), note, "{}", stderr(&o));
        assert_eq!(read(&report), read(&sim_report));
    }
}

/// Runs `replay` with `args`; it must fail with `code` and no panic.
fn fails(args: &[&str], code: i32) -> String {
    let o = bin().arg("replay").args(args).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn bad_input_fails_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such.mcap");
    let e = fails(&[missing.to_str().unwrap()], 1);
    assert!(e.contains("no-such.mcap"), "{e}");

    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, "these are notes, not a recording\n").unwrap();
    let e = fails(&[text.to_str().unwrap(), "--headless"], 1);
    assert!(e.contains("notes.mcap") && e.contains("not a crawler-slam recording"), "{e}");

    // Cut short before its first chunk: not readable, and it says so.
    let rec = record(dir.path(), 10);
    let bytes = std::fs::read(&rec).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..40.min(bytes.len())]).unwrap();
    let e = fails(&[cut.to_str().unwrap()], 1);
    assert!(e.contains("cut.mcap"), "{e}");

    // The viewer's options conflict with --headless (a usage error).
    fails(&[rec.to_str().unwrap(), "--headless", "--screenshot", "x.png"], 2);
}
