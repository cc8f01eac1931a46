//! The simulated crawler as a [`CrawlerSource`].

use anyhow::Result;
use sim::SimCrawler;
use slam_core::{CrawlerGeometry, MotionCommand, Pose2};

use crate::session::{CrawlerSource, Observation};

/// IMU readings taken after each move and averaged by the filter (report 5.3).
const IMU_READINGS_PER_MOVE: usize = 3;

/// A [`SimCrawler`] with its start pose.
pub struct SimSource {
    /// The simulated crawler (its world is editable through it).
    pub crawler: SimCrawler,
    start: Pose2,
}

impl SimSource {
    /// Wraps a simulated crawler standing at its start pose.
    pub fn new(crawler: SimCrawler) -> Self {
        let start = crawler.true_pose();
        Self { crawler, start }
    }

    fn sense(&mut self, collided: bool) -> Observation {
        let sonar = self.crawler.read_sonars();
        let imu = (0..IMU_READINGS_PER_MOVE).map(|_| self.crawler.read_imu()).collect();
        Observation { sonar, imu, truth: Some(self.crawler.true_pose()), collided }
    }
}

impl CrawlerSource for SimSource {
    fn geometry(&self) -> &CrawlerGeometry {
        self.crawler.geometry()
    }

    fn start_pose(&self) -> Pose2 {
        self.start
    }

    fn observe(&mut self) -> Result<Observation> {
        Ok(self.sense(false))
    }

    fn execute(&mut self, command: &MotionCommand) -> Result<Observation> {
        let outcome = self.crawler.execute(*command);
        Ok(self.sense(outcome.collided))
    }
}
