//! Frontier detection (tentative cells, the unexplored space behind a frontier), inflation, the way
//! out of an inflated obstacle, region growing (plain and with costly unknown cells) and the robot's
//! connected free space on small hand-made grids.

use explore::region_growing::goal_cells;
use explore::{
    Adjacency, Frontier, GridWindow, InflatedGrid, NavCell, NavGrid, NoFrontierReached, closest_frontier,
    closest_frontier_costed, connected_space, detect_frontiers, inflation_radius_cells, nearest_traversable,
    nearest_traversable_through_footprint, unexplored_regions,
};
use slam_core::Cell;
use std::collections::BTreeSet;

const RES: f64 = 0.05;
/// Region growing's cost of a straight move.
const STRAIGHT: u32 = 10;

fn frontier_cells(nav: &NavGrid, adjacency: Adjacency, min: usize) -> Vec<BTreeSet<(i32, i32)>> {
    detect_frontiers(nav, adjacency, min, |_| false)
        .iter()
        .map(|f| f.cells.iter().map(|c| (c.ix, c.iy)).collect())
        .collect()
}

#[test]
fn frontier_cells_one_by_one() {
    // Row 0 is the top (iy = 4); the lower-left character is cell (0, 0).
    let nav = NavGrid::from_rows(
        Cell::new(0, 0),
        RES,
        &[
            "#####?", // iy 4
            "#...??", // iy 3
            "#....?", // iy 2
            "#....?", // iy 1
            "######", // iy 0
        ],
    );
    let four = frontier_cells(&nav, Adjacency::Four, 1);
    assert_eq!(four, vec![BTreeSet::from([(3, 3), (4, 2), (4, 1)])]);
    // 8-adjacency adds (3, 2), whose diagonal neighbour (4, 3) is unknown.
    let eight = frontier_cells(&nav, Adjacency::Eight, 1);
    assert_eq!(eight, vec![BTreeSet::from([(3, 3), (4, 2), (4, 1), (3, 2)])]);
    // Size filter.
    assert_eq!(frontier_cells(&nav, Adjacency::Four, 3).len(), 1);
    assert!(frontier_cells(&nav, Adjacency::Four, 4).is_empty());
    // Size and centroid.
    let f = &detect_frontiers(&nav, Adjacency::Four, 1, |_| false)[0];
    assert_eq!(f.size(), 3);
    let (cx, cy) = f.centroid_m;
    assert!((cx - (3.5 + 4.5 + 4.5) / 3.0 * RES).abs() < 1e-12);
    assert!((cy - (3.5 + 2.5 + 1.5) / 3.0 * RES).abs() < 1e-12);
    // Excluded cells split the frontier.
    let split = detect_frontiers(&nav, Adjacency::Four, 1, |c| c == Cell::new(4, 2));
    assert_eq!(split.len(), 2);
}

#[test]
fn frontiers_group_by_eight_connectivity() {
    let nav = NavGrid::from_rows(
        Cell::new(-3, -2),
        RES,
        &[
            "#########",
            "#?.....?#", // unknown cells in three corners
            "#.......#",
            "#.......#",
            "#.......#",
            "#.......#",
            "#?......#",
            "#########",
        ],
    );
    let f = frontier_cells(&nav, Adjacency::Four, 1);
    assert_eq!(f.len(), 3, "{f:?}");
    // Each corner unknown cell makes two frontier cells, diagonal to each other: one group.
    assert!(f.iter().all(|g| g.len() == 2));
    // Unknown outside the grid counts: the whole rim of an all-free grid is one frontier.
    let open = NavGrid::from_rows(Cell::new(0, 0), RES, &["...", "...", "..."]);
    assert_eq!(frontier_cells(&open, Adjacency::Four, 1)[0].len(), 8);
}

#[test]
fn inflation_radius_is_exact_on_a_single_obstacle() {
    let r = inflation_radius_cells(0.08, 0.05, RES);
    assert!((r - 2.6).abs() < 1e-12);
    let window = GridWindow::new(Cell::new(-6, -6), 13, 13);
    let wall = Cell::new(0, 0);
    let nav = NavGrid::from_fn(window, RES, |c| if c == wall { NavCell::Occupied } else { NavCell::Free });
    let inflated = InflatedGrid::new(&nav, r);
    let mut blocked = 0;
    for i in 0..window.len() {
        let c = window.cell_at(i);
        let d2 = (c.ix * c.ix + c.iy * c.iy) as f64;
        assert_eq!(inflated.is_traversable(c), d2 > r * r, "cell {c:?}");
        assert_eq!(inflated.is_inflated(c), d2 <= r * r, "cell {c:?}");
        blocked += !inflated.is_traversable(c) as usize;
    }
    // d^2 in {0, 1, 2, 4, 5}: 1 + 4 + 4 + 4 + 8 cells.
    assert_eq!(blocked, 21);
    // Integer radius: the boundary is included.
    let inflated = InflatedGrid::new(&nav, 2.0);
    assert!(!inflated.is_traversable(Cell::new(2, 0)));
    assert!(inflated.is_traversable(Cell::new(2, 1)));
    assert!(inflated.is_traversable(Cell::new(3, 0)));
    // Unknown cells are never traversable, and not inflated.
    let unknown = NavGrid::from_rows(Cell::new(0, 0), RES, &["?.."]);
    let inflated = InflatedGrid::new(&unknown, 0.0);
    assert!(!inflated.is_traversable(Cell::new(0, 0)));
    assert!(!inflated.is_inflated(Cell::new(0, 0)));
    assert!(inflated.is_traversable(Cell::new(1, 0)));
}

#[test]
fn nearest_free_cell_from_inside_an_inflated_obstacle() {
    // A wall along iy = 0 with free space above it; the robot stands right next to the wall.
    let window = GridWindow::new(Cell::new(0, 0), 12, 10);
    let nav = NavGrid::from_fn(window, RES, |c| if c.iy == 0 { NavCell::Occupied } else { NavCell::Free });
    let inflated = InflatedGrid::new(&nav, 2.6);
    let start = Cell::new(5, 1);
    assert!(!inflated.is_traversable(start));
    let path = nearest_traversable(&nav, &inflated, start).unwrap();
    assert_eq!(path.first(), Some(&start));
    // Cells with iy <= 2 are within 2.6 of the wall; iy = 3 is the first free row, straight up.
    assert_eq!(path, vec![start, Cell::new(5, 2), Cell::new(5, 3)]);
    // Already traversable: the path is the start alone.
    assert_eq!(nearest_traversable(&nav, &inflated, Cell::new(5, 6)), Some(vec![Cell::new(5, 6)]));
    // Never through unknown or walls: a pocket closed by a wall and unknown cells has no way out.
    let pocket = NavGrid::from_rows(Cell::new(0, 0), RES, &["??????", "?..#..", "??????"]);
    let inflated = InflatedGrid::new(&pocket, 2.0);
    assert_eq!(nearest_traversable(&pocket, &inflated, Cell::new(1, 1)), None);
    // Even from a cell mapped occupied (pose error), the way out is found.
    let inflated = InflatedGrid::new(&nav, 2.6);
    let out = nearest_traversable(&nav, &inflated, Cell::new(5, 0)).unwrap();
    assert_eq!(out.last(), Some(&Cell::new(5, 3)));
}

#[test]
fn a_wall_mapped_under_the_robot_is_crossed_only_within_its_footprint() {
    // A wall drawn through open space along ix = `wall` (one or two cells thick), and a pocket on
    // its west side closed by walls (ix = 0, iy = 0, iy = 8) and inside the inflation everywhere.
    // The robot's estimate sits in the pocket against the drawn wall, at (4, 4); the open space
    // east of the wall is traversable from ix = 8 (3 cells from ix = 5) or ix = 9.
    let grid = |thick: i32| {
        let window = GridWindow::new(Cell::new(0, 0), 14, 9);
        NavGrid::from_fn(window, RES, move |c| {
            let drawn = c.ix >= 5 && c.ix < 5 + thick;
            let pocket_wall = c.ix < 5 && (c.ix == 0 || c.iy == 0 || c.iy == 8);
            if drawn || pocket_wall { NavCell::Occupied } else { NavCell::Free }
        })
    };
    let start = Cell::new(4, 4);
    let nav = grid(1);
    let inflated = InflatedGrid::new(&nav, 2.0);
    assert!(!inflated.is_traversable(start));
    assert!(inflated.is_traversable(Cell::new(8, 4)));
    assert!(!inflated.is_traversable(Cell::new(7, 4)));
    // Over the cells that lean free there is no way out of the pocket.
    assert_eq!(nearest_traversable(&nav, &inflated, start), None);
    assert_eq!(nearest_traversable_through_footprint(&nav, &inflated, start, 0.9, &[]), None);
    // A footprint of 1.6 cells (the crawler's 8 cm on 5 cm cells) covers (5, 3), (5, 4) and
    // (5, 5): straight east across the wall, 4 moves of 10, is the one cheapest way out.
    let path = nearest_traversable_through_footprint(&nav, &inflated, start, 1.6, &[]).unwrap();
    let east: Vec<Cell> = (4..=8).map(|ix| Cell::new(ix, 4)).collect();
    assert_eq!(path, east);
    // The boundary is included: (5, 4) lies exactly 1 cell away.
    assert_eq!(nearest_traversable_through_footprint(&nav, &inflated, start, 1.0, &[]), Some(east));
    // A blocked cell (an echo heard now) stays in the way: around it through the diagonal cell
    // (5, 5), 1.41 cells away, which a footprint of 1.0 does not cover. No corner is cut, so the
    // step onto (5, 5) comes from (4, 5): 10 + 10 + 3 x 10.
    let echo = [Cell::new(5, 4)];
    let around = nearest_traversable_through_footprint(&nav, &inflated, start, 1.6, &echo).unwrap();
    assert_eq!(around.len(), 6, "{around:?}");
    assert!(around.contains(&Cell::new(5, 5)) || around.contains(&Cell::new(5, 3)), "{around:?}");
    assert!(!around.contains(&Cell::new(5, 4)));
    assert_eq!(nearest_traversable_through_footprint(&nav, &inflated, start, 1.0, &echo), None);
    // A wall two cells thick reaches beyond the footprint: still trapped.
    let thick = grid(2);
    let inflated = InflatedGrid::new(&thick, 2.0);
    assert_eq!(nearest_traversable_through_footprint(&thick, &inflated, start, 1.6, &[]), None);
    // With a free way out, the footprint changes nothing.
    let nav = NavGrid::from_fn(GridWindow::new(Cell::new(0, 0), 12, 10), RES, |c| {
        if c.iy == 0 { NavCell::Occupied } else { NavCell::Free }
    });
    let inflated = InflatedGrid::new(&nav, 2.6);
    let from = Cell::new(5, 1);
    assert_eq!(
        nearest_traversable_through_footprint(&nav, &inflated, from, 1.6, &[]),
        nearest_traversable(&nav, &inflated, from)
    );
}

/// Free space with a long wall: an unknown patch just behind the wall (close in a straight line,
/// far by path) and an unknown strip at the bottom (farther in a straight line, close by path).
fn wall_between() -> NavGrid {
    let window = GridWindow::new(Cell::new(0, 0), 30, 16);
    NavGrid::from_fn(window, RES, |c| {
        if c.ix == 5 && c.iy <= 13 {
            NavCell::Occupied
        } else if ((7..=9).contains(&c.ix) && (7..=8).contains(&c.iy)) || (c.iy == 0 && c.ix <= 3) {
            NavCell::Unknown // patch A behind the wall, strip B below the robot
        } else if c.ix == 0 || c.ix == 29 || c.iy == 15 || (c.iy == 0 && c.ix > 3) {
            NavCell::Occupied // closed box around everything else
        } else {
            NavCell::Free
        }
    })
}

#[test]
fn region_growing_picks_the_closest_frontier_by_path_not_by_line() {
    let nav = wall_between();
    let inflated = InflatedGrid::new(&nav, 0.0);
    let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
    assert_eq!(frontiers.len(), 2);
    let robot = Cell::new(3, 8);
    let (rx, ry) = nav.center_m(robot);
    let line = |k: usize| {
        let (x, y) = frontiers[k].centroid_m;
        (x - rx).hypot(y - ry)
    };
    let a = frontiers.iter().position(|f| f.cells.iter().any(|c| c.ix >= 6)).unwrap();
    let b = 1 - a;
    assert!(line(a) < line(b), "A must be closer in a straight line");
    let reach = closest_frontier(&nav, &inflated, &frontiers, robot, 0.0).unwrap();
    assert_eq!(reach.frontier, b);
    // B's frontier cells lie on row 1 (above the unknown strip); straight down from (3, 8).
    assert_eq!(reach.goal, Cell::new(3, 1));
    assert_eq!(reach.path_cost, 70);
    assert!((reach.path_length_m(RES) - 0.35).abs() < 1e-12);
    // Without B, A is found around the wall's end.
    let only_a = [frontiers[a].clone()];
    let reach = closest_frontier(&nav, &inflated, &only_a, robot, 0.0).unwrap();
    assert!(reach.path_cost > 100, "cost {}", reach.path_cost);
}

/// With cell weights the closest frontier is the one the planned path reaches cheapest: B, 70 by
/// path length, costs more than A once the cells on the way to B weigh 5 (the path cost is then in
/// the same units as the planner's).
#[test]
fn region_growing_with_weights_measures_cost_as_the_planner_does() {
    let nav = wall_between();
    let inflated = InflatedGrid::new(&nav, 0.0);
    let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
    let robot = Cell::new(3, 8);
    let a = frontiers.iter().position(|f| f.cells.iter().any(|c| c.ix >= 6)).unwrap();
    let b = 1 - a;
    let window = *nav.window();
    let ones = vec![1; window.len()];
    let plain = closest_frontier_costed(&nav, &inflated, &frontiers, robot, 0.0, 1, Some(&ones)).unwrap();
    assert_eq!((plain.frontier, plain.path_cost), (b, 70), "weight 1 is plain path length");
    // The cells below the robot, west of the wall (every way to B), weigh 5.
    let mut heavy = ones.clone();
    for iy in 1..8 {
        for ix in 1..5 {
            heavy[window.index(Cell::new(ix, iy)).unwrap()] = 5;
        }
    }
    let weighted = closest_frontier_costed(&nav, &inflated, &frontiers, robot, 0.0, 1, Some(&heavy)).unwrap();
    let to_a = closest_frontier(&nav, &inflated, &[frontiers[a].clone()], robot, 0.0).unwrap();
    assert_eq!(weighted.frontier, a, "B now costs more than A's {} by path length", to_a.path_cost);
    assert_eq!(weighted.path_cost, to_a.path_cost, "A's way avoids the heavy cells");
}

#[test]
fn region_growing_reports_why_nothing_was_reached() {
    let nav = wall_between();
    let inflated = InflatedGrid::new(&nav, 0.0);
    assert_eq!(closest_frontier(&nav, &inflated, &[], Cell::new(3, 8), 0.0), Err(NoFrontierReached::NoFrontiers));
    assert_eq!(closest_frontier(&nav, &inflated, &[], Cell::new(5, 5), 0.0), Err(NoFrontierReached::NoFrontiers));
    let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
    assert_eq!(
        closest_frontier(&nav, &inflated, &frontiers, Cell::new(5, 5), 0.0),
        Err(NoFrontierReached::StartNotTraversable)
    );
    // Frontiers in a closed room next door: they exist but cannot be reached.
    let rooms = NavGrid::from_rows(
        Cell::new(0, 0),
        RES,
        &["###########", "#...#....?#", "#...#....?#", "#...#....?#", "###########"],
    );
    let inflated = InflatedGrid::new(&rooms, 0.0);
    let frontiers = detect_frontiers(&rooms, Adjacency::Four, 1, |_| false);
    assert_eq!(frontiers.len(), 1);
    assert_eq!(
        closest_frontier(&rooms, &inflated, &frontiers, Cell::new(2, 2), 0.0),
        Err(NoFrontierReached::Unreachable { count: 1 })
    );
}

#[test]
fn goal_cells_reach_around_frontier_cells() {
    let nav = wall_between();
    let inflated = InflatedGrid::new(&nav, 0.0);
    let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
    let exact = goal_cells(&nav, &inflated, &frontiers, 0.0);
    let near = goal_cells(&nav, &inflated, &frontiers, 2.0);
    let count = |g: &[u32]| g.iter().filter(|k| **k != u32::MAX).count();
    assert!(count(&near) > count(&exact));
    // Goal cells are traversable and within reach of their frontier.
    for (i, k) in near.iter().enumerate() {
        if *k == u32::MAX {
            continue;
        }
        let c = inflated.window().cell_at(i);
        assert!(inflated.is_traversable(c));
        assert!(frontiers[*k as usize].cells.iter().any(|f| {
            let (dx, dy) = (f.ix - c.ix, f.iy - c.iy);
            dx * dx + dy * dy <= 4
        }));
        let of_a = frontiers[*k as usize].cells.iter().any(|f| f.ix >= 6);
        assert!(!(of_a && c.ix < 5), "goal cell {c:?} across the wall from patch A");
    }
    // Reaching within 2 cells, the robot stops 2 cells short of row 1.
    let reach = closest_frontier(&nav, &inflated, &frontiers, Cell::new(3, 8), 2.0).unwrap();
    assert_eq!(reach.goal, Cell::new(3, 3));
    assert_eq!(reach.path_cost, 50);
}

#[test]
fn tentative_cells_are_free_for_planning_and_unexplored_for_frontiers() {
    // `,` cells lean free (one sonar reading) without reaching the map's free threshold.
    let nav = NavGrid::from_rows(Cell::new(0, 0), RES, &["######", "#..,,#", "#..,,#", "######"]);
    // Frontier cells are the confirmed-free cells next to tentative ones; no frontier is made of
    // tentative cells.
    assert_eq!(frontier_cells(&nav, Adjacency::Four, 1), vec![BTreeSet::from([(2, 1), (2, 2)])]);
    // The planner may cross tentative cells.
    let inflated = InflatedGrid::new(&nav, 0.0);
    assert!(inflated.is_traversable(Cell::new(3, 1)));
    assert!(inflated.is_traversable(Cell::new(4, 2)));
    assert!(!inflated.is_traversable(Cell::new(5, 2)));
    // A single stray cone (tentative cells in the unknown) makes no frontier at all.
    let stray = NavGrid::from_rows(Cell::new(0, 0), RES, &["?????", "?,,,?", "?????"]);
    assert!(frontier_cells(&stray, Adjacency::Four, 1).is_empty());
}

#[test]
fn frontiers_know_how_much_unexplored_space_lies_behind_them() {
    // A mapped room with a 1-cell hole in the middle and an open side to the east.
    let nav =
        NavGrid::from_rows(Cell::new(0, 0), RES, &["#########", "#.......?", "#...?...?", "#.......?", "#########"]);
    let (region, sizes) = unexplored_regions(&nav);
    let hole = region[nav.window().index(Cell::new(4, 2)).unwrap()] as usize;
    let east = region[nav.window().index(Cell::new(8, 2)).unwrap()] as usize;
    assert_eq!(sizes[hole], 1);
    // The east column touches the grid's edge: the unknown beyond it has no end.
    assert!(sizes[east] >= nav.window().len());
    assert_eq!(region[nav.window().index(Cell::new(1, 1)).unwrap()], u32::MAX);
    let frontiers = detect_frontiers(&nav, Adjacency::Four, 1, |_| false);
    assert_eq!(frontiers.len(), 2);
    let gains: BTreeSet<usize> = frontiers.iter().map(|f| f.unexplored_cells).collect();
    assert!(gains.contains(&1), "{gains:?}");
    assert!(gains.iter().any(|&g| g >= nav.window().len()), "{gains:?}");
    // A closed pocket of 2 x 3 unknown cells: every frontier around it counts 6.
    let pocket =
        NavGrid::from_rows(Cell::new(0, 0), RES, &["######", "#....#", "#.??.#", "#.??.#", "#.??.#", "######"]);
    let f = detect_frontiers(&pocket, Adjacency::Four, 1, |_| false);
    assert!(!f.is_empty());
    assert!(f.iter().all(|f| f.unexplored_cells == 6), "{f:?}");
}

#[test]
fn unknown_cells_can_cost_more_than_free_ones() {
    // A free room with an unknown block between the robot (west) and a frontier cell (east).
    let nav = NavGrid::from_rows(
        Cell::new(0, 0),
        RES,
        &[
            "###########", // iy 6
            "#.........#", // iy 5: the way round
            "#..?????..#", // iy 4
            "#..?????..#", // iy 3
            "#..?????..#", // iy 2
            "#..?????..#", // iy 1
            "###########", // iy 0
        ],
    );
    let target = Cell::new(9, 2);
    let frontier = Frontier { cells: vec![target], centroid_m: nav.center_m(target), unexplored_cells: 100 };
    let robot = Cell::new(1, 2);
    let through = InflatedGrid::with_unknown(&nav, 0.0, true);
    let plain = closest_frontier_costed(&nav, &through, std::slice::from_ref(&frontier), robot, 0.0, 1, None).unwrap();
    assert_eq!(plain.path_cost, 80, "straight through the unknown");
    assert_eq!(closest_frontier(&nav, &through, std::slice::from_ref(&frontier), robot, 0.0), Ok(plain));
    // Costly unknown cells: the region grows round over the free cells (diagonals may brush an
    // unknown corner, so at most as long as with the unknown blocked) and enters no unknown cell.
    let round = closest_frontier(&nav, &InflatedGrid::new(&nav, 0.0), std::slice::from_ref(&frontier), robot, 0.0)
        .unwrap()
        .path_cost;
    assert!(round > 80);
    let weighted =
        closest_frontier_costed(&nav, &through, std::slice::from_ref(&frontier), robot, 0.0, 100, None).unwrap();
    assert!(weighted.path_cost > plain.path_cost && weighted.path_cost <= round, "{}", weighted.path_cost);
    assert!(weighted.path_cost < 100 * STRAIGHT);
    // A factor in between gives a path in between: partly round, partly through the unknown.
    let two = closest_frontier_costed(&nav, &through, std::slice::from_ref(&frontier), robot, 0.0, 2, None).unwrap();
    assert!(plain.path_cost < two.path_cost && two.path_cost <= weighted.path_cost, "{}", two.path_cost);
}

#[test]
fn free_patches_behind_walls_are_not_connected_to_the_robot() {
    // The robot's room, a wall, and a patch of stray-cone free cells beyond it in the unknown.
    let nav = NavGrid::from_rows(
        Cell::new(0, 0),
        RES,
        &["?????????????", "#####????????", "#...#?..?????", "#...#?..?????", "#####????????"],
    );
    let inflated = InflatedGrid::with_unknown(&nav, 1.0, true);
    let connected = connected_space(&nav, &inflated, Cell::new(2, 2));
    let at = |c: Cell| connected[nav.window().index(c).unwrap()];
    assert!(at(Cell::new(1, 1)) && at(Cell::new(3, 2)));
    assert!(!at(Cell::new(6, 2)), "the patch behind the wall is isolated");
    // A gap in the wall narrower than the inflated robot still connects over free cells.
    let gap = NavGrid::from_fn(*nav.window(), RES, |c| {
        if c == Cell::new(4, 2) || c == Cell::new(5, 2) { NavCell::Free } else { nav.get(c) }
    });
    let gap_inflated = InflatedGrid::with_unknown(&gap, 1.0, true);
    assert!(!gap_inflated.is_traversable(Cell::new(4, 2)));
    let connected = connected_space(&gap, &gap_inflated, Cell::new(2, 2));
    assert!(connected[gap.window().index(Cell::new(6, 2)).unwrap()]);
    // The same gap seen free by one reading only (a stray cone through the wall) connects nothing.
    let stray = NavGrid::from_fn(*nav.window(), RES, |c| {
        if c == Cell::new(4, 2) || c == Cell::new(5, 2) { NavCell::Tentative } else { nav.get(c) }
    });
    let stray_inflated = InflatedGrid::with_unknown(&stray, 1.0, true);
    let connected = connected_space(&stray, &stray_inflated, Cell::new(2, 2));
    assert!(!connected[stray.window().index(Cell::new(6, 2)).unwrap()]);
}
