//! End-to-end tests of `crawler-slam batch` and `batch merge` through the real binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crawler-slam")).args(args).output().expect("the binary runs")
}

fn repo(path: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(path).to_string_lossy().into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// summary.csv without its timing column.
fn results(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let timing = header.iter().position(|h| *h == "ms_per_step").unwrap();
    text.lines()
        .map(|l| l.split(',').enumerate().filter(|(i, _)| *i != timing).map(|(_, v)| v).collect::<Vec<_>>().join(","))
        .collect::<Vec<_>>()
        .join("\n")
}

fn sweep(out: &Path, extra: &[&str]) -> Output {
    let (arena, lp) = (repo("worlds/arena.toml"), repo("worlds/loop.toml"));
    let mut args = vec![
        "batch",
        "--world",
        &lp,
        "--world",
        &arena,
        "--filter",
        "likelihood-field:20",
        "--filter",
        "beam:10",
        "--seeds",
        "1..2",
        "--steps",
        "40",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn a_sweep_writes_everything_and_reruns_identically() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let o = sweep(&a, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("ATE m [IQR]") && table.contains("beam:10"), "{table}");
    for f in ["summary.csv", "summary.json", "aggregate.csv", "config.toml", "ate-0.png", "ate-1.png"] {
        assert!(a.join(f).is_file(), "missing {f}");
    }
    let runs: Vec<_> = std::fs::read_dir(a.join("runs")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(runs.len(), 4, "2 worlds x 2 seeds");
    for r in &runs {
        for f in [
            "report.json",
            "trajectories.csv",
            "readings.csv",
            "config.toml",
            "trajectories.png",
            "errors.png",
            "neff.png",
            "map-0-likelihood-field_20.pgm",
            "map-1-beam_10.yaml",
        ] {
            assert!(r.join(f).is_file(), "{} lacks {f}", r.display());
        }
    }
    let png = image::open(a.join("runs/000-loop-seed1/trajectories.png")).unwrap();
    assert!(png.width() > 300 && png.height() > 200);
    assert_eq!(std::fs::read_to_string(a.join("summary.csv")).unwrap().lines().count(), 1 + 2 * 2 * 2);

    // Rerun from the written config: identical results apart from timing.
    let o = run(&["batch", "--sweep", a.join("config.toml").to_str().unwrap(), "--out", b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(results(&a), results(&b));
}

#[test]
fn two_shards_merged_equal_the_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, s1, s2, merged) =
        (dir.path().join("w"), dir.path().join("s1"), dir.path().join("s2"), dir.path().join("m"));
    for (out, extra) in [
        (&whole, vec!["--no-plots"]),
        (&s1, vec!["--no-plots", "--shard", "1/2"]),
        (&s2, vec!["--no-plots", "--shard", "2/2"]),
    ] {
        let o = sweep(out, &extra);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = run(&["batch", "merge", "--out", merged.to_str().unwrap(), s1.to_str().unwrap(), s2.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(results(&whole), results(&merged));
    assert_eq!(std::fs::read_dir(merged.join("runs")).unwrap().count(), 4);
    // A shard merged twice is refused.
    let again = dir.path().join("again");
    let o = run(&["batch", "merge", "--out", again.to_str().unwrap(), s1.to_str().unwrap(), s1.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("more than one input"), "{}", stderr(&o));
}

#[test]
fn a_bad_sweep_fails_at_once_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases: [(&[&str], &str); 5] = [
        (&["batch", "--world", "no/such.toml", "--out"], "no/such.toml"),
        (&["batch", "--seeds", "5..2", "--out"], "empty"),
        (&["batch", "--seeds", "x", "--out"], "A..B"),
        (&["batch", "--filter", "beam:10,nope=1", "--out"], "unknown key `nope`"),
        (&["batch", "--shard", "3/2", "--out"], "shard"),
    ];
    for (args, message) in cases {
        let mut a = args.to_vec();
        a.push(out.to_str().unwrap());
        let o = run(&a);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // An output path that cannot be a folder.
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let o = run(&["batch", "--steps", "5", "--out", file.join("sub").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("cannot create output folder"), "{}", stderr(&o));
}
