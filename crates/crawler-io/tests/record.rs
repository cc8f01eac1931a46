//! MCAP recording: channels and schemas as the `mcap` library sees them, replay of the raw
//! steps, files cut short at many offsets, and finishing on drop.

use crawler_io::{EstimateRecord, GridRecord, Recorder, Replay, RunMetadata, StepRecord, WorldEdit, WorldEditRecord};
use slam_core::{CrawlerGeometry, ImuReading, MotionCommand, Pose2, SonarReading};
use std::collections::BTreeMap;

fn metadata() -> RunMetadata {
    RunMetadata {
        source: "test".into(),
        config_toml: "[filter]\nparticles = 30\n".into(),
        seed: 42,
        geometry: CrawlerGeometry::default(),
        start_pose: Pose2::new(0.5, 0.25, 0.1),
    }
}

fn step(k: u64) -> StepRecord {
    let f = k as f64;
    StepRecord {
        step: k,
        command: (k > 0).then(|| MotionCommand::new(0.05, 0.001 * f, -0.01 * f)),
        executed: (k % 2 == 1).then(|| MotionCommand::new(0.049, 0.0, 0.0)),
        collided: k % 7 == 3,
        sonar: vec![
            SonarReading::Echo { range_m: 0.5 + 0.01 * f },
            SonarReading::NoEcho,
            SonarReading::Echo { range_m: 1.0 / 3.0 },
            SonarReading::Echo { range_m: 2.0 },
        ],
        imu: vec![ImuReading::AbsoluteYaw { yaw_rad: 0.1 * f }, ImuReading::DeltaYaw { dyaw_rad: -0.01 }],
        truth: Some(Pose2::new(0.05 * f, 0.0, if k == 2 { f64::NAN } else { 0.01 * f })),
    }
}

fn record(path: &std::path::Path, n: u64) -> Vec<StepRecord> {
    let mut rec = Recorder::create(path, &metadata()).unwrap();
    let steps: Vec<StepRecord> = (0..n).map(step).collect();
    for s in &steps {
        rec.record_step(s).unwrap();
        let est = EstimateRecord {
            estimate: Pose2::new(0.05 * s.step as f64, 0.01, 0.0),
            odometry: Pose2::new(0.05 * s.step as f64, 0.0, 0.0),
            particles: vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.01, 0.0, 0.1)],
        };
        rec.record_estimate(s.step, &est).unwrap();
        if s.step % 5 == 0 {
            rec.record_grid(
                s.step,
                &GridRecord {
                    origin_x_m: -1.0,
                    origin_y_m: -1.0,
                    cell_size_m: 0.05,
                    width: 4,
                    height: 2,
                    cells: vec![-1, 0, 50, 100, -1, -1, 0, 0],
                },
            )
            .unwrap();
            rec.record_paths(s.step).unwrap();
        }
    }
    rec.finish().unwrap();
    steps
}

/// Steps compare equal except that a NaN yaw stays NaN.
fn same(a: &[StepRecord], b: &[StepRecord]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        let mut x = x.clone();
        let mut y = y.clone();
        for t in [&mut x.truth, &mut y.truth].into_iter().flatten() {
            if t.yaw_rad.is_nan() {
                t.yaw_rad = -99.0;
            }
        }
        assert_eq!(x, y);
    }
}

#[test]
fn channels_and_schemas_as_the_mcap_library_sees_them() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    record(&path, 12);
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a finished file has a summary");
    let topics: BTreeMap<String, (String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            (c.topic.clone(), (s.name.clone(), s.encoding.clone(), c.message_encoding.clone()))
        })
        .collect();
    for (topic, schema) in [
        ("/run/config", "crawler.RunConfig"),
        ("/crawler/command", "crawler.Command"),
        ("/crawler/sonar", "crawler.Sonar"),
        ("/crawler/imu", "crawler.Imu"),
        ("/crawler/truth", "crawler.Truth"),
        ("/world/edit", "crawler.WorldEdit"),
        ("/map", "foxglove.Grid"),
        ("/estimate", "foxglove.PoseInFrame"),
        ("/particles", "foxglove.PosesInFrame"),
        ("/path/estimate", "foxglove.PosesInFrame"),
        ("/path/truth", "foxglove.PosesInFrame"),
        ("/tf", "foxglove.FrameTransform"),
        ("/sonar/cones", "foxglove.SceneUpdate"),
    ] {
        let got = topics.get(topic).unwrap_or_else(|| panic!("no channel {topic}"));
        assert_eq!(got, &(schema.to_string(), "jsonschema".into(), "json".into()), "{topic}");
    }
    // Every message is JSON; schemas are JSON objects titled with their name.
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        let s: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(s["title"], schema.name.as_str());
        assert!(s["properties"].is_object());
        if m.channel.topic == "/map" {
            assert_eq!(v["column_count"], 4);
            assert_eq!(v["fields"][0]["type"], 2); // INT8
            assert_eq!(v["data"], "/wAyZP//AAA=");
        }
        if m.channel.topic == "/tf" {
            assert!(v["parent_frame_id"] == "map" || v["parent_frame_id"] == "odom");
        }
        if m.channel.topic == "/sonar/cones" {
            assert_eq!(v["entities"].as_array().unwrap().len(), 4);
            assert_eq!(v["entities"][0]["frame_id"], "base_link");
        }
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
    }
    assert_eq!(counts["/run/config"], 1);
    assert_eq!(counts["/crawler/sonar"], 12);
    assert_eq!(counts["/crawler/command"], 11);
    assert_eq!(counts["/tf"], 24);
    assert_eq!(counts["/map"], 3);
    // Paths at steps 0, 5, 10 and once more on finish.
    assert_eq!(counts["/path/estimate"], 4);
    // Log times come from the step counter (100 ms per step).
    let last = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/crawler/sonar")
        .last()
        .unwrap();
    assert_eq!(last.log_time, 11 * 100_000_000);
}

#[test]
fn replay_yields_the_recorded_steps_and_config() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let steps = record(&path, 20);
    let replay = Replay::open(&path).unwrap();
    assert!(!replay.truncated, "{:?}", replay.warnings);
    assert!(replay.warnings.is_empty(), "{:?}", replay.warnings);
    assert_eq!(replay.metadata, metadata());
    assert!((replay.step_period_s - 0.1).abs() < 1e-12);
    same(&replay.steps, &steps);
    assert!(replay.steps[2].truth.unwrap().yaw_rad.is_nan());
}

#[test]
fn a_file_cut_short_replays_up_to_its_last_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let steps = record(&path, 30);
    let bytes = std::fs::read(&path).unwrap();
    let mut seen_partial = false;
    let mut previous = 0;
    for frac in [0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 0.97, 0.999] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let replay = Replay::from_bytes(&bytes[..cut], &path).unwrap();
        assert!(replay.truncated, "cut at {cut}");
        assert!(!replay.warnings.is_empty());
        assert_eq!(replay.metadata, metadata());
        let n = replay.steps.len();
        assert!(n >= previous, "more bytes never give fewer steps");
        previous = n;
        // Whatever is read is a prefix of what was recorded, with each step complete.
        same(&replay.steps, &steps[..n]);
        if n > 0 && n < steps.len() {
            seen_partial = true;
        }
    }
    assert!(seen_partial);
    // Cut inside the first chunk (the config): a clear error.
    let e = Replay::from_bytes(&bytes[..40], &path).unwrap_err();
    assert!(e.to_string().contains("/run/config"), "{e}");
}

#[test]
fn a_dropped_recorder_is_finished_and_an_unfinished_file_still_replays() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    {
        let mut rec = Recorder::create(&path, &metadata()).unwrap();
        for k in 0..5 {
            rec.record_step(&step(k)).unwrap();
        }
        // Before the drop, the file already holds every step in complete chunks (no summary).
        let replay = Replay::open(&path).unwrap();
        assert!(replay.truncated);
        assert_eq!(replay.steps.len(), 5);
    }
    let bytes = std::fs::read(&path).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_some());
    let replay = Replay::open(&path).unwrap();
    assert!(!replay.truncated);
    assert_eq!(replay.steps.len(), 5);
}

#[test]
fn garbage_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("garbage.mcap");
    std::fs::write(&path, b"this is not an mcap file at all").unwrap();
    assert!(Replay::open(&path).is_err());
    assert!(Replay::open(dir.path().join("missing.mcap")).is_err());
}

/// World edits come back in the order made, with their steps.
#[test]
fn world_edits_are_replayed_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let edits = vec![
        WorldEditRecord { step: 3, edit: WorldEdit::Door { id: "west_room".into(), open: false } },
        WorldEditRecord { step: 3, edit: WorldEdit::Obstacle { id: "box".into(), x_m: 1.25, y_m: -0.5 } },
        WorldEditRecord { step: 7, edit: WorldEdit::Door { id: "west_room".into(), open: true } },
    ];
    let mut rec = Recorder::create(&path, &metadata()).unwrap();
    for k in 0..10 {
        rec.record_step(&step(k)).unwrap();
        for e in edits.iter().filter(|e| e.step == k) {
            rec.record_world_edit(e.step, &e.edit).unwrap();
        }
    }
    rec.finish().unwrap();
    let replay = Replay::open(&path).unwrap();
    assert_eq!(replay.world_edits, edits);
    // The message is plain JSON with the kind as a tag.
    let bytes = std::fs::read(&path).unwrap();
    let first = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/world/edit")
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&first.data).unwrap();
    assert_eq!(v, serde_json::json!({ "step": 3, "kind": "door", "id": "west_room", "open": false }));
    // A recording without edits has none.
    let plain = dir.path().join("plain.mcap");
    record(&plain, 4);
    assert!(Replay::open(&plain).unwrap().world_edits.is_empty());
}
