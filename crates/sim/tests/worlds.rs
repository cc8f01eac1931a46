//! Every shipped world loads, and its default trajectory is collision-free without noise.

mod common;

use common::{replay_noise_free, worlds_dir};
use sim::{World, default_world};

fn check(name: &str, min_steps: usize) -> World {
    let w = World::load(&worlds_dir().join(format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"));
    let g = w.crawler.clone().unwrap_or_default();
    let start = w.start_pose(None, g.radius_m);
    assert!(!w.disk_collides(start.x_m, start.y_m, g.radius_m), "{name}: start collides");
    let t = w.trajectory.clone().expect("a default trajectory");
    assert!(t.len() >= min_steps, "{name}: only {} steps", t.len());
    let (collisions, path) = replay_noise_free(&w, &g, start, &t);
    assert_eq!(collisions, 0, "{name}: the default trajectory collides");
    // The walk goes somewhere and the sonars see walls along it.
    let (x0, y0, x1, y1) = path.iter().fold((f64::MAX, f64::MAX, f64::MIN, f64::MIN), |b, p| {
        (b.0.min(p.x_m), b.1.min(p.y_m), b.2.max(p.x_m), b.3.max(p.y_m))
    });
    assert!(x1 - x0 > 0.3 && y1 - y0 > 0.2, "{name}: the path stays put");
    let sensed = w.wall_cells_sensed_along(&path, &g);
    assert!(sensed.len() > 50, "{name}: only {} wall cells sensed", sensed.len());
    println!(
        "{name}: {} steps, {:.2} x {:.2} m at {} m, {} wall cells sensed",
        t.len(),
        w.bounds_m().2 - w.bounds_m().0,
        w.bounds_m().3 - w.bounds_m().1,
        w.resolution_m(),
        sensed.len()
    );
    w
}

#[test]
fn loop_world() {
    let w = check("loop", 900);
    assert_eq!(w.movable_obstacles().len(), 1);
    // The path goes around twice: it returns to the start.
    let t = w.trajectory.as_ref().unwrap();
    assert_eq!(t.len(), 1280);
}

#[test]
fn arena_world() {
    let w = check("arena", 300);
    assert_eq!((w.doors().len(), w.movable_obstacles().len()), (1, 1));
    let (x0, y0, x1, y1) = w.bounds_m();
    assert!((x1 - x0) < 1.4 && (y1 - y0) < 0.9);
    // Closing the door cuts the loop: the default trajectory now collides.
    let mut closed = w.clone();
    closed.set_door_open("door", false).unwrap();
    let g = w.crawler.clone().unwrap_or_default();
    let start = w.start_pose(None, g.radius_m);
    let (collisions, _) = replay_noise_free(&closed, &g, start, w.trajectory.as_ref().unwrap());
    assert!(collisions > 0);
}

#[test]
fn office_world() {
    let w = check("office", 600);
    assert_eq!(w.doors().iter().filter(|d| !d.open).count(), 2);
}

#[test]
fn default_world_is_the_loop() {
    let d = default_world();
    let l = World::load(&worlds_dir().join("loop.toml")).unwrap();
    assert_eq!(d.name, "loop");
    assert_eq!(d.bounds(), l.bounds());
    assert!(d.occupied_cells().eq(l.occupied_cells()));
    assert_eq!(d.trajectory, l.trajectory);
    assert_eq!(d.start, l.start);
}

#[test]
fn load_dispatches_on_extension() {
    let e = World::load(std::path::Path::new("x.png")).unwrap_err().to_string();
    assert!(e.contains("unsupported"), "{e}");
    let e = World::load(&worlds_dir().join("nope.toml")).unwrap_err().to_string();
    assert!(e.contains("nope.toml"), "{e}");
}
