//! The native world format (`worlds/*.toml`); see `worlds/README.md` for a commented example.
//!
//! Walls are given as shapes in metres in the world frame (REP-103: x right/forward, y up/left):
//! `[[segments]]`, `[[polylines]]`, `[[boxes]]` (filled or outline), `[[circles]]`; `[[doors]]` are
//! segments that can be opened at run time and `[[movable]]` are boxes or circles with an id. The
//! raster covers the bounding box of everything plus `margin_m`. Unknown keys are errors, and
//! every error names the file, line and column.

use crate::error::{SimError, line_col};
use crate::shapes::Shape;
use crate::trajectory::Trajectory;
use crate::world::{CellBounds, CellKind, World, WorldSource};
use serde::Deserialize;
use slam_core::{CrawlerGeometry, Pose2, SonarMount};
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Largest raster a TOML world may ask for, in cells.
const MAX_CELLS: usize = 64_000_000;

#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct WorldSpec {
    /// Display name; defaults to the file stem.
    name: Option<String>,
    /// Raster resolution in metres (default 0.05).
    resolution_m: f64,
    /// Map resolution recommended to the filter in metres (default: `resolution_m`).
    map_resolution_m: Option<f64>,
    /// Thickness of walls that do not give their own, in metres (default 0.05).
    wall_thickness_m: f64,
    /// Free space added around the geometry's bounding box, in metres (default 0.2).
    margin_m: f64,
    start: Option<StartSpec>,
    /// Trajectory file, relative to the TOML file.
    trajectory: Option<String>,
    /// Inline trajectory text (same format as a `.traj` file).
    trajectory_text: Option<String>,
    crawler: Option<CrawlerSpec>,
    segments: Vec<Spanned<SegmentSpec>>,
    polylines: Vec<Spanned<PolylineSpec>>,
    boxes: Vec<Spanned<BoxSpec>>,
    circles: Vec<Spanned<CircleSpec>>,
    doors: Vec<Spanned<DoorSpec>>,
    movable: Vec<Spanned<MovableSpec>>,
}

impl Default for WorldSpec {
    fn default() -> Self {
        Self {
            name: None,
            resolution_m: 0.05,
            map_resolution_m: None,
            wall_thickness_m: 0.05,
            margin_m: 0.2,
            start: None,
            trajectory: None,
            trajectory_text: None,
            crawler: None,
            segments: Vec::new(),
            polylines: Vec::new(),
            boxes: Vec::new(),
            circles: Vec::new(),
            doors: Vec::new(),
            movable: Vec::new(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StartSpec {
    x_m: f64,
    y_m: f64,
    #[serde(default)]
    yaw_deg: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CrawlerSpec {
    radius_m: Option<f64>,
    sonars: Option<Vec<SonarMount>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentSpec {
    from_m: [f64; 2],
    to_m: [f64; 2],
    thickness_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolylineSpec {
    points_m: Vec<[f64; 2]>,
    #[serde(default)]
    closed: bool,
    thickness_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxSpec {
    min_m: Option<[f64; 2]>,
    max_m: Option<[f64; 2]>,
    center_m: Option<[f64; 2]>,
    size_m: Option<[f64; 2]>,
    #[serde(default = "yes")]
    filled: bool,
    thickness_m: Option<f64>,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CircleSpec {
    center_m: [f64; 2],
    radius_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DoorSpec {
    id: String,
    from_m: [f64; 2],
    to_m: [f64; 2],
    thickness_m: Option<f64>,
    #[serde(default)]
    open: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MovableSpec {
    id: String,
    center_m: [f64; 2],
    size_m: Option<[f64; 2]>,
    radius_m: Option<f64>,
}

/// Where an item sits in the text, for messages: "line L".
struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Ctx<'_> {
    fn at(&self, span: std::ops::Range<usize>, message: String) -> SimError {
        let (line, column) = line_col(self.text, span.start);
        SimError::Parse { path: self.path.to_owned(), line, column, message }
    }
}

fn segment(a: [f64; 2], b: [f64; 2], thickness_m: f64) -> Shape {
    Shape::Segment { x0_m: a[0], y0_m: a[1], x1_m: b[0], y1_m: b[1], thickness_m }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Reads a trajectory named in a world file: returns its text and the path for messages.
pub(crate) type TrajectoryResolver<'a> = &'a dyn Fn(&str) -> Result<(String, PathBuf), SimError>;

/// Parses a native world. `path` is used for messages; `resolve` loads `trajectory = "..."`.
pub(crate) fn parse_world(
    text: &str,
    path: &Path,
    default_name: &str,
    resolve: TrajectoryResolver<'_>,
) -> Result<World, SimError> {
    let spec: WorldSpec = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
        SimError::Parse { path: path.to_owned(), line, column, message: e.message().trim().to_owned() }
    })?;
    let ctx = Ctx { text, path };
    let invalid = |message: String| SimError::Invalid { path: path.to_owned(), message };
    let res = spec.resolution_m;
    if !(res.is_finite() && res > 0.0) {
        return Err(invalid(format!("resolution_m must be positive, got {res}")));
    }
    let thickness = |t: Option<f64>, span: &std::ops::Range<usize>| {
        let t = t.unwrap_or(spec.wall_thickness_m);
        if t.is_finite() && t >= 0.0 {
            Ok(t)
        } else {
            Err(ctx.at(span.clone(), format!("thickness_m must be >= 0, got {t}")))
        }
    };

    let mut walls: Vec<Shape> = Vec::new();
    for s in &spec.segments {
        let (span, v) = (s.span(), s.get_ref());
        if !finite(&[v.from_m[0], v.from_m[1], v.to_m[0], v.to_m[1]]) {
            return Err(ctx.at(span, "segment coordinates must be finite".into()));
        }
        walls.push(segment(v.from_m, v.to_m, thickness(v.thickness_m, &span)?));
    }
    for p in &spec.polylines {
        let (span, v) = (p.span(), p.get_ref());
        if v.points_m.len() < 2 || !v.points_m.iter().all(|q| finite(q)) {
            return Err(ctx.at(span, "a polyline needs at least 2 finite points".into()));
        }
        let t = thickness(v.thickness_m, &span)?;
        for w in v.points_m.windows(2) {
            walls.push(segment(w[0], w[1], t));
        }
        if v.closed {
            walls.push(segment(v.points_m[v.points_m.len() - 1], v.points_m[0], t));
        }
    }
    for b in &spec.boxes {
        let (span, v) = (b.span(), b.get_ref());
        let (lo, hi) = match (v.min_m, v.max_m, v.center_m, v.size_m) {
            (Some(lo), Some(hi), None, None) => (lo, hi),
            (None, None, Some(c), Some(s)) => {
                ([c[0] - 0.5 * s[0], c[1] - 0.5 * s[1]], [c[0] + 0.5 * s[0], c[1] + 0.5 * s[1]])
            }
            _ => {
                return Err(ctx.at(span, "a box needs either `min_m` and `max_m`, or `center_m` and `size_m`".into()));
            }
        };
        if !finite(&[lo[0], lo[1], hi[0], hi[1]]) || lo[0] > hi[0] || lo[1] > hi[1] {
            return Err(ctx.at(span, "a box needs finite min_m <= max_m".into()));
        }
        if v.filled {
            walls.push(Shape::Box { x_min_m: lo[0], y_min_m: lo[1], x_max_m: hi[0], y_max_m: hi[1] });
        } else {
            let t = thickness(v.thickness_m, &span)?;
            let c = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
            for i in 0..4 {
                walls.push(segment(c[i], c[(i + 1) % 4], t));
            }
        }
    }
    for c in &spec.circles {
        let (span, v) = (c.span(), c.get_ref());
        if !finite(&[v.center_m[0], v.center_m[1], v.radius_m]) || v.radius_m <= 0.0 {
            return Err(ctx.at(span, "a circle needs a finite centre and radius_m > 0".into()));
        }
        walls.push(Shape::Circle { x_m: v.center_m[0], y_m: v.center_m[1], radius_m: v.radius_m });
    }
    let mut doors = Vec::new();
    for d in &spec.doors {
        let (span, v) = (d.span(), d.get_ref());
        if !finite(&[v.from_m[0], v.from_m[1], v.to_m[0], v.to_m[1]]) {
            return Err(ctx.at(span, "door coordinates must be finite".into()));
        }
        if doors.iter().any(|(id, _, _)| id == &v.id) {
            return Err(ctx.at(span, format!("duplicate door id `{}`", v.id)));
        }
        let t = thickness(v.thickness_m, &span)?;
        doors.push((v.id.clone(), segment(v.from_m, v.to_m, t), v.open));
    }
    let mut movables = Vec::new();
    for m in &spec.movable {
        let (span, v) = (m.span(), m.get_ref());
        let [x, y] = v.center_m;
        let shape = match (v.size_m, v.radius_m) {
            (Some([w, h]), None) if finite(&[x, y, w, h]) && w > 0.0 && h > 0.0 => {
                Shape::Box { x_min_m: x - 0.5 * w, y_min_m: y - 0.5 * h, x_max_m: x + 0.5 * w, y_max_m: y + 0.5 * h }
            }
            (None, Some(r)) if finite(&[x, y, r]) && r > 0.0 => Shape::Circle { x_m: x, y_m: y, radius_m: r },
            _ => {
                return Err(ctx.at(
                    span,
                    "a movable obstacle needs a finite centre_m and either a positive `size_m` (box) or `radius_m` (circle)".into(),
                ));
            }
        };
        if movables.iter().any(|(id, _)| id == &v.id) {
            return Err(ctx.at(span, format!("duplicate movable id `{}`", v.id)));
        }
        movables.push((v.id.clone(), shape));
    }
    let start = match &spec.start {
        Some(s) if finite(&[s.x_m, s.y_m, s.yaw_deg]) => Some(Pose2::new(s.x_m, s.y_m, s.yaw_deg.to_radians())),
        Some(_) => return Err(invalid("[start] must be finite".into())),
        None => None,
    };

    // Bounds of everything, plus the margin.
    let mut bb = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut grow = |b: (f64, f64, f64, f64)| {
        bb = (bb.0.min(b.0), bb.1.min(b.1), bb.2.max(b.2), bb.3.max(b.3));
    };
    for s in walls.iter().chain(doors.iter().map(|d| &d.1)).chain(movables.iter().map(|m| &m.1)) {
        grow(s.bounds_m());
    }
    if let Some(p) = start {
        grow((p.x_m, p.y_m, p.x_m, p.y_m));
    }
    if !bb.0.is_finite() {
        bb = (0.0, 0.0, 0.0, 0.0);
    }
    let margin = if spec.margin_m.is_finite() { spec.margin_m.max(0.0) } else { 0.0 } + res;
    // Check the size in metres first, so that absurd coordinates cannot overflow cell indices.
    let (wm, hm) = (bb.2 - bb.0 + 2.0 * margin, bb.3 - bb.1 + 2.0 * margin);
    let limit_m = 1e6;
    if bb.0.abs().max(bb.1.abs()).max(bb.2.abs()).max(bb.3.abs()) > limit_m
        || (wm / res + 2.0) * (hm / res + 2.0) > MAX_CELLS as f64
    {
        return Err(invalid(format!(
            "the world spans {wm:.1} m x {hm:.1} m, more than {MAX_CELLS} cells at {res} m (or beyond {limit_m} m)"
        )));
    }
    let geometry = slam_core::CellGeometry::new(res);
    let lo = geometry.cell_of(bb.0 - margin, bb.1 - margin);
    let hi = geometry.cell_of(bb.2 + margin, bb.3 + margin);
    let (width, height) = ((hi.ix - lo.ix + 1) as usize, (hi.iy - lo.iy + 1) as usize);
    if width.saturating_mul(height) > MAX_CELLS {
        return Err(invalid(format!("the world needs {width} x {height} cells at {res} m, more than {MAX_CELLS}")));
    }
    let bounds = CellBounds { min: lo, width, height };
    let mut world = World::new_filled(res, bounds, CellKind::Free);
    world.name = spec.name.clone().unwrap_or_else(|| default_name.to_owned());
    world.source = WorldSource::Native;
    world.start = start;
    world.recommended_map_resolution_m = spec.map_resolution_m.unwrap_or(res);
    let cells: Vec<_> = walls.iter().flat_map(|s| s.cells(world.geometry())).collect();
    world.set_kinds(cells, CellKind::Occupied);
    for (id, shape, open) in doors {
        world.add_door(id, shape, open);
    }
    for (id, shape) in movables {
        world.add_movable(id, shape);
    }
    world.crawler = spec.crawler.as_ref().map(crawler_geometry).transpose().map_err(invalid)?;
    world.trajectory = match (&spec.trajectory, &spec.trajectory_text) {
        (Some(_), Some(_)) => {
            return Err(invalid("give either `trajectory` or `trajectory_text`, not both".into()));
        }
        (Some(file), None) => {
            let (text, tpath) = resolve(file)?;
            Some(Trajectory::parse(&text, &tpath)?)
        }
        (None, Some(t)) => Some(Trajectory::parse(t, &path.with_extension("toml#trajectory_text"))?),
        (None, None) => None,
    };
    Ok(world)
}

/// The crawler override: a radius re-mounts the default four sonars on the new body unless the
/// sonars are given explicitly.
fn crawler_geometry(spec: &CrawlerSpec) -> Result<CrawlerGeometry, String> {
    let mut g = CrawlerGeometry::default();
    if let Some(r) = spec.radius_m {
        if !(r.is_finite() && r > 0.0) {
            return Err(format!("[crawler] radius_m must be positive, got {r}"));
        }
        for s in &mut g.sonars {
            let yaw = s.robot_from_sensor.yaw_rad;
            s.robot_from_sensor = Pose2::new(r * yaw.cos(), r * yaw.sin(), yaw);
        }
        g.radius_m = r;
    }
    if let Some(s) = &spec.sonars {
        g.sonars = s.clone();
    }
    Ok(g)
}

/// Loads a native world from a file; a `trajectory` is read relative to the file's folder.
pub(crate) fn load_world(path: &Path) -> Result<World, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io { path: path.to_owned(), source })?;
    let base = path.parent().unwrap_or(Path::new(".")).to_owned();
    let stem = path.file_stem().map_or("world".into(), |s| s.to_string_lossy().into_owned());
    parse_world(&text, path, &stem, &|f| read_relative(&base, f))
}

/// Reads `file` relative to `base`.
pub(crate) fn read_relative(base: &Path, file: &str) -> Result<(String, PathBuf), SimError> {
    let p = base.join(file);
    let text = std::fs::read_to_string(&p).map_err(|source| SimError::Io { path: p.clone(), source })?;
    Ok((text, p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::Cell;

    fn parse(text: &str) -> Result<World, SimError> {
        parse_world(text, Path::new("w.toml"), "w", &|f| {
            Err(SimError::Invalid { path: f.into(), message: "no files in tests".into() })
        })
    }

    #[test]
    fn tiny_world_cell_by_cell() {
        let w = parse(
            "resolution_m = 0.1\nmargin_m = 0.0\n[[segments]]\nfrom_m = [0.05, 0.05]\nto_m = [0.25, 0.05]\nthickness_m = 0.02\n[[boxes]]\nmin_m = [0.0, 0.3]\nmax_m = [0.2, 0.4]\n",
        )
        .unwrap();
        let occ: Vec<Cell> = w.occupied_cells().filter(|c| w.kind(*c) == CellKind::Occupied).collect();
        assert_eq!(occ, vec![Cell::new(0, 0), Cell::new(1, 0), Cell::new(2, 0), Cell::new(0, 3), Cell::new(1, 3)]);
        assert_eq!(w.bounds().min, Cell::new(-1, -1));
    }

    #[test]
    fn outline_box_door_movable_start_inline_trajectory() {
        let w = parse(
            "name = \"t\"\nresolution_m = 0.1\nwall_thickness_m = 0.0\ntrajectory_text = \"2x 0.1 0 0\"\n[start]\nx_m = 0.5\ny_m = 0.5\nyaw_deg = 90\n[[boxes]]\nmin_m = [0, 0]\nmax_m = [1, 1]\nfilled = false\n[[doors]]\nid = \"d\"\nfrom_m = [0.3, 0.0]\nto_m = [0.3, 1.0]\n[[movable]]\nid = \"m\"\ncenter_m = [0.75, 0.75]\nradius_m = 0.04\n",
        )
        .unwrap();
        assert_eq!(w.name, "t");
        assert!((w.start.unwrap().yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(w.trajectory.as_ref().unwrap().len(), 2);
        assert!(w.is_occupied_at(0.55, 0.0) && w.is_occupied_at(0.55, -0.05));
        assert!(!w.is_occupied_at(0.55, 0.55));
        assert!(w.is_occupied_at(0.3, 0.5) && w.is_occupied_at(0.75, 0.75));
    }

    #[test]
    fn crawler_override_remounts_sonars() {
        let w = parse("[crawler]\nradius_m = 0.05\n").unwrap();
        let g = w.crawler.unwrap();
        assert_eq!(g.radius_m, 0.05);
        assert_eq!(g.sonars.len(), 4);
        assert!((g.sonars[1].robot_from_sensor.y_m - 0.05).abs() < 1e-12);
        assert!(parse("[crawler]\nradius_m = -1.0\n").is_err());
    }

    #[test]
    fn errors_have_line_and_column() {
        let e = parse("resolution_m = 0.1\n\n[[segments]]\nfrom_m = [0, 0]\nto_m = [1, 0]\nthick = 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("w.toml:6:1:") && e.contains("thick"), "{e}");
        let e = parse("resolution_m = \"fine\"\n").unwrap_err().to_string();
        assert!(e.starts_with("w.toml:1:16:"), "{e}");
        let e = parse("resolution_m = 0.1\n[[boxes]]\nmin_m = [0, 0]\n").unwrap_err().to_string();
        assert!(e.starts_with("w.toml:2:") && e.contains("box needs"), "{e}");
        let e = parse("resolution_m = 0.01\n[[segments]]\nfrom_m = [-1e12, 0]\nto_m = [1e12, 0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("more than"), "{e}");
        let e = parse("resolution_m = -1\n").unwrap_err().to_string();
        assert!(e.contains("resolution_m must be positive"), "{e}");
        let e = parse("trajectory_text = \"0 0\"\n").unwrap_err().to_string();
        assert!(e.contains(":1:1: expected"), "{e}");
    }
}
