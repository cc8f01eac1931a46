//! What the viewer remembers between frames: pan and zoom of each panel, the selection, the
//! teleoperation settings, and the uploaded textures.

use egui::{Pos2, Rect, TextureHandle, Vec2};

/// Pan and zoom of one map panel: which point of the map frame is at the panel's centre and how
/// many screen points a metre takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View2d {
    /// The map-frame point at the panel's centre, metres.
    pub center_m: [f64; 2],
    /// Zoom, screen points per metre.
    pub points_per_m: f32,
    /// False until the view has been fitted to the scene (on the first frame, or after a
    /// double-click).
    pub fitted: bool,
}

impl Default for View2d {
    fn default() -> Self {
        Self { center_m: [0.0, 0.0], points_per_m: 50.0, fitted: false }
    }
}

impl View2d {
    /// Smallest zoom, points per metre.
    pub const MIN_POINTS_PER_M: f32 = 2.0;
    /// Largest zoom, points per metre.
    pub const MAX_POINTS_PER_M: f32 = 5000.0;

    /// The screen position of a map point, in a panel occupying `rect`.
    pub fn to_screen(&self, rect: Rect, x_m: f64, y_m: f64) -> Pos2 {
        let c = rect.center();
        Pos2::new(
            c.x + ((x_m - self.center_m[0]) as f32) * self.points_per_m,
            c.y - ((y_m - self.center_m[1]) as f32) * self.points_per_m,
        )
    }

    /// The map point under a screen position, metres.
    pub fn to_map(&self, rect: Rect, pos: Pos2) -> [f64; 2] {
        let c = rect.center();
        [
            self.center_m[0] + f64::from((pos.x - c.x) / self.points_per_m),
            self.center_m[1] - f64::from((pos.y - c.y) / self.points_per_m),
        ]
    }

    /// Shows the rectangle `(x_min, y_min, x_max, y_max)` (metres) whole, centred, with a margin.
    pub fn fit(&mut self, rect: Rect, bounds_m: (f64, f64, f64, f64)) {
        let (x0, y0, x1, y1) = bounds_m;
        let (w, h) = ((x1 - x0).max(0.5), (y1 - y0).max(0.5));
        let zoom = (f64::from(rect.width()) / w).min(f64::from(rect.height()) / h) * 0.95;
        self.points_per_m = (zoom as f32).clamp(Self::MIN_POINTS_PER_M, Self::MAX_POINTS_PER_M);
        self.center_m = [0.5 * (x0 + x1), 0.5 * (y0 + y1)];
        self.fitted = true;
    }

    /// Moves the view by a screen drag.
    pub fn pan(&mut self, delta: Vec2) {
        self.center_m[0] -= f64::from(delta.x / self.points_per_m);
        self.center_m[1] += f64::from(delta.y / self.points_per_m);
    }

    /// Zooms by `factor` keeping the map point under `anchor` where it is.
    pub fn zoom_at(&mut self, rect: Rect, anchor: Pos2, factor: f32) {
        let before = self.to_map(rect, anchor);
        self.points_per_m = (self.points_per_m * factor).clamp(Self::MIN_POINTS_PER_M, Self::MAX_POINTS_PER_M);
        let after = self.to_map(rect, anchor);
        self.center_m[0] += before[0] - after[0];
        self.center_m[1] += before[1] - after[1];
    }
}

/// An obstacle being dragged in the world panel.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleDrag {
    /// The obstacle's id.
    pub id: String,
    /// Where its centre would go now, metres.
    pub center_m: [f64; 2],
    /// Offset from the grab point to the centre, metres.
    pub grab_offset_m: [f64; 2],
}

/// Textures uploaded from the snapshot's images, reused while their revision is unchanged.
#[derive(Default)]
pub struct TextureCache {
    pub(crate) world: Option<(usize, u64, TextureHandle)>,
    pub(crate) map: Option<(usize, u64, TextureHandle)>,
}

impl std::fmt::Debug for TextureCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TextureCache")
            .field("world_revision", &self.world.as_ref().map(|w| w.1))
            .field("map", &self.map.as_ref().map(|m| (m.0, m.1)))
            .finish()
    }
}

/// The viewer's own state, kept by the driver between frames and handed to [`ui`](crate::ui).
#[derive(Debug)]
pub struct ViewerState {
    /// Pan and zoom of the world panel (left).
    pub world_view: View2d,
    /// Pan and zoom of the map panel (right).
    pub map_view: View2d,
    /// The filter whose map and particles the map panel shows.
    pub selected_filter: usize,
    /// Target speed, steps per second.
    pub speed_steps_per_s: f32,
    /// Whether teleoperation moves take a measurement (sense and filter) after the move.
    pub teleop_measure: bool,
    /// Translation of one teleoperation move, metres.
    pub teleop_step_m: f64,
    /// Rotation of one teleoperation move, radians.
    pub teleop_turn_rad: f64,
    /// The trajectory file typed in the control bar.
    pub trajectory_path: String,
    /// The obstacle being dragged, if any.
    pub drag: Option<ObstacleDrag>,
    /// The timeline position being dragged in a replay.
    pub seek_step: usize,
    /// Where the world panel's drawing area was on screen last frame.
    pub world_rect: Option<Rect>,
    /// Where the map panel's drawing area was on screen last frame.
    pub map_rect: Option<Rect>,
    /// Uploaded textures.
    pub textures: TextureCache,
}

impl Default for ViewerState {
    fn default() -> Self {
        Self {
            world_view: View2d::default(),
            map_view: View2d::default(),
            selected_filter: 0,
            speed_steps_per_s: 30.0,
            teleop_measure: true,
            teleop_step_m: 0.05,
            teleop_turn_rad: 10f64.to_radians(),
            trajectory_path: String::new(),
            drag: None,
            seek_step: 0,
            world_rect: None,
            map_rect: None,
            textures: TextureCache::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn screen_and_map_are_inverse_and_y_points_up() {
        let rect = Rect::from_min_size(Pos2::new(10.0, 20.0), Vec2::new(400.0, 300.0));
        let mut v = View2d::default();
        v.fit(rect, (0.0, 0.0, 10.0, 8.0));
        let p = v.to_screen(rect, 2.0, 3.0);
        let back = v.to_map(rect, p);
        assert!((back[0] - 2.0).abs() < 1e-4 && (back[1] - 3.0).abs() < 1e-4);
        assert!(v.to_screen(rect, 0.0, 1.0).y < v.to_screen(rect, 0.0, 0.0).y);
        let anchor = Pos2::new(100.0, 100.0);
        let under = v.to_map(rect, anchor);
        v.zoom_at(rect, anchor, 2.0);
        let still = v.to_map(rect, anchor);
        assert!((under[0] - still[0]).abs() < 1e-3 && (under[1] - still[1]).abs() < 1e-3);
    }
}
