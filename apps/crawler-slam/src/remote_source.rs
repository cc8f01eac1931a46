//! A real crawler (through `bridge-py` over TCP, or straight over a serial port) as a
//! [`CrawlerSource`], with optional ground truth from an external position tracker.

use anyhow::{Context, Result, bail};
use crawler_io::RemoteCrawler;
use slam_core::{CrawlerGeometry, MotionCommand, Pose2};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::session::{CrawlerSource, Observation};

/// IMU readings taken after each move and averaged by the filter (report 5.3).
const IMU_READINGS_PER_MOVE: usize = 3;

/// Positions from an external tracker (the seed's ceiling camera): `(unix time s, x m, y m)`.
pub struct GroundTruthTrack {
    samples: Vec<(f64, f64, f64)>,
}

impl GroundTruthTrack {
    /// Reads a CSV with a header and the columns `t_s,x_m,y_m` (`t_s` in seconds since the Unix
    /// epoch, the tracker's clock synchronised with this computer's), sorted by time.
    pub fn load(path: &Path) -> Result<Self> {
        let mut reader =
            csv::Reader::from_path(path).with_context(|| format!("reading ground truth {}", path.display()))?;
        let mut samples = Vec::new();
        for (i, row) in reader.records().enumerate() {
            let row = row.with_context(|| format!("{}: line {}", path.display(), i + 2))?;
            let num = |k: usize| -> Result<f64> {
                let v = row.get(k).unwrap_or("").trim();
                v.parse::<f64>().ok().filter(|x| x.is_finite()).with_context(|| {
                    format!("{}: line {}: column {} `{v}` is not a number", path.display(), i + 2, k + 1)
                })
            };
            samples.push((num(0)?, num(1)?, num(2)?));
        }
        if samples.windows(2).any(|w| w[1].0 < w[0].0) {
            bail!("{}: times must not decrease", path.display());
        }
        Ok(Self { samples })
    }

    /// The position at `t_s`, linearly interpolated; `None` outside the tracked interval. The
    /// heading is unknown (NaN): evaluations drop heading metrics.
    pub fn at(&self, t_s: f64) -> Option<Pose2> {
        let i = self.samples.partition_point(|s| s.0 < t_s);
        let (a, b) = match (i.checked_sub(1).and_then(|j| self.samples.get(j)), self.samples.get(i)) {
            (_, Some(b)) if b.0 == t_s => (b, b),
            (Some(a), Some(b)) => (a, b),
            _ => return None,
        };
        let f = if b.0 > a.0 { (t_s - a.0) / (b.0 - a.0) } else { 0.0 };
        Some(Pose2 { x_m: a.1 + f * (b.1 - a.1), y_m: a.2 + f * (b.2 - a.2), yaw_rad: f64::NAN })
    }
}

/// A crawler on the other end of the line protocol.
pub struct RemoteSource {
    crawler: RemoteCrawler,
    geometry: CrawlerGeometry,
    truth: Option<GroundTruthTrack>,
}

impl RemoteSource {
    /// Wraps a connected crawler with its geometry and optional ground truth.
    pub fn new(crawler: RemoteCrawler, geometry: CrawlerGeometry, truth: Option<GroundTruthTrack>) -> Self {
        Self { crawler, geometry, truth }
    }

    fn sense(&mut self, collided: bool) -> Result<Observation> {
        let sonar = self.crawler.read_sonars().context("reading the sonars")?;
        if sonar.len() != self.geometry.sonars.len() {
            bail!("the crawler reports {} sonars, the geometry has {}", sonar.len(), self.geometry.sonars.len());
        }
        let imu = (0..IMU_READINGS_PER_MOVE)
            .map(|_| self.crawler.read_imu().context("reading the IMU"))
            .collect::<Result<Vec<_>>>()?;
        let now = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
        let truth = self.truth.as_ref().and_then(|t| t.at(now));
        Ok(Observation { sonar, imu, truth, collided })
    }

    /// Closes the connection.
    pub fn close(self) -> Result<()> {
        self.crawler.close().context("closing the connection")
    }
}

impl CrawlerSource for RemoteSource {
    fn geometry(&self) -> &CrawlerGeometry {
        &self.geometry
    }

    fn start_pose(&self) -> Pose2 {
        // The map frame is where the crawler starts.
        Pose2::default()
    }

    fn observe(&mut self) -> Result<Observation> {
        self.sense(false)
    }

    fn execute(&mut self, command: &MotionCommand) -> Result<Observation> {
        let reply = self.crawler.move_by(command).context("moving")?;
        self.sense(reply.collided)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_truth_interpolates_and_rejects_bad_rows() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("gt.csv");
        std::fs::write(&p, "t_s,x_m,y_m\n10,0,0\n12,2,-2\n").unwrap();
        let t = GroundTruthTrack::load(&p).unwrap();
        let m = t.at(11.0).unwrap();
        assert_eq!((m.x_m, m.y_m), (1.0, -1.0));
        assert!(m.yaw_rad.is_nan());
        assert_eq!(t.at(10.0).unwrap().x_m, 0.0);
        assert!(t.at(9.0).is_none() && t.at(12.5).is_none());
        std::fs::write(&p, "t_s,x_m,y_m\n10,0,zero\n").unwrap();
        let e = format!("{:#}", GroundTruthTrack::load(&p).err().unwrap());
        assert!(e.contains("line 2") && e.contains("zero"), "{e}");
    }
}
