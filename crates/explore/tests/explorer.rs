//! The explorer on tiny synthetic worlds with a perfect line-of-sight sensor: it maps a two-room
//! world and stops with `Explored`, and stops with `UnreachableFrontiersRemain` when the second
//! room lies behind a gap narrower than the robot (but with `Explored` when behind the gap lies
//! only a small pocket).

use explore::{ExploreConfig, ExploreDecision, Explorer, FrontierStatus, StopReason};
use slam_core::tile::TilePool;
use slam_core::{Cell, CrawlerGeometry, GridConfig, OccupancyGrid, Pose2, SonarReading};

const RES: f64 = 0.05;

/// A true world: cells `0..w x 0..h`, everything outside is wall.
struct World {
    w: i32,
    h: i32,
    wall: Vec<bool>,
}

impl World {
    /// Two rooms side by side, each 1.1 m x 1.1 m inside, joined by a door of `door_cells`.
    fn two_rooms(door_cells: i32) -> Self {
        Self::rooms(door_cells, 23)
    }

    /// A room and, east of the wall at `divider_ix`, a second one, joined by a door of `door_cells`.
    fn rooms(door_cells: i32, divider_ix: i32) -> Self {
        let (w, h) = (46, 24);
        let mut wall = vec![false; (w * h) as usize];
        for iy in 0..h {
            for ix in 0..w {
                let border = ix == 0 || iy == 0 || ix == w - 1 || iy == h - 1;
                let lo = h / 2 - door_cells / 2;
                let divider = ix == divider_ix && !(lo..lo + door_cells).contains(&iy);
                wall[(iy * w + ix) as usize] = border || divider;
            }
        }
        Self { w, h, wall }
    }

    fn is_wall(&self, c: Cell) -> bool {
        c.ix < 0 || c.iy < 0 || c.ix >= self.w || c.iy >= self.h || self.wall[(c.iy * self.w + c.ix) as usize]
    }

    /// True when a disc of `radius_m` at (x, y) overlaps a wall cell.
    fn collides(&self, x: f64, y: f64, radius_m: f64) -> bool {
        let c = Cell::new((x / RES).floor() as i32, (y / RES).floor() as i32);
        let reach = (radius_m / RES).ceil() as i32 + 1;
        (-reach..=reach).any(|dy| {
            (-reach..=reach).any(|dx| {
                let k = Cell::new(c.ix + dx, c.iy + dy);
                if !self.is_wall(k) {
                    return false;
                }
                let (x0, y0) = (k.ix as f64 * RES, k.iy as f64 * RES);
                let nx = x.clamp(x0, x0 + RES);
                let ny = y.clamp(y0, y0 + RES);
                (nx - x).hypot(ny - y) < radius_m
            })
        })
    }

    /// The perfect sensor: every cell within `range_cells` in line of sight is written to the map
    /// as free or occupied.
    fn sense(&self, map: &mut OccupancyGrid, pool: &TilePool, pose: &Pose2, range_cells: i32) {
        let (px, py) = (pose.x_m / RES, pose.y_m / RES);
        let origin = Cell::new(px.floor() as i32, py.floor() as i32);
        for dy in -range_cells..=range_cells {
            for dx in -range_cells..=range_cells {
                if dx * dx + dy * dy > range_cells * range_cells {
                    continue;
                }
                let target = Cell::new(origin.ix + dx, origin.iy + dy);
                let (tx, ty) = (target.ix as f64 + 0.5, target.iy as f64 + 0.5);
                let n = ((tx - px).hypot(ty - py) * 4.0).ceil() as i32;
                let visible = (0..n).all(|k| {
                    let t = k as f64 / n as f64;
                    let c = Cell::new((px + t * (tx - px)).floor() as i32, (py + t * (ty - py)).floor() as i32);
                    c == target || !self.is_wall(c)
                });
                if visible {
                    let value = if self.is_wall(target) { 3.0 } else { -2.0 };
                    map.set_log_odds(target, value, pool);
                }
            }
        }
    }

    fn free_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (0..self.h).flat_map(move |iy| (0..self.w).map(move |ix| Cell::new(ix, iy))).filter(|c| !self.is_wall(*c))
    }
}

struct Run {
    reason: StopReason,
    steps: usize,
    map: OccupancyGrid,
    explorer: Explorer,
}

fn explore(world: &World, start: Pose2, max_steps: usize) -> Run {
    let pool = TilePool::new(64);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    let mut explorer = Explorer::new(ExploreConfig::default());
    let radius = explorer.config().robot_radius_m;
    let mut pose = start;
    for steps in 0..max_steps {
        world.sense(&mut map, &pool, &pose, 12);
        match explorer.next_command(&map, &pose) {
            ExploreDecision::Move(cmd) => {
                let next = cmd.apply(&pose);
                if world.collides(next.x_m, next.y_m, radius) {
                    explorer.report_collision();
                } else {
                    pose = next;
                }
            }
            ExploreDecision::Stop(reason) => {
                return Run { reason, steps, map, explorer };
            }
        }
    }
    panic!("no stop within {max_steps} steps");
}

#[test]
fn explores_two_rooms_fully_and_stops_with_explored() {
    let world = World::two_rooms(8);
    let run = explore(&world, Pose2::new(0.3, 0.6, 0.0), 3000);
    assert!(matches!(run.reason, StopReason::Explored { .. }), "after {} steps", run.steps);
    let (known, total) = world
        .free_cells()
        .fold((0, 0), |(k, t), c| (k + (run.map.state(c) == slam_core::CellState::Free) as usize, t + 1));
    let fraction = known as f64 / total as f64;
    println!("explored {known}/{total} free cells ({fraction:.3}) in {} steps", run.steps);
    assert!(fraction > 0.98, "only {fraction} of the free cells mapped");
    // The second room was visited, not just seen: its far wall is mapped.
    assert!(run.map.is_occupied(Cell::new(45, 12)));
    assert!(run.explorer.frontiers().is_empty());
    assert!(matches!(run.explorer.stop_reason(), Some(StopReason::Explored { .. })));
    let left = run.explorer.frontiers_left();
    assert!(left.iter().all(|f| f.status.counts_as_explored()), "{left:?}");
}

#[test]
fn a_gap_narrower_than_the_robot_leaves_unreachable_frontiers() {
    let world = World::two_rooms(2);
    let run = explore(&world, Pose2::new(0.3, 0.6, 0.0), 3000);
    let count = match run.reason {
        StopReason::UnreachableFrontiersRemain { count } => count,
        other => panic!("stopped with {other:?} after {} steps", run.steps),
    };
    assert!(count >= 1);
    // The robot never squeezed through: the far wall of the second room is unmapped.
    assert!(!run.map.is_occupied(Cell::new(45, 12)));
    // The frontiers left say where: the ones the stop counts lie in the gap or just behind it
    // (the divider is the column from x = 1.15 m to 1.20 m), in the second room's unexplored
    // space, and none of them is taken for a pocket or an isolated patch.
    let left = run.explorer.frontiers_left();
    let counted: Vec<_> = left.iter().filter(|f| !f.status.counts_as_explored()).collect();
    assert_eq!(counted.len(), count, "{left:?}");
    for f in &counted {
        assert!((1.0..1.6).contains(&f.x_m), "{f:?}");
        assert!((0.45..0.75).contains(&f.y_m), "{f:?}");
        assert!(f.unexplored_cells > ExploreConfig::default().max_pocket_cells, "{f:?}");
        assert_ne!(f.status, FrontierStatus::Pocket);
    }
}

/// The same narrow gap into a closet 0.3 m wide (6 x 22 cells inside, some of them seen through
/// the gap), with the building's outer walls mapped beforehand so that the closet is enclosed: the
/// unexplored rest is a pocket below `max_pocket_cells` and the run is explored; with pockets not
/// counted (`max_pocket_cells = 0`) the same run stops with unreachable frontiers.
#[test]
fn a_small_closet_behind_a_narrow_gap_is_a_pocket() {
    let world = World::rooms(2, 38);
    let run = |max_pocket_cells: usize| {
        let pool = TilePool::new(64);
        let mut map = OccupancyGrid::new(&GridConfig::default());
        for iy in 0..world.h {
            for ix in 0..world.w {
                if ix == 0 || iy == 0 || ix == world.w - 1 || iy == world.h - 1 {
                    map.set_log_odds(Cell::new(ix, iy), 3.0, &pool);
                }
            }
        }
        let mut explorer = Explorer::new(ExploreConfig { max_pocket_cells, ..ExploreConfig::default() });
        let mut pose = Pose2::new(0.3, 0.6, 0.0);
        loop {
            world.sense(&mut map, &pool, &pose, 12);
            match explorer.next_command(&map, &pose) {
                ExploreDecision::Move(cmd) => {
                    let next = cmd.apply(&pose);
                    assert!(!world.collides(next.x_m, next.y_m, explorer.config().robot_radius_m));
                    pose = next;
                }
                ExploreDecision::Stop(reason) => return (reason, map, explorer.frontiers_left().to_vec()),
            }
            assert!(explorer.steps() < 3000);
        }
    };
    let (reason, map, left) = run(200);
    let pockets = match reason {
        StopReason::Explored { pockets, .. } => pockets,
        other => panic!("stopped with {other:?}"),
    };
    assert!(pockets >= 1, "{reason:?}");
    // The closet was not entered: its far corner is unknown.
    assert_eq!(map.state(Cell::new(44, 1)), slam_core::CellState::Unknown);
    // The pockets left lie at the closet's gap (the divider at x = 1.90 to 1.95 m).
    let in_pockets: Vec<_> = left.iter().filter(|f| f.status == FrontierStatus::Pocket).collect();
    assert_eq!(in_pockets.len(), pockets, "{left:?}");
    assert!(in_pockets.iter().all(|f| (1.75..2.3).contains(&f.x_m) && f.unexplored_cells <= 200), "{left:?}");
    let (reason, _, left) = run(0);
    let count = match reason {
        StopReason::UnreachableFrontiersRemain { count } => count,
        other => panic!("stopped with {other:?}"),
    };
    // Not counted as pockets, the same frontiers are what the stop counts.
    assert!(left.iter().all(|f| f.status != FrontierStatus::Pocket), "{left:?}");
    assert_eq!(left.iter().filter(|f| !f.status.counts_as_explored()).count(), count, "{left:?}");
    assert!(left.iter().any(|f| (1.75..2.3).contains(&f.x_m)), "{left:?}");
}

#[test]
fn collisions_and_the_step_budget_stop_with_their_reason() {
    let world = World::two_rooms(8);
    let pool = TilePool::new(16);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    let pose = Pose2::new(0.3, 0.6, 0.0);
    world.sense(&mut map, &pool, &pose, 12);
    let mut explorer = Explorer::new(ExploreConfig { max_steps: 1, ..ExploreConfig::default() });
    assert!(matches!(explorer.next_command(&map, &pose), ExploreDecision::Move(_)));
    assert_eq!(explorer.next_command(&map, &pose), ExploreDecision::Stop(StopReason::StepBudget { steps: 1 }));
    // The reason sticks.
    assert_eq!(explorer.next_command(&map, &pose), ExploreDecision::Stop(StopReason::StepBudget { steps: 1 }));
    // A stop that judged no frontier leaves none in the list.
    assert!(explorer.frontiers_left().is_empty());
    let mut explorer = Explorer::new(ExploreConfig::default());
    explorer.report_collision();
    assert_eq!(explorer.next_command(&map, &pose), ExploreDecision::Stop(StopReason::Collision));
}

/// The two-room world mapped from a pose 7 cm from the west wall's face, inside its 13 cm
/// inflation: the world, the map and the pose.
fn inside_the_west_walls_inflation() -> (World, OccupancyGrid, Pose2) {
    let world = World::two_rooms(8);
    let pool = TilePool::new(16);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    let pose = Pose2::new(0.12, 0.6, 0.0);
    world.sense(&mut map, &pool, &pose, 12);
    (world, map, pose)
}

#[test]
fn a_pose_inside_an_inflated_obstacle_first_escapes_to_free_space() {
    let (world, map, pose) = inside_the_west_walls_inflation();
    let mut explorer = Explorer::new(ExploreConfig::default());
    let ExploreDecision::Move(cmd) = explorer.next_command(&map, &pose) else {
        panic!("expected a move");
    };
    assert_eq!(explorer.mode(), explore::Mode::Escape);
    let inflated = explorer.inflated().unwrap();
    let goal = explorer.goal().unwrap();
    assert!(inflated.is_traversable(goal));
    assert!(!inflated.is_traversable(Cell::new(2, 12)));
    assert_eq!(goal, Cell::new(3, 12), "nearest free cell straight east");
    assert!(cmd.dx_m > 0.0 && cmd.dyaw_rad > 0.0, "{cmd:?}"); // east, turning a little north
    // The whole run from there still explores everything.
    let run = explore(&world, pose, 3000);
    assert!(matches!(run.reason, StopReason::Explored { .. }));
}

#[test]
fn the_viewer_sees_frontiers_goal_and_path() {
    let world = World::two_rooms(8);
    let pool = TilePool::new(16);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    let pose = Pose2::new(0.3, 0.6, 0.0);
    world.sense(&mut map, &pool, &pose, 12);
    let mut explorer = Explorer::new(ExploreConfig::default());
    assert!(matches!(explorer.next_command(&map, &pose), ExploreDecision::Move(_)));
    assert!(!explorer.frontiers().is_empty());
    let goal = explorer.goal().unwrap();
    assert_eq!(explorer.path().last(), Some(&goal));
    assert_eq!(explorer.path().first(), Some(&Cell::new(6, 12)));
    assert_eq!(explorer.mode(), explore::Mode::Planned);
    let (total, _) = explorer.planner_expansions().unwrap();
    assert!(total > 0);
}

/// Issue 5 on the intel building: the crawler walked on along a plan made on the last search's
/// snapshot into a wall the front sonar had mapped since. With `guard_steps` the next translation
/// is checked against the current map; without it the stale plan is followed into the wall.
#[test]
fn a_wall_mapped_after_the_search_stops_the_stale_plan() {
    let world = World::two_rooms(8);
    let pool = TilePool::new(16);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    // Facing the first waypoint of the plan (north), so the first command walks.
    let pose = Pose2::new(0.3, 0.6, std::f64::consts::FRAC_PI_2);
    world.sense(&mut map, &pool, &pose, 12);
    let second_step = |guard_steps: bool| {
        let mut map = map.clone();
        // Shortest paths (no clearance costs), so that the plan heads north, where the robot faces.
        let config = ExploreConfig { guard_steps, clearance_m: 0.0, ..ExploreConfig::default() };
        let mut explorer = Explorer::new(config);
        let ExploreDecision::Move(first) = explorer.next_command(&map, &pose) else {
            panic!("expected a move");
        };
        assert_eq!(explorer.mode(), explore::Mode::Planned);
        assert!(first.dx_m > 0.0, "walks at once: {first:?}");
        let moved = first.apply(&pose);
        // A block of wall 0.15 m ahead of the robot, just seen.
        let (ax, ay) = moved.transform_point(0.15 + 0.05, 0.0);
        let centre = Cell::new((ax / RES).floor() as i32, (ay / RES).floor() as i32);
        let mut block = Vec::new();
        for dy in -2..=2 {
            for dx in 0..=1 {
                let c = Cell::new(centre.ix + dx, centre.iy + dy);
                map.set_log_odds(c, 3.0, &pool);
                block.push(c);
            }
        }
        let ExploreDecision::Move(cmd) = explorer.next_command(&map, &moved) else {
            panic!("expected a move");
        };
        let (x, y) = moved.transform_point(cmd.dx_m, cmd.dy_m);
        let end = Cell::new((x / RES).floor() as i32, (y / RES).floor() as i32);
        let radius = (explorer.config().robot_radius_m + explorer.config().inflation_margin_m) / RES;
        let d = |c: &Cell| f64::from(c.ix - end.ix).hypot(f64::from(c.iy - end.iy));
        block.iter().map(d).fold(f64::INFINITY, f64::min) > radius
    };
    assert!(!second_step(false), "without the guard the stale plan steps into the new wall's inflation");
    assert!(second_step(true), "with the guard the step keeps clear of the new wall");
}

/// A sonar arc across the door the robot came through (drawn again at every step, so looking
/// around does not clear it) cuts it off from the unexplored west end of the first room. Without
/// the trail (`trail_steps = 0`) that end is a patch behind a mapped wall and the run stops as
/// "explored" with it unknown; with the trail the robot walks back through the door it stood in
/// and maps it.
#[test]
fn a_door_closed_behind_the_robot_is_passed_again_over_its_trail() {
    let world = World::two_rooms(8);
    let door: Vec<Cell> = (8..16).map(|iy| Cell::new(23, iy)).collect();
    // The map as the robot saw it: everything mapped but the cells from `unknown_from_ix` east
    // and, unless `west_strip_known`, the west strip of the first room (ix 1..=6).
    let mapped = |pool: &TilePool, west_strip_known: bool, unknown_from_ix: i32| {
        let mut map = OccupancyGrid::new(&GridConfig::default());
        for iy in -1..=world.h {
            for ix in -1..=world.w {
                let c = Cell::new(ix, iy);
                if world.is_wall(c) {
                    map.set_log_odds(c, 3.0, pool);
                } else if (west_strip_known || ix > 6) && ix < unknown_from_ix {
                    map.set_log_odds(c, -2.0, pool);
                }
            }
        }
        map
    };
    let run = |trail_steps: u64, guard_steps: bool, jump: bool, look_gap_m: f64| {
        let pool = TilePool::new(64);
        let mut explorer =
            Explorer::new(ExploreConfig { trail_steps, guard_steps, look_gap_m, ..ExploreConfig::default() });
        // The robot walked east through the open door towards the unknown east end of the second
        // room (the poses are given; its commands on the way are not followed).
        let walk_map = mapped(&pool, true, 40);
        for k in 0..=20 {
            let pose = Pose2::new(0.625 + 0.05 * f64::from(k), 0.6, 0.0);
            assert!(matches!(explorer.next_command(&walk_map, &pose), ExploreDecision::Move(_)));
        }
        // (With `trail_steps = 0` no trail is kept.)
        assert_eq!(
            explorer.trail().last_step(Cell::new(23, 12)).is_some(),
            trail_steps > 0,
            "the trail passes the door"
        );
        if jump {
            // The estimate jumps 0.15 m north and back (a resampling): the trail's current piece
            // starts after the door.
            assert!(matches!(
                explorer.next_command(&walk_map, &Pose2::new(1.625, 0.75, 0.0)),
                ExploreDecision::Move(_)
            ));
            assert!(explorer.trail().recent(0).all(|c| c.ix > 23), "the current piece lies east of the door");
        }
        // Now the second room is mapped, the west strip of the first one is not, and the door is
        // closed by the arc.
        let mut map = mapped(&pool, false, i32::MAX);
        let mut pose = Pose2::new(1.625, 0.6, 0.0);
        let mut crossed_back = false;
        loop {
            world.sense(&mut map, &pool, &pose, 12);
            for &c in &door {
                map.set_log_odds(c, 3.0, &pool);
            }
            match explorer.next_command(&map, &pose) {
                ExploreDecision::Move(cmd) => {
                    let next = cmd.apply(&pose);
                    assert!(!world.collides(next.x_m, next.y_m, explorer.config().robot_radius_m));
                    pose = next;
                    crossed_back |= pose.x_m < 1.1;
                }
                ExploreDecision::Stop(reason) => return (reason, map, crossed_back, explorer),
            }
            assert!(explorer.steps() < 3000, "no stop");
        }
    };
    let strip_state = |map: &OccupancyGrid| map.state(Cell::new(3, 12));

    let (reason, map, crossed_back, explorer) = run(0, false, false, 0.0);
    assert!(matches!(reason, StopReason::Explored { isolated, .. } if isolated >= 1), "{reason:?}");
    assert!(!crossed_back);
    assert_eq!(strip_state(&map), slam_core::CellState::Unknown, "a false 'explored' without the trail");
    assert_eq!(explorer.steps_over_trail(), 0);

    // The door was passed about 50 commands before the search is blocked: a trail of the last 20
    // commands has forgotten it, the same false "explored" (in long runs the 1000 commands of the
    // old default forgot doors the same way).
    let (reason, map, crossed_back, _) = run(20, false, false, 0.0);
    assert!(matches!(reason, StopReason::Explored { isolated, .. } if isolated >= 1), "{reason:?}");
    assert!(!crossed_back);
    assert_eq!(strip_state(&map), slam_core::CellState::Unknown, "the door was forgotten");

    // Within the default trail (the whole run).
    // With the step guard too: steps over the trail are not guarded (they cross the arc).
    // When the estimate jumped after the door, the piece of trail through it is older than the
    // current one and is used only when the current piece reaches nothing, as here.
    // With look points too: they wait for the trail's verdict.
    for (guard_steps, jump, look_gap_m) in
        [(false, false, 0.0), (true, false, 0.0), (false, true, 0.0), (false, true, 0.5)]
    {
        let (reason, map, crossed_back, explorer) =
            run(ExploreConfig::default().trail_steps, guard_steps, jump, look_gap_m);
        assert!(crossed_back, "the robot went back through the door: {reason:?}, guard {guard_steps}, jump {jump}");
        assert_eq!(strip_state(&map), slam_core::CellState::Free, "the west end is mapped");
        assert!(matches!(reason, StopReason::Explored { .. }), "{reason:?}");
        assert!(explorer.steps_over_trail() > 0);
        assert!(!explorer.is_on_trail(), "back on the plain grid once the west end was reachable without the trail");
    }
}

/// The step guard lets escapes pass ([`ExploreConfig::guard_steps`]): the robot stands inside the
/// inflation at the bottom of a corridor whose only way out narrows past a wall stub, so every
/// escape step through the narrowing comes nearer to a mapped wall than the robot is now. Guarded,
/// such a step would be refused at every search and the escape would never end; exempted, the
/// robot walks out into the room.
#[test]
fn the_step_guard_lets_an_escape_pass_a_narrowing() {
    let pool = TilePool::new(16);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    // A room (ix 0..=20, iy 10..=20, its east end unknown) and, below its floor (iy 9), a
    // corridor ix 8..=11 down to iy 0, with a wall stub at (10, 7).
    for iy in -1..=21 {
        for ix in -1..=21 {
            let room = (0..=20).contains(&ix) && (10..=20).contains(&iy);
            let corridor = (8..=11).contains(&ix) && (0..=9).contains(&iy);
            let value = if (room || corridor) && Cell::new(ix, iy) != Cell::new(10, 7) {
                if ix >= 16 && room {
                    continue;
                }
                -2.0
            } else {
                3.0
            };
            map.set_log_odds(Cell::new(ix, iy), value, &pool);
        }
    }
    let mut explorer = Explorer::new(ExploreConfig { guard_steps: true, ..ExploreConfig::default() });
    let mut pose = Pose2::new(0.475, 0.125, 0.0);
    let mut escaped = false;
    for _ in 0..300 {
        match explorer.next_command(&map, &pose) {
            ExploreDecision::Move(cmd) => pose = cmd.apply(&pose),
            ExploreDecision::Stop(reason) => panic!("stopped with {reason:?} at {pose:?}"),
        }
        if pose.y_m > 0.6 {
            escaped = true;
            break;
        }
    }
    assert!(escaped, "still in the corridor at {pose:?} after {} steps", explorer.steps());
    assert_eq!(explorer.guarded_steps(), 0, "no escape step was refused");
}

/// Trapped: the robot's cell is walled in by mapped cells, two rings of them (arcs drawn around
/// it, thicker than its footprint). Without a trail it stops with `Trapped`; having walked in from
/// the west, it walks out over its trail; and when nothing can be reached over the trail either
/// (here: no frontier left at all) the stop is still `Trapped`, not "explored". A cage of one ring
/// lies under the robot's footprint (8 cm, 1.6 cells): it is crossed as the last resort.
#[test]
fn a_trapped_robot_walks_out_over_its_trail_or_stops_trapped() {
    let pool = TilePool::new(16);
    // A walled room ix 0..=20, iy 0..=20; its east end (ix >= 16) unknown unless `all_mapped`; a
    // cage of `rings` rings of occupied cells around (10, 10).
    let caged_room = |all_mapped: bool, rings: i32| {
        let mut map = OccupancyGrid::new(&GridConfig::default());
        for iy in -1..=21 {
            for ix in -1..=21 {
                let c = Cell::new(ix, iy);
                let wall = !(0..=20).contains(&ix) || !(0..=20).contains(&iy);
                let caged = c != Cell::new(10, 10) && (ix - 10).abs() <= rings && (iy - 10).abs() <= rings;
                if wall || caged {
                    map.set_log_odds(c, 3.0, &pool);
                } else if all_mapped || ix < 16 {
                    map.set_log_odds(c, -2.0, &pool);
                }
            }
        }
        map
    };
    let room = |all_mapped: bool, cage: bool| caged_room(all_mapped, if cage { 2 } else { 0 });
    let inside = Pose2::new(0.525, 0.525, 0.0);
    let walked_in = |trail_steps: u64| {
        let mut explorer = Explorer::new(ExploreConfig { trail_steps, ..ExploreConfig::default() });
        for k in 0..5 {
            let pose = Pose2::new(0.275 + 0.05 * f64::from(k), 0.525, 0.0);
            assert!(matches!(explorer.next_command(&room(false, false), &pose), ExploreDecision::Move(_)));
        }
        explorer
    };

    let mut explorer = walked_in(0);
    assert_eq!(explorer.next_command(&room(false, true), &inside), ExploreDecision::Stop(StopReason::Trapped));

    let mut explorer = walked_in(ExploreConfig::default().trail_steps);
    let decision = explorer.next_command(&room(false, true), &inside);
    assert!(matches!(decision, ExploreDecision::Move(_)), "{decision:?}");
    assert!(explorer.is_on_trail());
    assert!(
        explorer.path().iter().any(|c| *c == Cell::new(9, 10)),
        "out through the cage's west side: {:?}",
        explorer.path()
    );

    let mut explorer = walked_in(ExploreConfig::default().trail_steps);
    assert_eq!(explorer.next_command(&room(true, true), &inside), ExploreDecision::Stop(StopReason::Trapped));
    assert_eq!(explorer.footprint_escapes(), 0);

    // One ring: with no trail, out across the footprint to the nearest traversable cell.
    let mut explorer = walked_in(0);
    let decision = explorer.next_command(&caged_room(false, 1), &inside);
    assert!(matches!(decision, ExploreDecision::Move(_)), "{decision:?}");
    assert_eq!(explorer.footprint_escapes(), 1);
    assert_eq!(explorer.path().first(), Some(&Cell::new(10, 10)));
    let ring = |c: &Cell| (c.ix - 10).abs().max((c.iy - 10).abs());
    let path = explorer.path();
    assert!(path.len() >= 3 && ring(&path[1]) == 1, "across the cage: {path:?}");
    assert!(path[2..].iter().all(|c| ring(c) >= 2), "then on free cells: {path:?}");
    // Searched again from the same cell (the robot did not get out yet): the same escape.
    let searches = explorer.searches();
    for _ in 0..12 {
        assert!(matches!(explorer.next_command(&caged_room(false, 1), &inside), ExploreDecision::Move(_)));
    }
    assert!(explorer.searches() > searches + 1, "searched again");
    assert_eq!(explorer.footprint_escapes(), 1);
    // With a trail, the trail comes first.
    let mut explorer = walked_in(ExploreConfig::default().trail_steps);
    let decision = explorer.next_command(&caged_room(false, 1), &inside);
    assert!(matches!(decision, ExploreDecision::Move(_)), "{decision:?}");
    assert!(explorer.is_on_trail());
    assert_eq!(explorer.footprint_escapes(), 0);
}

/// The two-room world with the west room mapped from five poses inside it.
fn west_room_mapped() -> (World, OccupancyGrid) {
    let world = World::two_rooms(8);
    let pool = TilePool::new(64);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    for (x, y) in [(0.3, 0.6), (0.8, 0.3), (0.8, 0.9), (0.3, 0.2), (0.3, 1.0)] {
        world.sense(&mut map, &pool, &Pose2::new(x, y, 0.0), 12);
    }
    (world, map)
}

/// Clearance costs ([`explore::clearance`]): from the west room's south-west corner to the door,
/// the shortest path runs along the south wall at the inflation's edge (3 cells from it); with the
/// default clearance it leaves the wall at once and keeps 5 cells or more from every wall between
/// its first and last few cells.
#[test]
fn the_planned_path_keeps_away_from_walls_where_there_is_room() {
    let (world, map) = west_room_mapped();
    let pose = Pose2::new(0.17, 0.17, 0.0);
    // The distance in cells from a cell's centre to the nearest wall cell's centre.
    let wall_distance = |c: &Cell| {
        let mut best = f64::INFINITY;
        for dy in -10..=10 {
            for dx in -10..=10 {
                if world.is_wall(Cell::new(c.ix + dx, c.iy + dy)) {
                    best = best.min(f64::from(dx).hypot(f64::from(dy)));
                }
            }
        }
        best
    };
    let closest_approach = |clearance_m: f64| {
        let mut explorer = Explorer::new(ExploreConfig { clearance_m, ..ExploreConfig::default() });
        assert!(matches!(explorer.next_command(&map, &pose), ExploreDecision::Move(_)));
        assert_eq!(explorer.mode(), explore::Mode::Planned);
        let path = explorer.path().to_vec();
        assert!(path.len() > 12, "{path:?}");
        // The start lies in the corner and the goal by the door's jamb: only the middle counts.
        path[4..path.len() - 4].iter().map(wall_distance).fold(f64::INFINITY, f64::min)
    };
    assert_eq!(closest_approach(0.0), 3.0, "the shortest path runs at the inflation's edge");
    let with = closest_approach(ExploreConfig::default().clearance_m);
    assert!(with >= 5.0, "with clearance the path keeps {with} cells from the walls");
}
/// The way out of the inflation ends in a traversable cell, not within the PID's tolerance of its
/// centre: a robot in an inflated cell two cells from the south wall, 2.6 cm from the centre of the
/// free cell north of it (the tolerance is 5 cm), goes onto that centre instead of looking around
/// where it stands (before, it turned on the spot for ever: the next search found the same escape).
/// Walking forward only (the default), it turns to face the centre and steps; omnidirectional, it
/// steps sideways at once.
#[test]
fn an_escape_ends_inside_the_traversable_cell() {
    let (_, map) = west_room_mapped();
    // Cell (12, 2): 2 cells from the wall row 0, inside the 2.6-cell inflation; (12, 3) is not.
    let start = Pose2::new(0.625, 0.149, 0.0);
    for omnidirectional in [false, true] {
        let mut config = ExploreConfig::default();
        config.pid.omnidirectional = omnidirectional;
        let mut explorer = Explorer::new(config);
        let mut pose = start;
        let mut commands = Vec::new();
        while map.geometry().cell_of(pose.x_m, pose.y_m) != Cell::new(12, 3) {
            let ExploreDecision::Move(cmd) = explorer.next_command(&map, &pose) else {
                panic!("expected a move");
            };
            assert_eq!(explorer.mode(), explore::Mode::Escape);
            assert_eq!(explorer.path().last(), Some(&Cell::new(12, 3)));
            commands.push(cmd);
            assert!(commands.len() <= 8, "not in the cell after {commands:?}");
            pose = cmd.apply(&pose);
        }
        if omnidirectional {
            let [cmd] = commands[..] else { panic!("{commands:?}") };
            assert!(cmd.dyaw_rad == 0.0 && (cmd.dy_m - 0.026).abs() < 1e-9 && cmd.dx_m.abs() < 1e-9, "{cmd:?}");
        } else {
            // Turns (the 15-degree limit) until facing north within 0.2 rad, then one step ahead.
            let (last, turns) = commands.split_last().unwrap();
            assert!(turns.iter().all(|c| c.dx_m == 0.0 && c.dy_m == 0.0 && c.dyaw_rad > 0.0), "{commands:?}");
            assert!(last.dy_m == 0.0 && last.dyaw_rad == 0.0 && last.dx_m > 0.02, "{commands:?}");
        }
        assert!(matches!(explorer.next_command(&map, &pose), ExploreDecision::Move(_)));
        assert_ne!(explorer.mode(), explore::Mode::Escape);
    }
}

impl World {
    /// What the default crawler's four sonars (front, left, back, right; on the body's edge) read
    /// at the true `pose`: the distance along each axis to the first wall cell, 1 mm steps, up to
    /// 4 m (no echo beyond).
    fn sonar_readings(&self, pose: &Pose2) -> Vec<SonarReading> {
        CrawlerGeometry::default()
            .sonars
            .iter()
            .map(|mount| {
                let sensor = pose.compose(&mount.robot_from_sensor);
                let (s, c) = sensor.yaw_rad.sin_cos();
                (0..4000)
                    .map(|mm| mm as f64 * 0.001)
                    .find(|r| {
                        let (x, y) = (sensor.x_m + r * c, sensor.y_m + r * s);
                        self.is_wall(Cell::new((x / RES).floor() as i32, (y / RES).floor() as i32))
                    })
                    .map_or(SonarReading::NoEcho, |range_m| SonarReading::Echo { range_m })
            })
            .collect()
    }
}

/// Explores the two-room world on a perfect map while the estimate lags `offset_m` west of the
/// truth (the robot is further east than it believes); returns the stop and the explorer.
fn explore_with_estimate_off(sonar_stop_m: f64, offset_m: f64) -> (StopReason, Explorer) {
    let world = World::two_rooms(8);
    let pool = TilePool::new(64);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    let mut explorer = Explorer::new(ExploreConfig { sonar_stop_m, ..ExploreConfig::default() });
    let mounts = CrawlerGeometry::default().sonars;
    let mut truth = Pose2::new(0.5, 0.6, 0.0);
    for _ in 0..4000 {
        world.sense(&mut map, &pool, &truth, 12);
        let estimate = Pose2::new(truth.x_m - offset_m, truth.y_m, truth.yaw_rad);
        explorer.sense(&mounts, &world.sonar_readings(&truth));
        match explorer.next_command(&map, &estimate) {
            ExploreDecision::Move(cmd) => {
                let next = cmd.apply(&truth);
                if world.collides(next.x_m, next.y_m, explorer.config().robot_radius_m) {
                    explorer.report_collision();
                } else {
                    truth = next;
                }
            }
            ExploreDecision::Stop(reason) => return (reason, explorer),
        }
    }
    panic!("no stop within 4000 steps");
}

#[test]
fn the_sonar_stop_keeps_a_robot_with_a_wrong_estimate_off_the_walls() {
    // The estimate 25 cm behind the truth: paths that keep the estimate clear of the walls (13 cm
    // of inflation, 30 cm of clearance where there is room) take the true body into the east
    // walls (at step 28 without the stop). With the stop the robot keeps off them; it cannot
    // finish exploring with such an estimate (frontiers it never gets nearer stay: no progress).
    let (reason, explorer) = explore_with_estimate_off(0.0, 0.25);
    assert_eq!(reason, StopReason::Collision, "without the sonar stop");
    assert_eq!(explorer.sonar_stops(), 0);
    let (reason, explorer) = explore_with_estimate_off(0.05, 0.25);
    assert!(matches!(reason, StopReason::NoProgress { .. }), "with the sonar stop: {reason:?}");
    assert!(explorer.sonar_stops() > 0);
    // With a right estimate the stop never has to step in.
    let (reason, explorer) = explore_with_estimate_off(0.05, 0.0);
    assert!(matches!(reason, StopReason::Explored { .. }), "{reason:?}");
    assert_eq!(explorer.sonar_stops(), 0);
}

#[test]
fn translations_refused_for_a_whole_turn_stop_the_run_as_sonar_blocked() {
    // Inside the west wall's inflation, so the explorer escapes east; the sonars hear echoes 2 cm
    // off on every side (what a robot boxed in by obstacles missing from the map would hear):
    // every translation is refused, the explorer turns instead, and after a full turn of refusals
    // (`blocked_look_arounds`, 24) it stops and says why.
    // Without the echo memory, the refusals are all there is: 24 turns, 24 refusals (the pose is
    // held still, so every escape heads straight east).
    let (_, map, pose) = inside_the_west_walls_inflation();
    let mounts = CrawlerGeometry::default().sonars;
    let boxed_in = [SonarReading::Echo { range_m: 0.02 }; 4];
    let latest_only = ExploreConfig { echo_memory_m: 0.0, ..ExploreConfig::default() };
    let boxed_in_run = |config: ExploreConfig, turn_the_pose: bool| {
        let mut explorer = Explorer::new(config);
        let mut pose = pose;
        let mut turns = 0;
        let reason = loop {
            explorer.sense(&mounts, &boxed_in);
            match explorer.next_command(&map, &pose) {
                ExploreDecision::Move(cmd) => {
                    assert!(cmd.dx_m == 0.0 && cmd.dy_m == 0.0, "a translation got through: {cmd:?}");
                    if turn_the_pose {
                        pose = cmd.apply(&pose);
                    }
                    turns += 1;
                    assert!(turns <= 400, "no stop after {turns} turns");
                }
                ExploreDecision::Stop(reason) => break reason,
            }
        };
        (reason, turns, explorer.sonar_stops())
    };
    assert_eq!(boxed_in_run(latest_only.clone(), false), (StopReason::SonarBlocked { refusals: 24 }, 24, 24));
    // With it (the default), each refused escape leaves the echo it ran into in the planning
    // snapshot, so the next escape heads elsewhere and the robot turns to it first (the pose
    // follows the turns here, or it would never face the new way out): more turns. After 24
    // refusals in a row the explorer does not stop yet, since the memory alone may have blocked
    // it: it forgets the remembered and refused echoes once and listens afresh. The readings
    // refuse another full turn, and only then does it stop: 48 refusals in all, 24 in a row.
    let (reason, turns, refusals) = boxed_in_run(ExploreConfig::default(), true);
    assert_eq!((reason, refusals), (StopReason::SonarBlocked { refusals: 24 }, 48));
    assert!(turns > 48, "{turns}");
    // Without the memory, the readings serve one decision only: without new ones the same
    // explorer escapes east at once.
    let mut explorer = Explorer::new(latest_only);
    explorer.sense(&mounts, &boxed_in);
    let _ = explorer.next_command(&map, &pose);
    let ExploreDecision::Move(cmd) = explorer.next_command(&map, &pose) else { panic!("expected a move") };
    assert!(cmd.dx_m > 0.0, "the readings of the previous decision were used again: {cmd:?}");
    // With it, the echo heard 2 cm east is remembered, and the step east stays refused.
    let mut explorer = Explorer::new(ExploreConfig::default());
    explorer.sense(&mounts, &boxed_in);
    let _ = explorer.next_command(&map, &pose);
    let ExploreDecision::Move(cmd) = explorer.next_command(&map, &pose) else { panic!("expected a move") };
    assert!(cmd.dx_m == 0.0 && cmd.dy_m == 0.0, "a remembered echo was forgotten: {cmd:?}");
}

#[test]
fn an_echo_that_refused_a_step_is_an_obstacle_for_the_next_plans() {
    // In the west room at (0.3, 0.6) facing east, where the first plan leads; the front sonar
    // hears an echo 2 cm ahead that neither the world nor the map has (a stray echo). The step is
    // refused; the remembered echo, across the axis 0.02 m from the sensor at (0.38, 0.6) (x = 0.4,
    // y within 0.6 -+ (0.02 tan 7.5 deg + 0.05) = 0.6 -+ 0.0526), is occupied in the next search's
    // snapshot: one of its cells, the one of the point the step would have come nearest to.
    let world = World::two_rooms(8);
    let pool = TilePool::new(64);
    let mut map = OccupancyGrid::new(&GridConfig::default());
    let mut pose = Pose2::new(0.3, 0.6, 0.0);
    world.sense(&mut map, &pool, &pose, 12);
    let mounts = CrawlerGeometry::default().sonars;
    let stray =
        [SonarReading::Echo { range_m: 0.02 }, SonarReading::NoEcho, SonarReading::NoEcho, SonarReading::NoEcho];
    let half_width_m = 0.02 * 7.5f64.to_radians().tan() + explore::echo_memory::SURFACE_BEYOND_CONE_M;
    let mut echo_cells: Vec<Cell> =
        (-5..=5).map(|k| map.geometry().cell_of(0.4, 0.6 + half_width_m * f64::from(k) / 5.0)).collect();
    echo_cells.dedup();
    assert!(echo_cells.len() >= 2, "{echo_cells:?}");
    let occupied = |explorer: &Explorer| {
        echo_cells
            .iter()
            .filter(|&&c| explorer.nav_grid().is_some_and(|n| n.get(c) == explore::NavCell::Occupied))
            .count()
    };
    let mut explorer = Explorer::new(ExploreConfig { refused_echo_steps: 50, ..ExploreConfig::default() });
    explorer.sense(&mounts, &stray);
    let ExploreDecision::Move(first) = explorer.next_command(&map, &pose) else { panic!("expected a move") };
    assert!(first.dx_m == 0.0 && first.dy_m == 0.0, "the step into the echo got through: {first:?}");
    assert_eq!((explorer.sonar_stops(), occupied(&explorer)), (1, 0));
    pose = first.apply(&pose);
    let _ = explorer.next_command(&map, &pose);
    assert_eq!(occupied(&explorer), 1);
    assert_eq!(explorer.refused_echoes().count(), 1);
    // Exploring on from there (the world has nothing there), it is gone from the snapshots after
    // `refused_echo_steps` commands (50 here; the default 300 outlasts this small world's
    // exploration), and the map decides again.
    let mut forgotten_at = None;
    while forgotten_at.is_none() {
        world.sense(&mut map, &pool, &pose, 12);
        explorer.sense(&mounts, &world.sonar_readings(&pose));
        match explorer.next_command(&map, &pose) {
            ExploreDecision::Move(cmd) => {
                let next = cmd.apply(&pose);
                assert!(!world.collides(next.x_m, next.y_m, explorer.config().robot_radius_m));
                pose = next;
            }
            ExploreDecision::Stop(reason) => panic!("stopped at {}: {reason:?}", explorer.steps()),
        }
        if occupied(&explorer) == 0 {
            forgotten_at = Some(explorer.steps());
        }
    }
    let steps = forgotten_at.unwrap();
    assert!((50..60).contains(&steps), "{steps}");
    assert_eq!(explorer.refused_echoes().count(), 0);
}

/// A door that the sonar arcs drew shut ([`ExploreConfig::look_gap_m`]): the two rooms' 8-cell
/// door is mapped occupied but for one cell (a cone that got through), and the test's sensor
/// rewrites the door's cells only from within 5 cells (0.25 m) of one of them, as cones fit
/// through a doorway only from close by. Room 2 is seen through the one free cell, so its
/// frontiers touch the robot's space but cannot be reached. Without looks, the run stops with
/// them unreachable; with look points within 0.5 m, the robot walks to the door, looks, and
/// explores room 2 too.
#[test]
fn a_door_drawn_shut_is_opened_by_looking_from_close_by() {
    let world = World::two_rooms(8);
    let door: Vec<Cell> = (8..16).map(|iy| Cell::new(23, iy)).collect();
    let run = |look_gap_m: f64, max_steps: u64| {
        let pool = TilePool::new(64);
        let mut map = OccupancyGrid::new(&GridConfig::default());
        for &cell in &door {
            map.set_log_odds(cell, if cell.iy == 12 { -2.0 } else { 3.0 }, &pool);
        }
        let mut explorer = Explorer::new(ExploreConfig { look_gap_m, max_steps, ..ExploreConfig::default() });
        let mut walk_began = None;
        let mut pose = Pose2::new(0.3, 0.6, 0.0);
        loop {
            let shut: Vec<(Cell, f32)> = door.iter().map(|&c| (c, map.log_odds(c))).collect();
            world.sense(&mut map, &pool, &pose, 12);
            let here = Cell::new((pose.x_m / RES).floor() as i32, (pose.y_m / RES).floor() as i32);
            let close = door.iter().any(|c| (c.ix - here.ix).pow(2) + (c.iy - here.iy).pow(2) <= 25);
            if !close {
                for &(c, v) in &shut {
                    map.set_log_odds(c, v, &pool);
                }
            }
            let decision = explorer.next_command(&map, &pose);
            if explorer.look_walks() > 0 && walk_began.is_none() {
                walk_began = Some(explorer.steps());
            }
            match decision {
                ExploreDecision::Move(cmd) => {
                    let next = cmd.apply(&pose);
                    assert!(!world.collides(next.x_m, next.y_m, explorer.config().robot_radius_m));
                    pose = next;
                    // A look walk follows a judgment of the frontiers, not a stop: a caller that
                    // ends the run here (its own budget) must find no frontiers left.
                    assert!(explorer.frontiers_left().is_empty(), "reported while walking");
                }
                ExploreDecision::Stop(reason) => return (reason, map, explorer, walk_began),
            }
            assert!(explorer.steps() < 5000, "no stop");
        }
    };
    let (reason, map, explorer, _) = run(0.0, 100_000);
    assert!(matches!(reason, StopReason::UnreachableFrontiersRemain { .. }), "{reason:?}");
    assert!(!map.is_occupied(Cell::new(45, 12)), "room 2's far wall is not mapped");
    assert_eq!(explorer.look_walks(), 0);
    assert!(explorer.frontiers_left().iter().any(|f| f.status == FrontierStatus::Unreachable));
    let (reason, map, explorer, walk_began) = run(0.5, 100_000);
    assert!(matches!(reason, StopReason::Explored { .. }), "{reason:?}");
    assert!(map.is_occupied(Cell::new(45, 12)), "room 2 was visited: its far wall is mapped");
    assert!(explorer.look_walks() >= 1);
    // A step budget that ends the run during the walk: the frontiers the walk judged are not
    // reported as the stop's.
    let budget = walk_began.expect("a walk began") + 2;
    let (reason, _, explorer, _) = run(0.5, budget);
    assert_eq!(reason, StopReason::StepBudget { steps: budget }, "{reason:?}");
    assert!(explorer.frontiers_left().is_empty(), "{:?}", explorer.frontiers_left());
}
