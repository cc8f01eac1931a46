//! D* Lite (Koenig and Likhachev 2002, the optimized version of Figure 4, with the key modifier
//! `km`) on the 8-connected grid.
//!
//! The search runs backwards from the goal, so the goal stays fixed while the start moves with the
//! robot ([`DStarLite::update_start`]) and changed cells are repaired incrementally
//! ([`DStarLite::update_cells`]): only vertices whose shortest distance to the goal changed are
//! expanded again, instead of searching from scratch.
//!
//! Graph: one vertex per cell of a dense [`GridWindow`], each with a cost weight ([`CellCost`]:
//! [`BLOCKED`], or 1 and up; [`DStarLite::new`] takes plain traversability, weight 1 everywhere).
//! An edge between 8-neighbours costs its length, 1 (straight) or sqrt 2 (diagonal), times the
//! mean weight of its two cells, when both are traversable, and a diagonal edge also needs both
//! orthogonal cells it brushes to be traversable (no corner cutting); otherwise the edge costs
//! infinity. Edges cost the same both ways, as the backward search needs. Weights above 1 let the
//! explorer keep paths away from walls where there is room ([`crate::clearance`]). The heuristic is
//! the octile distance, which is consistent for these costs since no weight is below 1.
//!
//! Costs are exact integers: a straight move costs [`UNIT`] = 10^9 and a diagonal
//! [`DIAGONAL`] = round(sqrt 2 * 10^9). With floating-point costs, `km` and the heuristic pick up
//! rounding errors that break the ties D* Lite's termination test relies on (a queued vertex whose
//! key equals the start's key up to 1e-14 ends the search early and leaves a stale path); with
//! integers every comparison is exact. The rounding of sqrt 2 (below 5e-10 per diagonal and unit
//! of weight) is far below the smallest cost difference between distinct paths on grids of
//! practical size, with weights up to the explorer's ([`crate::clearance::MAX_EXTRA_WEIGHT`] + 1).
//!
//! Deviations from the paper, both for simplicity and neither affecting the result:
//! - When cells change, the right-hand side of every vertex whose outgoing edges changed (the
//!   changed cell and its 8 neighbours) is recomputed from its successors, instead of the paper's
//!   case split on the old and new edge cost.
//! - `km` is advanced on every start move (`km += h(s_last, s_start)`, `s_last = s_start`), not
//!   only when edge costs change; this keeps every queued key a lower bound of the current key.
//! - The priority queue is a binary heap with lazy deletion: an entry is live while it matches the
//!   key recorded for its vertex.

use crate::grid_window::{GridWindow, MOVES};
use slam_core::Cell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Cost of a straight move (one cell) in the planner's integer units.
pub const UNIT: u64 = 1_000_000_000;
/// Cost of a diagonal move: sqrt 2 cells, rounded to the integer unit.
pub const DIAGONAL: u64 = 1_414_213_562;
/// An infinite cost (blocked edge, unreached vertex).
const INF: u64 = u64::MAX;

/// The weight of a cell in the planner: [`BLOCKED`] (not traversable), or the factor (1 and up) on
/// the length of the moves into and out of it.
pub type CellCost = u16;
/// The weight of a cell the robot may not enter.
pub const BLOCKED: CellCost = 0;

/// A D* Lite priority: `[min(g, rhs) + h(s_start, s) + km; min(g, rhs)]`, compared
/// lexicographically.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Key(u64, u64);

/// An incremental shortest-path planner from a moving start to a fixed goal.
#[derive(Debug, Clone)]
pub struct DStarLite {
    window: GridWindow,
    costs: Vec<CellCost>,
    g: Vec<u64>,
    rhs: Vec<u64>,
    queued: Vec<Option<Key>>,
    heap: BinaryHeap<Reverse<(Key, usize)>>,
    start: usize,
    last: usize,
    goal: usize,
    km: u64,
    expansions_total: u64,
    expansions_last: u64,
}

/// Why a planner could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerError {
    /// The cell mask's (traversability or weights) length differs from the window's cell count.
    MaskSize {
        /// Cells in the window.
        expected: usize,
        /// Length of the mask given.
        actual: usize,
    },
    /// The start or goal cell lies outside the window.
    OutsideWindow(Cell),
}

impl std::fmt::Display for PlannerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlannerError::MaskSize { expected, actual } => {
                write!(f, "the cell mask has {actual} cells, the window {expected}")
            }
            PlannerError::OutsideWindow(c) => {
                write!(f, "cell ({}, {}) lies outside the planning window", c.ix, c.iy)
            }
        }
    }
}

impl std::error::Error for PlannerError {}

impl DStarLite {
    /// A planner over `window` with row-major `traversable` cells (weight 1 each), planning from
    /// `start` to `goal`; runs the initial search.
    pub fn new(window: GridWindow, traversable: Vec<bool>, start: Cell, goal: Cell) -> Result<Self, PlannerError> {
        let costs = traversable.iter().map(|&t| if t { 1 } else { BLOCKED }).collect();
        Self::with_costs(window, costs, start, goal)
    }

    /// A planner over `window` with row-major cell weights ([`CellCost`]), planning from `start` to
    /// `goal`; runs the initial search. Costs add up in `u64` units of 10^9 per cell and saturate:
    /// a path dearer than about 1.8e10 cells of weight 1 (weights of thousands over millions of
    /// cells) counts as unreachable.
    pub fn with_costs(window: GridWindow, costs: Vec<CellCost>, start: Cell, goal: Cell) -> Result<Self, PlannerError> {
        if costs.len() != window.len() {
            return Err(PlannerError::MaskSize { expected: window.len(), actual: costs.len() });
        }
        let s = window.index(start).ok_or(PlannerError::OutsideWindow(start))?;
        let t = window.index(goal).ok_or(PlannerError::OutsideWindow(goal))?;
        let n = window.len();
        let mut planner = Self {
            window,
            costs,
            g: vec![INF; n],
            rhs: vec![INF; n],
            queued: vec![None; n],
            heap: BinaryHeap::new(),
            start: s,
            last: s,
            goal: t,
            km: 0,
            expansions_total: 0,
            expansions_last: 0,
        };
        planner.rhs[t] = 0;
        let key = Key(planner.h(s, t), 0);
        planner.queued[t] = Some(key);
        planner.heap.push(Reverse((key, t)));
        planner.compute_shortest_path();
        Ok(planner)
    }

    /// The planning window.
    pub fn window(&self) -> &GridWindow {
        &self.window
    }

    /// The cell weights the planner currently assumes (row-major).
    pub fn costs(&self) -> &[CellCost] {
        &self.costs
    }

    /// The current start cell.
    pub fn start(&self) -> Cell {
        self.window.cell_at(self.start)
    }

    /// The goal cell.
    pub fn goal(&self) -> Cell {
        self.window.cell_at(self.goal)
    }

    /// Moves the start (the robot moved) and repairs the plan. A start outside the window is
    /// refused with an error and leaves the planner unchanged.
    pub fn update_start(&mut self, start: Cell) -> Result<(), PlannerError> {
        let s = self.window.index(start).ok_or(PlannerError::OutsideWindow(start))?;
        if s != self.start {
            self.km += self.h(self.last, s);
            self.last = s;
            self.start = s;
        }
        self.compute_shortest_path();
        Ok(())
    }

    /// Applies changed cells, `(cell, traversable)` (weight 1 when traversable), and repairs the
    /// plan incrementally. Cells outside the window and entries that change nothing are ignored.
    pub fn update_cells(&mut self, changes: &[(Cell, bool)]) {
        let costs: Vec<(Cell, CellCost)> = changes.iter().map(|&(c, t)| (c, if t { 1 } else { BLOCKED })).collect();
        self.update_costs(&costs);
    }

    /// Applies changed cell weights, `(cell, weight)`, and repairs the plan incrementally. Cells
    /// outside the window and entries that change nothing are ignored.
    pub fn update_costs(&mut self, changes: &[(Cell, CellCost)]) {
        let mut affected = Vec::new();
        for &(cell, cost) in changes {
            let Some(i) = self.window.index(cell) else {
                continue;
            };
            if self.costs[i] == cost {
                continue;
            }
            self.costs[i] = cost;
            affected.push(i);
            affected.extend(MOVES.iter().filter_map(|&(dx, dy)| self.window.step(i, dx, dy)));
        }
        affected.sort_unstable();
        affected.dedup();
        for u in affected {
            if u != self.goal {
                self.rhs[u] = self.best_successor(u).1;
            }
            self.update_vertex(u);
        }
        self.compute_shortest_path();
    }

    /// The cost of the shortest path from start to goal in cells (1 per straight move, sqrt 2 per
    /// diagonal, each times the mean weight of its two cells), or `None` when the goal cannot be
    /// reached.
    pub fn path_cost(&self) -> Option<f64> {
        if self.costs[self.start] == BLOCKED || self.costs[self.goal] == BLOCKED {
            return None;
        }
        let c = self.rhs[self.start];
        (c != INF).then(|| c as f64 / UNIT as f64)
    }

    /// The shortest path from the start (first) to the goal (last), or `None` when there is none
    /// (goal or start blocked, or walled off).
    pub fn path(&self) -> Option<Vec<Cell>> {
        self.path_cost()?;
        let mut path = vec![self.window.cell_at(self.start)];
        let mut u = self.start;
        while u != self.goal {
            let (next, cost) = self.best_successor(u);
            if cost == INF || path.len() > self.window.len() {
                return None;
            }
            u = next;
            path.push(self.window.cell_at(u));
        }
        Some(path)
    }

    /// Vertex expansions (vertices made consistent or underconsistent) since construction.
    pub fn expansions_total(&self) -> u64 {
        self.expansions_total
    }

    /// Vertex expansions of the most recent search or repair.
    pub fn expansions_last(&self) -> u64 {
        self.expansions_last
    }

    /// Octile distance in integer units.
    fn h(&self, a: usize, b: usize) -> u64 {
        let (ca, cb) = (self.window.cell_at(a), self.window.cell_at(b));
        let dx = ca.ix.abs_diff(cb.ix) as u64;
        let dy = ca.iy.abs_diff(cb.iy) as u64;
        let (lo, hi) = (dx.min(dy), dx.max(dy));
        (hi - lo) * UNIT + lo * DIAGONAL
    }

    /// The edge from `u` by `(dx, dy)`: the neighbour and the edge cost (infinite when blocked).
    #[inline]
    fn edge(&self, u: usize, dx: i32, dy: i32) -> Option<(usize, u64)> {
        let v = self.window.step(u, dx, dy)?;
        let c = &self.costs;
        let mut open = c[u] != BLOCKED && c[v] != BLOCKED;
        let diagonal = dx != 0 && dy != 0;
        if diagonal && open {
            // Both corner cells exist because u and v do.
            let a = self.window.step(u, dx, 0).expect("corner inside");
            let b = self.window.step(u, 0, dy).expect("corner inside");
            open = c[a] != BLOCKED && c[b] != BLOCKED;
        }
        // Length times the mean weight: UNIT and DIAGONAL are even, so the halving is exact.
        let weight_sum = u64::from(c[u]) + u64::from(c[v]);
        let cost = match (open, diagonal) {
            (false, _) => INF,
            (true, false) => UNIT / 2 * weight_sum,
            (true, true) => DIAGONAL / 2 * weight_sum,
        };
        Some((v, cost))
    }

    /// `argmin_{s'} c(u, s') + g(s')` and its value (first minimum in [`MOVES`] order).
    fn best_successor(&self, u: usize) -> (usize, u64) {
        let mut best = (u, INF);
        for &(dx, dy) in &MOVES {
            if let Some((v, c)) = self.edge(u, dx, dy) {
                let total = c.saturating_add(self.g[v]);
                if total < best.1 {
                    best = (v, total);
                }
            }
        }
        best
    }

    fn key(&self, s: usize) -> Key {
        let m = self.g[s].min(self.rhs[s]);
        Key(m.saturating_add(self.h(self.start, s)).saturating_add(self.km), m)
    }

    fn update_vertex(&mut self, u: usize) {
        if self.g[u] != self.rhs[u] {
            let k = self.key(u);
            if self.queued[u] != Some(k) {
                self.queued[u] = Some(k);
                self.heap.push(Reverse((k, u)));
            }
        } else {
            self.queued[u] = None;
        }
    }

    /// The live top of the queue, dropping stale heap entries.
    fn top(&mut self) -> Option<(Key, usize)> {
        while let Some(&Reverse((k, u))) = self.heap.peek() {
            if self.queued[u] == Some(k) {
                return Some((k, u));
            }
            self.heap.pop();
        }
        None
    }

    fn compute_shortest_path(&mut self) {
        self.expansions_last = 0;
        while let Some((k_old, u)) = self.top() {
            let start_key = self.key(self.start);
            if k_old >= start_key && self.rhs[self.start] <= self.g[self.start] {
                break;
            }
            self.heap.pop();
            self.queued[u] = None;
            let k_new = self.key(u);
            if k_old < k_new {
                self.queued[u] = Some(k_new);
                self.heap.push(Reverse((k_new, u)));
            } else if self.g[u] > self.rhs[u] {
                self.expansions_last += 1;
                self.g[u] = self.rhs[u];
                for &(dx, dy) in &MOVES {
                    let Some((s, c)) = self.edge(u, dx, dy) else {
                        continue;
                    };
                    if c == INF {
                        continue;
                    }
                    if s != self.goal {
                        self.rhs[s] = self.rhs[s].min(c.saturating_add(self.g[u]));
                    }
                    self.update_vertex(s);
                }
            } else {
                self.expansions_last += 1;
                let g_old = self.g[u];
                self.g[u] = INF;
                for &(dx, dy) in &MOVES {
                    let Some((s, c)) = self.edge(u, dx, dy) else {
                        continue;
                    };
                    if c == INF {
                        continue;
                    }
                    if s != self.goal && self.rhs[s] == c.saturating_add(g_old) {
                        self.rhs[s] = self.best_successor(s).1;
                    }
                    self.update_vertex(s);
                }
                self.update_vertex(u);
            }
        }
        self.expansions_total += self.expansions_last;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    impl DStarLite {
        /// The first vertex breaking `rhs = min(c + g)` or (outside the queue) `g = rhs`.
        fn invariant_violation(&self) -> Option<String> {
            for u in 0..self.window.len() {
                if u != self.goal {
                    let best = self.best_successor(u).1;
                    if best != self.rhs[u] {
                        return Some(format!("rhs({u}) = {} but min = {best}", self.rhs[u]));
                    }
                }
                if self.queued[u].is_none() && self.g[u] != self.rhs[u] {
                    return Some(format!("{u} inconsistent and not queued"));
                }
                if let Some(k) = self.queued[u]
                    && !self.heap.iter().any(|Reverse(e)| *e == (k, u))
                {
                    return Some(format!("{u} queued without a heap entry"));
                }
            }
            None
        }
    }

    #[test]
    fn invariants_hold_through_edits() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let window = GridWindow::new(Cell::new(0, 0), 12, 12);
        for case in 0..200 {
            let mut free: Vec<bool> = (0..144).map(|_| !rng.random_bool(0.25)).collect();
            let start = window.cell_at(rng.random_range(0..144));
            let goal = window.cell_at(rng.random_range(0..144));
            let mut p = DStarLite::new(window, free.clone(), start, goal).unwrap();
            assert_eq!(p.invariant_violation(), None, "case {case} initial");
            for round in 0..10 {
                let s = window.cell_at(rng.random_range(0..144));
                p.update_start(s).unwrap();
                assert_eq!(p.invariant_violation(), None, "case {case}/{round} start");
                let mut changes = Vec::new();
                for _ in 0..3 {
                    let i = rng.random_range(0..144);
                    free[i] = !free[i];
                    changes.push((window.cell_at(i), free[i]));
                }
                p.update_cells(&changes);
                assert_eq!(p.invariant_violation(), None, "case {case}/{round} edit");
            }
        }
    }
}
