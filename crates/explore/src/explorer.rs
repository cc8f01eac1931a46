//! The exploration loop of report 5.4 as a state machine called once per step.
//!
//! Each search: snapshot the map ([`NavGrid`]), mark the robot's footprint free, inflate obstacles
//! ([`InflatedGrid`]), detect frontiers (keeping those with at least `min_unexplored_cells`
//! unexplored cells behind them), then
//! 1. if the pose lies inside an inflated obstacle, walk the shortest way to the nearest traversable
//!    cell first ([`nearest_traversable`], over cells that lean free; then over the [`Trail`]; as
//!    the last resort across the occupied cells under the robot's footprint,
//!    [`nearest_traversable_through_footprint`], before stopping trapped);
//! 2. find the closest frontier by path ([`closest_frontier_costed`]); if none can be reached,
//!    turn on the spot up to `blocked_look_arounds` times (a sonar arc may close a door for one
//!    search), then plan over the robot's own [`Trail`] as well (`trail_steps`: an arc
//!    that stays closes the door the robot came through), and stop only when that reaches nothing
//!    either (the same when the robot is trapped inside the inflation); with `look_gap_m` set (the
//!    default), a stop with frontiers unreachable first walks to the reachable cell nearest to one of them
//!    and looks around there, each frontier once ([`look_point`](crate::look_point));
//! 3. if the robot already stands within reach of it, turn on the spot so the sonars sweep it;
//!    if its goal cell is next to the robot (`direct_walk_cells`), walk straight to it with the PID;
//!    otherwise plan with [`DStarLite`], reusing the planner while the goal and the window stay the
//!    same (the new inflated grid is compared to the planner's and only changed cells are fed in);
//! 4. follow the path with the [`WaypointFollower`] for at most `steps_per_plan` commands (the
//!    caller measures and updates the filter after each), then search again.
//!
//! A goal whose path cost has not shrunk for `no_progress_attempts` of the searches that chose it
//! (including looking around on arrival while the frontier persists, and, with `remembered_goals`
//! above 1, across switches to other goals and back, [`goal_progress`](crate::goal_progress)), or
//! that D* Lite finds unreachable, is set aside: frontier cells within `set_aside_radius_m` of it
//! are ignored from then on, and the reason is recorded ([`Explorer::set_aside`]). Every stop
//! carries a [`StopReason`]; `Explored` means that no frontier is left in the robot's connected
//! free space ([`connected_space`]).

use crate::clearance::clearance_costs;
use crate::dstar_lite::{CellCost, DStarLite};
use crate::frontier::{Adjacency, Frontier, detect_frontiers};
use crate::frontier_left::{FrontierLeft, FrontierStatus};
use crate::goal_progress::GoalProgress;
use crate::grid_window::{DIAGONAL_COST, octile_distance};
use crate::inflation::{
    InflatedGrid, inflation_radius_cells, nearest_traversable, nearest_traversable_through_footprint,
};
use crate::look_point::closest_look_point;
use crate::nav_grid::{NavCell, NavGrid};
use crate::pid::{PidConfig, Steer, WaypointFollower};
use crate::region_growing::{FrontierReach, NoFrontierReached, closest_frontier_costed};
use crate::sonar_stop::SonarStop;
use crate::trail::Trail;
use serde::{Deserialize, Serialize};
use slam_core::{Cell, MotionCommand, OccupancyGrid, Pose2, SonarMount, SonarReading};

/// Parameters of the exploration loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExploreConfig {
    /// Radius of the robot's footprint, metres (default 0.08, the crawler's). The `crawler-slam`
    /// commands set it to the crawler geometry's radius (a world's own crawler, else the default
    /// one), whatever the `[explore]` table says, and record that value.
    pub robot_radius_m: f64,
    /// Clearance added to the radius for obstacle inflation, metres (default 0.05).
    pub inflation_margin_m: f64,
    /// Which neighbours of a free cell are checked for unknown ones (default `four`).
    pub frontier_adjacency: Adjacency,
    /// Frontiers with fewer cells are ignored (default 3).
    pub min_frontier_cells: usize,
    /// Frontiers that border fewer unexplored cells than this (the size of the unexplored regions
    /// behind them, [`Frontier::unexplored_cells`]) are ignored: holes of a few cells in a mapped
    /// room, left by sonar noise, are not worth a trip (default 40 cells, 0.1 m2 at 5 cm).
    pub min_unexplored_cells: usize,
    /// Frontier cells must be free by the map's threshold, and tentative cells count as
    /// unexplored (default true); false: any cell whose evidence leans free is a frontier cell and
    /// only unknown cells are unexplored.
    pub confirmed_free_frontiers: bool,
    /// A move into an unknown cell costs this many times a move into a free one when the closest
    /// frontier is searched (default 1): frontiers reached over mapped space come first.
    pub unknown_cost_factor: u32,
    /// A traversable cell within this distance of a frontier cell is a goal cell of that frontier,
    /// metres (default 0.15; frontier cells along walls lie inside the inflation).
    pub frontier_reach_m: f64,
    /// A goal cell within this many cells (octile distance) of the robot is walked to straight
    /// with the PID, without planning (default 2.0).
    pub direct_walk_cells: f64,
    /// Commands issued from one plan before the frontier search runs again (default 5, the seed's
    /// five steps).
    pub steps_per_plan: u32,
    /// Searches that chose a goal without its path cost shrinking by at least a cell before the
    /// goal is set aside (default 6: six 15-degree looks sweep the four sonars over every
    /// direction). With `remembered_goals` above 1, the count of each remembered goal goes on
    /// when the search comes back to it.
    pub no_progress_attempts: u32,
    /// How many of the goals chosen lately keep their count of searches without progress
    /// ([`GoalProgress`](crate::goal_progress::GoalProgress); default 1, the current goal only; at
    /// least 1). With 4, two goals chosen in turn without getting closer are both set aside; on
    /// the loop over 36 seeds it changed coverage by +0.003 (SE 0.005), but on the Intel building
    /// (8 seeds, 20000 steps) by -0.049 (SE 0.028) with 2 collisions against none
    /// (`docs/experiments.md`, 2026-12-22).
    pub remembered_goals: usize,
    /// Frontier cells within this distance of a set-aside goal are ignored, metres (default 0.5).
    pub set_aside_radius_m: f64,
    /// When no other frontier is left, goals set aside at least this many steps ago get another
    /// chance: the map around them has changed since (default 150).
    pub readmit_after_steps: u64,
    /// A goal is set aside at most this many times before it is given up for good (default 3).
    pub max_set_aside_rounds: u32,
    /// When no frontier can be reached, turn on the spot this many times (each `pid.max_turn_rad`)
    /// before stopping: the sonars look again at what blocks the way (default 24, a full turn).
    /// The same bound ends a run whose translations the sonar stop refuses this many times in a
    /// row (`StopReason::SonarBlocked`); when echoes are remembered or refused ones stand in the
    /// plan, they are first forgotten once and the count starts again (the memory fills again
    /// from the readings of the second turn).
    pub blocked_look_arounds: u32,
    /// When no frontier can be reached, frontiers whose unexplored region behind them is enclosed
    /// and smaller than this are pockets, not unexplored space (default 200 cells, 0.5 m2 at 5 cm):
    /// the inside of boxes and pillars, or a wall's thickness smeared by the pose error, seen
    /// through a gap in the mapped walls. A room behind a gap is larger; its frontiers still stop
    /// with `UnreachableFrontiersRemain`. 0 counts no pocket.
    pub max_pocket_cells: usize,
    /// Before stopping with frontiers unreachable, walk to the reachable cell nearest to one of
    /// them, if it lies within this many metres of a frontier cell, and look around there; each
    /// frontier once, the shortest walk first ([`look_point`](crate::look_point)). A door that the
    /// arcs of the sonar cones drew shut from across a corridor opens to cones from close by.
    /// Looks change only runs that would have stopped with frontiers unreachable. Default 0.5 m;
    /// 0 turns them off. Over 36 loop explorations: 27 stops "explored" against 20, no run worse,
    /// paired +0.005 explored (SE 0.005), no collision (`docs/experiments.md`, "Looking at the
    /// frontiers left").
    pub look_gap_m: f64,
    /// When no frontier can be reached even after looking around, or the robot is trapped inside
    /// the inflation, plan with the cells its estimated pose stood on during the last
    /// `trail_steps` commands traversable ([`Trail`]) until a frontier is reachable without them
    /// again (default 20000, the whole of a 20000-step run; 0: never): first only the piece since
    /// the estimate last jumped, and when that reaches nothing either, the pieces from before the
    /// jumps as well (they are in the frame of the estimate before its correction, so they may
    /// cross a wall). Mapped walls across the trail are sonar arcs across a door the robot walked
    /// through, or the map and the trail disagree by the pose error. With 1000 commands, the door
    /// into a room the robot spent longer in was forgotten and the run stopped falsely "explored"
    /// or with the building "unreachable" (loop world, 36 seeds, mean explored: 0.715 with 1000
    /// commands of the current piece, 0.769 with 20000, 0.799 with the older pieces as the last
    /// resort, at 4, 4 and 5 collisions; `docs/experiments.md`). Steps over the trail
    /// are not checked against the map (`guard_steps`: they cross mapped walls on purpose), only
    /// by the sonar stop (`sonar_stop_m`). When nothing can be
    /// reached over the trail either, the stop reason is decided on the grid without it, so a
    /// building behind an arc across a door the robot passed longer ago still counts as isolated
    /// (a false "explored").
    pub trail_steps: u64,
    /// Step budget: after this many commands the explorer stops with `StepBudget` (default
    /// 100000).
    pub max_steps: u64,
    /// Unknown cells added around the map's written bounds in the planning snapshot (default 2).
    pub nav_margin_cells: u32,
    /// Plan through unknown cells, as the seed's D* cost map did (only inflated obstacles block;
    /// default true). Sonar maps are narrow cones of free space that an inflated robot does not fit
    /// through; the front sonar sees what lies ahead before the robot walks into it.
    pub plan_through_unknown: bool,
    /// Check every translation against the current map before issuing it (default false): a step
    /// whose middle or end cell lies within radius + margin of a cell the map now calls occupied,
    /// and nearer to it than the robot's cell is, is not taken; the explorer searches again on the
    /// current map, and if the new path's first step fails too, turns on the spot instead. Without
    /// it a plan is followed for `steps_per_plan` commands (and a direct walk to its end) on the
    /// snapshot of the last search, even after the front sonar has mapped the wall it runs into.
    /// Escapes from inside the inflation are not guarded (they are planned afresh at each search).
    pub guard_steps: bool,
    /// The sonars as a bumper ([`crate::sonar_stop`]; metres, default 0.05, 0 disables): a
    /// translation that would bring the body nearer than this to an echo heard in the direction of
    /// travel is not taken, on the trail and in escapes too; the explorer searches again, and if
    /// the fresh plan's first step is refused as well, turns on the spot; `blocked_look_arounds`
    /// refusals in a row stop the run. Needs the readings through [`Explorer::sense`] before each
    /// [`Explorer::next_command`].
    pub sonar_stop_m: f64,
    /// The sonar stop remembers the echoes heard until the robot has walked this far, metres
    /// (default 0.3; 0: only the latest readings count; [`crate::echo_memory`]): a step that comes
    /// nearer to a remembered echo and within [`crate::sonar_stop::REMEMBERED_STOP_M`] (1 cm) of it
    /// is refused like one into a latest echo. The echoes follow the commands issued, so the caller must execute every
    /// [`ExploreDecision::Move`] (as the simulator and the robot do).
    pub echo_memory_m: f64,
    /// A remembered echo that refused a step stands in the planning snapshot as an occupied cell
    /// for this many commands (default 300: about a full look around and a dozen searches; 0:
    /// never). The map may not show it where the estimate puts the robot (that is how the plan came
    /// to lead into it), and without it the planner sent the robot at the same obstacle after
    /// every look around until a full turn of refusals stopped the run (16 of 36 loop
    /// explorations, `docs/experiments.md`, "Remembered echoes").
    pub refused_echo_steps: u64,
    /// Paths keep this far beyond the inflation from mapped walls where there is room, metres
    /// (default 0.3; 0: shortest paths along the inflation): crossing a cell at the inflation's
    /// edge costs `1 + clearance_weight` times a free cell's, falling linearly to 1 at this distance
    /// ([`crate::clearance`]). The same weights pick the closest frontier and measure the progress
    /// towards it, so a goal reached by a detour around a tight spot is not taken for no progress.
    pub clearance_m: f64,
    /// The extra cost factor of a cell at the inflation's edge (default 4; 0 disables; at most
    /// [`crate::clearance::MAX_EXTRA_WEIGHT`]).
    pub clearance_weight: u16,
    /// Point-based navigation: step length, turn limit, tolerance and PID gains.
    pub pid: PidConfig,
}

impl Default for ExploreConfig {
    fn default() -> Self {
        Self {
            robot_radius_m: 0.08,
            inflation_margin_m: 0.05,
            frontier_adjacency: Adjacency::Four,
            min_frontier_cells: 3,
            min_unexplored_cells: 40,
            confirmed_free_frontiers: true,
            unknown_cost_factor: 1,
            frontier_reach_m: 0.15,
            direct_walk_cells: 2.0,
            steps_per_plan: 5,
            no_progress_attempts: 6,
            remembered_goals: 1,
            set_aside_radius_m: 0.5,
            readmit_after_steps: 150,
            max_set_aside_rounds: 3,
            blocked_look_arounds: 24,
            max_pocket_cells: 200,
            look_gap_m: 0.5,
            trail_steps: 20_000,
            max_steps: 100_000,
            nav_margin_cells: 2,
            plan_through_unknown: true,
            guard_steps: false,
            sonar_stop_m: 0.05,
            echo_memory_m: 0.3,
            refused_echo_steps: 300,
            clearance_m: 0.3,
            clearance_weight: 4,
            pid: PidConfig::default(),
        }
    }
}

/// How far off the heading a cell centre may lie for [`Explorer`]'s last step of an escape to walk
/// straight at it (0.2 rad: a step of at most a cell then ends within a fifth of a cell of it).
const NUDGE_HEADING_RAD: f64 = 0.2;

/// The largest `clearance_m` accepted (metres): more would weigh whole rooms and only slow the
/// search.
pub const MAX_CLEARANCE_M: f64 = 2.0;

impl ExploreConfig {
    /// Checks the settings that would otherwise hang or mislead the search; the message names the
    /// key.
    pub fn validate(&self) -> Result<(), String> {
        let c = self.clearance_m;
        if !(0.0..=MAX_CLEARANCE_M).contains(&c) {
            return Err(format!("explore.clearance_m = {c}: must lie in 0..={MAX_CLEARANCE_M} metres"));
        }
        for (name, v) in [
            ("explore.robot_radius_m", self.robot_radius_m),
            ("explore.inflation_margin_m", self.inflation_margin_m),
            ("explore.frontier_reach_m", self.frontier_reach_m),
            ("explore.look_gap_m", self.look_gap_m),
            ("explore.sonar_stop_m", self.sonar_stop_m),
            ("explore.echo_memory_m", self.echo_memory_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v}: must be a non-negative number of metres"));
            }
        }
        if self.remembered_goals == 0 {
            return Err("explore.remembered_goals = 0: must be at least 1 (the current goal)".into());
        }
        self.pid.validate()
    }
}

/// What the robot should do next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ExploreDecision {
    /// Execute this command, then measure and update the filter.
    Move(MotionCommand),
    /// Exploration is over, for this reason.
    Stop(StopReason),
}

/// Why exploration stopped. Once stopped, the explorer keeps returning the same reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// No frontier (of the minimum size) is left in the robot's free space: the reachable space is
    /// mapped. Frontiers of isolated free patches may remain: free cells behind mapped walls that no
    /// free or traversable cell connects to the robot (stray sonar cones through walls, random
    /// readings); nothing suggests a way there. Pockets may remain too: frontiers in the robot's
    /// free space that it cannot reach, with less than `max_pocket_cells` of enclosed unexplored
    /// space behind them.
    Explored {
        /// Frontiers left on isolated free patches.
        isolated: usize,
        /// Unreachable frontiers of small enclosed pockets.
        pockets: usize,
    },
    /// Frontiers remain, but none can be reached by the inflated robot (e.g. they lie behind a gap
    /// narrower than the robot).
    UnreachableFrontiersRemain {
        /// Number of frontiers left, set-aside ones included.
        count: usize,
    },
    /// Frontiers remain, but every reachable one was set aside because going there did not make
    /// progress (it persisted while the robot stood next to it, or the robot could not approach).
    NoProgress {
        /// Number of frontiers left, set-aside ones included.
        count: usize,
    },
    /// The step budget (`max_steps`) was used up.
    StepBudget {
        /// Commands issued.
        steps: u64,
    },
    /// The caller reported a collision ([`Explorer::report_collision`]).
    Collision,
    /// The robot's cell is inside an inflated obstacle and no traversable cell can be reached from
    /// it over cells that lean free, nor over the trail, nor across the occupied cells under the
    /// robot's footprint.
    Trapped,
    /// The sonar stop refused every translation for a whole turn on the spot
    /// (`blocked_look_arounds` decisions in a row, counted again after forgetting the remembered
    /// echoes): the sonars hear obstacles wherever the plans lead, which the map does not show
    /// where the estimate puts them.
    SonarBlocked {
        /// Decisions in a row whose translation was refused.
        refusals: u32,
    },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Explored { isolated: 0, pockets: 0 } => write!(f, "explored: no frontiers left"),
            StopReason::Explored { isolated, pockets } => write!(
                f,
                "explored: no reachable frontier left ({isolated} frontier(s) of free patches behind mapped walls, not connected to the robot's free space; {pockets} unreachable frontier(s) of small enclosed pockets)"
            ),
            StopReason::UnreachableFrontiersRemain { count } => {
                write!(f, "{count} frontier(s) remain but none is reachable")
            }
            StopReason::NoProgress { count } => {
                write!(f, "{count} frontier(s) remain; the reachable ones were set aside for lack of progress")
            }
            StopReason::StepBudget { steps } => {
                write!(f, "step budget used up after {steps} steps")
            }
            StopReason::Collision => write!(f, "collision reported"),
            StopReason::Trapped => {
                write!(f, "trapped inside an inflated obstacle with no way to free space")
            }
            StopReason::SonarBlocked { refusals } => write!(
                f,
                "blocked: the sonar stop refused the planned translation {refusals} times in a row, turning on the spot"
            ),
        }
    }
}

/// Why a goal was set aside.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetAsideReason {
    /// Region growing reached it but D* Lite found no path.
    Unreachable,
    /// Its path cost did not shrink for `no_progress_attempts` of the searches that chose it.
    NoProgress,
}

/// A goal set aside, with the reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetAside {
    /// The goal cell; frontier cells within `set_aside_radius_m` of it are ignored.
    pub cell: Cell,
    /// Why.
    pub reason: SetAsideReason,
    /// The step count when it was set aside.
    pub at_step: u64,
    /// How many times this goal has been set aside (re-admitted goals count again).
    pub round: u32,
}

/// What the explorer is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Not yet started, or between searches.
    Idle,
    /// Leaving an inflated obstacle for the nearest traversable cell.
    Escape,
    /// Walking straight to a goal next to the robot.
    Direct,
    /// Following a D* Lite path.
    Planned,
    /// Turning on the spot at a goal so the sonars sweep the frontier.
    LookAround,
    /// Stopped.
    Stopped,
}

/// The result of one search.
enum Search {
    /// The follower holds fresh waypoints.
    Follow,
    /// Issue this command (looking around).
    Command(MotionCommand),
    /// A goal was set aside; search again.
    Retry,
    /// Nothing can be reached on the grid without the trail, but the trail may open a way
    /// (planning over it is allowed and was not tried in this search). [`Explorer::search`] handles
    /// it; it never reaches [`Explorer::next_command`]'s loop.
    Blocked,
    /// Stop.
    Stop(StopReason),
}

/// Searches per call before giving up (each extra search sets a goal aside or arrives at one).
const MAX_SEARCHES_PER_CALL: usize = 64;

/// The frontier index of a look point's reach ([`Explorer::look_point`]): not a frontier of the
/// search.
const LOOK_POINT: usize = usize::MAX;

/// Autonomous exploration: call [`next_command`](Self::next_command) once per step.
#[derive(Debug, Clone)]
pub struct Explorer {
    config: ExploreConfig,
    follower: WaypointFollower,
    mode: Mode,
    steps: u64,
    steps_since_search: u32,
    collision: bool,
    stopped: Option<StopReason>,
    frontiers: Vec<Frontier>,
    goal: Option<Cell>,
    path: Vec<Cell>,
    /// Whether the goals chosen lately get closer.
    progress: GoalProgress,
    planner: Option<DStarLite>,
    set_aside: Vec<SetAside>,
    /// Set-aside goals that were given another chance, kept to count rounds.
    readmitted: Vec<SetAside>,
    nav: Option<NavGrid>,
    inflated: Option<InflatedGrid>,
    searches: u64,
    /// Looks around in a row because no frontier could be reached.
    blocked_looks: u32,
    /// Translations refused by the step guard.
    guarded_steps: u64,
    /// The latest sonar readings and the echoes of the last steps, as a bumper.
    sonar_stop: SonarStop,
    /// Decisions whose translation the sonar stop refused.
    sonar_stops: u64,
    /// Decisions in a row whose translation the sonar stop refused, and whether the current one
    /// was refused already (counted once).
    refusals_in_a_row: u32,
    refused_now: bool,
    /// Remembered echoes that refused a step, as cells of the map with the step they did it at:
    /// obstacles for the planner ([`ExploreConfig::refused_echo_steps`]).
    refused_echoes: Vec<(Cell, u64)>,
    /// True once the remembered and refused echoes have been forgotten to listen afresh before a
    /// `SonarBlocked` stop; reset by the next translation that gets through.
    relistened: bool,
    /// The estimated pose and the map's cells of the current decision.
    frame: Option<(Pose2, slam_core::CellGeometry)>,
    /// The cells the estimated pose has stood on.
    trail: Trail,
    /// Planning over the trail, because nothing was reachable without it.
    on_trail: bool,
    /// Planning over the trail's pieces from before jumps of the estimate as well, because the
    /// current piece reached nothing either.
    on_whole_trail: bool,
    /// Commands issued while planning over the trail.
    steps_over_trail: u64,
    /// The trail was tried in the current search.
    trail_tried: bool,
    /// The frontiers judged by the latest [`Explorer::final_reason`], with their status; a look
    /// walk may follow the judgment instead of the stop.
    judged: Vec<FrontierLeft>,
    /// The frontiers judged by the decision to stop, once the explorer has stopped for want of a
    /// frontier to pursue.
    frontiers_left: Vec<FrontierLeft>,
    /// The frontier cells looked at from the nearest reachable cell ([`ExploreConfig::look_gap_m`]).
    looked_at: Vec<Cell>,
    /// The look point being walked to, and the frontier cell it faces.
    look: Option<(Cell, Cell)>,
    /// Walks to a look point begun so far.
    look_walks: u64,
    /// Escapes from the inflation that crossed mapped walls under the robot's footprint.
    footprint_escapes: u64,
    /// The latest search ([`Explorer::searches`]) that planned such an escape.
    footprint_escape_search: Option<u64>,
    /// The search in progress runs over the whole trail (`search_over_trail`'s last pass).
    on_whole_trail_pass: bool,
}

impl Explorer {
    /// An explorer that has not moved yet.
    pub fn new(config: ExploreConfig) -> Self {
        let remembered_goals = config.remembered_goals;
        Self {
            follower: WaypointFollower::new(config.pid.clone()),
            sonar_stop: SonarStop::with_memory(config.sonar_stop_m, config.robot_radius_m, config.echo_memory_m),
            config,
            mode: Mode::Idle,
            steps: 0,
            steps_since_search: 0,
            collision: false,
            stopped: None,
            frontiers: Vec::new(),
            goal: None,
            path: Vec::new(),
            progress: GoalProgress::new(remembered_goals),
            planner: None,
            set_aside: Vec::new(),
            readmitted: Vec::new(),
            nav: None,
            inflated: None,
            searches: 0,
            blocked_looks: 0,
            guarded_steps: 0,
            sonar_stops: 0,
            refusals_in_a_row: 0,
            refused_now: false,
            refused_echoes: Vec::new(),
            relistened: false,
            frame: None,
            trail: Trail::new(),
            on_trail: false,
            on_whole_trail: false,
            steps_over_trail: 0,
            trail_tried: false,
            judged: Vec::new(),
            frontiers_left: Vec::new(),
            looked_at: Vec::new(),
            look: None,
            look_walks: 0,
            footprint_escapes: 0,
            footprint_escape_search: None,
            on_whole_trail_pass: false,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ExploreConfig {
        &self.config
    }

    /// Tells the explorer the robot collided; the next call stops with [`StopReason::Collision`].
    pub fn report_collision(&mut self) {
        self.collision = true;
    }

    /// The robot was moved, or the world changed, outside the explorer's commands (a user's
    /// teleoperation, a door opened in the simulator): the echoes its sonar stop remembers, carried
    /// along by its own commands ([`ExploreConfig::echo_memory_m`]), no longer hold and are
    /// forgotten.
    pub fn forget_echoes(&mut self) {
        self.sonar_stop.forget_remembered();
    }

    /// Hands the explorer the sonar readings taken at `pose` (one per mount) for its sonar stop
    /// ([`ExploreConfig::sonar_stop_m`]); call it before each [`Explorer::next_command`]. The
    /// readings serve that one decision: without a call before the next, the stop hears nothing.
    pub fn sense(&mut self, mounts: &[SonarMount], readings: &[SonarReading]) {
        self.sonar_stop.sense(mounts, readings);
    }

    /// The next command from the estimated `map` and `pose`, or the reason to stop.
    pub fn next_command(&mut self, map: &OccupancyGrid, pose: &Pose2) -> ExploreDecision {
        if self.stopped.is_none() && self.refusals_in_a_row >= self.config.blocked_look_arounds.max(1) {
            // A remembered echo that no reading can clear any more (beside the front cone, or a
            // random echo) can refuse every way out; forget them once and listen afresh.
            if !self.relistened && (!self.sonar_stop.memory().is_empty() || !self.refused_echoes.is_empty()) {
                self.sonar_stop.forget_remembered();
                self.refused_echoes.clear();
                self.refusals_in_a_row = 0;
                self.relistened = true;
            } else {
                self.sonar_stop.forget();
                return self.stop(StopReason::SonarBlocked { refusals: self.refusals_in_a_row });
            }
        }
        self.refused_now = false;
        let decision = self.decide(map, pose);
        self.sonar_stop.forget();
        if let ExploreDecision::Move(cmd) = &decision {
            self.sonar_stop.moved(cmd);
        }
        if self.refused_now {
            self.sonar_stops += 1;
            self.refusals_in_a_row += 1;
        } else if matches!(decision, ExploreDecision::Move(cmd) if cmd.dx_m != 0.0 || cmd.dy_m != 0.0) {
            self.refusals_in_a_row = 0;
            self.relistened = false;
        }
        decision
    }

    fn decide(&mut self, map: &OccupancyGrid, pose: &Pose2) -> ExploreDecision {
        self.frame = Some((*pose, *map.geometry()));
        if let Some(reason) = self.stopped {
            return ExploreDecision::Stop(reason);
        }
        self.trail.record(map.geometry().cell_of(pose.x_m, pose.y_m), self.steps);
        if self.collision {
            return self.stop(StopReason::Collision);
        }
        if self.steps >= self.config.max_steps {
            return self.stop(StopReason::StepBudget { steps: self.steps });
        }
        // Follow the plan while it lasts; when the map now shows an obstacle in the way, or a sonar
        // hears one, plan again on the current map.
        let following = matches!(self.mode, Mode::Escape | Mode::Direct | Mode::Planned);
        if following
            && self.steps_since_search < self.config.steps_per_plan
            && let Steer::Move(cmd) = self.follower.step(pose)
            && self.step_allowed(map, pose, &cmd)
        {
            return self.emit(cmd);
        }
        for _ in 0..MAX_SEARCHES_PER_CALL {
            match self.search(map, pose) {
                Search::Follow => {
                    if let Steer::Move(cmd) = self.follower.step(pose) {
                        if self.step_allowed(map, pose, &cmd) {
                            return self.emit(cmd);
                        }
                        // Even the fresh plan's first step runs into the mapped obstacle (the
                        // planner works on cell centres, the pose is continuous) or into an echo
                        // the map does not show where the estimate puts it: turn on the spot so
                        // the sonars look, and search again next time.
                        return self.look_around();
                    }
                    // An escape must end inside the traversable cell, and the PID's tolerance is
                    // as wide as a cell: the robot could stay in the inflated cell, escape to the
                    // same neighbour and look around for ever (seen in the two-room test once
                    // paths kept clear of walls). Step onto the cell's centre instead.
                    if self.mode == Mode::Escape
                        && let Some(&target) = self.path.last()
                    {
                        let (cx, cy) = map.geometry().center_of(target);
                        return self.emit(self.step_onto(pose, (cx, cy)));
                    }
                    // Already at the goal (within the PID's tolerance) but the frontier is still
                    // there: look around so the sonars sweep it, and let the next search count
                    // the lack of progress. Searching again at once could flip between two goals
                    // without ever issuing a command.
                    return self.look_around();
                }
                Search::Command(cmd) => return self.emit(cmd),
                Search::Retry => {}
                Search::Blocked => unreachable!("search() retries a blocked search over the trail"),
                Search::Stop(reason) => return self.stop(reason),
            }
        }
        let count = self.frontiers.len();
        // Not judged by `final_reason`: whatever a look walk judged earlier is stale.
        self.judged.clear();
        self.stop(StopReason::NoProgress { count })
    }

    /// The command that puts the robot on `centre_m`, at most a PID step away: a sideways step when
    /// the PID may walk omnidirectionally; otherwise a turn towards it until it lies within
    /// [`NUDGE_HEADING_RAD`] of the heading, then a step straight ahead by its distance along the
    /// heading (which ends `distance * sin(bearing)` beside it, inside its cell).
    fn step_onto(&self, pose: &Pose2, centre_m: (f64, f64)) -> MotionCommand {
        let pid = &self.config.pid;
        let (dx, dy) = pose.inverse().transform_point(centre_m.0, centre_m.1);
        let distance = dx.hypot(dy);
        let scale = if distance > pid.step_m { pid.step_m / distance } else { 1.0 };
        if pid.omnidirectional {
            return MotionCommand::new(dx * scale, dy * scale, 0.0);
        }
        let bearing = dy.atan2(dx);
        if bearing.abs() > NUDGE_HEADING_RAD {
            return MotionCommand::new(0.0, 0.0, bearing.clamp(-pid.max_turn_rad, pid.max_turn_rad));
        }
        MotionCommand::new(dx * scale, 0.0, 0.0)
    }

    /// The frontiers found by the last search (set-aside cells excluded).
    pub fn frontiers(&self) -> &[Frontier] {
        &self.frontiers
    }

    /// The goal cell being pursued, if any.
    pub fn goal(&self) -> Option<Cell> {
        self.goal
    }

    /// The last planned path (D* Lite, escape or direct), from the robot's cell to the goal.
    pub fn path(&self) -> &[Cell] {
        &self.path
    }

    /// The frontiers left when the explorer stopped because none could be pursued (explored,
    /// unreachable frontiers remain, no progress), each with the reason; empty before such a stop
    /// and after the others (step budget, collision, trapped, sonar blocked). Isolated patches and
    /// pockets are what an "explored" stop leaves; the rest are counted in its reason.
    pub fn frontiers_left(&self) -> &[FrontierLeft] {
        &self.frontiers_left
    }

    /// Walks begun so far to the reachable cell nearest to a frontier that would have stopped the
    /// run as unreachable, to look at it from there ([`ExploreConfig::look_gap_m`]).
    pub fn look_walks(&self) -> u64 {
        self.look_walks
    }

    /// Escapes planned across occupied cells under the robot's footprint, because the cells that
    /// lean free around it led to no traversable cell, nor did the trail (a wall mapped through
    /// where the robot stands; [`crate::inflation::nearest_traversable_through_footprint`]).
    /// Consecutive searches that plan one count once; without the first of them the run would
    /// have stopped as [`StopReason::Trapped`].
    pub fn footprint_escapes(&self) -> u64 {
        self.footprint_escapes
    }

    /// The goals set aside so far, with reasons.
    pub fn set_aside(&self) -> &[SetAside] {
        &self.set_aside
    }

    /// What the explorer is doing.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Commands issued so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Translations refused so far because the current map showed an obstacle in the way
    /// ([`ExploreConfig::guard_steps`]).
    pub fn guarded_steps(&self) -> u64 {
        self.guarded_steps
    }

    /// Decisions so far whose translation the sonar stop refused (a sonar heard an echo that the
    /// step would have come within the stop distance of; [`ExploreConfig::sonar_stop_m`]); each
    /// became a new search or a turn on the spot.
    pub fn sonar_stops(&self) -> u64 {
        self.sonar_stops
    }

    /// Frontier searches run so far.
    pub fn searches(&self) -> u64 {
        self.searches
    }

    /// The reason exploration stopped, once it has.
    pub fn stop_reason(&self) -> Option<StopReason> {
        self.stopped
    }

    /// The planning snapshot of the last search.
    pub fn nav_grid(&self) -> Option<&NavGrid> {
        self.nav.as_ref()
    }

    /// The inflated grid of the last search: with the trail (its current piece, or all of it)
    /// traversable while on the trail.
    pub fn inflated(&self) -> Option<&InflatedGrid> {
        self.inflated.as_ref()
    }

    /// The sonar stop, with the echoes it remembers.
    pub fn sonar_stop(&self) -> &SonarStop {
        &self.sonar_stop
    }

    /// The cells the estimated pose has stood on so far.
    pub fn trail(&self) -> &Trail {
        &self.trail
    }

    /// True while the explorer plans over its trail because nothing was reachable without it
    /// ([`ExploreConfig::trail_steps`]).
    pub fn is_on_trail(&self) -> bool {
        self.on_trail
    }

    /// Commands issued so far while planning over the trail.
    pub fn steps_over_trail(&self) -> u64 {
        self.steps_over_trail
    }

    /// Node expansions of the current D* Lite planner: `(total, last search or repair)`.
    pub fn planner_expansions(&self) -> Option<(u64, u64)> {
        self.planner.as_ref().map(|p| (p.expansions_total(), p.expansions_last()))
    }

    /// Issues `cmd`, unless the sonar stop refuses it (a step from a search: a direct walk, an
    /// escape, a step onto a cell); then the explorer turns on the spot instead and searches again
    /// next time.
    fn emit(&mut self, cmd: MotionCommand) -> ExploreDecision {
        if !self.sonar_stop.allows(&cmd) {
            self.refuse(&cmd);
            return self.look_around();
        }
        self.issue(cmd)
    }

    /// Counts a refusal by the sonar stop, and when a remembered echo refused `cmd`, keeps it for
    /// the planner ([`ExploreConfig::refused_echo_steps`]).
    fn refuse(&mut self, cmd: &MotionCommand) {
        self.refused_now = true;
        if self.config.refused_echo_steps == 0 {
            return;
        }
        if let (Some((bx, by)), Some((pose, geometry))) = (self.sonar_stop.remembered_obstacle(cmd), self.frame) {
            let (x, y) = pose.transform_point(bx, by);
            let cell = geometry.cell_of(x, y);
            self.refused_echoes.retain(|&(c, _)| c != cell);
            self.refused_echoes.push((cell, self.steps));
        }
    }

    /// The cells of the remembered echoes that refused a step in the last
    /// [`ExploreConfig::refused_echo_steps`] commands (as of the last search): occupied in the
    /// planning snapshot.
    pub fn refused_echoes(&self) -> impl Iterator<Item = Cell> + '_ {
        self.refused_echoes.iter().map(|&(cell, _)| cell)
    }

    /// Turns on the spot so that the sonars look around, and searches again at the next call.
    fn look_around(&mut self) -> ExploreDecision {
        self.mode = Mode::LookAround;
        self.steps_since_search = self.config.steps_per_plan;
        self.issue(MotionCommand::new(0.0, 0.0, self.config.pid.max_turn_rad))
    }

    fn issue(&mut self, cmd: MotionCommand) -> ExploreDecision {
        self.steps += 1;
        self.steps_over_trail += u64::from(self.on_trail);
        self.steps_since_search += 1;
        ExploreDecision::Move(cmd)
    }

    fn stop(&mut self, reason: StopReason) -> ExploreDecision {
        // The frontiers judged by `final_reason` belong to the stops it decides; a look walk judges
        // them too, and a budget, collision or other stop after it must not report them.
        let judged = std::mem::take(&mut self.judged);
        if matches!(
            reason,
            StopReason::Explored { .. } | StopReason::UnreachableFrontiersRemain { .. } | StopReason::NoProgress { .. }
        ) {
            self.frontiers_left = judged;
        }
        self.stopped = Some(reason);
        self.mode = Mode::Stopped;
        self.follower.clear();
        ExploreDecision::Stop(reason)
    }

    fn is_set_aside(&self, cell: Cell, radius_cells: f64) -> bool {
        self.set_aside.iter().any(|s| within_cells(s.cell, cell, radius_cells))
    }

    fn put_aside(&mut self, cell: Cell, reason: SetAsideReason) {
        let near = |s: &&SetAside| (s.cell.ix - cell.ix).abs() <= 2 && (s.cell.iy - cell.iy).abs() <= 2;
        let round = 1 + self.readmitted.iter().filter(near).map(|s| s.round).max().unwrap_or(0);
        self.set_aside.push(SetAside { cell, reason, at_step: self.steps, round });
        self.progress.forget(cell);
        self.planner = None;
        self.goal = None;
    }

    /// Gives set-aside goals another chance when nothing else is left: those set aside at least
    /// `readmit_after_steps` ago and fewer than `max_set_aside_rounds` times. True if any was.
    fn readmit_set_aside(&mut self) -> bool {
        let (after, rounds) = (self.config.readmit_after_steps, self.config.max_set_aside_rounds);
        let steps = self.steps;
        let (again, keep): (Vec<SetAside>, Vec<SetAside>) =
            self.set_aside.drain(..).partition(|s| s.round < rounds && s.at_step + after <= steps);
        self.set_aside = keep;
        let any = !again.is_empty();
        self.readmitted.extend(again);
        any
    }

    /// The reason to stop when no frontier can be pursued; `unreachable` counts frontiers that
    /// exist (not set aside) but cannot be reached.
    ///
    /// Frontiers that the robot's free space does not touch (see [`connected_space`]) are isolated;
    /// pockets are frontiers it touches but cannot reach (region growing over the inflated grid
    /// finds no way) with at most `max_pocket_cells` enclosed unexplored cells behind them. When
    /// only those are left, the reachable space is explored. Keeps every frontier judged, with
    /// its status, for [`Explorer::frontiers_left`], and returns them with the reason.
    fn final_reason(
        &mut self,
        nav: &NavGrid,
        inflated: &InflatedGrid,
        robot: Cell,
        unreachable: usize,
    ) -> (StopReason, Vec<Frontier>, Vec<FrontierStatus>) {
        let (all, statuses) = self.frontier_statuses(nav, inflated, robot);
        let left: Vec<FrontierLeft> = all
            .iter()
            .zip(&statuses)
            .map(|(f, &status)| FrontierLeft {
                x_m: f.centroid_m.0,
                y_m: f.centroid_m.1,
                cells: f.size(),
                unexplored_cells: f.unexplored_cells,
                status,
            })
            .collect();
        let isolated = statuses.iter().filter(|&&s| s == FrontierStatus::Isolated).count();
        let pockets = statuses.iter().filter(|&&s| s == FrontierStatus::Pocket).count();
        let count = all.len() - isolated - pockets;
        self.judged = left;
        let reason = if count == 0 {
            StopReason::Explored { isolated, pockets }
        } else if unreachable == 0 && self.set_aside.iter().any(|s| s.reason == SetAsideReason::NoProgress) {
            StopReason::NoProgress { count }
        } else {
            StopReason::UnreachableFrontiersRemain { count }
        };
        (reason, all, statuses)
    }

    /// Every frontier (set-aside cells included) and why it cannot be pursued, when none can: see
    /// [`Explorer::final_reason`] and [`FrontierStatus`].
    fn frontier_statuses(
        &self,
        nav: &NavGrid,
        inflated: &InflatedGrid,
        robot: Cell,
    ) -> (Vec<Frontier>, Vec<FrontierStatus>) {
        let all = self.frontiers_of(nav, |_| false);
        let connected = connected_space(nav, inflated, robot);
        let window = *nav.window();
        // A frontier cell in the robot's space, or next to it: with `confirmed_free_frontiers` off,
        // frontier cells may be tentative, which `connected_space` does not pass through.
        let near = |i: usize| {
            connected[i]
                || [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|&(dx, dy)| window.step(i, dx, dy).is_some_and(|n| connected[n]))
        };
        let touches = |f: &Frontier| f.cells.iter().any(|&c| window.index(c).is_some_and(near));
        let c = &self.config;
        let reach_cells = c.frontier_reach_m / nav.resolution_m();
        let is_pocket = |f: &Frontier| {
            f.unexplored_cells <= c.max_pocket_cells
                && matches!(
                    closest_frontier_costed(nav, inflated, std::slice::from_ref(f), robot, reach_cells, 1, None),
                    Err(NoFrontierReached::Unreachable { .. })
                )
        };
        let aside_cells = c.set_aside_radius_m / nav.resolution_m();
        let status = |f: &Frontier| {
            if !touches(f) {
                return FrontierStatus::Isolated;
            }
            if is_pocket(f) {
                return FrontierStatus::Pocket;
            }
            // The nearest set-aside goal within the radius of a frontier cell, if any.
            let nearest = self
                .set_aside
                .iter()
                .filter_map(|s| {
                    let d2 = f
                        .cells
                        .iter()
                        .map(|&cell| {
                            let (dx, dy) = (f64::from(s.cell.ix - cell.ix), f64::from(s.cell.iy - cell.iy));
                            dx * dx + dy * dy
                        })
                        .fold(f64::INFINITY, f64::min);
                    (d2 <= aside_cells * aside_cells).then_some((d2, s.reason))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            nearest.map_or(FrontierStatus::Unreachable, |(_, reason)| FrontierStatus::set_aside(reason))
        };
        let statuses = all.iter().map(status).collect();
        (all, statuses)
    }

    /// The frontiers worth a trip: at least `min_frontier_cells` cells, at least
    /// `min_unexplored_cells` unexplored cells behind them, cells for which `exclude` holds left out.
    fn frontiers_of(&self, nav: &NavGrid, exclude: impl Fn(Cell) -> bool) -> Vec<Frontier> {
        let c = &self.config;
        let lenient;
        let nav = if c.confirmed_free_frontiers {
            nav
        } else {
            let mut n = nav.clone();
            for i in 0..n.window().len() {
                let cell = n.window().cell_at(i);
                if n.get(cell) == crate::nav_grid::NavCell::Tentative {
                    n.set(cell, crate::nav_grid::NavCell::Free);
                }
            }
            lenient = n;
            &lenient
        };
        let mut frontiers = detect_frontiers(nav, c.frontier_adjacency, c.min_frontier_cells, exclude);
        frontiers.retain(|f| f.unexplored_cells >= c.min_unexplored_cells);
        frontiers
    }

    /// Whether `cmd` may be taken from `pose`: the sonar stop allows it and, with the step guard,
    /// the current map does (see [`Explorer::step_is_clear`]). Counts the refusal.
    fn step_allowed(&mut self, map: &OccupancyGrid, pose: &Pose2, cmd: &MotionCommand) -> bool {
        if !self.sonar_stop.allows(cmd) {
            self.refuse(cmd);
            return false;
        }
        if !self.step_is_clear(map, pose, cmd) {
            self.guarded_steps += 1;
            return false;
        }
        true
    }

    /// Whether `cmd` from `pose` keeps the robot out of the inflation of what `map` calls occupied
    /// now, or at least does not bring it nearer (see [`ExploreConfig::guard_steps`]). Distances
    /// are cell centre to cell centre, as in [`InflatedGrid`]; occupied cells inside the footprint
    /// of the robot's cell are ignored, as the planning snapshot ignores them.
    fn step_is_clear(&self, map: &OccupancyGrid, pose: &Pose2, cmd: &MotionCommand) -> bool {
        let c = &self.config;
        // An escape is planned afresh on the current map at every search and has to pass near
        // obstacles to leave the inflation: guarding it would refuse the same path forever. A walk
        // over the trail crosses mapped walls on purpose.
        if !c.guard_steps || self.mode == Mode::Escape || self.on_trail || (cmd.dx_m == 0.0 && cmd.dy_m == 0.0) {
            return true;
        }
        let geometry = *map.geometry();
        let res = geometry.resolution_m();
        let radius = inflation_radius_cells(c.robot_radius_m, c.inflation_margin_m, res);
        let footprint = c.robot_radius_m / res;
        let start = geometry.cell_of(pose.x_m, pose.y_m);
        // Squared distance (cells) from `cell` to the nearest occupied cell within `reach`.
        let nearest = |cell: Cell, reach: f64| -> Option<i64> {
            let r = reach.ceil() as i32;
            let mut best: Option<i64> = None;
            for dy in -r..=r {
                for dx in -r..=r {
                    let d2 = i64::from(dx * dx + dy * dy);
                    if d2 as f64 > reach * reach || best.is_some_and(|b| b <= d2) {
                        continue;
                    }
                    let o = Cell::new(cell.ix + dx, cell.iy + dy);
                    let (fx, fy) = (f64::from(o.ix - start.ix), f64::from(o.iy - start.iy));
                    if fx * fx + fy * fy <= footprint * footprint {
                        continue;
                    }
                    if map.state(o) == slam_core::CellState::Occupied {
                        best = Some(d2);
                    }
                }
            }
            best
        };
        let here = nearest(start, radius + 2.0);
        [0.5, 1.0].iter().all(|&t| {
            let (x, y) = pose.transform_point(t * cmd.dx_m, t * cmd.dy_m);
            match nearest(geometry.cell_of(x, y), radius) {
                None => true,
                Some(d2) => here.is_some_and(|h| d2 >= h),
            }
        })
    }

    fn search(&mut self, map: &OccupancyGrid, pose: &Pose2) -> Search {
        self.searches += 1;
        self.steps_since_search = 0;
        let c = &self.config;
        let geometry = *map.geometry();
        let res = geometry.resolution_m();
        let robot = geometry.cell_of(pose.x_m, pose.y_m);
        let mut nav = NavGrid::from_map(map, &[robot], c.nav_margin_cells);
        nav.mark_footprint_free(robot, c.robot_radius_m / res);
        let (steps, keep) = (self.steps, self.config.refused_echo_steps);
        self.refused_echoes.retain(|&(_, at)| steps.saturating_sub(at) < keep);
        for &(cell, _) in &self.refused_echoes {
            nav.set(cell, NavCell::Occupied);
        }
        let plain = InflatedGrid::with_unknown(
            &nav,
            inflation_radius_cells(c.robot_radius_m, c.inflation_margin_m, res),
            c.plan_through_unknown,
        );
        let aside_cells = c.set_aside_radius_m / res;
        let reach_cells = c.frontier_reach_m / res;
        let factor = c.unknown_cost_factor;
        self.frontiers = self.frontiers_of(&nav, |cell| self.is_set_aside(cell, aside_cells));
        self.trail_tried = false;
        self.trail.forget_before((self.steps + 1).saturating_sub(self.config.trail_steps));
        if self.on_trail {
            let reachable_without = plain.is_traversable(robot)
                && closest_frontier_costed(&nav, &plain, &self.frontiers, robot, reach_cells, factor, None).is_ok();
            if reachable_without {
                self.leave_trail();
            }
        }
        let (result, planned_on) = if self.on_trail {
            self.search_over_trail(&nav, plain, robot, &geometry, reach_cells)
        } else {
            match self.search_on(&nav, &plain, &plain, robot, &geometry, reach_cells) {
                Search::Blocked => {
                    self.on_trail = true;
                    // Costs over the trail are not comparable with those without it.
                    self.progress.clear();
                    self.search_over_trail(&nav, plain, robot, &geometry, reach_cells)
                }
                other => (other, plain),
            }
        };
        self.nav = Some(nav);
        self.inflated = Some(planned_on);
        result
    }

    /// Searches with the trail's current piece traversable, then with its older pieces as well;
    /// when that reaches nothing either, leaves the trail and returns the verdict of the grid
    /// without it (an escape, looking around, or why to stop). Returns the result and the grid it
    /// was found on.
    fn search_over_trail(
        &mut self,
        nav: &NavGrid,
        plain: InflatedGrid,
        robot: Cell,
        geometry: &slam_core::CellGeometry,
        reach_cells: f64,
    ) -> (Search, InflatedGrid) {
        self.trail_tried = true;
        // The current piece first; the pieces from before jumps only when it reaches nothing (they
        // are in the frame of an estimate corrected since, so they may cross walls).
        // The cells stood on during the last `trail_steps` commands (the robot's cell now included).
        let since = (self.steps + 1).saturating_sub(self.config.trail_steps);
        for whole in [false, true] {
            if !whole && self.on_whole_trail {
                continue;
            }
            let mut grid = plain.clone();
            if whole {
                grid.mark_traversable(self.trail.since(since));
            } else {
                grid.mark_traversable(self.trail.recent(since));
            }
            self.on_whole_trail_pass = whole;
            let result = self.search_on(nav, &grid, &plain, robot, geometry, reach_cells);
            self.on_whole_trail_pass = false;
            if !matches!(result, Search::Stop(_)) {
                self.on_whole_trail = whole;
                return (result, grid);
            }
        }
        self.leave_trail();
        (self.search_on(nav, &plain, &plain, robot, geometry, reach_cells), plain)
    }

    /// Stops planning over the trail; the goal's progress is counted afresh on the plain grid.
    fn leave_trail(&mut self) {
        self.on_trail = false;
        self.on_whole_trail = false;
        self.progress.clear();
    }

    /// Whether a blocked search may be retried over the trail: allowed, and neither in use nor
    /// tried already in this search.
    fn trail_may_help(&self) -> bool {
        self.config.trail_steps > 0 && !self.on_trail && !self.trail_tried
    }

    /// Escapes from the inflation, or pursues the closest frontier, on the grid `inflated` (the
    /// trail's cells traversable or not); a stop reason is decided on `plain`, the grid without
    /// the trail.
    fn search_on(
        &mut self,
        nav: &NavGrid,
        inflated: &InflatedGrid,
        plain: &InflatedGrid,
        robot: Cell,
        geometry: &slam_core::CellGeometry,
        reach_cells: f64,
    ) -> Search {
        if !inflated.is_traversable(robot) {
            // The robot's footprint is crossed only as the last resort, after the trail.
            let footprint = self.config.robot_radius_m / nav.resolution_m();
            let way_out = nearest_traversable(nav, inflated, robot).or_else(|| {
                if self.trail_may_help() {
                    return None;
                }
                // The echoes the sonar stop refused stay in the way: the sonars hear them now.
                let refused: Vec<Cell> = self.refused_echoes().collect();
                let path = nearest_traversable_through_footprint(nav, inflated, robot, footprint, &refused);
                if path.is_some() {
                    // Consecutive searches that cross the footprint are one escape.
                    let searches = self.searches;
                    if self.footprint_escape_search.is_none_or(|s| s + 1 < searches) {
                        self.footprint_escapes += 1;
                    }
                    self.footprint_escape_search = Some(searches);
                }
                path
            });
            match way_out {
                Some(path) => {
                    self.mode = Mode::Escape;
                    self.follower.set_path(&path[1..], geometry);
                    self.goal = path.last().copied();
                    self.path = path;
                    Search::Follow
                }
                None if self.trail_may_help() => Search::Blocked,
                None => Search::Stop(StopReason::Trapped),
            }
        } else {
            self.pursue_frontier(nav, inflated, plain, robot, reach_cells)
        }
    }

    /// The reachable cell to look from at the frontier that stops the run as unreachable, has not
    /// been looked at, and is the shortest walk away ([`ExploreConfig::look_gap_m`]); while the
    /// frontier of the look point being walked to is still left unreachable, that frontier's. As a
    /// reach of the frontier index [`LOOK_POINT`], searched on `inflated` (the grid of this search)
    /// among the `frontiers` with the `statuses` that the stop judged ([`Explorer::final_reason`]).
    fn look_point(
        &mut self,
        nav: &NavGrid,
        inflated: &InflatedGrid,
        robot: Cell,
        frontiers: Vec<Frontier>,
        statuses: Vec<FrontierStatus>,
    ) -> Option<FrontierReach> {
        let res = nav.resolution_m();
        let max_gap = self.config.look_gap_m / res;
        if max_gap <= 0.0 {
            return None;
        }
        let aside = self.config.set_aside_radius_m / res;
        let near = |a: Cell, b: Cell| within_cells(a, b, aside);
        let mut candidates: Vec<Frontier> = frontiers
            .into_iter()
            .zip(statuses)
            .filter(|(f, status)| {
                *status == FrontierStatus::Unreachable
                    && !f.cells.iter().any(|&c| self.looked_at.iter().any(|&l| near(c, l)))
            })
            .map(|(f, _)| f)
            .collect();
        // Keep walking to the current look point while its frontier is still left.
        let mut walking = false;
        if let Some((_, cell)) = self.look {
            let same: Vec<Frontier> =
                candidates.iter().filter(|f| f.cells.iter().any(|&c| near(c, cell))).cloned().collect();
            if !same.is_empty() {
                candidates = same;
                walking = true;
            }
        }
        let found = closest_look_point(inflated, &candidates, robot, max_gap);
        self.look_walks += u64::from(found.is_some() && !walking);
        self.look = found.map(|l| (l.look_from, l.frontier_cell));
        let found = found?;
        Some(FrontierReach { frontier: LOOK_POINT, goal: found.look_from, path_cost: found.path_cost, expanded: 0 })
    }

    fn pursue_frontier(
        &mut self,
        nav: &NavGrid,
        inflated: &InflatedGrid,
        plain: &InflatedGrid,
        robot: Cell,
        reach_cells: f64,
    ) -> Search {
        let factor = self.config.unknown_cost_factor;
        // The same weights for the closest frontier, its progress and the planned path.
        let clearance_cells = self.config.clearance_m / nav.resolution_m();
        let costs = clearance_costs(nav, inflated, clearance_cells, self.config.clearance_weight);
        let reached = closest_frontier_costed(nav, inflated, &self.frontiers, robot, reach_cells, factor, Some(&costs));
        let reach = match reached {
            Ok(reach) => reach,
            Err(NoFrontierReached::NoFrontiers) if self.readmit_set_aside() => return Search::Retry,
            Err(NoFrontierReached::NoFrontiers) => return Search::Stop(self.final_reason(nav, plain, robot, 0).0),
            Err(NoFrontierReached::Unreachable { .. }) if self.readmit_set_aside() => return Search::Retry,
            Err(NoFrontierReached::Unreachable { .. }) if self.blocked_looks < self.config.blocked_look_arounds => {
                // The way may be blocked by a wall that is not there (a sonar arc across a door):
                // turn on the spot so the sonars look again before giving up.
                self.blocked_looks += 1;
                self.mode = Mode::LookAround;
                self.path = vec![robot];
                self.steps_since_search = self.config.steps_per_plan;
                return Search::Command(MotionCommand::new(0.0, 0.0, self.config.pid.max_turn_rad));
            }
            Err(NoFrontierReached::Unreachable { .. }) if self.trail_may_help() => return Search::Blocked,
            Err(NoFrontierReached::Unreachable { count }) => {
                let (reason, frontiers, statuses) = self.final_reason(nav, plain, robot, count);
                // Only at the final verdict: on the whole trail's grid (which reaches the most), or
                // on the plain grid when no trail is kept. A stop over the trail's recent piece is
                // not final: the whole trail is searched next (`search_over_trail`).
                let look = match reason {
                    StopReason::UnreachableFrontiersRemain { .. } if !self.on_trail || self.on_whole_trail_pass => {
                        self.look_point(nav, inflated, robot, frontiers, statuses)
                    }
                    _ => None,
                };
                match look {
                    Some(look) => look,
                    None => return Search::Stop(reason),
                }
            }
            Err(NoFrontierReached::StartNotTraversable) => {
                unreachable!("the start was checked to be traversable")
            }
        };
        if reach.frontier != LOOK_POINT {
            self.look = None;
        } else if reach.path_cost <= DIAGONAL_COST {
            // At the look point: the frontier is looked at once; the turns on the spot that follow
            // (`blocked_look_arounds`) sweep the sonars over it from here.
            if let Some((_, cell)) = self.look.take() {
                self.looked_at.push(cell);
            }
            self.blocked_looks = 0;
            self.progress.clear();
            return Search::Retry;
        }
        let goal = reach.goal;
        if reach.frontier != LOOK_POINT {
            self.blocked_looks = 0;
        }

        // Progress bookkeeping: the same goal (within a cell) must get closer by a cell.
        let progress = self.progress.record(goal, reach.path_cost);
        if progress.switched {
            self.follower.clear();
        }
        if progress.stalls >= self.config.no_progress_attempts {
            self.put_aside(goal, SetAsideReason::NoProgress);
            return Search::Retry;
        }
        self.goal = Some(goal);

        if reach.path_cost == 0 {
            // Standing within reach of the frontier: turn so the sonars sweep it.
            self.mode = Mode::LookAround;
            self.path = vec![robot];
            self.steps_since_search = self.config.steps_per_plan;
            return Search::Command(MotionCommand::new(0.0, 0.0, self.config.pid.max_turn_rad));
        }
        let geometry = slam_core::CellGeometry::new(nav.resolution_m());
        if octile_distance(robot, goal) <= self.config.direct_walk_cells {
            self.mode = Mode::Direct;
            self.path = vec![robot, goal];
            self.follower.set_path(&[goal], &geometry);
            return Search::Follow;
        }

        let window = *inflated.window();
        let reusable = self.planner.as_ref().is_some_and(|p| p.goal() == goal && *p.window() == window);
        if reusable {
            let planner = self.planner.as_mut().expect("checked");
            let changes: Vec<(Cell, CellCost)> = planner
                .costs()
                .iter()
                .zip(&costs)
                .enumerate()
                .filter(|(_, (old, new))| old != new)
                .map(|(i, (_, new))| (window.cell_at(i), *new))
                .collect();
            planner.update_costs(&changes);
            planner.update_start(robot).expect("the robot's cell is inside the window");
        } else {
            self.planner = DStarLite::with_costs(window, costs, robot, goal).ok();
        }
        match self.planner.as_ref().and_then(DStarLite::path) {
            Some(path) => {
                self.mode = Mode::Planned;
                self.follower.set_path(&path[1..], &geometry);
                self.path = path;
                Search::Follow
            }
            None => {
                self.put_aside(goal, SetAsideReason::Unreachable);
                Search::Retry
            }
        }
    }
}

/// Whether the centres of `a` and `b` lie within `radius_cells` of each other.
fn within_cells(a: Cell, b: Cell, radius_cells: f64) -> bool {
    let (dx, dy) = (f64::from(a.ix - b.ix), f64::from(a.iy - b.iy));
    dx * dx + dy * dy <= radius_cells * radius_cells
}

/// The robot's free space: the cells connected to `robot` (8-connected, no corner cutting) over
/// cells the map calls free or that the inflated robot may traverse (unknown ones included when
/// planning through unknown). Walls, as mapped and inflated, bound it; a free patch seen through a
/// gap narrower than the robot belongs to it, a patch of stray cones behind a wall does not, nor
/// does one behind a wall crossed by a stray reading: tentative cells (one free reading) connect
/// nothing the robot cannot traverse.
pub fn connected_space(nav: &NavGrid, inflated: &InflatedGrid, robot: Cell) -> Vec<bool> {
    let window = *nav.window();
    let passable: Vec<bool> =
        nav.cells().iter().zip(inflated.traversable()).map(|(c, t)| *c == NavCell::Free || *t).collect();
    let mut seen = vec![false; window.len()];
    let Some(start) = window.index(robot) else {
        return seen;
    };
    seen[start] = true;
    let mut stack = vec![start];
    while let Some(u) = stack.pop() {
        for (v, _) in window.moves(u, &passable) {
            if !seen[v] {
                seen[v] = true;
                stack.push(v);
            }
        }
    }
    seen
}
