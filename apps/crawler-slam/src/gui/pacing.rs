//! How many steps a frame runs: the speed setting (steps per second) times the frame's duration,
//! never more than a wall-time budget per frame, so that the window stays responsive.

use std::time::{Duration, Instant};

/// Wall time spent stepping per frame at most.
pub const FRAME_STEP_BUDGET: Duration = Duration::from_millis(25);
/// Wall time spent stepping per frame at most while racing to `--quit-after-steps` or seeking.
pub const FAST_FRAME_STEP_BUDGET: Duration = Duration::from_millis(80);

/// Steps owed by the speed setting, carried from frame to frame.
#[derive(Debug, Default)]
pub struct Pacer {
    /// Steps owed (fractional).
    owed_steps: f64,
    last_frame: Option<Instant>,
    frame_start: Option<Instant>,
    budget: Duration,
}

impl Pacer {
    /// Starts a frame: adds the steps `speed_steps_per_s` owes for the time since the last frame
    /// (none when not `running`); `racing` owes every step the budget allows.
    pub fn begin_frame(&mut self, speed_steps_per_s: f32, running: bool, racing: bool) {
        let now = Instant::now();
        let dt = self.last_frame.map_or(0.0, |t| (now - t).as_secs_f64().min(0.1));
        self.last_frame = Some(now);
        self.frame_start = Some(now);
        self.budget = if racing { FAST_FRAME_STEP_BUDGET } else { FRAME_STEP_BUDGET };
        self.owed_steps = if !running {
            0.0
        } else if racing {
            f64::INFINITY
        } else {
            self.owed_steps + f64::from(speed_steps_per_s) * dt
        };
    }

    /// Whether the frame may run one more step (owed and within the budget); counts it if so.
    pub fn take_step(&mut self) -> bool {
        let in_time = self.frame_start.is_some_and(|t| t.elapsed() < self.budget);
        if self.owed_steps >= 1.0 && in_time {
            self.owed_steps -= 1.0;
            true
        } else {
            false
        }
    }

    /// Whether the frame's wall-time budget has time left (for work that is not paced by the speed,
    /// such as a seek).
    pub fn in_budget(&self, budget: Duration) -> bool {
        self.frame_start.is_some_and(|t| t.elapsed() < budget)
    }

    /// Ends the frame: no backlog builds up when stepping is slower than asked.
    pub fn end_frame(&mut self, speed_steps_per_s: f32) {
        self.owed_steps = self.owed_steps.min(f64::from(speed_steps_per_s) * 0.1 + 1.0);
    }
}
