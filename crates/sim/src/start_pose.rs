//! Choosing where the crawler starts.

use crate::world::World;
use slam_core::{Cell, Pose2};

impl World {
    /// The start pose by the project's rule: an explicit `override_pose` wins; then the world's own
    /// [`World::start`]; then the map frame origin (0, 0, yaw 0) if the crawler disk of `radius_m`
    /// fits there; then the centre of the nearest cell (breadth-first from the origin's cell) where
    /// the disk fits; then the nearest free cell; and if the world has no free cell, the origin.
    pub fn start_pose(&self, override_pose: Option<Pose2>, radius_m: f64) -> Pose2 {
        if let Some(p) = override_pose.or(self.start) {
            return p;
        }
        if !self.disk_collides(0.0, 0.0, radius_m) {
            return Pose2::default();
        }
        let fits = |c: Cell| {
            let (x, y) = self.geometry().center_of(c);
            !self.disk_collides(x, y, radius_m)
        };
        let free = |c: Cell| !self.is_occupied(c);
        self.nearest_cell_from_origin(fits).or_else(|| self.nearest_cell_from_origin(free)).map_or(
            Pose2::default(),
            |c| {
                let (x, y) = self.geometry().center_of(c);
                Pose2::new(x, y, 0.0)
            },
        )
    }

    /// Breadth-first (4-connected, over all cells of the raster) from the cell nearest to the
    /// origin to the first cell satisfying `pred`.
    fn nearest_cell_from_origin(&self, pred: impl Fn(Cell) -> bool) -> Option<Cell> {
        let b = self.bounds();
        if b.is_empty() {
            return None;
        }
        let o = self.geometry().cell_of(0.0, 0.0);
        let max = b.max();
        let start = Cell::new(o.ix.clamp(b.min.ix, max.ix), o.iy.clamp(b.min.iy, max.iy));
        b.index(start)?;
        b.breadth_first(start, |_| true, pred)
    }
}

#[cfg(test)]
mod tests {
    use crate::world::{CellBounds, CellKind, World};
    use slam_core::{Cell, Pose2};

    #[test]
    fn rule_order() {
        let mut w =
            World::new_filled(0.1, CellBounds { min: Cell::new(-10, -10), width: 20, height: 20 }, CellKind::Free);
        assert_eq!(w.start_pose(None, 0.08), Pose2::default());
        // Block the origin's neighbourhood: the start moves to the nearest cell where it fits.
        w.set_kinds((-1..=1).flat_map(|ix| (-1..=1).map(move |iy| Cell::new(ix, iy))), CellKind::Occupied);
        let p = w.start_pose(None, 0.08);
        assert!(!w.disk_collides(p.x_m, p.y_m, 0.08));
        assert!(p.x_m.hypot(p.y_m) < 0.5, "{p:?}");
        w.start = Some(Pose2::new(0.5, 0.5, 1.0));
        assert_eq!(w.start_pose(None, 0.08), Pose2::new(0.5, 0.5, 1.0));
        assert_eq!(w.start_pose(Some(Pose2::new(-0.5, 0.0, 0.0)), 0.08).x_m, -0.5);
    }
}
