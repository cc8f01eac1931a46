//! End to end: the firmware emulator on a pseudo-terminal, the Python bridge forwarding TCP to it,
//! and `crawler-slam real` driving a 50-step trajectory through both with `--record`; the
//! recording replays. Killing `real` mid-run leaves a recording that replays up to its last step.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crawler-slam"))
}

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(path)
}

/// Kills its process when dropped, so a failing test leaves nothing running.
struct Killed(Child);
impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn wait_for_port(port: u16) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "the bridge did not start listening");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Starts the emulator on a pty and the bridge in front of it; returns them and the bridge's port.
fn emulator_and_bridge() -> Option<(Killed, Killed, u16)> {
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!("skipped: python3 is not available");
        return None;
    }
    let mut emulator = bin().args(["emulate", "--pty", "--seed", "4"]).stdout(Stdio::piped()).spawn().unwrap();
    let mut line = String::new();
    BufReader::new(emulator.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let pty = line.trim().to_string();
    assert!(Path::new(&pty).exists(), "the emulator printed `{pty}`");
    let port = free_port();
    let bridge = Command::new("python3")
        .arg(repo("bridge-py/crawler_bridge.py"))
        .args(["--serial", &pty, "--listen", &format!("127.0.0.1:{port}"), "--timeout-s", "6"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (emulator, bridge) = (Killed(emulator), Killed(bridge));
    wait_for_port(port);
    Some((emulator, bridge, port))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn replay(path: &Path) -> (Output, serde_json::Value) {
    let report = path.with_extension("json");
    let o = bin().args(["replay", path.to_str().unwrap(), "--report", report.to_str().unwrap()]).output().unwrap();
    let v = if o.status.success() {
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap()
    } else {
        serde_json::Value::Null
    };
    (o, v)
}

#[test]
fn emulator_bridge_and_real_drive_fifty_steps_and_the_recording_replays() {
    let Some((_emulator, _bridge, port)) = emulator_and_bridge() else { return };
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("real.mcap");
    let report = dir.path().join("real.json");
    let o = bin()
        .args(["real", "--connect", &format!("tcp://127.0.0.1:{port}"), "--steps", "50"])
        .args(["--record", rec.to_str().unwrap(), "--report", report.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let live: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(live["steps"], 50);
    let (o, replayed) = replay(&rec);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(replayed["steps"], 50);
    assert_eq!(replayed["filters"][0]["mean_n_eff"], live["filters"][0]["mean_n_eff"], "replay reproduces the run");
}

/// `real --explore` explores on the first filter's map and reports its exploration section as a
/// simulated run does, without the explored fraction (there is no true world to compare with):
/// the area mapped free, the estimated path, the steps, and why it stopped.
#[test]
fn real_explore_reports_its_exploration_section() {
    let Some((_emulator, _bridge, port)) = emulator_and_bridge() else { return };
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("explore.json");
    // Archived under the temporary folder's runs/, with the estimates in trajectories.csv.
    let o = bin()
        .current_dir(dir.path())
        .args(["real", "--connect", &format!("tcp://127.0.0.1:{port}"), "--explore", "--steps", "40"])
        .args(["--report", report.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let e = &r["exploration"];
    assert!(e["explored_fraction"].is_null(), "{e}");
    let steps = e["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps <= 40 && r["steps"] == steps, "{r}");
    assert_eq!(e["collisions"], r["collisions"]);
    let reason = e["stop_reason"].as_str().unwrap();
    assert!(steps < 40 || reason == "step budget: 40 steps used up with frontiers left", "{reason}");
    assert!(e["mapped_free_m2"].as_f64().unwrap() > 0.1, "{e}");
    // No ground truth: the path is the first filter's estimate, from the origin (the start).
    let run = std::fs::read_dir(dir.path().join("runs")).unwrap().next().unwrap().unwrap().path();
    let csv = std::fs::read_to_string(run.join("trajectories.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let (ix, iy) =
        (header.iter().position(|&h| h == "f0_x_m").unwrap(), header.iter().position(|&h| h == "f0_y_m").unwrap());
    let mut previous = (0.0, 0.0);
    let mut estimated_m = 0.0;
    for line in csv.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        let p: (f64, f64) = (v[ix].parse().unwrap(), v[iy].parse().unwrap());
        estimated_m += ((p.0 - previous.0).powi(2) + (p.1 - previous.1).powi(2)).sqrt();
        previous = p;
    }
    let path_m = e["path_length_m"].as_f64().unwrap();
    // The CSV holds the estimates to the micrometre.
    assert!(path_m > 0.1 && (path_m - estimated_m).abs() < 1e-4, "{path_m} against {estimated_m}");
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("exploration: ") && table.contains("explored - of the reachable free space"), "{table}");
}

#[test]
fn killing_real_mid_run_leaves_a_readable_recording() {
    let Some((_emulator, _bridge, port)) = emulator_and_bridge() else { return };
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("killed.mcap");
    let child = bin()
        .args(["real", "--connect", &format!("tcp://127.0.0.1:{port}"), "--steps", "100000"])
        .args(["--record", rec.to_str().unwrap()])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut child = Killed(child);
    // Kill it once it has flushed steps (it flushes after every step): the file exists and has
    // grown since it was first seen. A fixed sleep failed on a loaded machine (nothing written
    // yet after 1.5 s).
    let deadline = Instant::now() + Duration::from_secs(60);
    let size = || std::fs::metadata(&rec).map_or(0, |m| m.len());
    while size() == 0 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    let first = size();
    while size() <= first && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(200));
    child.0.kill().unwrap(); // SIGKILL: no chance to finish the file
    child.0.wait().unwrap();
    let (o, replayed) = replay(&rec);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(replayed["steps"].as_u64().unwrap() > 0, "{replayed}");
    assert!(stderr(&o).contains("warning") || stderr(&o).contains("cut short"), "{}", stderr(&o));
}

#[test]
fn garbage_on_the_wire_is_an_error_not_a_panic() {
    // A server that answers the handshake with garbage.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        use std::io::Write;
        if let Ok((mut s, _)) = listener.accept() {
            let _ = s.write_all(b"\xff\xfe garbage \x01\n");
            std::thread::sleep(Duration::from_millis(500));
        }
    });
    let o = bin()
        .args(["real", "--connect", &format!("tcp://127.0.0.1:{port}"), "--no-record", "--steps", "5"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(!e.contains("panicked") && e.contains("error"), "{e}");
}
