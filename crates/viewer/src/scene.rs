//! The two map panels: the true world (left) and the selected filter's estimate (right).

use crate::event::UserEvent;
use crate::map_image::MapImage;
use crate::snapshot::{PointM, ShapeView, Snapshot};
use crate::state::{ObstacleDrag, View2d, ViewerState};
use egui::{Align2, Color32, FontId, Painter, Pos2, Rect, Response, Sense, Shape, Stroke, TextureOptions, Ui, Vec2};
use slam_core::Pose2;

/// The true path.
pub const TRUE_PATH: Color32 = Color32::from_rgb(220, 40, 40);
/// The estimated path and pose.
pub const ESTIMATE: Color32 = Color32::from_rgb(30, 90, 230);
/// Particles.
pub const PARTICLE: Color32 = Color32::from_rgb(0, 160, 190);
/// Dead reckoning.
pub const DEAD_RECKONING: Color32 = Color32::from_rgb(130, 130, 130);
/// Frontier cells.
pub const FRONTIER: Color32 = Color32::from_rgb(210, 0, 210);
/// The planned path and goal.
pub const PLAN: Color32 = Color32::from_rgb(20, 170, 60);
/// Movable obstacles.
pub const OBSTACLE: Color32 = Color32::from_rgb(235, 140, 20);
/// Closed doors.
pub const DOOR_CLOSED: Color32 = Color32::from_rgb(150, 80, 20);
/// Open doors.
pub const DOOR_OPEN: Color32 = Color32::from_rgb(40, 170, 70);

/// Distance (metres) within which a click picks a door or an obstacle, at least.
const PICK_MIN_M: f64 = 0.05;
/// Pick distance in screen points.
const PICK_POINTS: f32 = 6.0;
/// Most points drawn along one polyline; longer paths are thinned.
const MAX_POLYLINE_POINTS: usize = 4000;

/// A painter with its panel's view.
struct Canvas<'a> {
    painter: &'a Painter,
    rect: Rect,
    view: View2d,
}

impl Canvas<'_> {
    fn pt(&self, x_m: f64, y_m: f64) -> Pos2 {
        self.view.to_screen(self.rect, x_m, y_m)
    }

    fn len(&self, m: f64) -> f32 {
        m as f32 * self.view.points_per_m
    }

    fn image(&self, texture: &egui::TextureHandle, image: &MapImage) {
        let (x0, y0, x1, y1) = image.bounds_m();
        let r = Rect::from_two_pos(self.pt(x0, y1), self.pt(x1, y0));
        self.painter.image(texture.id(), r, Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)), Color32::WHITE);
    }

    fn polyline(&self, points: &[PointM], stroke: Stroke) {
        if points.len() < 2 {
            return;
        }
        let every = points.len().div_ceil(MAX_POLYLINE_POINTS).max(1);
        let mut pts: Vec<Pos2> = points.iter().step_by(every).map(|p| self.pt(p[0], p[1])).collect();
        if let Some(last) = points.last() {
            pts.push(self.pt(last[0], last[1]));
        }
        self.painter.add(Shape::line(pts, stroke));
    }

    fn dashed(&self, points: &[PointM], stroke: Stroke) {
        if points.len() < 2 {
            return;
        }
        let every = points.len().div_ceil(MAX_POLYLINE_POINTS).max(1);
        let pts: Vec<Pos2> = points.iter().step_by(every).map(|p| self.pt(p[0], p[1])).collect();
        self.painter.extend(Shape::dashed_line(&pts, stroke, 6.0, 4.0));
    }

    fn robot(&self, pose: &Pose2, radius_m: f64, fill: Color32, stroke: Stroke) {
        let c = self.pt(pose.x_m, pose.y_m);
        let r = self.len(radius_m).max(4.0);
        self.painter.circle(c, r, fill, stroke);
        let (s, co) = pose.yaw_rad.sin_cos();
        let tip = c + Vec2::new(co as f32, -(s as f32)) * r * 1.6;
        self.painter.line_segment([c, tip], Stroke::new(2.0, stroke.color));
    }

    fn shape(&self, shape: &ShapeView, fill: Color32, stroke: Stroke) {
        match *shape {
            ShapeView::Segment { x0_m, y0_m, x1_m, y1_m, thickness_m } => {
                let width = self.len(thickness_m).max(2.0);
                self.painter.line_segment([self.pt(x0_m, y0_m), self.pt(x1_m, y1_m)], Stroke::new(width, fill));
            }
            ShapeView::Box { x_min_m, y_min_m, x_max_m, y_max_m } => {
                let r = Rect::from_two_pos(self.pt(x_min_m, y_min_m), self.pt(x_max_m, y_max_m));
                self.painter.rect(r, 0.0, fill, stroke, egui::StrokeKind::Inside);
            }
            ShapeView::Circle { x_m, y_m, radius_m } => {
                self.painter.circle(self.pt(x_m, y_m), self.len(radius_m), fill, stroke);
            }
        }
    }

    /// A scale bar of a round length (1, 2 or 5 times a power of ten metres) near 100 points.
    fn scale_bar(&self, text_color: Color32) {
        let target_m = 100.0 / f64::from(self.view.points_per_m);
        let pow = 10f64.powf(target_m.log10().floor());
        let length_m = [1.0, 2.0, 5.0, 10.0].into_iter().map(|k| k * pow).rfind(|l| *l <= target_m).unwrap_or(pow);
        let px = self.len(length_m);
        let left = self.rect.left_bottom() + Vec2::new(12.0, -14.0);
        let right = left + Vec2::new(px, 0.0);
        let backing = Rect::from_min_max(left - Vec2::new(6.0, 22.0), right + Vec2::new(6.0, 6.0));
        self.painter.rect_filled(backing, 3.0, Color32::from_black_alpha(150));
        let stroke = Stroke::new(2.0, text_color);
        self.painter.line_segment([left, right], stroke);
        self.painter.line_segment([left, left - Vec2::new(0.0, 5.0)], stroke);
        self.painter.line_segment([right, right - Vec2::new(0.0, 5.0)], stroke);
        let label = if length_m >= 1.0 { format!("{length_m:.0} m") } else { format!("{:.0} cm", length_m * 100.0) };
        self.painter.text(
            Pos2::new(0.5 * (left.x + right.x), left.y - 4.0),
            Align2::CENTER_BOTTOM,
            label,
            FontId::proportional(12.0),
            text_color,
        );
    }

    fn caption(&self, lines: &[(&str, Color32)]) {
        let galleys: Vec<_> = lines
            .iter()
            .map(|(text, color)| self.painter.layout_no_wrap(text.to_string(), FontId::proportional(12.0), *color))
            .collect();
        let width = galleys.iter().map(|g| g.size().x).fold(0.0, f32::max);
        let height: f32 = galleys.iter().map(|g| g.size().y + 1.0).sum();
        let top_right = self.rect.right_top() + Vec2::new(-8.0, 6.0);
        let backing = Rect::from_min_max(top_right - Vec2::new(width, 0.0), top_right + Vec2::new(0.0, height));
        self.painter.rect_filled(backing.expand(4.0), 3.0, Color32::from_black_alpha(150));
        let mut y = top_right.y;
        for g in galleys {
            let size = g.size();
            self.painter.galley(Pos2::new(top_right.x - size.x, y), g, Color32::WHITE);
            y += size.y + 1.0;
        }
    }
}

/// Handles pan (drag), zoom (scroll or pinch) and re-fit (double-click) for one panel.
fn navigate(ui: &Ui, response: &Response, view: &mut View2d, bounds: Option<(f64, f64, f64, f64)>, pan: bool) {
    let rect = response.rect;
    if (!view.fitted || response.double_clicked())
        && let Some(b) = bounds
    {
        view.fit(rect, b);
    }
    if pan && response.dragged_by(egui::PointerButton::Primary) {
        view.pan(response.drag_delta());
    }
    if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
        view.pan(response.drag_delta());
    }
    if response.hovered() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta().y, i.zoom_delta()));
        let factor = (scroll * 0.003).exp() * zoom;
        if (factor - 1.0).abs() > 1e-4
            && let Some(anchor) = response.hover_pos()
        {
            view.zoom_at(rect, anchor, factor);
        }
    }
}

/// The part of the map frame worth showing at first: the world, else the map, else the pose.
fn scene_bounds(snapshot: &Snapshot, map: Option<&MapImage>) -> Option<(f64, f64, f64, f64)> {
    if let Some(img) = snapshot.world.image.as_deref() {
        return Some(img.bounds_m());
    }
    if let Some(img) = map {
        return Some(img.bounds_m());
    }
    snapshot
        .true_pose
        .or_else(|| snapshot.filters.first().map(|f| f.estimate))
        .map(|p| (p.x_m - 2.0, p.y_m - 2.0, p.x_m + 2.0, p.y_m + 2.0))
}

fn texture<'t>(
    ui: &Ui,
    slot: &'t mut Option<(usize, u64, egui::TextureHandle)>,
    key: usize,
    image: &MapImage,
) -> &'t egui::TextureHandle {
    let stale = !matches!(slot, Some((k, r, _)) if *k == key && *r == image.revision);
    if stale {
        let color = egui::ColorImage::from_rgba_unmultiplied([image.width, image.height], &image.rgba);
        let handle = ui.ctx().load_texture(format!("map-{key}"), color, TextureOptions::NEAREST);
        *slot = Some((key, image.revision, handle));
    }
    &slot.as_ref().expect("just filled").2
}

fn background(painter: &Painter, rect: Rect) -> Color32 {
    painter.rect_filled(rect, 0.0, Color32::from_gray(60));
    Color32::from_gray(235)
}

/// The world panel: truth, doors and obstacles (click a door to toggle it, drag an obstacle to
/// move it; not in a replay), the true path, the sonar cones with their readings.
pub fn world_panel(ui: &mut Ui, snapshot: &Snapshot, state: &mut ViewerState, events: &mut Vec<UserEvent>) {
    ui.label(egui::RichText::new("World (truth)").strong());
    let size = ui.available_size();
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "World panel"));
    let rect = response.rect;
    state.world_rect = Some(rect);
    let bounds = scene_bounds(snapshot, None);
    let editable = !snapshot.is_replay();
    let grabbing = editable && (state.drag.is_some() || grabs_obstacle(ui, &response, snapshot, state));
    navigate(ui, &response, &mut state.world_view, bounds, !grabbing);
    let view = state.world_view;
    let canvas = Canvas { painter: &painter, rect, view };
    let ink = background(&painter, rect);

    // Obstacle dragging: pick on press, follow the pointer, report on release.
    let pick_m = |view: &View2d| (f64::from(PICK_POINTS / view.points_per_m)).max(PICK_MIN_M);
    if editable
        && response.drag_started_by(egui::PointerButton::Primary)
        && let Some(pos) = ui.input(|i| i.pointer.press_origin())
    {
        let [x, y] = view.to_map(rect, pos);
        if let Some(ob) = snapshot.world.obstacles.iter().find(|o| o.shape.distance_m(x, y) <= pick_m(&view)) {
            let [cx, cy] = ob.shape.center_m();
            state.drag = Some(ObstacleDrag { id: ob.id.clone(), center_m: [cx, cy], grab_offset_m: [cx - x, cy - y] });
        }
    }
    if let Some(drag) = &mut state.drag
        && let Some(pos) = response.interact_pointer_pos()
    {
        let [x, y] = view.to_map(rect, pos);
        drag.center_m = [x + drag.grab_offset_m[0], y + drag.grab_offset_m[1]];
    }
    if response.drag_stopped()
        && let Some(drag) = state.drag.take()
    {
        events.push(UserEvent::MoveObstacle { id: drag.id, x_m: drag.center_m[0], y_m: drag.center_m[1] });
    }
    if editable
        && response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let [x, y] = view.to_map(rect, pos);
        if let Some(door) = snapshot.world.doors.iter().find(|d| d.shape.distance_m(x, y) <= pick_m(&view)) {
            events.push(UserEvent::ToggleDoor(door.id.clone()));
        }
    }

    if let Some(img) = snapshot.world.image.as_deref() {
        let handle = texture(ui, &mut state.textures.world, 0, img).clone();
        canvas.image(&handle, img);
    }
    for door in &snapshot.world.doors {
        if door.open {
            if let ShapeView::Segment { x0_m, y0_m, x1_m, y1_m, .. } = door.shape {
                canvas.dashed(&[[x0_m, y0_m], [x1_m, y1_m]], Stroke::new(2.0, DOOR_OPEN));
            } else {
                canvas.shape(&door.shape, Color32::TRANSPARENT, Stroke::new(2.0, DOOR_OPEN));
            }
        } else {
            canvas.shape(&door.shape, DOOR_CLOSED, Stroke::new(1.0, DOOR_CLOSED));
        }
    }
    for ob in &snapshot.world.obstacles {
        canvas.shape(&ob.shape, OBSTACLE, Stroke::new(1.0, Color32::from_rgb(120, 60, 0)));
        if let Some(drag) = state.drag.as_ref().filter(|d| d.id == ob.id) {
            let ghost = ob.shape.centred_at(drag.center_m[0], drag.center_m[1]);
            canvas.shape(&ghost, OBSTACLE.gamma_multiply(0.4), Stroke::new(1.5, OBSTACLE));
        }
    }
    canvas.polyline(&snapshot.true_path, Stroke::new(2.0, TRUE_PATH));
    for sonar in &snapshot.sonars {
        draw_cone(&canvas, sonar);
    }
    if let Some(pose) = snapshot.true_pose {
        canvas.robot(&pose, snapshot.robot_radius_m, TRUE_PATH.gamma_multiply(0.5), Stroke::new(1.5, TRUE_PATH));
    }
    canvas.scale_bar(ink);
    canvas.caption(&[("true path", TRUE_PATH), ("sonar cones and readings", Color32::from_rgb(240, 200, 40))]);
}

fn grabs_obstacle(ui: &Ui, response: &Response, snapshot: &Snapshot, state: &ViewerState) -> bool {
    let Some(pos) = ui.input(|i| i.pointer.press_origin()).filter(|_| response.drag_started()) else {
        return false;
    };
    let view = state.world_view;
    let [x, y] = view.to_map(response.rect, pos);
    let pick = (f64::from(PICK_POINTS / view.points_per_m)).max(PICK_MIN_M);
    snapshot.world.obstacles.iter().any(|o| o.shape.distance_m(x, y) <= pick)
}

fn draw_cone(canvas: &Canvas<'_>, sonar: &crate::snapshot::SonarView) {
    let p = sonar.world_from_sensor;
    let (range, echo) = match sonar.range_m {
        Some(r) => (r.min(sonar.max_range_m), true),
        None => (sonar.max_range_m, false),
    };
    let apex = canvas.pt(p.x_m, p.y_m);
    const ARC_POINTS: usize = 12;
    let arc: Vec<Pos2> = (0..=ARC_POINTS)
        .map(|k| {
            let a = p.yaw_rad - sonar.half_opening_rad + 2.0 * sonar.half_opening_rad * k as f64 / ARC_POINTS as f64;
            canvas.pt(p.x_m + range * a.cos(), p.y_m + range * a.sin())
        })
        .collect();
    let (fill, edge) = if echo {
        (Color32::from_rgba_unmultiplied(255, 210, 40, 70), Color32::from_rgb(240, 170, 0))
    } else {
        (Color32::from_rgba_unmultiplied(255, 210, 40, 22), Color32::from_rgba_unmultiplied(240, 170, 0, 90))
    };
    let mut fan = vec![apex];
    fan.extend(arc.iter().copied());
    // The fan is convex (the opening is below 180 degrees).
    canvas.painter.add(Shape::convex_polygon(fan, fill, Stroke::NONE));
    if echo {
        canvas.painter.add(Shape::line(arc.clone(), Stroke::new(2.5, edge)));
    }
    let mid = arc[ARC_POINTS / 2];
    let label = match sonar.range_m {
        Some(r) => format!("{r:.2} m"),
        None => "no echo".to_string(),
    };
    let dir = (mid - apex).normalized();
    let galley = canvas.painter.layout_no_wrap(label, FontId::proportional(11.0), Color32::from_rgb(255, 225, 120));
    let at = Rect::from_center_size(mid + dir * 14.0, galley.size());
    canvas.painter.rect_filled(at.expand(2.0), 2.0, Color32::from_black_alpha(170));
    canvas.painter.galley(at.min, galley, Color32::WHITE);
}

/// The map panel: the selected filter's best map, its particles, the estimated and true paths,
/// dead reckoning, frontiers and the planned path. A click sends the crawler to the point (not in a
/// replay).
pub fn map_panel(ui: &mut Ui, snapshot: &Snapshot, state: &mut ViewerState, events: &mut Vec<UserEvent>) {
    let selected = state.selected_filter.min(snapshot.filters.len().saturating_sub(1));
    let filter = snapshot.filters.get(selected);
    let title = match filter {
        Some(f) => format!("Map: {} (best particle)", f.name),
        None => "Map (no filter)".to_string(),
    };
    ui.label(egui::RichText::new(title).strong());
    let size = ui.available_size();
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Map panel"));
    let rect = response.rect;
    state.map_rect = Some(rect);
    let map = filter.and_then(|f| f.map.as_deref());
    navigate(ui, &response, &mut state.map_view, scene_bounds(snapshot, map), true);
    let view = state.map_view;
    let canvas = Canvas { painter: &painter, rect, view };
    let ink = background(&painter, rect);

    if !snapshot.is_replay()
        && response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let [x_m, y_m] = view.to_map(rect, pos);
        events.push(UserEvent::GoTo { x_m, y_m });
    }
    if let Some(img) = map {
        let handle = texture(ui, &mut state.textures.map, selected, img).clone();
        canvas.image(&handle, img);
    }
    let e = &snapshot.exploration;
    let dot = (canvas.len(0.02)).clamp(1.0, 3.0);
    for f in &e.frontiers {
        canvas.painter.circle_filled(canvas.pt(f[0], f[1]), dot, FRONTIER);
    }
    canvas.polyline(&e.planned_path, Stroke::new(2.0, PLAN));
    if let Some(g) = e.goal {
        let c = canvas.pt(g[0], g[1]);
        let s = Stroke::new(2.0, PLAN);
        canvas.painter.line_segment([c - Vec2::splat(6.0), c + Vec2::splat(6.0)], s);
        canvas.painter.line_segment([c + Vec2::new(-6.0, 6.0), c + Vec2::new(6.0, -6.0)], s);
    }
    canvas.dashed(&snapshot.dead_reckoning_path, Stroke::new(1.5, DEAD_RECKONING));
    canvas.polyline(&snapshot.true_path, Stroke::new(2.0, TRUE_PATH));
    if let Some(f) = filter {
        canvas.polyline(&f.path, Stroke::new(2.0, ESTIMATE));
        for p in &f.particles {
            canvas.painter.circle_filled(canvas.pt(p.x_m, p.y_m), 1.5, PARTICLE);
        }
        canvas.robot(&f.estimate, snapshot.robot_radius_m, ESTIMATE.gamma_multiply(0.35), Stroke::new(1.5, ESTIMATE));
    }
    if let Some(pose) = snapshot.true_pose {
        canvas.robot(&pose, snapshot.robot_radius_m, Color32::TRANSPARENT, Stroke::new(1.5, TRUE_PATH));
    }
    canvas.scale_bar(ink);
    let mut legend = vec![("true path", TRUE_PATH), ("estimate", ESTIMATE), ("particles", PARTICLE)];
    if !snapshot.dead_reckoning_path.is_empty() {
        legend.push(("dead reckoning", DEAD_RECKONING));
    }
    if !e.frontiers.is_empty() || !e.planned_path.is_empty() {
        legend.push(("frontiers", FRONTIER));
        legend.push(("planned path", PLAN));
    }
    canvas.caption(&legend);
}
