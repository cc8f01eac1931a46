//! A tiny stand-in world for the filter's integration tests: a rectangular room in a dense grid,
//! read with the same ray caster the beam model uses (the real simulator lives in `crates/sim`).
#![allow(dead_code, missing_docs)]

use slam_core::raycast::{OccupancyLookup, cast_ray};
use slam_core::{Cell, CellGeometry, CrawlerGeometry, MotionCommand, Pose2, SonarReading};

pub struct Room {
    geometry: CellGeometry,
    width_cells: i32,
    height_cells: i32,
}

impl Room {
    /// A room of the given inner size whose lower-left inner corner is at (-1, -1).
    pub fn new(width_m: f64, height_m: f64) -> Self {
        let g = CellGeometry::new(0.05);
        Self { geometry: g, width_cells: (width_m / 0.05) as i32, height_cells: (height_m / 0.05) as i32 }
    }
}

impl OccupancyLookup for Room {
    fn cell_geometry(&self) -> &CellGeometry {
        &self.geometry
    }
    fn blocks_ray(&self, c: Cell) -> bool {
        let (x, y) = (c.ix + 20, c.iy + 20);
        // A 2-cell post in the middle of the room gives the filter something to hold on to.
        let post = (x - self.width_cells / 2).abs() <= 1 && (y - self.height_cells / 2).abs() <= 1;
        x < 0 || y < 0 || x >= self.width_cells || y >= self.height_cells || post
    }
}

/// Noise-free readings of all sonars: the nearest hit over 9 rays across each cone.
pub fn read(room: &Room, pose: &Pose2, geometry: &CrawlerGeometry, out: &mut Vec<SonarReading>) {
    out.clear();
    for m in &geometry.sonars {
        let s = pose.compose(&m.robot_from_sensor);
        let mut best = m.max_range_m;
        for k in 0..9 {
            let a = s.yaw_rad + m.opening_rad * (k as f64 / 8.0 - 0.5);
            best = best.min(cast_ray(room, s.x_m, s.y_m, a, m.max_range_m));
        }
        out.push(if best < m.max_range_m { SonarReading::Echo { range_m: best } } else { SonarReading::NoEcho });
    }
}

/// A square walk inside the room: forward steps with a 90 degree turn every 20 steps.
pub fn command(step: usize) -> MotionCommand {
    if step % 20 == 19 {
        MotionCommand::new(0.0, 0.0, std::f64::consts::FRAC_PI_2)
    } else {
        MotionCommand::new(0.04, 0.0, 0.0)
    }
}
