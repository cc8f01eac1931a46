//! MCAP recording of a run, and its replay.
//!
//! A [`Recorder`] writes JSON messages with jsonschema schemas:
//!
//! | topic | schema | written by |
//! |---|---|---|
//! | `/run/config` | `crawler.RunConfig` | [`Recorder::create`], once |
//! | `/crawler/command` | `crawler.Command` | [`Recorder::record_step`] (steps with a command) |
//! | `/crawler/sonar` | `crawler.Sonar` | [`Recorder::record_step`] |
//! | `/crawler/imu` | `crawler.Imu` | [`Recorder::record_step`] |
//! | `/crawler/truth` | `crawler.Truth` | [`Recorder::record_step`] (when the truth is known) |
//! | `/world/edit` | `crawler.WorldEdit` | [`Recorder::record_world_edit`] (a door opened or closed, an obstacle moved, in a simulated world) |
//! | `/sonar/cones` | `foxglove.SceneUpdate` | [`Recorder::record_step`] (frame `base_link`) |
//! | `/estimate` | `foxglove.PoseInFrame` | [`Recorder::record_estimate`] (frame `map`) |
//! | `/tf` | `foxglove.FrameTransform` | [`Recorder::record_estimate`]: `map -> odom -> base_link` |
//! | `/particles` | `foxglove.PosesInFrame` | [`Recorder::record_estimate`] (if particles are given) |
//! | `/path/estimate`, `/path/truth` | `foxglove.PosesInFrame` | [`Recorder::record_paths`] and on finish |
//! | `/map` | `foxglove.Grid` | [`Recorder::record_grid`] (the caller limits the rate) |
//!
//! Log and publish times come from the step counter: step `k` is at `k * step_period`
//! (default 100 ms) from time 0, so a recording is byte-for-byte reproducible.
//!
//! Crash safety: the chunk in progress is closed and flushed to the file after every
//! `flush_every_steps` steps (default 1), so a file cut short still holds every complete
//! chunk; [`Replay::open`] reads such a file up to its last complete chunk and warns.
//! [`Recorder::finish`] writes the summary; dropping a recorder finishes it too.

mod replay;
mod schemas;

pub use replay::Replay;

/// A change made to a simulated world during a run (from the viewer), recorded so that a replay
/// shows and scores against the world the crawler sensed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WorldEdit {
    /// A door set open or closed.
    Door {
        /// The door's id in the world file.
        id: String,
        /// Open after the edit.
        open: bool,
    },
    /// A movable obstacle moved so that its centre is at `(x_m, y_m)`.
    Obstacle {
        /// The obstacle's id in the world file.
        id: String,
        /// New centre x, metres (map frame).
        x_m: f64,
        /// New centre y, metres (map frame).
        y_m: f64,
    },
}

/// A [`WorldEdit`] and when it was made: after step `step`'s move and readings, before the next
/// move (so the readings of step `step + 1` on see it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldEditRecord {
    /// The step after which the edit was made.
    pub step: u64,
    /// What changed.
    #[serde(flatten)]
    pub edit: WorldEdit,
}

use mcap::records::Metadata;
use mcap::{Compression, WriteOptions, Writer};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use slam_core::{CrawlerGeometry, ImuReading, MotionCommand, Pose2, SonarReading};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Version of the recording layout, in `/run/config`.
pub const FORMAT_VERSION: u32 = 1;

/// Errors of recording and replay.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Opening, reading or writing the file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The MCAP library refused (a corrupt file, or a write error).
    #[error("{path}: MCAP error: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The error.
        source: mcap::McapError,
    },
    /// A message that does not fit its channel's schema.
    #[error("{path}: message {index} on {topic} is not valid: {reason}")]
    BadMessage {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// 0-based index of the message in the file.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// The file has no `/run/config` message (not a crawler-slam recording, or cut before its
    /// first chunk was complete).
    #[error("{path}: no /run/config message: not a crawler-slam recording, or cut short before its first chunk")]
    NoConfig {
        /// The file.
        path: PathBuf,
    },
    /// The recorder was already finished.
    #[error("the recording was already finished")]
    Finished,
}

/// What a run's recording starts with (`/run/config`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetadata {
    /// What produced the run: `sim`, `real`, `replay`, ...
    pub source: String,
    /// The effective configuration as TOML.
    pub config_toml: String,
    /// The run's random seed.
    pub seed: u64,
    /// The crawler's geometry (the sonar cones of `/sonar/cones` are drawn from it).
    pub geometry: CrawlerGeometry,
    /// The start pose in the map frame.
    pub start_pose: Pose2,
}

/// The raw data of one step, enough to rerun the filters exactly.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepRecord {
    /// Step number: 0 is the scan before the first move, `k` the k-th move and what was sensed
    /// after it (as in `readings.csv`).
    pub step: u64,
    /// The command the filters were given (`None` for step 0).
    pub command: Option<MotionCommand>,
    /// What the crawler reported it executed, if it reports it.
    pub executed: Option<MotionCommand>,
    /// True if the move stopped early at an obstacle.
    pub collided: bool,
    /// The sonar readings, in mount order.
    pub sonar: Vec<SonarReading>,
    /// The IMU readings, in the order taken.
    pub imu: Vec<ImuReading>,
    /// The true pose, when known (simulator, external tracker). A tracker without heading
    /// gives `yaw_rad = NaN` (recorded as `null`).
    pub truth: Option<Pose2>,
}

/// A filter's estimate at a step, for the Foxglove channels.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EstimateRecord {
    /// The estimated pose in the map frame.
    pub estimate: Pose2,
    /// The odometry pose (dead reckoning) in the odom frame: `odom -> base_link`.
    pub odometry: Pose2,
    /// The particles' poses (may be empty: then `/particles` is not written).
    pub particles: Vec<Pose2>,
}

/// An occupancy grid for `foxglove.Grid` (the best particle's map).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GridRecord {
    /// Map-frame position of the lower-left corner of cell (0, 0), metres.
    pub origin_x_m: f64,
    /// Map-frame position of the lower-left corner of cell (0, 0), metres.
    pub origin_y_m: f64,
    /// Cell edge length in metres.
    pub cell_size_m: f64,
    /// Number of columns (x).
    pub width: u32,
    /// Number of rows (y).
    pub height: u32,
    /// `width * height` cells, row-major from the bottom-left (row 0 is the lowest y), as
    /// ROS occupancy: 0..=100 probability of occupied in percent, -1 unknown.
    pub cells: Vec<i8>,
}

/// Options of a [`Recorder`].
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// Log time per step in nanoseconds (default 100 ms).
    pub step_period_ns: u64,
    /// Close the chunk and flush the file after this many steps (default 1: a crash loses at
    /// most the step being written).
    pub flush_every_steps: u64,
    /// zstd-compress chunks (default true).
    pub compress: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self { step_period_ns: 100_000_000, flush_every_steps: 1, compress: true }
    }
}

/// Topics, in the order their channels are created.
const TOPICS: &[(&str, &str)] = &[
    ("/run/config", "crawler.RunConfig"),
    ("/crawler/command", "crawler.Command"),
    ("/crawler/sonar", "crawler.Sonar"),
    ("/crawler/imu", "crawler.Imu"),
    ("/crawler/truth", "crawler.Truth"),
    ("/world/edit", "crawler.WorldEdit"),
    ("/sonar/cones", "foxglove.SceneUpdate"),
    ("/estimate", "foxglove.PoseInFrame"),
    ("/tf", "foxglove.FrameTransform"),
    ("/particles", "foxglove.PosesInFrame"),
    ("/path/estimate", "foxglove.PosesInFrame"),
    ("/path/truth", "foxglove.PosesInFrame"),
    ("/map", "foxglove.Grid"),
];

fn schema_data(name: &str) -> Vec<u8> {
    match name {
        "crawler.RunConfig" => schemas::run_config(),
        "crawler.Command" => schemas::command(),
        "crawler.Sonar" => schemas::sonar(),
        "crawler.Imu" => schemas::imu(),
        "crawler.Truth" => schemas::truth(),
        "crawler.WorldEdit" => schemas::world_edit(),
        "foxglove.SceneUpdate" => schemas::scene_update(),
        "foxglove.PoseInFrame" => schemas::pose_in_frame(),
        "foxglove.FrameTransform" => schemas::frame_transform(),
        "foxglove.PosesInFrame" => schemas::poses_in_frame(),
        "foxglove.Grid" => schemas::grid(),
        _ => Vec::new(),
    }
}

/// Writes a run to an MCAP file; see the [module docs](self).
pub struct Recorder {
    path: PathBuf,
    writer: Option<Writer<BufWriter<File>>>,
    channels: BTreeMap<&'static str, u16>,
    sequences: BTreeMap<u16, u32>,
    options: RecorderOptions,
    geometry: CrawlerGeometry,
    steps_since_flush: u64,
    last_step: u64,
    estimate_path: Vec<Pose2>,
    truth_path: Vec<Pose2>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field("finished", &self.writer.is_none())
            .field("last_step", &self.last_step)
            .finish()
    }
}

fn time(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn quat(yaw: f64) -> Value {
    json!({ "x": 0.0, "y": 0.0, "z": (yaw / 2.0).sin(), "w": (yaw / 2.0).cos() })
}

fn fox_pose(p: &Pose2) -> Value {
    json!({ "position": { "x": p.x_m, "y": p.y_m, "z": 0.0 }, "orientation": quat(p.yaw_rad) })
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n =
            (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        out.push(T[(n >> 18) as usize & 63] as char);
        out.push(T[(n >> 12) as usize & 63] as char);
        out.push(if c.len() > 1 { T[(n >> 6) as usize & 63] as char } else { '=' });
        out.push(if c.len() > 2 { T[n as usize & 63] as char } else { '=' });
    }
    out
}

impl Recorder {
    /// Creates (truncates) `path` with the default options and writes `/run/config`.
    pub fn create(path: impl AsRef<Path>, metadata: &RunMetadata) -> Result<Recorder, RecordError> {
        Self::create_with_options(path, metadata, RecorderOptions::default())
    }

    /// Creates (truncates) `path` and writes `/run/config` in a chunk of its own.
    pub fn create_with_options(
        path: impl AsRef<Path>,
        metadata: &RunMetadata,
        options: RecorderOptions,
    ) -> Result<Recorder, RecordError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| RecordError::Io { path: path.clone(), source })?;
        let mcap_err = |source| RecordError::Mcap { path: path.clone(), source };
        let mut writer = WriteOptions::new()
            .profile("")
            .library(concat!("crawler-io ", env!("CARGO_PKG_VERSION")))
            .compression(options.compress.then_some(Compression::Zstd))
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let mut schema_ids = BTreeMap::new();
        let mut channels = BTreeMap::new();
        for (topic, schema) in TOPICS {
            let sid = match schema_ids.get(schema) {
                Some(id) => *id,
                None => {
                    let id = writer.add_schema(schema, "jsonschema", &schema_data(schema)).map_err(mcap_err)?;
                    schema_ids.insert(*schema, id);
                    id
                }
            };
            let cid = writer.add_channel(sid, topic, "json", &BTreeMap::new()).map_err(mcap_err)?;
            channels.insert(*topic, cid);
        }
        writer
            .write_metadata(&Metadata {
                name: "crawler-slam".into(),
                metadata: BTreeMap::from([
                    ("source".to_string(), metadata.source.clone()),
                    ("seed".to_string(), metadata.seed.to_string()),
                    ("format_version".to_string(), FORMAT_VERSION.to_string()),
                ]),
            })
            .map_err(mcap_err)?;
        let mut rec = Recorder {
            path: path.clone(),
            writer: Some(writer),
            channels,
            sequences: BTreeMap::new(),
            geometry: metadata.geometry.clone(),
            steps_since_flush: 0,
            last_step: 0,
            estimate_path: Vec::new(),
            truth_path: Vec::new(),
            options,
        };
        let config = json!({
            "format_version": FORMAT_VERSION,
            "source": metadata.source,
            "config_toml": metadata.config_toml,
            "seed": metadata.seed,
            "geometry": metadata.geometry,
            "start_pose": metadata.start_pose,
            "step_period_s": rec.options.step_period_ns as f64 * 1e-9,
        });
        rec.write("/run/config", 0, &config)?;
        rec.flush()?;
        Ok(rec)
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn mcap_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap { path: self.path.clone(), source }
    }

    fn write(&mut self, topic: &str, step: u64, value: &Value) -> Result<(), RecordError> {
        let channel = self.channels[topic];
        let seq = self.sequences.entry(channel).or_insert(0);
        *seq += 1;
        let sequence = *seq;
        let t = step.saturating_mul(self.options.step_period_ns);
        let data = serde_json::to_vec(value).unwrap_or_default();
        let writer = self.writer.as_mut().ok_or(RecordError::Finished)?;
        let result = writer.write_to_known_channel(
            &mcap::records::MessageHeader { channel_id: channel, sequence, log_time: t, publish_time: t },
            &data,
        );
        result.map_err(|e| self.mcap_err(e))
    }

    /// Closes the chunk in progress and flushes the file.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let writer = self.writer.as_mut().ok_or(RecordError::Finished)?;
        let result = writer.flush();
        result.map_err(|e| self.mcap_err(e))
    }

    /// Records one step's raw data (and the sonar cones for Foxglove); flushes the chunk every
    /// `flush_every_steps` steps.
    pub fn record_step(&mut self, rec: &StepRecord) -> Result<(), RecordError> {
        let s = rec.step;
        self.last_step = self.last_step.max(s);
        if let Some(c) = &rec.command {
            let executed = rec.executed.map(|e| json!({ "dx_m": e.dx_m, "dy_m": e.dy_m, "dyaw_rad": e.dyaw_rad }));
            let v = json!({ "step": s, "dx_m": c.dx_m, "dy_m": c.dy_m, "dyaw_rad": c.dyaw_rad,
                            "executed": executed, "collided": rec.collided });
            self.write("/crawler/command", s, &v)?;
        }
        let ranges: Vec<Value> = rec.sonar.iter().map(|r| json!(r.range_m())).collect();
        self.write("/crawler/sonar", s, &json!({ "step": s, "ranges_m": ranges }))?;
        self.write("/crawler/imu", s, &json!({ "step": s, "readings": rec.imu }))?;
        if let Some(t) = &rec.truth {
            let v = json!({ "step": s, "x_m": t.x_m, "y_m": t.y_m, "yaw_rad": finite_or_null(t.yaw_rad) });
            self.write("/crawler/truth", s, &v)?;
            self.truth_path.push(*t);
        }
        let cones = self.sonar_cones(s, &rec.sonar);
        self.write("/sonar/cones", s, &cones)?;
        self.steps_since_flush += 1;
        if self.steps_since_flush >= self.options.flush_every_steps.max(1) {
            self.steps_since_flush = 0;
            self.flush()?;
        }
        Ok(())
    }

    fn sonar_cones(&self, step: u64, sonar: &[SonarReading]) -> Value {
        let ts = time(step.saturating_mul(self.options.step_period_ns));
        let mut entities = Vec::new();
        for (i, mount) in self.geometry.sonars.iter().enumerate() {
            let reading = sonar.get(i).copied().unwrap_or(SonarReading::NoEcho);
            let (range, color) = match reading.range_m() {
                Some(r) if r.is_finite() => (r, json!({ "r": 0.1, "g": 0.8, "b": 0.2, "a": 0.35 })),
                _ => (mount.max_range_m, json!({ "r": 0.6, "g": 0.6, "b": 0.6, "a": 0.15 })),
            };
            // A fan of triangles from the sensor to an arc at the range.
            let m = mount.robot_from_sensor;
            let half = mount.half_opening_rad();
            let n = 6;
            let arc: Vec<(f64, f64)> = (0..=n)
                .map(|k| {
                    let a = -half + 2.0 * half * k as f64 / n as f64;
                    m.transform_point(range * a.cos(), range * a.sin())
                })
                .collect();
            let mut points = Vec::new();
            for w in arc.windows(2) {
                points.push(json!({ "x": m.x_m, "y": m.y_m, "z": 0.0 }));
                points.push(json!({ "x": w[0].0, "y": w[0].1, "z": 0.0 }));
                points.push(json!({ "x": w[1].0, "y": w[1].1, "z": 0.0 }));
            }
            entities.push(json!({
                "timestamp": ts,
                "frame_id": "base_link",
                "id": format!("sonar{i}"),
                "lifetime": { "sec": 0, "nsec": 0 },
                "frame_locked": true,
                "metadata": [],
                "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [], "texts": [], "models": [],
                "triangles": [{
                    "pose": fox_pose(&Pose2::default()),
                    "points": points,
                    "color": color,
                    "colors": [],
                    "indices": []
                }]
            }));
        }
        json!({ "deletions": [], "entities": entities })
    }

    /// Records a change of the simulated world made after step `step` on `/world/edit`, and
    /// flushes at once (edits are rare, and a replay needs every one).
    pub fn record_world_edit(&mut self, step: u64, edit: &WorldEdit) -> Result<(), RecordError> {
        let record = WorldEditRecord { step, edit: edit.clone() };
        let value = serde_json::to_value(&record).unwrap_or_default();
        self.write("/world/edit", step, &value)?;
        self.flush()
    }

    /// Records an estimate: `/estimate`, the `map -> odom -> base_link` transforms on `/tf`
    /// (`map_from_odom = estimate * odometry^-1`, `odom_from_base_link = odometry`), and the
    /// particles on `/particles` if any. Adds the estimate to the path of `/path/estimate`.
    pub fn record_estimate(&mut self, step: u64, rec: &EstimateRecord) -> Result<(), RecordError> {
        let ts = time(step.saturating_mul(self.options.step_period_ns));
        let pose = json!({ "timestamp": ts, "frame_id": "map", "pose": fox_pose(&rec.estimate) });
        self.write("/estimate", step, &pose)?;
        let map_from_odom = rec.estimate.compose(&rec.odometry.inverse());
        for (parent, child, p) in [("map", "odom", map_from_odom), ("odom", "base_link", rec.odometry)] {
            let tf = json!({
                "timestamp": ts,
                "parent_frame_id": parent,
                "child_frame_id": child,
                "translation": { "x": p.x_m, "y": p.y_m, "z": 0.0 },
                "rotation": quat(p.yaw_rad)
            });
            self.write("/tf", step, &tf)?;
        }
        if !rec.particles.is_empty() {
            let poses: Vec<Value> = rec.particles.iter().map(fox_pose).collect();
            let v = json!({ "timestamp": ts, "frame_id": "map", "poses": poses });
            self.write("/particles", step, &v)?;
        }
        self.estimate_path.push(rec.estimate);
        Ok(())
    }

    /// Writes the estimated and true paths so far (`/path/estimate`, `/path/truth`). Each
    /// message holds the whole path, so the caller limits the rate; [`Recorder::finish`] writes
    /// the final paths.
    pub fn record_paths(&mut self, step: u64) -> Result<(), RecordError> {
        let ts = time(step.saturating_mul(self.options.step_period_ns));
        let mut messages = Vec::new();
        for (topic, path) in [("/path/estimate", &self.estimate_path), ("/path/truth", &self.truth_path)] {
            if path.is_empty() {
                continue;
            }
            let poses: Vec<Value> = path
                .iter()
                .map(|p| {
                    let yaw = if p.yaw_rad.is_finite() { p.yaw_rad } else { 0.0 };
                    fox_pose(&Pose2::new(p.x_m, p.y_m, yaw))
                })
                .collect();
            messages.push((topic, json!({ "timestamp": ts, "frame_id": "map", "poses": poses })));
        }
        for (topic, v) in messages {
            self.write(topic, step, &v)?;
        }
        Ok(())
    }

    /// Records an occupancy grid on `/map` as `foxglove.Grid` (one `int8` field `occupancy`).
    pub fn record_grid(&mut self, step: u64, grid: &GridRecord) -> Result<(), RecordError> {
        let ts = time(step.saturating_mul(self.options.step_period_ns));
        let bytes: Vec<u8> = grid.cells.iter().map(|&c| c as u8).collect();
        let v = json!({
            "timestamp": ts,
            "frame_id": "map",
            "pose": fox_pose(&Pose2::new(grid.origin_x_m, grid.origin_y_m, 0.0)),
            "column_count": grid.width,
            "cell_size": { "x": grid.cell_size_m, "y": grid.cell_size_m },
            "row_stride": grid.width,
            "cell_stride": 1,
            "fields": [{ "name": "occupancy", "offset": 0, "type": 2 }],
            "data": base64(&bytes)
        });
        self.write("/map", step, &v)
    }

    /// Writes the final paths, the summary and the footer, and closes the file. Dropping a
    /// recorder does the same but cannot report errors.
    pub fn finish(&mut self) -> Result<(), RecordError> {
        if self.writer.is_none() {
            return Ok(());
        }
        let last = self.last_step;
        let paths = self.record_paths(last);
        let Some(mut writer) = self.writer.take() else {
            return Ok(());
        };
        let result = writer.finish().map(|_| ());
        let flushed = writer
            .into_inner()
            .into_inner()
            .map_err(|e| RecordError::Io { path: self.path.clone(), source: e.into_error() });
        paths?;
        result.map_err(|e| self.mcap_err(e))?;
        let file = flushed?;
        file.sync_all().map_err(|source| RecordError::Io { path: self.path.clone(), source })
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_matches_rfc4648() {
        assert_eq!(super::base64(b""), "");
        assert_eq!(super::base64(b"f"), "Zg==");
        assert_eq!(super::base64(b"fo"), "Zm8=");
        assert_eq!(super::base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(super::base64(&[0xff, 0x00, 0x80]), "/wCA");
    }
}
