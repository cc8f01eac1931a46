//! A fixed synthetic scene and a tiny fake session that applies the viewer's events to it.

#![allow(dead_code)]

use slam_core::{Cell, MotionCommand, Pose2};
use std::sync::Arc;
use viewer::{
    DoorView, ExplorationView, FilterView, MapImage, ObstacleView, ShapeView, Snapshot, SonarView, UserEvent,
    ViewerState, WorldView,
};

/// Cell size of the synthetic world, metres.
pub const RES_M: f64 = 0.05;

/// A 4 m x 3 m room with an inner wall, a door in it, and a box obstacle.
fn is_wall(c: Cell) -> bool {
    let (x, y) = (c.ix, c.iy);
    x == 0 || y == 0 || x == 79 || y == 59 || (x == 40 && !(25..35).contains(&y))
}

/// A deterministic pseudo-random number in [-1, 1) (a tiny LCG; no dependency).
fn noise(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn arc_path(n: usize, offset_m: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = k as f64 / (n - 1) as f64;
            [0.4 + 2.8 * t, 0.5 + 1.6 * (std::f64::consts::PI * t).sin() * 0.7 + offset_m * t]
        })
        .collect()
}

/// The fixed scene of the snapshot test: world, two filters, cones, exploration overlays, plots.
pub fn synthetic_scene() -> Snapshot {
    let world = MapImage::from_fn(Cell::new(0, 0), 80, 60, RES_M, 1, |c| {
        if is_wall(c) { [25, 25, 25, 255] } else { [255, 255, 255, 255] }
    });
    // The estimate: walls seen on the left half only, the rest unknown, a bit of blur.
    let map = MapImage::from_fn(Cell::new(-2, -2), 70, 64, RES_M, 1, |c| {
        if c.ix > 55 || c.ix < 0 || c.iy < 0 || c.iy > 59 {
            viewer::occupancy_color(0.5)
        } else if is_wall(c) {
            viewer::occupancy_color(0.95)
        } else {
            viewer::occupancy_color(0.15)
        }
    });
    let true_path = arc_path(120, 0.0);
    let est_path = arc_path(120, 0.08);
    let truth = {
        let [x, y] = *true_path.last().unwrap();
        Pose2::new(x, y, -0.6)
    };
    let mut rng = 7u64;
    let mut filters = Vec::new();
    for (i, name) in ["likelihood-field:100", "beam:100"].iter().enumerate() {
        let [ex, ey] = *est_path.last().unwrap();
        let estimate = Pose2::new(ex, ey + 0.03 * i as f64, -0.58);
        let particles = (0..100)
            .map(|_| Pose2::new(ex - 0.2 + 0.15 * noise(&mut rng), ey + 0.1 + 0.15 * noise(&mut rng), -0.6))
            .collect();
        let steps = 120;
        let position_error_m: Vec<f64> =
            (0..steps).map(|k| 0.01 + 0.0007 * k as f64 * (1.0 + 0.5 * i as f64)).collect();
        let mut total = 0.0;
        let cumulative_error_m = position_error_m
            .iter()
            .map(|e| {
                total += e;
                total
            })
            .collect();
        filters.push(FilterView {
            name: name.to_string(),
            particle_count: 100,
            particles,
            estimate,
            map: (i == 0).then(|| Arc::new(map.clone())),
            path: est_path.clone(),
            n_eff: (0..steps).map(|k| 100.0 - ((k * 37 + 11 * i) % 60) as f64).collect(),
            position_error_m,
            heading_error_rad: (0..steps).map(|k| 0.002 * (k as f64 * 0.2).sin().abs() + 0.001 * i as f64).collect(),
            cumulative_error_m,
        });
    }
    let sonars = [0.0f64, 90.0, 180.0, -90.0]
        .iter()
        .zip([Some(0.62), Some(1.1), None, Some(0.4)])
        .map(|(deg, range_m)| {
            let mount = Pose2::new(0.08 * deg.to_radians().cos(), 0.08 * deg.to_radians().sin(), deg.to_radians());
            SonarView {
                world_from_sensor: truth.compose(&mount),
                half_opening_rad: 7.5f64.to_radians(),
                max_range_m: 4.0,
                range_m,
            }
        })
        .collect();
    Snapshot {
        step: 120,
        running: true,
        mode: "trajectory 120/400 (operator)".into(),
        status: String::new(),
        world: WorldView {
            image: Some(Arc::new(world)),
            doors: vec![DoorView {
                id: "d1".into(),
                shape: ShapeView::Segment { x0_m: 2.025, y0_m: 1.25, x1_m: 2.025, y1_m: 1.75, thickness_m: 0.05 },
                open: false,
            }],
            obstacles: vec![ObstacleView {
                id: "box".into(),
                shape: ShapeView::Box { x_min_m: 3.0, y_min_m: 2.2, x_max_m: 3.4, y_max_m: 2.6 },
            }],
        },
        true_pose: Some(truth),
        true_path,
        dead_reckoning_path: arc_path(120, -0.25),
        robot_radius_m: 0.08,
        sonars,
        filters,
        exploration: ExplorationView {
            available: true,
            active: false,
            frontiers: (0..30).map(|k| [2.8, 0.1 + 0.1 * k as f64]).collect(),
            planned_path: vec![[3.2, 1.0], [3.0, 1.3], [2.8, 1.5]],
            goal: Some([2.8, 1.5]),
        },
        replay: None,
    }
}

/// A stand-in for the app's session driver: applies the viewer's events to a snapshot.
pub struct FakeSession {
    /// What is drawn.
    pub snapshot: Snapshot,
    /// The viewer's state.
    pub viewer: ViewerState,
    /// Every event received, in order.
    pub log: Vec<UserEvent>,
}

impl FakeSession {
    /// A session on the synthetic scene.
    pub fn new() -> Self {
        Self { snapshot: synthetic_scene(), viewer: ViewerState::default(), log: Vec::new() }
    }

    /// Applies one event the way the real driver does, in miniature.
    pub fn apply(&mut self, event: UserEvent) {
        let s = &mut self.snapshot;
        match &event {
            UserEvent::Run => s.running = true,
            UserEvent::Pause => s.running = false,
            UserEvent::Step => s.step += 1,
            UserEvent::Teleop { command, measure } => {
                s.running = false;
                let pose = command.apply(&s.true_pose.unwrap());
                s.true_pose = Some(pose);
                s.true_path.push([pose.x_m, pose.y_m]);
                if *measure {
                    s.step += 1;
                }
            }
            UserEvent::ToggleDoor(id) => {
                let door = s.world.doors.iter_mut().find(|d| &d.id == id).unwrap();
                door.open = !door.open;
            }
            UserEvent::MoveObstacle { id, x_m, y_m } => {
                let ob = s.world.obstacles.iter_mut().find(|o| &o.id == id).unwrap();
                ob.shape = ob.shape.centred_at(*x_m, *y_m);
            }
            UserEvent::StartExploration => s.exploration.active = true,
            UserEvent::StopExploration => s.exploration.active = false,
            UserEvent::Seek(step) => s.step = *step,
            _ => {}
        }
        self.log.push(event);
    }

    /// Draws one frame and applies what the user did.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let events = viewer::ui(ui, &self.snapshot, &mut self.viewer);
        for e in events {
            self.apply(e);
        }
    }
}

/// A forward teleoperation move of the default step.
pub fn forward(viewer: &ViewerState) -> MotionCommand {
    MotionCommand::new(viewer.teleop_step_m, 0.0, 0.0)
}
