//! The shared intel map (a real map_server map): loads, has a free start, and the generated
//! default route over it never collides.

mod common;

use common::{intel_yaml, replay_noise_free, worlds_dir};
use sim::{CellKind, RouteConfig, World, WorldSource, generate_route};
use slam_core::CrawlerGeometry;

#[test]
fn intel_loads_with_free_start() {
    let Some(p) = intel_yaml() else { return };
    let w = World::load(&p).unwrap();
    assert_eq!(w.source, WorldSource::MapServer);
    let b = w.bounds();
    assert!((b.width as i64 - 812).abs() <= 1 && (b.height as i64 - 773).abs() <= 1, "{b:?}");
    assert_eq!(w.resolution_m(), 0.05);
    let g = CrawlerGeometry::default();
    let s = w.start_pose(None, g.radius_m);
    assert!(!w.disk_collides(s.x_m, s.y_m, g.radius_m));
    let free = w.free_cells().count();
    // This copy of the intel map is black (occupied) outside the building, not grey (unknown);
    // only the half-cell rim from the unaligned origin is unknown.
    let occupied = (0..b.len()).filter(|&i| w.kind(b.cell_at(i)) == CellKind::Occupied).count();
    assert!(free > 100_000 && occupied > 100_000, "free {free} occupied {occupied}");
    let reach = w.reachable_free_cells(&s, g.radius_m);
    assert!(reach.len() > 5_000, "only {} reachable cells", reach.len());
    println!("intel: start {s:?}, {free} free cells, {} reachable", reach.len());
}

#[test]
fn generated_route_on_intel_is_collision_free() {
    let Some(p) = intel_yaml() else { return };
    let w = World::load(&p).unwrap();
    let g = CrawlerGeometry::default();
    let s = w.start_pose(None, g.radius_m);
    let cfg = RouteConfig::default();
    let t = generate_route(&w, &g, s, &cfg, 1);
    assert_eq!(t.len(), cfg.steps);
    assert_eq!(t, generate_route(&w, &g, s, &cfg, 1), "deterministic");
    let (collisions, path) = replay_noise_free(&w, &g, s, &t);
    assert_eq!(collisions, 0);
    let travelled: f64 = path.windows(2).map(|p| p[0].distance_m(&p[1])).sum();
    assert!(travelled > 20.0, "travelled only {travelled} m");
    let spread = w.wall_cells_sensed_along(&path, &g).len();
    println!("intel route: {travelled:.1} m, {spread} wall cells sensed");
    assert_eq!(w.trajectory_or_route(&g, s, &cfg, 1), t);
    assert!(t.commands.iter().all(|c| c.dx_m <= cfg.step_m + 1e-9 && c.dyaw_rad.abs() <= cfg.max_turn_rad + 1e-9));
}

#[test]
fn generated_route_on_loop_is_collision_free() {
    let w = World::load(&worlds_dir().join("loop.toml")).unwrap();
    let g = CrawlerGeometry::default();
    let s = w.start_pose(None, g.radius_m);
    let cfg = RouteConfig { steps: 1500, ..RouteConfig::default() };
    for seed in 0..3 {
        let t = generate_route(&w, &g, s, &cfg, seed);
        let (collisions, path) = replay_noise_free(&w, &g, s, &t);
        assert_eq!(collisions, 0, "seed {seed}");
        let travelled: f64 = path.windows(2).map(|p| p[0].distance_m(&p[1])).sum();
        assert!(travelled > 30.0, "seed {seed}: travelled only {travelled} m");
    }
}
