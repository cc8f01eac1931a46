//! The true world: an occupancy raster with doors and movable obstacles, plus its metadata.
//!
//! The raster is anchored at the world origin exactly like the filter's grids
//! ([`CellGeometry`]): cell `(ix, iy)` covers `[ix*res, (ix+1)*res) x [iy*res, (iy+1)*res)`. It
//! spans a rectangle of cells ([`World::bounds`]); everything outside it reads as solid, so the
//! crawler can never leave the world. Each cell has a static kind ([`CellKind`]): free, occupied, or
//! unknown (never observed in a map_server map, solid for the simulation). Closed doors and movable
//! obstacles are layered on top and can change at run time.

use crate::error::SimError;
use crate::shapes::Shape;
use crate::trajectory::Trajectory;
use slam_core::{Cell, CellGeometry, CrawlerGeometry, Pose2};

/// What a cell of the static map holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellKind {
    /// Genuinely free space.
    Free,
    /// A wall or other fixed obstacle.
    Occupied,
    /// Never observed (map_server "unknown"); solid for the simulation.
    Unknown,
}

/// A door: a wall segment that can be opened and closed at run time.
#[derive(Debug, Clone, PartialEq)]
pub struct Door {
    /// The door's id, unique in its world.
    pub id: String,
    /// The door leaf as a shape (usually a [`Shape::Segment`]).
    pub shape: Shape,
    /// Whether the door is open (its cells free) right now.
    pub open: bool,
    cells: Vec<Cell>,
}

/// An obstacle that can be moved at run time (a box or a circle).
#[derive(Debug, Clone, PartialEq)]
pub struct MovableObstacle {
    /// The obstacle's id, unique in its world.
    pub id: String,
    /// The obstacle's shape at its current position.
    pub shape: Shape,
    cells: Vec<Cell>,
}

/// Where a world came from, which decides the start pose rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorldSource {
    /// A native TOML world or one built in code.
    Native,
    /// A ROS map_server YAML + image.
    MapServer,
}

/// A rectangle of cells: `min` inclusive, `width` x `height` cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellBounds {
    /// The lower-left cell.
    pub min: Cell,
    /// Number of columns.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
}

impl CellBounds {
    /// Breadth-first search over the 4-neighbours inside the bounds, from `start` (which must be
    /// inside): every reached cell is passed to `visit` in BFS order, and the search stops at the
    /// first one for which `visit` returns true (that cell is returned). Neighbours are entered
    /// only when `enter` allows it.
    pub fn breadth_first(
        &self,
        start: Cell,
        enter: impl Fn(Cell) -> bool,
        mut visit: impl FnMut(Cell) -> bool,
    ) -> Option<Cell> {
        let mut seen = vec![false; self.len()];
        seen[self.index(start)?] = true;
        let mut queue = std::collections::VecDeque::from([start]);
        while let Some(c) = queue.pop_front() {
            if visit(c) {
                return Some(c);
            }
            for n in [
                Cell::new(c.ix + 1, c.iy),
                Cell::new(c.ix - 1, c.iy),
                Cell::new(c.ix, c.iy + 1),
                Cell::new(c.ix, c.iy - 1),
            ] {
                if let Some(i) = self.index(n)
                    && !seen[i]
                {
                    seen[i] = true;
                    if enter(n) {
                        queue.push_back(n);
                    }
                }
            }
        }
        None
    }

    /// The upper-right cell (inclusive).
    pub fn max(&self) -> Cell {
        Cell::new(self.min.ix + self.width as i32 - 1, self.min.iy + self.height as i32 - 1)
    }

    /// Row-major index of a cell, or `None` outside.
    #[inline]
    pub fn index(&self, cell: Cell) -> Option<usize> {
        let dx = cell.ix.wrapping_sub(self.min.ix);
        let dy = cell.iy.wrapping_sub(self.min.iy);
        if dx < 0 || dy < 0 || dx as usize >= self.width || dy as usize >= self.height {
            None
        } else {
            Some(dy as usize * self.width + dx as usize)
        }
    }

    /// The cell at a row-major index.
    #[inline]
    pub fn cell_at(&self, index: usize) -> Cell {
        Cell::new(self.min.ix + (index % self.width) as i32, self.min.iy + (index / self.width) as i32)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Whether the rectangle has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The true world the simulated crawler lives in. See the module doc.
#[derive(Debug, Clone)]
pub struct World {
    /// Human-readable name (the file stem for loaded worlds).
    pub name: String,
    /// The world's own start pose, if it defines one.
    pub start: Option<Pose2>,
    /// The world's default trajectory, if it defines one.
    pub trajectory: Option<Trajectory>,
    /// A crawler geometry that this world asks for (e.g. a smaller robot for a tiny arena).
    pub crawler: Option<CrawlerGeometry>,
    /// The map resolution the world recommends for the filter, in metres.
    pub recommended_map_resolution_m: f64,
    /// Where the world came from.
    pub source: WorldSource,
    geometry: CellGeometry,
    bounds: CellBounds,
    kinds: Vec<CellKind>,
    solid: Vec<bool>,
    doors: Vec<Door>,
    movables: Vec<MovableObstacle>,
}

impl World {
    /// A world of `bounds` at `resolution_m` with every cell of kind `fill`, no doors or obstacles.
    pub fn new_filled(resolution_m: f64, bounds: CellBounds, fill: CellKind) -> World {
        let n = bounds.len();
        World {
            name: String::from("unnamed"),
            start: None,
            trajectory: None,
            crawler: None,
            recommended_map_resolution_m: resolution_m,
            source: WorldSource::Native,
            geometry: CellGeometry::new(resolution_m),
            bounds,
            kinds: vec![fill; n],
            solid: vec![fill != CellKind::Free; n],
            doors: Vec::new(),
            movables: Vec::new(),
        }
    }

    /// The cell geometry (resolution) of the raster.
    pub fn geometry(&self) -> &CellGeometry {
        &self.geometry
    }

    /// The raster's resolution in metres.
    pub fn resolution_m(&self) -> f64 {
        self.geometry.resolution_m()
    }

    /// The rectangle of cells the raster covers; outside it everything is solid.
    pub fn bounds(&self) -> CellBounds {
        self.bounds
    }

    /// The raster's extent in metres: `(x_min, y_min, x_max, y_max)`.
    pub fn bounds_m(&self) -> (f64, f64, f64, f64) {
        let r = self.resolution_m();
        let max = self.bounds.max();
        (self.bounds.min.ix as f64 * r, self.bounds.min.iy as f64 * r, (max.ix + 1) as f64 * r, (max.iy + 1) as f64 * r)
    }

    /// Whether a cell is solid right now (static obstacle, unknown, closed door, movable obstacle,
    /// or outside the raster).
    #[inline]
    pub fn is_occupied(&self, cell: Cell) -> bool {
        self.bounds.index(cell).is_none_or(|i| self.solid[i])
    }

    /// Whether the point (x, y) in metres lies in a solid cell.
    #[inline]
    pub fn is_occupied_at(&self, x_m: f64, y_m: f64) -> bool {
        self.is_occupied(self.geometry.cell_of(x_m, y_m))
    }

    /// The static kind of a cell (ignoring doors and movable obstacles); `Unknown` outside.
    pub fn kind(&self, cell: Cell) -> CellKind {
        self.bounds.index(cell).map_or(CellKind::Unknown, |i| self.kinds[i])
    }

    /// Sets the static kind of a cell inside the raster (ignored outside).
    pub fn set_kind(&mut self, cell: Cell, kind: CellKind) {
        if let Some(i) = self.bounds.index(cell) {
            self.kinds[i] = kind;
            self.rebuild_solid();
        }
    }

    /// Sets the static kind of many cells at once (faster than repeated [`World::set_kind`]).
    pub fn set_kinds(&mut self, cells: impl IntoIterator<Item = Cell>, kind: CellKind) {
        for c in cells {
            if let Some(i) = self.bounds.index(c) {
                self.kinds[i] = kind;
            }
        }
        self.rebuild_solid();
    }

    /// Every solid cell inside the raster, in row-major order.
    pub fn occupied_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        self.solid.iter().enumerate().filter(|(_, s)| **s).map(|(i, _)| self.bounds.cell_at(i))
    }

    /// Every cell that is free right now (genuinely free and not covered by a closed door or an
    /// obstacle), in row-major order.
    pub fn free_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        self.solid.iter().enumerate().filter(|(_, s)| !**s).map(|(i, _)| self.bounds.cell_at(i))
    }

    /// The doors.
    pub fn doors(&self) -> &[Door] {
        &self.doors
    }

    /// The movable obstacles.
    pub fn movable_obstacles(&self) -> &[MovableObstacle] {
        &self.movables
    }

    /// Adds a door (its cells solid while closed).
    pub fn add_door(&mut self, id: impl Into<String>, shape: Shape, open: bool) {
        let cells = shape.cells(&self.geometry);
        self.doors.push(Door { id: id.into(), shape, open, cells });
        self.rebuild_solid();
    }

    /// Adds a movable obstacle.
    pub fn add_movable(&mut self, id: impl Into<String>, shape: Shape) {
        let cells = shape.cells(&self.geometry);
        self.movables.push(MovableObstacle { id: id.into(), shape, cells });
        self.rebuild_solid();
    }

    /// Opens or closes a door.
    pub fn set_door_open(&mut self, id: &str, open: bool) -> Result<(), SimError> {
        let door = self.doors.iter_mut().find(|d| d.id == id).ok_or_else(|| SimError::UnknownDoor(id.to_owned()))?;
        door.open = open;
        self.rebuild_solid();
        Ok(())
    }

    /// Moves a movable obstacle so that its centre is at (x, y) in metres (the parts outside the
    /// raster are dropped).
    pub fn move_obstacle(&mut self, id: &str, x_m: f64, y_m: f64) -> Result<(), SimError> {
        if !(x_m.is_finite() && y_m.is_finite()) {
            return Err(SimError::InvalidArgument(format!(
                "obstacle `{id}` moved to a non-finite position ({x_m}, {y_m})"
            )));
        }
        let geometry = self.geometry;
        let ob =
            self.movables.iter_mut().find(|m| m.id == id).ok_or_else(|| SimError::UnknownObstacle(id.to_owned()))?;
        ob.shape = ob.shape.centred_at(x_m, y_m);
        ob.cells = ob.shape.cells(&geometry);
        self.rebuild_solid();
        Ok(())
    }

    fn rebuild_solid(&mut self) {
        for (s, k) in self.solid.iter_mut().zip(&self.kinds) {
            *s = *k != CellKind::Free;
        }
        let closed = self.doors.iter().filter(|d| !d.open).map(|d| &d.cells);
        let obstacles = self.movables.iter().map(|m| &m.cells);
        for cells in closed.chain(obstacles) {
            for c in cells {
                if let Some(i) = self.bounds.index(*c) {
                    self.solid[i] = true;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn empty() -> World {
        World::new_filled(0.1, CellBounds { min: Cell::new(-5, -5), width: 10, height: 10 }, CellKind::Free)
    }

    #[test]
    fn outside_is_solid_inside_free() {
        let w = empty();
        assert!(!w.is_occupied_at(-0.45, 0.45));
        assert!(w.is_occupied_at(-0.51, 0.0));
        assert!(w.is_occupied_at(0.0, 0.5));
        assert_eq!(w.free_cells().count(), 100);
    }

    #[test]
    fn doors_and_movables_toggle() {
        let mut w = empty();
        let seg = Shape::Segment { x0_m: 0.05, y0_m: -0.45, x1_m: 0.05, y1_m: 0.45, thickness_m: 0.05 };
        w.add_door("d", seg, false);
        assert!(w.is_occupied_at(0.05, 0.0));
        w.set_door_open("d", true).unwrap();
        assert!(!w.is_occupied_at(0.05, 0.0));
        assert!(w.set_door_open("nope", true).is_err());
        let b = Shape::Circle { x_m: -0.25, y_m: -0.25, radius_m: 0.04 };
        w.add_movable("m", b);
        assert!(w.is_occupied_at(-0.25, -0.25));
        w.move_obstacle("m", 0.35, 0.35).unwrap();
        assert!(!w.is_occupied_at(-0.25, -0.25));
        assert!(w.is_occupied_at(0.35, 0.35));
        assert_eq!(w.occupied_cells().count(), 1);
    }
}
