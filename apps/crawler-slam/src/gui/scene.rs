//! The parts of the viewer's [`Snapshot`] that come from a true world or a session's filters and
//! sonars, the same for every driver.

use sim::{Shape, World};
use slam_core::{CrawlerGeometry, Pose2, SonarReading};
use std::sync::Arc;
use viewer::{DoorView, FilterView, MapImage, ObstacleView, ShapeView, Snapshot, SonarView, WorldView};

use crate::session::FilterTrack;

/// Most particles drawn per filter (a regular subsample beyond).
const MAX_DRAWN_PARTICLES: usize = 2000;

/// A simulator shape as the viewer's.
pub fn shape_view(shape: &Shape) -> ShapeView {
    match *shape {
        Shape::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
            ShapeView::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m }
        }
        Shape::Box { x_min_m, y_min_m, x_max_m, y_max_m } => ShapeView::Box { x_min_m, y_min_m, x_max_m, y_max_m },
        Shape::Circle { x_m, y_m, radius_m } => ShapeView::Circle { x_m, y_m, radius_m },
    }
}

/// The static part of the true world (free white, walls black, unknown grey); doors and obstacles
/// are drawn on top by the viewer.
pub fn world_image(world: &World) -> MapImage {
    let b = world.bounds();
    MapImage::from_fn(b.min, b.width, b.height, world.resolution_m(), 0, |c| match world.kind(c) {
        sim::CellKind::Free => [255, 255, 255, 255],
        sim::CellKind::Occupied => [25, 25, 25, 255],
        sim::CellKind::Unknown => [150, 150, 150, 255],
    })
}

/// The world as the viewer shows it: its image, and its doors and obstacles as they are now.
pub fn world_view(world: &World, image: &Arc<MapImage>) -> WorldView {
    WorldView {
        image: Some(image.clone()),
        doors: world
            .doors()
            .iter()
            .map(|d| DoorView { id: d.id.clone(), shape: shape_view(&d.shape), open: d.open })
            .collect(),
        obstacles: world
            .movable_obstacles()
            .iter()
            .map(|o| ObstacleView { id: o.id.clone(), shape: shape_view(&o.shape) })
            .collect(),
    }
}

/// The sonar cones at `truth` with `readings` (one per mount, in order).
pub fn sonar_views(geometry: &CrawlerGeometry, truth: &Pose2, readings: &[SonarReading]) -> Vec<SonarView> {
    geometry
        .sonars
        .iter()
        .enumerate()
        .map(|(i, mount)| SonarView {
            world_from_sensor: truth.compose(&mount.robot_from_sensor),
            half_opening_rad: mount.half_opening_rad(),
            max_range_m: mount.max_range_m,
            range_m: readings.get(i).and_then(|r| r.range_m()),
        })
        .collect()
}

/// One empty view per filter, its path starting at `start`.
pub fn filter_views(filters: &[FilterTrack], start: Pose2) -> Vec<FilterView> {
    filters
        .iter()
        .map(|t| FilterView {
            name: t.spec.name.clone(),
            particle_count: t.filter.particles().len(),
            path: vec![[start.x_m, start.y_m]],
            ..Default::default()
        })
        .collect()
}

/// The selected filter's best map as an image, rebuilt only when the filter or the step changes
/// (or when told to, after a seek).
#[derive(Debug, Default)]
pub struct MapCache {
    built_for: Option<(usize, usize)>,
    revision: u64,
}

impl MapCache {
    /// Forces a rebuild at the next refresh.
    pub fn invalidate(&mut self) {
        self.built_for = None;
    }
}

/// Refreshes every filter's particles (a subsample) and estimate, and the selected filter's map
/// (the others' maps are dropped), for the session's state after `step` steps.
pub fn refresh_filters(
    snapshot: &mut Snapshot,
    filters: &[FilterTrack],
    selected: usize,
    step: usize,
    maps: &mut MapCache,
) {
    let selected = selected.min(filters.len() - 1);
    for (i, (view, track)) in snapshot.filters.iter_mut().zip(filters).enumerate() {
        let particles = track.filter.particles();
        let every = particles.len().div_ceil(MAX_DRAWN_PARTICLES).max(1);
        view.particles = particles.iter().step_by(every).map(|p| p.pose).collect();
        view.estimate = track.filter.estimate().mean;
        if i != selected {
            view.map = None;
        }
    }
    if maps.built_for != Some((selected, step)) {
        maps.revision += 1;
        let grid = &filters[selected].filter.best_particle().map;
        snapshot.filters[selected].map = MapImage::from_grid(grid, maps.revision).map(Arc::new);
        maps.built_for = Some((selected, step));
    }
}
