//! D* Lite against a plain Dijkstra from scratch: optimal on random grids, still optimal after
//! random edits and start moves, `None` when the goal is walled off, and far fewer expansions for a
//! small repair than for the first search.

use explore::{DStarLite, GridWindow};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slam_core::Cell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::f64::consts::SQRT_2;

/// Dijkstra with f64 costs 1 / sqrt 2 over the same move rule (no corner cutting).
fn dijkstra(window: &GridWindow, free: &[bool], start: Cell, goal: Cell) -> Option<f64> {
    let s = window.index(start)?;
    let t = window.index(goal)?;
    if !free[s] || !free[t] {
        return None;
    }
    let mut dist = vec![f64::INFINITY; window.len()];
    let mut heap = BinaryHeap::new();
    dist[s] = 0.0;
    // Costs as integers of 1e-9 to order the heap exactly enough; distances kept in f64.
    heap.push(Reverse((0u64, s)));
    while let Some(Reverse((_, u))) = heap.pop() {
        if u == t {
            return Some(dist[t]);
        }
        let du = dist[u];
        for (n, diagonal) in window.moves(u, free) {
            let nd = du + if diagonal { SQRT_2 } else { 1.0 };
            if nd < dist[n] - 1e-12 {
                dist[n] = nd;
                heap.push(Reverse(((nd * 1e9) as u64, n)));
            }
        }
    }
    None
}

/// Checks a path is connected, traversable, without corner cutting, from start to goal, and
/// returns its cost.
fn path_cost(window: &GridWindow, free: &[bool], path: &[Cell], start: Cell, goal: Cell) -> f64 {
    assert_eq!(path.first(), Some(&start));
    assert_eq!(path.last(), Some(&goal));
    let mut cost = 0.0;
    for pair in path.windows(2) {
        let a = window.index(pair[0]).unwrap();
        let b = window.index(pair[1]).unwrap();
        let step = window
            .moves(a, free)
            .find(|(n, _)| *n == b)
            .unwrap_or_else(|| panic!("illegal move {:?} -> {:?}", pair[0], pair[1]));
        cost += if step.1 { SQRT_2 } else { 1.0 };
    }
    cost
}

fn random_grid(rng: &mut ChaCha8Rng, w: usize, h: usize, p_blocked: f64) -> Vec<bool> {
    (0..w * h).map(|_| !rng.random_bool(p_blocked)).collect()
}

fn random_free_cell(rng: &mut ChaCha8Rng, window: &GridWindow, free: &[bool]) -> Cell {
    loop {
        let i = rng.random_range(0..window.len());
        if free[i] {
            return window.cell_at(i);
        }
    }
}

fn assert_matches_dijkstra(planner: &DStarLite, window: &GridWindow, free: &[bool], case: &str) {
    let (start, goal) = (planner.start(), planner.goal());
    let reference = dijkstra(window, free, start, goal);
    match (planner.path(), reference) {
        (None, None) => assert_eq!(planner.path_cost(), None, "{case}"),
        (Some(path), Some(best)) => {
            let cost = path_cost(window, free, &path, start, goal);
            assert!((cost - best).abs() < 1e-6, "{case}: path cost {cost} vs Dijkstra {best}");
            let reported = planner.path_cost().unwrap();
            assert!((reported - best).abs() < 1e-6, "{case}: reported {reported}");
        }
        (p, r) => panic!("{case}: D* Lite path {p:?}, Dijkstra {r:?}"),
    }
}

#[test]
fn optimal_on_200_random_grids() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let window = GridWindow::new(Cell::new(-15, 4), 30, 30);
    let mut reachable = 0;
    for case in 0..200 {
        let free = random_grid(&mut rng, 30, 30, 0.25);
        let start = random_free_cell(&mut rng, &window, &free);
        let goal = random_free_cell(&mut rng, &window, &free);
        let planner = DStarLite::new(window, free.clone(), start, goal).unwrap();
        assert_matches_dijkstra(&planner, &window, &free, &format!("grid {case}"));
        reachable += planner.path().is_some() as usize;
    }
    // The comparison must cover both outcomes.
    assert!(reachable > 100 && reachable < 200, "reachable {reachable}");
}

#[test]
fn correct_after_random_edits_and_start_moves() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let window = GridWindow::new(Cell::new(0, 0), 30, 30);
    for case in 0..60 {
        let mut free = random_grid(&mut rng, 30, 30, 0.25);
        let start = random_free_cell(&mut rng, &window, &free);
        let goal = random_free_cell(&mut rng, &window, &free);
        let mut planner = DStarLite::new(window, free.clone(), start, goal).unwrap();
        for round in 0..15 {
            // Move the start along the path (or jump when there is none).
            let next = match planner.path() {
                Some(path) if path.len() > 1 => path[rng.random_range(1..path.len().min(4))],
                _ => random_free_cell(&mut rng, &window, &free),
            };
            planner.update_start(next).unwrap();
            assert_matches_dijkstra(&planner, &window, &free, &format!("{case}/{round} move"));
            // Toggle a few random cells, sometimes on the path; keep the start's own cell.
            let mut changes = Vec::new();
            for _ in 0..rng.random_range(1..8) {
                let i = match planner.path() {
                    Some(path) if rng.random_bool(0.5) => window.index(path[rng.random_range(0..path.len())]).unwrap(),
                    _ => rng.random_range(0..window.len()),
                };
                if window.cell_at(i) == planner.start() {
                    continue;
                }
                free[i] = !free[i];
                changes.push((window.cell_at(i), free[i]));
            }
            planner.update_cells(&changes);
            assert_matches_dijkstra(&planner, &window, &free, &format!("{case}/{round} edit"));
        }
    }
}

#[test]
fn walled_off_goal_has_no_path() {
    let window = GridWindow::new(Cell::new(0, 0), 10, 10);
    let mut free = vec![true; 100];
    // A closed ring of blocked cells around (7, 7).
    for ix in 5..=9 {
        for iy in 5..=9 {
            if ix == 5 || iy == 5 || ix == 9 || iy == 9 {
                free[iy * 10 + ix] = false;
            }
        }
    }
    let mut planner = DStarLite::new(window, free, Cell::new(1, 1), Cell::new(7, 7)).unwrap();
    assert_eq!(planner.path(), None);
    assert_eq!(planner.path_cost(), None);
    // Opening the ring makes it reachable; closing it again removes the path.
    planner.update_cells(&[(Cell::new(5, 7), true)]);
    assert!(planner.path().is_some());
    planner.update_cells(&[(Cell::new(5, 7), false)]);
    assert_eq!(planner.path(), None);
    // A blocked goal is unreachable too.
    planner.update_cells(&[(Cell::new(5, 7), true), (Cell::new(7, 7), false)]);
    assert_eq!(planner.path(), None);
    // Start equal to goal is a one-cell path.
    let planner = DStarLite::new(window, vec![true; 100], Cell::new(3, 3), Cell::new(3, 3)).unwrap();
    assert_eq!(planner.path(), Some(vec![Cell::new(3, 3)]));
}

#[test]
fn small_edit_expands_far_fewer_nodes_than_the_first_search() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (w, h) = (80, 80);
    let window = GridWindow::new(Cell::new(0, 0), w, h);
    let mut free = random_grid(&mut rng, w, h, 0.15);
    let start = Cell::new(2, 2);
    let goal = Cell::new(77, 77);
    for c in [start, goal] {
        free[window.index(c).unwrap()] = true;
    }
    let mut planner = DStarLite::new(window, free.clone(), start, goal).unwrap();
    let initial = planner.expansions_last();
    let path = planner.path().expect("open enough to be reachable");

    // The robot walks 5 cells, then sees a 3-cell obstacle across its path a few cells ahead.
    planner.update_start(path[5]).unwrap();
    let after_move = planner.expansions_last();
    let ahead = path[9];
    let mut changes = Vec::new();
    for d in -1..=1 {
        let c = Cell::new(ahead.ix + d, ahead.iy - d);
        free[window.index(c).unwrap()] = false;
        changes.push((c, false));
    }
    planner.update_cells(&changes);
    let repair = planner.expansions_last();
    assert_matches_dijkstra(&planner, &window, &free, "after the edit");

    // Removing an obstacle cell next to the path (a shortcut may open).
    let mid = path[path.len() / 2];
    let mut opened: Vec<(Cell, bool)> = Vec::new();
    'search: for r in 1..6 {
        for dy in -r..=r {
            for dx in -r..=r {
                let c = Cell::new(mid.ix + dx, mid.iy + dy);
                if window.index(c).is_some_and(|i| !free[i]) {
                    opened.push((c, true));
                    if opened.len() == 2 {
                        break 'search;
                    }
                }
            }
        }
    }
    assert!(!opened.is_empty());
    for (c, _) in &opened {
        free[window.index(*c).unwrap()] = true;
    }
    planner.update_cells(&opened);
    let removal = planner.expansions_last();
    assert_matches_dijkstra(&planner, &window, &free, "after the removal");

    println!(
        "D* Lite expansions on {w}x{h} (15% obstacles): initial {initial}, start move {after_move}, \
         3-cell wall ahead {repair} ({:.1}%), {} cell(s) opened mid-path {removal} ({:.1}%)",
        100.0 * repair as f64 / initial as f64,
        opened.len(),
        100.0 * removal as f64 / initial as f64,
    );
    assert!(initial > 1000, "initial search expanded only {initial}");
    assert!((repair as f64) < 0.3 * initial as f64);
    assert!((removal as f64) < 0.3 * initial as f64);

    // Averaged over random small edits near the robot on many grids.
    let (mut sum_initial, mut sum_repair) = (0u64, 0u64);
    for _ in 0..30 {
        let mut free = random_grid(&mut rng, w, h, 0.15);
        for c in [start, goal] {
            free[window.index(c).unwrap()] = true;
        }
        let mut planner = DStarLite::new(window, free.clone(), start, goal).unwrap();
        let Some(path) = planner.path() else { continue };
        sum_initial += planner.expansions_last();
        planner.update_start(path[3]).unwrap();
        let c = path[6];
        free[window.index(c).unwrap()] = false;
        planner.update_cells(&[(c, false)]);
        sum_repair += planner.expansions_last();
        assert_matches_dijkstra(&planner, &window, &free, "averaged case");
    }
    println!(
        "30 grids, one path cell blocked 3 cells ahead: mean initial {}, mean repair {} ({:.1}%)",
        sum_initial / 30,
        sum_repair / 30,
        100.0 * sum_repair as f64 / sum_initial as f64
    );
    assert!((sum_repair as f64) < 0.3 * sum_initial as f64);
}
