//! Reading a recording back: the run's metadata and its raw steps, in order.

use super::{RecordError, RunMetadata, StepRecord, WorldEditRecord};
use mcap::read::{MessageStream, Options};
use serde::Deserialize;
use slam_core::{CrawlerGeometry, ImuReading, MotionCommand, Pose2, SonarReading};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A recording read back: what [`super::Recorder`] wrote on `/run/config` and `/crawler/*`.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// The run's metadata.
    pub metadata: RunMetadata,
    /// Log time per step in seconds, as recorded.
    pub step_period_s: f64,
    /// The steps in step order.
    pub steps: Vec<StepRecord>,
    /// Changes made to the simulated world during the run, in the order made.
    pub world_edits: Vec<WorldEditRecord>,
    /// True if the file ended early (no summary/footer, or a chunk cut short).
    pub truncated: bool,
    /// Warnings: why the file was read only up to its last complete chunk.
    pub warnings: Vec<String>,
}

#[derive(Deserialize)]
struct ConfigMsg {
    source: String,
    config_toml: String,
    seed: u64,
    geometry: CrawlerGeometry,
    start_pose: Pose2,
    #[serde(default)]
    step_period_s: Option<f64>,
}

#[derive(Deserialize)]
struct Executed {
    dx_m: f64,
    dy_m: f64,
    dyaw_rad: f64,
}

#[derive(Deserialize)]
struct CommandMsg {
    step: u64,
    dx_m: f64,
    dy_m: f64,
    dyaw_rad: f64,
    #[serde(default)]
    executed: Option<Executed>,
    #[serde(default)]
    collided: bool,
}

#[derive(Deserialize)]
struct SonarMsg {
    step: u64,
    ranges_m: Vec<Option<f64>>,
}

#[derive(Deserialize)]
struct ImuMsg {
    step: u64,
    readings: Vec<ImuReading>,
}

#[derive(Deserialize)]
struct TruthMsg {
    step: u64,
    x_m: f64,
    y_m: f64,
    yaw_rad: Option<f64>,
}

impl Replay {
    /// Reads a recording. A file cut short (a crash, a kill) is read up to its last complete
    /// chunk: `truncated` is set and `warnings` says where it stopped. Steps whose messages were
    /// only partly recorded (no sonar message) are dropped with a warning.
    pub fn open(path: impl AsRef<Path>) -> Result<Replay, RecordError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| RecordError::Io { path: path.to_path_buf(), source })?;
        Self::from_bytes(&bytes, path)
    }

    /// Like [`Replay::open`] on bytes in memory; `path` only names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Replay, RecordError> {
        let path: PathBuf = path.to_path_buf();
        let mut warnings = Vec::new();
        let finished = bytes.len() >= 8 && bytes.ends_with(mcap::MAGIC);
        let mut truncated = !finished;
        let stream = MessageStream::new_with_options(bytes, enumset::enum_set!(Options::IgnoreEndMagic))
            .map_err(|source| RecordError::Mcap { path: path.clone(), source })?;
        let mut config: Option<ConfigMsg> = None;
        let mut steps: BTreeMap<u64, StepRecord> = BTreeMap::new();
        let mut has_sonar: BTreeMap<u64, bool> = BTreeMap::new();
        let mut world_edits = Vec::new();
        for (index, msg) in stream.enumerate() {
            let msg = match msg {
                Ok(m) => m,
                Err(e) => {
                    truncated = true;
                    warnings.push(format!(
                        "{}: read up to the last complete chunk ({index} messages); the rest is unreadable: {e}",
                        path.display()
                    ));
                    break;
                }
            };
            let topic = msg.channel.topic.as_str();
            let bad = |reason: String| RecordError::BadMessage {
                path: path.clone(),
                topic: topic.to_string(),
                index,
                reason,
            };
            let data: &[u8] = &msg.data;
            match topic {
                "/run/config" => {
                    config = Some(serde_json::from_slice(data).map_err(|e| bad(e.to_string()))?);
                }
                "/crawler/command" => {
                    let m: CommandMsg = serde_json::from_slice(data).map_err(|e| bad(e.to_string()))?;
                    let s = steps.entry(m.step).or_insert_with(|| StepRecord { step: m.step, ..StepRecord::default() });
                    s.command = Some(MotionCommand::new(m.dx_m, m.dy_m, m.dyaw_rad));
                    s.executed = m.executed.map(|e| MotionCommand::new(e.dx_m, e.dy_m, e.dyaw_rad));
                    s.collided = m.collided;
                }
                "/crawler/sonar" => {
                    let m: SonarMsg = serde_json::from_slice(data).map_err(|e| bad(e.to_string()))?;
                    let s = steps.entry(m.step).or_insert_with(|| StepRecord { step: m.step, ..StepRecord::default() });
                    s.sonar = m
                        .ranges_m
                        .into_iter()
                        .map(|r| match r {
                            Some(range_m) => SonarReading::Echo { range_m },
                            None => SonarReading::NoEcho,
                        })
                        .collect();
                    has_sonar.insert(m.step, true);
                }
                "/crawler/imu" => {
                    let m: ImuMsg = serde_json::from_slice(data).map_err(|e| bad(e.to_string()))?;
                    let s = steps.entry(m.step).or_insert_with(|| StepRecord { step: m.step, ..StepRecord::default() });
                    s.imu = m.readings;
                }
                "/crawler/truth" => {
                    let m: TruthMsg = serde_json::from_slice(data).map_err(|e| bad(e.to_string()))?;
                    let s = steps.entry(m.step).or_insert_with(|| StepRecord { step: m.step, ..StepRecord::default() });
                    s.truth = Some(Pose2::new(m.x_m, m.y_m, m.yaw_rad.unwrap_or(f64::NAN)));
                }
                "/world/edit" => {
                    world_edits.push(serde_json::from_slice(data).map_err(|e| bad(e.to_string()))?);
                }
                _ => {} // Foxglove channels are for viewing only.
            }
        }
        let Some(config) = config else {
            return Err(RecordError::NoConfig { path });
        };
        if truncated && !warnings.iter().any(|w| w.contains("last complete chunk")) {
            warnings.push(format!(
                "{}: the file has no summary or footer (the recorder was not finished); read every complete chunk",
                path.display()
            ));
        }
        let incomplete: Vec<u64> = steps.keys().filter(|k| !has_sonar.contains_key(k)).copied().collect();
        for k in &incomplete {
            steps.remove(k);
        }
        if !incomplete.is_empty() {
            warnings.push(format!(
                "{}: dropped {} step(s) recorded only in part: {incomplete:?}",
                path.display(),
                incomplete.len()
            ));
        }
        Ok(Replay {
            step_period_s: config.step_period_s.unwrap_or(0.1),
            metadata: RunMetadata {
                source: config.source,
                config_toml: config.config_toml,
                seed: config.seed,
                geometry: config.geometry,
                start_pose: config.start_pose,
            },
            steps: steps.into_values().collect(),
            world_edits,
            truncated,
            warnings,
        })
    }
}
