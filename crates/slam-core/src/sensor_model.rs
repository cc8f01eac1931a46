//! The choice of measurement model, and the weight of a whole scan: beams combine as a product,
//! i.e. a sum of log-likelihoods.

use crate::beam_model::BeamModel;
use crate::likelihood_field::LikelihoodField;
use crate::occupancy_grid::OccupancyGrid;
use crate::pose::Pose2;
use crate::sensors::{SonarMount, SonarReading};
use serde::{Deserialize, Serialize};

/// Which measurement model weights the particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SensorModelKind {
    /// The likelihood-field model ([`crate::likelihood_field`]).
    LikelihoodField,
    /// The beam range-finder model ([`crate::beam_model`]).
    Beam,
}

impl SensorModelKind {
    /// The name used in filter specs and reports (`likelihood-field`, `beam`).
    pub fn name(&self) -> &'static str {
        match self {
            SensorModelKind::LikelihoodField => "likelihood-field",
            SensorModelKind::Beam => "beam",
        }
    }
}

/// A built measurement model.
#[derive(Debug, Clone)]
pub enum SensorModel {
    /// Likelihood field with its search table.
    LikelihoodField(LikelihoodField),
    /// Beam model.
    Beam(BeamModel),
}

impl SensorModel {
    /// `ln p(z | x, m)` of a whole scan: the sum over sensors of each reading's log-likelihood.
    pub fn scan_log_likelihood(
        &self,
        grid: &OccupancyGrid,
        world_from_robot: &Pose2,
        mounts: &[SonarMount],
        readings: &[SonarReading],
    ) -> f64 {
        mounts
            .iter()
            .zip(readings)
            .map(|(mount, &reading)| {
                let world_from_sensor = world_from_robot.compose(&mount.robot_from_sensor);
                match self {
                    SensorModel::LikelihoodField(m) => m.log_likelihood(grid, &world_from_sensor, mount, reading),
                    SensorModel::Beam(m) => m.log_likelihood(grid, &world_from_sensor, mount, reading),
                }
            })
            .sum()
    }
}
