//! Shared fixtures of the criterion benches in `benches/benches/`: the range_libc benchmark map
//! as a dense bitmap, its "grid" query set, and recorded simulator data for filter steps.
#![deny(missing_docs)]

use sim::{Operator, SimCrawler, SimCrawlerConfig, World};
use slam_core::raycast::OccupancyLookup;
use slam_core::{Cell, CellGeometry, CrawlerGeometry, ImuReading, MotionCommand, Pose2, SonarReading};
use std::path::{Path, PathBuf};

/// A dense occupancy bitmap (one byte per cell), as a static map for ray casting.
pub struct Bitmap {
    geometry: CellGeometry,
    width: i32,
    height: i32,
    blocked: Vec<bool>,
}

impl Bitmap {
    /// Loads an occupancy image (black = occupied) at `resolution_m` per pixel; the lower-left
    /// pixel is cell (0, 0). Outside the image is blocked.
    pub fn load(path: &Path, resolution_m: f64) -> Result<Self, image::ImageError> {
        let img = image::open(path)?.to_luma8();
        let (w, h) = (img.width() as i32, img.height() as i32);
        let mut blocked = vec![false; (w * h) as usize];
        for (x, y, p) in img.enumerate_pixels() {
            let iy = h - 1 - y as i32;
            blocked[(iy * w + x as i32) as usize] = p.0[0] < 128;
        }
        Ok(Self { geometry: CellGeometry::new(resolution_m), width: w, height: h, blocked })
    }

    /// Width and height in cells.
    pub fn size(&self) -> (i32, i32) {
        (self.width, self.height)
    }
}

impl OccupancyLookup for Bitmap {
    fn cell_geometry(&self) -> &CellGeometry {
        &self.geometry
    }
    #[inline]
    fn blocks_ray(&self, c: Cell) -> bool {
        if c.ix < 0 || c.iy < 0 || c.ix >= self.width || c.iy >= self.height {
            return true;
        }
        self.blocked[(c.iy * self.width + c.ix) as usize]
    }
}

/// range_libc's benchmark map, `../shared/maps/basement_hallways_5cm.png`, if present.
pub fn basement_map_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/maps/basement_hallways_5cm.png")
}

/// range_libc's "grid" query set: every 10th pixel in x and y, 40 headings each, as
/// `(x_m, y_m, angle_rad)` from the pixel centres.
pub fn grid_queries(map: &Bitmap) -> Vec<(f64, f64, f64)> {
    let (w, h) = map.size();
    let res = map.geometry.resolution_m();
    let mut q = Vec::new();
    for ix in (0..w).step_by(10) {
        for iy in (0..h).step_by(10) {
            for k in 0..40 {
                let a = k as f64 * std::f64::consts::TAU / 40.0;
                q.push(((ix as f64 + 0.5) * res, (iy as f64 + 0.5) * res, a));
            }
        }
    }
    q
}

/// One recorded step: the command and what the crawler sensed after it.
pub type RecordedStep = (MotionCommand, Vec<ImuReading>, Vec<SonarReading>);

/// Simulated data to feed a filter: the crawler's geometry and start pose, the IMU and sonar
/// readings before the first move, and the steps.
pub struct RecordedRun {
    /// The crawler's geometry.
    pub geometry: CrawlerGeometry,
    /// Where it starts.
    pub start: Pose2,
    /// IMU and sonar readings before the first move.
    pub first: (Vec<ImuReading>, Vec<SonarReading>),
    /// The steps.
    pub steps: Vec<RecordedStep>,
}

/// Runs the simulated crawler along the loop world's trajectory and records `steps` steps, plus
/// the scan before the first move.
pub fn loop_world_data(steps: usize, seed: u64) -> RecordedRun {
    let world = World::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../worlds/loop.toml"))
        .expect("worlds/loop.toml loads");
    let geometry = world.crawler.clone().unwrap_or_default();
    let start = world.start_pose(None, geometry.radius_m);
    let trajectory = world.trajectory.clone().expect("the loop world has a trajectory");
    let mut op = Operator::new(&trajectory, start, steps, 0.03, 0.087);
    let mut crawler = SimCrawler::new(world, geometry.clone(), start, SimCrawlerConfig::default(), seed);
    let first = (vec![crawler.read_imu()], crawler.read_sonars());
    let data = trajectory
        .cycle(steps)
        .map(|planned| {
            let cmd = op.next_command(&crawler.true_pose(), &planned).unwrap_or(planned);
            crawler.execute(cmd);
            (cmd, (0..3).map(|_| crawler.read_imu()).collect(), crawler.read_sonars())
        })
        .collect();
    RecordedRun { geometry, start, first, steps: data }
}
