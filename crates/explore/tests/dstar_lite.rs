//! D* Lite against a plain Dijkstra from scratch: optimal on random grids, still optimal after
//! random edits and start moves, `None` when the goal is walled off, and far fewer expansions for a
//! small repair than for the first search; the same on weighted cells.

use explore::{BLOCKED, CellCost, DStarLite, GridWindow};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slam_core::Cell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::f64::consts::SQRT_2;

/// Dijkstra with f64 costs 1 / sqrt 2 over the same move rule (no corner cutting).
fn dijkstra(window: &GridWindow, free: &[bool], start: Cell, goal: Cell) -> Option<f64> {
    dijkstra_weighted(window, &weights_of(free), start, goal)
}

/// Weight 1 for free cells, blocked for the others.
fn weights_of(free: &[bool]) -> Vec<CellCost> {
    free.iter().map(|&f| if f { 1 } else { BLOCKED }).collect()
}

/// The move rule's passability of weighted cells.
fn passable_of(costs: &[CellCost]) -> Vec<bool> {
    costs.iter().map(|&c| c != BLOCKED).collect()
}

/// A move's cost: its length (1 or sqrt 2) times the mean weight of its two cells.
fn move_cost(costs: &[CellCost], a: usize, b: usize, diagonal: bool) -> f64 {
    (if diagonal { SQRT_2 } else { 1.0 }) * 0.5 * f64::from(costs[a] + costs[b])
}

/// Dijkstra from scratch with f64 move costs (`move_cost`) over the same move rule.
fn dijkstra_weighted(window: &GridWindow, costs: &[CellCost], start: Cell, goal: Cell) -> Option<f64> {
    let s = window.index(start)?;
    let t = window.index(goal)?;
    let free = passable_of(costs);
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
        for (n, diagonal) in window.moves(u, &free) {
            let nd = du + move_cost(costs, u, n, diagonal);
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
    weighted_path_cost(window, &weights_of(free), path, start, goal)
}

/// `path_cost` on weighted cells.
fn weighted_path_cost(window: &GridWindow, costs: &[CellCost], path: &[Cell], start: Cell, goal: Cell) -> f64 {
    assert_eq!(path.first(), Some(&start));
    assert_eq!(path.last(), Some(&goal));
    let free = passable_of(costs);
    let mut cost = 0.0;
    for pair in path.windows(2) {
        let a = window.index(pair[0]).unwrap();
        let b = window.index(pair[1]).unwrap();
        let step = window
            .moves(a, &free)
            .find(|(n, _)| *n == b)
            .unwrap_or_else(|| panic!("illegal move {:?} -> {:?}", pair[0], pair[1]));
        cost += move_cost(costs, a, b, step.1);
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
    assert_matches_weighted_dijkstra(planner, window, &weights_of(free), case);
}

/// A cell to edit: on the current path half of the time, else anywhere; never the start's own.
fn cell_to_edit(rng: &mut ChaCha8Rng, planner: &DStarLite, window: &GridWindow) -> Option<usize> {
    let i = match planner.path() {
        Some(path) if rng.random_bool(0.5) => window.index(path[rng.random_range(0..path.len())]).unwrap(),
        _ => rng.random_range(0..window.len()),
    };
    (window.cell_at(i) != planner.start()).then_some(i)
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
                let Some(i) = cell_to_edit(&mut rng, &planner, &window) else { continue };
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

/// Random weights: a quarter blocked, the rest 1 (half of them) or 2..=9.
fn random_weights(rng: &mut ChaCha8Rng, n: usize) -> Vec<CellCost> {
    (0..n)
        .map(|_| match rng.random_range(0..8) {
            0 | 1 => BLOCKED,
            2..=4 => 1,
            _ => rng.random_range(2..10),
        })
        .collect()
}

fn assert_matches_weighted_dijkstra(planner: &DStarLite, window: &GridWindow, costs: &[CellCost], case: &str) {
    let (start, goal) = (planner.start(), planner.goal());
    let reference = dijkstra_weighted(window, costs, start, goal);
    match (planner.path(), reference) {
        (None, None) => assert_eq!(planner.path_cost(), None, "{case}"),
        (Some(path), Some(best)) => {
            let cost = weighted_path_cost(window, costs, &path, start, goal);
            assert!((cost - best).abs() < 1e-6, "{case}: path cost {cost} vs Dijkstra {best}");
            let reported = planner.path_cost().unwrap();
            assert!((reported - best).abs() < 1e-6, "{case}: reported {reported}");
        }
        (p, r) => panic!("{case}: D* Lite path {p:?}, Dijkstra {r:?}"),
    }
}

#[test]
fn optimal_on_weighted_grids_through_weight_edits_and_start_moves() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let window = GridWindow::new(Cell::new(-3, 2), 25, 25);
    let (mut reachable, mut detours) = (0, 0);
    for case in 0..60 {
        let mut costs = random_weights(&mut rng, window.len());
        let pick = |rng: &mut ChaCha8Rng, costs: &[CellCost]| loop {
            let i = rng.random_range(0..window.len());
            if costs[i] != BLOCKED {
                return window.cell_at(i);
            }
        };
        let (start, goal) = (pick(&mut rng, &costs), pick(&mut rng, &costs));
        let mut planner = DStarLite::with_costs(window, costs.clone(), start, goal).unwrap();
        assert_matches_weighted_dijkstra(&planner, &window, &costs, &format!("{case} initial"));
        // The weights must matter: the cheapest path is often longer than the shortest.
        let free = passable_of(&costs);
        if let (Some(path), Some(shortest)) = (planner.path(), dijkstra(&window, &free, start, goal)) {
            reachable += 1;
            detours += usize::from(path_cost(&window, &free, &path, start, goal) > shortest + 1e-6);
        }
        for round in 0..10 {
            let next = match planner.path() {
                Some(path) if path.len() > 1 => path[rng.random_range(1..path.len().min(4))],
                _ => pick(&mut rng, &costs),
            };
            planner.update_start(next).unwrap();
            assert_matches_weighted_dijkstra(&planner, &window, &costs, &format!("{case}/{round} move"));
            // Reweigh a few cells, on the path half of the time (raise, lower, block, open).
            let mut changes = Vec::new();
            for _ in 0..rng.random_range(1..8) {
                let Some(i) = cell_to_edit(&mut rng, &planner, &window) else { continue };
                costs[i] = if rng.random_bool(0.2) { BLOCKED } else { rng.random_range(1..10) };
                changes.push((window.cell_at(i), costs[i]));
            }
            planner.update_costs(&changes);
            assert_matches_weighted_dijkstra(&planner, &window, &costs, &format!("{case}/{round} edit"));
        }
    }
    assert!(reachable > 20, "reachable {reachable}");
    assert!(detours > 5, "the weights changed only {detours} of {reachable} paths");
}

#[test]
fn a_costly_band_is_walked_around_when_a_detour_is_cheaper() {
    // 9 x 5 cells, all weight 1 except a band of weight 9 across the direct line in row 2.
    let window = GridWindow::new(Cell::new(0, 0), 9, 5);
    let mut costs = vec![1; 45];
    for iy in 1..4 {
        costs[iy * 9 + 4] = 9;
    }
    let planner = DStarLite::with_costs(window, costs.clone(), Cell::new(0, 2), Cell::new(8, 2)).unwrap();
    let path = planner.path().unwrap();
    // Straight along row 2 costs 6 moves of 1 plus the two moves into and out of (4, 2) at the
    // mean weight (1 + 9) / 2 = 5 each: 16. Around by row 0 or 4: four diagonals and four straight
    // moves, all of weight 1: 4 + 4 sqrt 2 = 9.66, so the path leaves the band's cells.
    assert!(path.iter().all(|c| !(c.ix == 4 && (1..4).contains(&c.iy))), "{path:?}");
    assert_matches_weighted_dijkstra(&planner, &window, &costs, "band");
}
