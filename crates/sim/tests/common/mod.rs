//! Helpers shared by the integration tests.
#![allow(dead_code)]

use sim::{SimCrawler, SimCrawlerConfig, Trajectory, World};
use slam_core::{CrawlerGeometry, Pose2};
use std::path::PathBuf;

/// `worlds/` of the repository.
pub fn worlds_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds")
}

/// The shared intel map, if this machine has it.
pub fn intel_yaml() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/worlds/intel.yaml");
    if p.exists() {
        Some(p)
    } else {
        println!("skipping: {} is absent", p.display());
        None
    }
}

/// Replays a trajectory without noise; returns (collisions, path of true poses).
pub fn replay_noise_free(
    world: &World,
    geometry: &CrawlerGeometry,
    start: Pose2,
    t: &Trajectory,
) -> (usize, Vec<Pose2>) {
    let mut c = SimCrawler::new(world.clone(), geometry.clone(), start, SimCrawlerConfig::noise_free(), 0);
    let mut path = vec![start];
    for cmd in t.cycle(t.len()) {
        c.execute(cmd);
        path.push(c.true_pose());
    }
    (c.collisions(), path)
}
