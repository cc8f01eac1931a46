//! The noise-free sonar: the nearest solid cell anywhere inside the sensor's cone.
//!
//! A real ultrasonic sensor reports the first echo from anywhere in its beam, not along its axis.
//! The cone is covered by rays spaced at most 0.5 degrees apart, and no further apart than one
//! cell at the maximum range (so even a one-cell obstacle at the far end is not missed), edges
//! included. The nearest point of solid space inside the cone is never occluded (anything in
//! front of it would be nearer and in the cone too), so the shortest ray hit is that point.

use crate::raycast::RayHit;
use crate::world::World;
use slam_core::{Pose2, SonarMount};

/// Upper bound on rays per cone.
const MAX_RAYS: usize = 2048;

/// The bearings (relative to the cone's axis) of the rays covering a cone.
pub fn cone_ray_offsets_rad(mount: &SonarMount, resolution_m: f64) -> impl Iterator<Item = f64> {
    let half = mount.half_opening_rad().max(0.0);
    let step = 0.5f64.to_radians().min(resolution_m / mount.max_range_m.max(resolution_m));
    let n = (((2.0 * half) / step).ceil() as usize).clamp(1, MAX_RAYS - 2);
    // An even count of intervals puts a ray on the axis.
    let n = n + n % 2;
    (0..=n).map(move |i| -half + 2.0 * half * i as f64 / n as f64)
}

impl World {
    /// Every ray's first hit inside the cone of `mount` at `world_from_sensor` within its maximum
    /// range, passed to `visit`.
    pub fn for_each_cone_hit(&self, world_from_sensor: &Pose2, mount: &SonarMount, mut visit: impl FnMut(RayHit)) {
        for off in cone_ray_offsets_rad(mount, self.resolution_m()) {
            if let Some(h) = self.raycast(
                world_from_sensor.x_m,
                world_from_sensor.y_m,
                world_from_sensor.yaw_rad + off,
                mount.max_range_m,
            ) {
                visit(h);
            }
        }
    }

    /// The nearest solid point inside the cone within the maximum range (noise-free sonar), or
    /// `None` when the cone is clear that far.
    pub fn nearest_in_cone(&self, world_from_sensor: &Pose2, mount: &SonarMount) -> Option<RayHit> {
        let mut best: Option<RayHit> = None;
        let mut reach_m = mount.max_range_m;
        for off in cone_ray_offsets_rad(mount, self.resolution_m()) {
            // Later rays only need to go as far as the nearest hit so far.
            let angle = world_from_sensor.yaw_rad + off;
            if let Some(h) = self.raycast(world_from_sensor.x_m, world_from_sensor.y_m, angle, reach_m)
                && best.is_none_or(|b| h.range_m < b.range_m)
            {
                reach_m = h.range_m;
                best = Some(h);
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{CellBounds, CellKind};
    use slam_core::Cell;

    #[test]
    fn rays_cover_the_cone_edges() {
        let m = SonarMount::default();
        let v: Vec<f64> = cone_ray_offsets_rad(&m, 0.05).collect();
        assert!((v[0] + m.half_opening_rad()).abs() < 1e-12);
        assert!((v[v.len() - 1] - m.half_opening_rad()).abs() < 1e-12);
        assert!(v.windows(2).all(|w| w[1] - w[0] <= 0.05 / 4.0 + 1e-12));
    }

    #[test]
    fn nearest_in_cone_not_along_axis() {
        let mut w =
            World::new_filled(0.01, CellBounds { min: Cell::new(-300, -300), width: 600, height: 600 }, CellKind::Free);
        // A post 0.5 m away at 7 degrees off axis (inside the 7.5 degree half-cone).
        let a = 7f64.to_radians();
        let post = w.geometry().cell_of(0.5 * a.cos(), 0.5 * a.sin());
        w.set_kind(post, CellKind::Occupied);
        let m = SonarMount::default();
        let h = w.nearest_in_cone(&Pose2::default(), &m).unwrap();
        assert!(h.cell == post && (h.range_m - 0.5).abs() < 0.015, "{h:?}");
        // Outside the cone (at 9 degrees) it is not seen; the raster edge at 3 m is.
        w.set_kind(post, CellKind::Free);
        let b = 9f64.to_radians();
        w.set_kind(w.geometry().cell_of(0.5 * b.cos(), 0.5 * b.sin()), CellKind::Occupied);
        let h = w.nearest_in_cone(&Pose2::default(), &m).unwrap();
        assert!(h.range_m > 2.9, "{h:?}");
    }
}
