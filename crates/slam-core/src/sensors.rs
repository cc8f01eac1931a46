//! Sensor descriptions and readings: ultrasonic sonars with a cone, and the IMU's yaw.

use crate::pose::Pose2;
use serde::{Deserialize, Serialize};

/// One sonar reading: the range to the nearest echo, or no echo at all.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SonarReading {
    /// An echo at `range_m` metres from the sensor.
    Echo {
        /// Measured range in metres.
        range_m: f64,
    },
    /// No echo within the sensor's range (open space, or a dropout).
    NoEcho,
}

impl SonarReading {
    /// The range in metres, if there was an echo.
    pub fn range_m(&self) -> Option<f64> {
        match *self {
            SonarReading::Echo { range_m } => Some(range_m),
            SonarReading::NoEcho => None,
        }
    }

    /// The range in metres if there was an echo short of `max_range_m`; `None` for no echo and for
    /// an echo at or beyond the range (or not a number), which the maps treat alike.
    pub fn echo_within_m(&self, max_range_m: f64) -> Option<f64> {
        self.range_m().filter(|&z| z < max_range_m)
    }

    /// True when nothing was heard within `max_range_m` ([`SonarReading::echo_within_m`] is `None`).
    pub fn is_no_echo(&self, max_range_m: f64) -> bool {
        self.echo_within_m(max_range_m).is_none()
    }
}

/// Where a sonar sits on the robot and what it can sense.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SonarMount {
    /// Mounting pose in the body frame (metres, radians; yaw is the cone's axis).
    pub robot_from_sensor: Pose2,
    /// Full opening angle of the cone in radians (default 15 degrees).
    pub opening_rad: f64,
    /// Shortest range the sensor reports, in metres (default 0.02).
    pub min_range_m: f64,
    /// Longest range the sensor reports, in metres (default 4.0); beyond it reads as no echo.
    pub max_range_m: f64,
}

impl Default for SonarMount {
    fn default() -> Self {
        Self {
            robot_from_sensor: Pose2::default(),
            opening_rad: 15f64.to_radians(),
            min_range_m: 0.02,
            max_range_m: 4.0,
        }
    }
}

impl SonarMount {
    /// Half the opening angle, in radians.
    pub fn half_opening_rad(&self) -> f64 {
        0.5 * self.opening_rad
    }
}

/// A reading of the IMU's yaw, in the seed's two flavours (report 5.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ImuReading {
    /// Absolute yaw in the IMU's own frame, in radians.
    AbsoluteYaw {
        /// Yaw in radians in [-pi, pi).
        yaw_rad: f64,
    },
    /// The change of yaw over the last move, in radians.
    DeltaYaw {
        /// Yaw change in radians in [-pi, pi).
        dyaw_rad: f64,
    },
}

/// The geometry of the robot that the filter and the simulator share.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CrawlerGeometry {
    /// Radius of the robot's footprint in metres, for collisions and obstacle inflation.
    pub radius_m: f64,
    /// The sonars, in the order their readings arrive.
    pub sonars: Vec<SonarMount>,
}

impl Default for CrawlerGeometry {
    /// The ISAS crawler: a 0.08 m radius body with four sonars facing front, left, back and right.
    fn default() -> Self {
        let radius_m = 0.08;
        let sonars = [0.0, 90.0, 180.0, -90.0]
            .into_iter()
            .map(|deg: f64| {
                let yaw = deg.to_radians();
                SonarMount {
                    robot_from_sensor: Pose2::new(radius_m * yaw.cos(), radius_m * yaw.sin(), yaw),
                    ..SonarMount::default()
                }
            })
            .collect();
        Self { radius_m, sonars }
    }
}
