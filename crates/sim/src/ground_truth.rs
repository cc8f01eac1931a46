//! Ground truth for evaluation: which walls a path could have sensed, and where the robot can go.

use crate::world::World;
use slam_core::{Cell, CrawlerGeometry, Pose2};
use std::collections::BTreeSet;

impl World {
    /// The solid cells the sonars could sense from the poses of `path`: every cell that is the
    /// first hit of some ray inside some sonar's cone within its maximum range (so visible and not
    /// occluded). This is the reference set for the map F1 metric. Cells outside the raster are
    /// left out.
    pub fn wall_cells_sensed_along(&self, path: &[Pose2], geometry: &CrawlerGeometry) -> BTreeSet<Cell> {
        let mut out = BTreeSet::new();
        let b = self.bounds();
        for pose in path {
            for mount in &geometry.sonars {
                let world_from_sensor = pose.compose(&mount.robot_from_sensor);
                self.for_each_cone_hit(&world_from_sensor, mount, |h| {
                    if b.index(h.cell).is_some() {
                        out.insert(h.cell);
                    }
                });
            }
        }
        out
    }

    /// The cells whose centre the crawler (a disk of `radius_m`) can reach from `start`'s cell
    /// without overlapping solid cells: a 4-connected breadth-first search over cells where the
    /// disk fits at the centre. Empty when it does not fit at the start. Sorted.
    pub fn reachable_free_cells(&self, start: &Pose2, radius_m: f64) -> Vec<Cell> {
        let b = self.bounds();
        let g = self.geometry();
        let fits = |c: Cell| {
            let (x, y) = g.center_of(c);
            !self.is_occupied(c) && !self.disk_collides(x, y, radius_m)
        };
        let s = g.cell_of(start.x_m, start.y_m);
        if b.index(s).is_none() || !fits(s) {
            return Vec::new();
        }
        let mut out = Vec::new();
        b.breadth_first(s, fits, |c| {
            out.push(c);
            false
        });
        out.sort();
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::world::{CellBounds, CellKind, World};
    use slam_core::{Cell, CrawlerGeometry, Pose2};

    fn walled_room() -> World {
        // 2 m x 2 m free room at 0.1 m, the raster's border row/column solid.
        let b = CellBounds { min: Cell::new(-10, -10), width: 20, height: 20 };
        let mut w = World::new_filled(0.1, b, CellKind::Free);
        let border: Vec<Cell> = (0..b.len())
            .map(|i| b.cell_at(i))
            .filter(|c| c.ix == -10 || c.iy == -10 || c.ix == 9 || c.iy == 9)
            .collect();
        w.set_kinds(border, CellKind::Occupied);
        w
    }

    #[test]
    fn sensed_walls_are_in_front_of_the_sonars() {
        let w = walled_room();
        let cells = w.wall_cells_sensed_along(&[Pose2::default()], &CrawlerGeometry::default());
        assert!(!cells.is_empty());
        assert!(cells.iter().all(|c| w.kind(*c) == CellKind::Occupied));
        // The front sonar sees the east wall around y = 0; nothing at the room's corners.
        assert!(cells.contains(&Cell::new(9, 0)));
        assert!(!cells.contains(&Cell::new(9, 9)));
    }

    #[test]
    fn reachable_cells_respect_radius() {
        let w = walled_room();
        let r = w.reachable_free_cells(&Pose2::default(), 0.08);
        // Centres at x = -0.85 .. 0.75 fit (0.1 from the border at -0.9 / 0.9 minus 0.08).
        assert_eq!(r.len(), 16 * 16);
        assert!(w.reachable_free_cells(&Pose2::new(-0.95, 0.0, 0.0), 0.08).is_empty());
    }
}
