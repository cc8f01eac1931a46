//! A default route for worlds without a trajectory: random waypoints joined by shortest paths on
//! the true map, driven as turn-in-place and straight steps.
//!
//! The free space is shrunk by the crawler radius (cells where the body fits anywhere inside,
//! [`World::drivable_mask`]); paths prefer cells with `clearance_m` more room. Waypoints are
//! drawn with a seeded generator, preferring parts of the map visited least (1 m blocks), so the
//! route sweeps the map. Each leg is checked by sweeping the body disk along it before it is
//! kept, so the route replayed without noise never touches a wall.

use crate::trajectory::Trajectory;
use crate::world::World;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use slam_core::angle::wrap_angle_rad;
use slam_core::{Cell, CrawlerGeometry, MotionCommand, Pose2};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

/// Parameters of [`generate_route`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RouteConfig {
    /// Number of commands to produce. Default 1000.
    pub steps: usize,
    /// Longest forward step in metres. Default 0.05.
    pub step_m: f64,
    /// Largest turn per command in radians. Default 15 degrees.
    pub max_turn_rad: f64,
    /// Extra room beyond the crawler radius that paths prefer, in metres. Default 0.05.
    pub clearance_m: f64,
    /// Shortest distance to the next waypoint along the path, in metres. Default 1.0.
    pub min_leg_m: f64,
    /// Random waypoint candidates drawn per leg; the least visited one wins. Default 12.
    pub candidates: usize,
}

impl Default for RouteConfig {
    fn default() -> Self {
        Self {
            steps: 1000,
            step_m: 0.05,
            max_turn_rad: 15f64.to_radians(),
            clearance_m: 0.05,
            min_leg_m: 1.0,
            candidates: 12,
        }
    }
}

/// Generates a collision-free route of exactly `config.steps` commands from `start`,
/// deterministic for a given `seed`. Where the crawler cannot go anywhere (no reachable space),
/// it turns in place.
pub fn generate_route(
    world: &World,
    geometry: &CrawlerGeometry,
    start: Pose2,
    config: &RouteConfig,
    seed: u64,
) -> Trajectory {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let b = world.bounds();
    let g = *world.geometry();
    let res = g.resolution_m();
    let radius = geometry.radius_m;
    // 6 mm beyond the body so that the 5 mm sweep margin of `drive_leg` always holds in it.
    let safe = world.drivable_mask(radius + 0.006);
    let roomy = world.drivable_mask(radius + config.clearance_m.max(0.0));
    let step_m = if config.step_m > 0.0 { config.step_m } else { 0.05 };
    let max_turn = if config.max_turn_rad > 0.0 { config.max_turn_rad } else { 15f64.to_radians() };
    let mut pose = start;
    let mut commands: Vec<MotionCommand> = Vec::with_capacity(config.steps);
    let mut visits: HashMap<(i64, i64), u32> = HashMap::new();
    let block = |x: f64, y: f64| (x.floor() as i64, y.floor() as i64);
    let mut failures = 0;
    while commands.len() < config.steps && failures < 20 {
        let Some(si) = b.index(g.cell_of(pose.x_m, pose.y_m)) else {
            break;
        };
        let (dist, prev) = dijkstra(&b, &safe, &roomy, si);
        // Candidate waypoints: roomy cells far enough along the path.
        let min_cost = config.min_leg_m / res;
        let reachable: Vec<usize> = (0..b.len()).filter(|&i| roomy[i] && dist[i].is_finite()).collect();
        if reachable.is_empty() {
            break;
        }
        let far: Vec<usize> = reachable.iter().copied().filter(|&i| dist[i] >= min_cost).collect();
        let pool = if far.is_empty() { &reachable } else { &far };
        let mut best: Option<(u32, Reverse<u64>, usize)> = None;
        for _ in 0..config.candidates.max(1) {
            let i = pool[rng.random_range(0..pool.len())];
            let (x, y) = g.center_of(b.cell_at(i));
            let key = (*visits.get(&block(x, y)).unwrap_or(&0), Reverse(dist[i] as u64), i);
            if best.is_none_or(|bk| key < bk) {
                best = Some(key);
            }
        }
        let Some((_, _, goal)) = best else { break };
        // The cell path, then straight shortcuts between its cells.
        let mut path = vec![goal];
        while let Some(p) = prev[*path.last().unwrap_or(&si)] {
            path.push(p);
        }
        path.reverse();
        let pts: Vec<(f64, f64)> = path.iter().map(|&i| g.center_of(b.cell_at(i))).collect();
        let mut k = 0;
        let mut progressed = false;
        while k + 1 < pts.len() && commands.len() < config.steps {
            let mut j = pts.len() - 1;
            while j > k + 1 && !line_in_mask(world, &safe, (pose.x_m, pose.y_m), pts[j]) {
                j -= 1;
            }
            let leg = loop {
                if let Some(leg) = drive_leg(world, radius, pose, pts[j], step_m, max_turn) {
                    break Some(leg);
                }
                if j == k + 1 {
                    break None;
                }
                j -= 1;
            };
            let Some((cmds, end)) = leg else { break };
            commands.extend(cmds);
            pose = end;
            *visits.entry(block(pose.x_m, pose.y_m)).or_insert(0) += 1;
            progressed = true;
            k = j;
        }
        if !progressed {
            failures += 1;
        }
    }
    if commands.is_empty() {
        commands.push(MotionCommand::new(0.0, 0.0, max_turn));
    }
    let mut i = 0;
    while commands.len() < config.steps {
        let c = commands[i];
        // Pad by turning in place (always collision-free) when stuck.
        commands.push(MotionCommand::new(0.0, 0.0, if c.dyaw_rad != 0.0 { c.dyaw_rad } else { max_turn }));
        i += 1;
    }
    commands.truncate(config.steps);
    Trajectory { commands }
}

impl World {
    /// The world's own trajectory if it has one, else a route of `config.steps` commands from
    /// [`generate_route`] with `seed`.
    pub fn trajectory_or_route(
        &self,
        geometry: &CrawlerGeometry,
        start: Pose2,
        config: &RouteConfig,
        seed: u64,
    ) -> Trajectory {
        match &self.trajectory {
            Some(t) if !t.is_empty() => t.clone(),
            _ => generate_route(self, geometry, start, config, seed),
        }
    }
}

/// Dijkstra over `safe` cells (8-connected), cheaper through `roomy` cells. Costs in cells.
fn dijkstra(
    b: &crate::world::CellBounds,
    safe: &[bool],
    roomy: &[bool],
    start: usize,
) -> (Vec<f64>, Vec<Option<usize>>) {
    let mut dist = vec![f64::INFINITY; b.len()];
    let mut prev = vec![None; b.len()];
    let mut heap = BinaryHeap::new();
    dist[start] = 0.0;
    heap.push(Reverse((0u64, start)));
    const SCALE: f64 = 1000.0;
    while let Some(Reverse((d, i))) = heap.pop() {
        let d = d as f64 / SCALE;
        if d > dist[i] {
            continue;
        }
        let c = b.cell_at(i);
        for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let Some(j) = b.index(Cell::new(c.ix + dx, c.iy + dy)) else {
                continue;
            };
            if !safe[j] {
                continue;
            }
            let step = if dx != 0 && dy != 0 { std::f64::consts::SQRT_2 } else { 1.0 };
            let nd = d + step * if roomy[j] { 1.0 } else { 6.0 };
            if nd + 1e-9 < dist[j] {
                dist[j] = nd;
                prev[j] = Some(i);
                heap.push(Reverse(((nd * SCALE) as u64, j)));
            }
        }
    }
    (dist, prev)
}

/// Whether points sampled every tenth of a cell along the segment all lie in `mask` cells.
fn line_in_mask(world: &World, mask: &[bool], a: (f64, f64), b: (f64, f64)) -> bool {
    let res = world.resolution_m();
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = ((len / (0.1 * res)).ceil() as usize).max(1);
    (0..=n).all(|i| {
        let t = i as f64 / n as f64;
        let c = world.geometry().cell_of(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        world.bounds().index(c).is_some_and(|k| mask[k])
    })
}

/// Commands that turn towards `target` and walk to it; `None` if the body would touch a wall
/// anywhere along the way (swept every 5 mm with a 5 mm margin).
fn drive_leg(
    world: &World,
    radius_m: f64,
    from: Pose2,
    target: (f64, f64),
    step_m: f64,
    max_turn: f64,
) -> Option<(Vec<MotionCommand>, Pose2)> {
    let (dx, dy) = (target.0 - from.x_m, target.1 - from.y_m);
    let d = dx.hypot(dy);
    let mut cmds = Vec::new();
    let mut pose = from;
    if d < 1e-9 {
        return Some((cmds, pose));
    }
    let turn = wrap_angle_rad(dy.atan2(dx) - from.yaw_rad);
    let nt = (turn.abs() / max_turn).ceil() as usize;
    for _ in 0..nt {
        let c = MotionCommand::new(0.0, 0.0, turn / nt as f64);
        pose = c.apply(&pose);
        cmds.push(c);
    }
    let nf = ((d / step_m).ceil() as usize).max(1);
    let sweep = ((d / 0.005).ceil() as usize).max(1);
    for i in 0..=sweep {
        let t = i as f64 / sweep as f64;
        if world.disk_collides(from.x_m + t * dx, from.y_m + t * dy, radius_m + 0.005) {
            return None;
        }
    }
    for _ in 0..nf {
        let c = MotionCommand::new(d / nf as f64, 0.0, 0.0);
        pose = c.apply(&pose);
        cmds.push(c);
    }
    Some((cmds, pose))
}
