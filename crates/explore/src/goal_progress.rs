//! Whether the explorer's goals get closer: the bookkeeping that sets a goal aside for lack of
//! progress ([`ExploreConfig::no_progress_attempts`](crate::ExploreConfig::no_progress_attempts)).
//!
//! Every search chooses a goal and its path cost. A goal (within 1.5 cells, octile, of one
//! recorded) must get closer by at least a straight move:
//! - pursued without a switch, its cost must beat its best since it was chosen;
//! - chosen again after another goal, its cost must beat the one it had when last chosen (the
//!   robot went elsewhere meanwhile and may come back from far), and its count of stalls goes on.
//!
//! Once the current goal is set aside, the next choice is a switch. A goal within 1.5 cells of more
//! than one remembered goal (they move a cell at a time as the map changes) continues the one
//! chosen least recently, and the other stays remembered; a goal that goes on near both then
//! alternates between the two records and takes eleven choices instead of six to be set aside.
//! Continuing the current goal, or the earliest, and merging the others into it ends that, but
//! was left: with either (and four goals kept), loop seed 1 stopped at 0.917 with two frontiers
//! unreachable, and check 1 of issue 5 failed (`docs/experiments.md`, 2026-12-22).
//!
//! How many goals are kept is
//! [`ExploreConfig::remembered_goals`](crate::ExploreConfig::remembered_goals). With only the
//! current one (the default), a goal that flickers in and out of reach can make the search
//! alternate between it and a farther one; every switch restarts the count, and neither is
//! ever set aside: loop seed 1 with `inverse_sonar.occupied_log_odds` 0.6 alternated between the
//! east alcove and a frontier 8 m away for 250 steps. Four goals end that, but on the Intel
//! building they explored less and collided more (`docs/experiments.md`, 2026-12-22).

use crate::grid_window::{STRAIGHT_COST, octile_distance};
use slam_core::Cell;

/// Goals within this octile distance, in cells, are the same goal.
const SAME_GOAL_CELLS: f64 = 1.5;

/// A goal chosen lately and how its path cost developed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Target {
    goal: Cell,
    /// The lowest path cost since it was last chosen after another goal.
    best_cost: u32,
    /// The path cost when it was last chosen.
    last_cost: u32,
    /// Choices in a row without progress.
    stalls: u32,
}

/// What [`GoalProgress::record`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalRecord {
    /// Choices of this goal in a row that did not bring it closer.
    pub stalls: u32,
    /// The goal differs from the one chosen last (the waypoints of the old one are stale).
    pub switched: bool,
}

/// The progress of the goals chosen lately, the current one last.
#[derive(Debug, Clone)]
pub struct GoalProgress {
    targets: Vec<Target>,
    /// The last of `targets` is the goal the latest search chose (not set aside since).
    last_is_current: bool,
    /// How many goals are remembered (at least 1).
    remembered: usize,
}

impl GoalProgress {
    /// No goal recorded; `remembered` goals will be kept (at least one, the current).
    pub fn new(remembered: usize) -> Self {
        Self { targets: Vec::new(), last_is_current: false, remembered: remembered.max(1) }
    }

    /// Records that a search chose `goal` at path cost `cost` (tenths of a cell) and says how
    /// often in a row this goal has not come closer.
    pub fn record(&mut self, goal: Cell, cost: u32) -> GoalRecord {
        let last = self.targets.len().checked_sub(1).filter(|_| self.last_is_current);
        let same = |t: &Target| octile_distance(t.goal, goal) <= SAME_GOAL_CELLS;
        let found = self.targets.iter().position(same);
        let closer = |than: u32| cost + STRAIGHT_COST <= than;
        let target = match found {
            Some(i) if Some(i) == last => {
                let t = self.targets.remove(i);
                if closer(t.best_cost) {
                    Target { best_cost: cost, stalls: 0, ..t }
                } else {
                    Target { stalls: t.stalls + 1, ..t }
                }
            }
            Some(i) => {
                let t = self.targets.remove(i);
                Target { best_cost: cost, stalls: if closer(t.last_cost) { 0 } else { t.stalls + 1 }, ..t }
            }
            None => Target { goal, best_cost: cost, last_cost: cost, stalls: 0 },
        };
        self.targets.push(Target { goal, last_cost: cost, ..target });
        self.last_is_current = true;
        if self.targets.len() > self.remembered {
            self.targets.remove(0);
        }
        GoalRecord { stalls: target.stalls, switched: found.is_none() || found != last }
    }

    /// Forgets the goal at `cell` (set aside: if it is chosen again, it starts afresh).
    pub fn forget(&mut self, cell: Cell) {
        let near = |t: &Target| octile_distance(t.goal, cell) <= SAME_GOAL_CELLS;
        // The goal chosen before the current one is not current when the current is set aside.
        if self.targets.last().is_some_and(near) {
            self.last_is_current = false;
        }
        self.targets.retain(|t| !near(t));
    }

    /// Forgets every goal (the costs that follow are not comparable with the recorded ones).
    pub fn clear(&mut self) {
        self.targets.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: Cell = Cell { ix: 0, iy: 0 };
    const B: Cell = Cell { ix: 100, iy: 0 };

    fn rec(stalls: u32, switched: bool) -> GoalRecord {
        GoalRecord { stalls, switched }
    }

    #[test]
    fn a_goal_pursued_must_beat_its_best_cost_by_a_straight_move() {
        let mut p = GoalProgress::new(4);
        assert_eq!(p.record(A, 100), rec(0, true));
        assert_eq!(p.record(A, 90), rec(0, false));
        // 81 is not a straight move (10) below the best, 90; 85 neither; 80 is.
        assert_eq!(p.record(A, 81), rec(1, false));
        assert_eq!(p.record(A, 85), rec(2, false));
        assert_eq!(p.record(A, 80), rec(0, false));
        // A goal a cell away is the same goal; two cells away, another.
        assert_eq!(p.record(Cell::new(1, 1), 80), rec(1, false));
        assert_eq!(p.record(Cell::new(3, 1), 80), rec(0, true));
    }

    #[test]
    fn goals_chosen_in_turn_without_progress_stall_at_every_choice() {
        let mut p = GoalProgress::new(4);
        // The robot hovers near A while the search alternates between A and the far B.
        assert_eq!(p.record(A, 20), rec(0, true));
        assert_eq!(p.record(B, 300), rec(0, true));
        for k in 1..=6 {
            assert_eq!(p.record(A, 20), rec(k, true));
            assert_eq!(p.record(B, 300), rec(k, true));
        }
    }

    #[test]
    fn with_the_current_goal_only_every_switch_starts_afresh() {
        let mut p = GoalProgress::new(1);
        p.record(A, 20);
        assert_eq!(p.record(A, 20), rec(1, false));
        for _ in 0..6 {
            assert_eq!(p.record(B, 300), rec(0, true));
            assert_eq!(p.record(A, 20), rec(0, true));
        }
        // As many as asked for: zero is one.
        let mut p = GoalProgress::new(0);
        p.record(A, 20);
        assert_eq!(p.record(A, 20), rec(1, false));
    }

    #[test]
    fn a_goal_chosen_again_from_far_counts_its_approach_as_progress() {
        let mut p = GoalProgress::new(4);
        p.record(A, 20);
        p.record(A, 20);
        // The robot goes to B and comes back: A is farther than when last chosen (a stall, the
        // count goes on), and then gets closer at every search.
        for cost in [300, 200, 100] {
            p.record(B, cost);
        }
        assert_eq!(p.record(A, 250), rec(2, true));
        assert_eq!(p.record(A, 240), rec(0, false));
        assert_eq!(p.record(A, 235), rec(1, false));
        // Chosen again after B at a lower cost than when last chosen (235): progress.
        p.record(B, 90);
        assert_eq!(p.record(A, 225), rec(0, true));
    }

    #[test]
    fn after_a_set_aside_the_goal_before_it_is_chosen_again_as_a_switch() {
        let mut p = GoalProgress::new(4);
        p.record(B, 100);
        p.record(B, 80);
        p.record(B, 85);
        p.record(A, 50);
        p.forget(A);
        // B was last chosen at 85, and 75 is a straight move nearer: progress, after a switch.
        assert_eq!(p.record(B, 75), rec(0, true));
        assert_eq!(p.record(B, 75), rec(1, false));
    }

    #[test]
    fn only_the_last_goals_are_remembered_and_forgotten_goals_start_afresh() {
        let mut p = GoalProgress::new(4);
        p.record(A, 50);
        p.record(A, 50);
        for ix in 1..=3 {
            p.record(Cell::new(10 * ix, 0), 50);
        }
        assert_eq!(p.record(A, 50), rec(2, true), "still remembered");
        for ix in 1..=4 {
            p.record(Cell::new(10 * ix, 0), 50);
        }
        assert_eq!(p.record(A, 50), rec(0, true), "pushed out by four others");
        p.record(A, 50);
        p.forget(Cell::new(1, 0));
        assert_eq!(p.record(A, 50), rec(0, true), "set aside");
        p.record(A, 50);
        p.clear();
        assert_eq!(p.record(A, 50), rec(0, true));
    }
}
