//! The occupancy/cost grid the classical baseline plans on, built from a [`Scene`].
//!
//! ROS's costmap_2d marks obstacle cells from sensor data and then inflates
//! them; here the map is known, so each cell stores the *exact* 2D distance
//! from its centre to the nearest obstacle footprint (every [`Solid`] where it
//! meets the robot's height band, plus the arena boundary), and the cost is a
//! function of that distance with ROS's inflation-layer formula:
//!
//! | distance d (m) from the cell centre to the nearest obstacle | cost |
//! |---|---|
//! | d ≤ 0 (inside an obstacle) | [`LETHAL`] = 254 |
//! | 0 < d < r_inscribed (robot radius + margin) | [`INSCRIBED`] = 253 |
//! | r_inscribed ≤ d ≤ inflation_radius | ⌊252 · exp(−cost_scaling · (d − r_inscribed))⌋ |
//! | d > inflation_radius | 0 |
//!
//! Defaults follow turtlebot_navigation `costmap_common_params.yaml`
//! (inflation_radius 0.5 m, cost_scaling_factor 5.0) and a 0.05 m resolution.

use crate::sim::{Scene, Shape, Solid, World};

/// Cost of a cell whose centre lies inside an obstacle (ROS `LETHAL_OBSTACLE`).
pub const LETHAL: u8 = 254;
/// Cost of a cell whose centre is closer than the inscribed radius to an obstacle
/// (ROS `INSCRIBED_INFLATED_OBSTACLE`): the robot placed there would touch it.
pub const INSCRIBED: u8 = 253;
/// The largest cost of a cell the robot fits in (the inflation formula's scale).
pub const MAX_FREE: u8 = 252;

/// How the grid is built. Every length in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridConfig {
    /// Cell side, m (default 0.05, as the paper's ROS maps).
    pub resolution: f32,
    /// Robot radius, m (default 0.176, Kobuki).
    pub robot_radius: f32,
    /// Extra clearance added to the radius, m (default 0): r_inscribed = radius + margin.
    pub margin: f32,
    /// Distance from an obstacle beyond which cells cost 0, m (default 0.5).
    pub inflation_radius: f32,
    /// Exponential decay rate of the cost beyond r_inscribed, 1/m (default 5.0).
    pub cost_scaling: f32,
    /// Vertical band [z_min, z_max] the robot occupies, m (default 0–0.5):
    /// solids entirely above or below it (e.g. a table top at 0.7 m) are not obstacles.
    pub height_band: [f32; 2],
    /// Whether the arena's bounds act as walls even where the scene has none (default true).
    pub bounds_are_walls: bool,
}

impl Default for GridConfig {
    fn default() -> Self {
        GridConfig {
            resolution: 0.05,
            robot_radius: 0.176,
            margin: 0.0,
            inflation_radius: 0.5,
            cost_scaling: 5.0,
            height_band: [0.0, 0.5],
            bounds_are_walls: true,
        }
    }
}

impl GridConfig {
    /// r_inscribed = robot radius + margin, m: closer than this to an obstacle is a collision.
    pub fn inscribed_radius(&self) -> f32 {
        self.robot_radius + self.margin
    }

    /// The inflation-layer cost of a cell at distance `d` (m) from the nearest obstacle.
    pub fn cost_of_distance(&self, d: f32) -> u8 {
        let r = self.inscribed_radius();
        if d <= 0.0 {
            LETHAL
        } else if d < r {
            INSCRIBED
        } else if d <= self.inflation_radius {
            (MAX_FREE as f32 * (-self.cost_scaling * (d - r)).exp()).floor() as u8
        } else {
            0
        }
    }
}

/// The 2D footprint of one solid in the robot's height band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    /// A rectangle: centre, half extents along its own axes, and (cos, sin) of its yaw.
    Rect {
        /// Centre (x, y), m.
        center: [f32; 2],
        /// Half extents along the rectangle's local x and y, m.
        half: [f32; 2],
        /// (cos yaw, sin yaw).
        rot: [f32; 2],
    },
    /// A disc.
    Circle {
        /// Centre (x, y), m.
        center: [f32; 2],
        /// Radius, m.
        radius: f32,
    },
}

impl Footprint {
    /// The footprint of `solid` where it meets the band [z0, z1], or `None` if it does not.
    pub fn of_solid(solid: &Solid, band: [f32; 2]) -> Option<Footprint> {
        let [cx, cy, cz] = solid.center;
        let center = [cx, cy];
        match solid.shape {
            Shape::Cuboid { half_extents: [hx, hy, hz] } => overlaps(cz - hz, cz + hz, band).then(|| Footprint::Rect {
                center,
                half: [hx, hy],
                rot: [solid.yaw.cos(), solid.yaw.sin()],
            }),
            Shape::Cylinder { radius, half_height } => {
                overlaps(cz - half_height, cz + half_height, band).then_some(Footprint::Circle { center, radius })
            }
            Shape::Sphere { radius } => {
                // The widest horizontal section of the sphere inside the band.
                let dz = if cz < band[0] {
                    band[0] - cz
                } else if cz > band[1] {
                    cz - band[1]
                } else {
                    0.0
                };
                (dz < radius).then(|| Footprint::Circle { center, radius: (radius * radius - dz * dz).sqrt() })
            }
        }
    }

    /// Signed distance from (x, y) to the footprint, m: negative inside.
    pub fn distance(&self, x: f32, y: f32) -> f32 {
        match *self {
            Footprint::Circle { center, radius } => (x - center[0]).hypot(y - center[1]) - radius,
            Footprint::Rect { center, half, rot: [c, s] } => {
                let (dx, dy) = (x - center[0], y - center[1]);
                // Into the rectangle's frame (rotate by −yaw).
                let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
                let (qx, qy) = (lx.abs() - half[0], ly.abs() - half[1]);
                let outside = qx.max(0.0).hypot(qy.max(0.0));
                outside + qx.max(qy).min(0.0)
            }
        }
    }
}

fn overlaps(z0: f32, z1: f32, band: [f32; 2]) -> bool {
    z0 < band[1] && z1 > band[0]
}

/// A cell index (column, row); row 0 is the bottom (y_min) row.
pub type Cell = (usize, usize);

/// The cost grid: clearance and inflation cost per cell.
#[derive(Debug, Clone)]
pub struct CostGrid {
    /// How it was built.
    pub config: GridConfig,
    /// World (x, y) of the corner of cell (0, 0) (the arena's minimum corner), m.
    pub origin: [f32; 2],
    /// Columns (x).
    pub width: usize,
    /// Rows (y).
    pub height: usize,
    /// The footprints the grid was built from (for exact distance queries).
    pub footprints: Vec<Footprint>,
    bounds: [f32; 4],
    dist: Vec<f32>,
    cost: Vec<u8>,
}

/// Bytes per cell of a grid and of a search on it: distance (f32) and cost (u8), the
/// search's g (f32), parent (u32), stamp (u32) and closed flag, and the baseline's second
/// grid (for shortest paths).
const BYTES_PER_CELL: f64 = 2.0 * (4.0 + 1.0 + 4.0 + 4.0 + 4.0 + 1.0);

/// (width, height) in cells of a grid over `bounds` at `resolution`, or why the machine
/// cannot hold it (checked before allocating: a huge arena would abort the process).
fn grid_size(bounds: [f32; 4], resolution: f32) -> std::result::Result<(usize, usize), String> {
    let [x0, y0, x1, y1] = bounds.map(f64::from);
    let (w, h) = (((x1 - x0) / resolution as f64).ceil(), ((y1 - y0) / resolution as f64).ceil());
    let what = format!("a planner grid of {w}×{h} cells ({:.0} × {:.0} m at {resolution} m)", x1 - x0, y1 - y0);
    let need = w * h * BYTES_PER_CELL;
    if need >= u64::MAX as f64 || w * h >= usize::MAX as f64 {
        return Err(format!("{what} is too large to address"));
    }
    if let Some(msg) = crate::resources::exceeds_memory(need as u64, &what) {
        return Err(msg);
    }
    Ok((w as usize, h as usize))
}

impl CostGrid {
    /// Refuses an arena whose grid at `resolution` the machine cannot hold, with an error
    /// naming the world file's `arena.size` (before anything is built for it).
    pub fn check_fits(world: &World, resolution: f32) -> crate::Result<()> {
        grid_size(world.scene.bounds, resolution).map(|_| ()).map_err(|msg| {
            // A shipped world's path does not exist on disk: then the line is unknown.
            let text = std::fs::read_to_string(&world.path).unwrap_or_default();
            crate::tomlfile::invalid(&world.path, &text, "arena.size", msg)
        })
    }

    /// [`CostGrid::from_scene`] for `world`, after [`CostGrid::check_fits`].
    pub fn for_world(world: &World, config: GridConfig) -> crate::Result<CostGrid> {
        CostGrid::check_fits(world, config.resolution)?;
        CostGrid::from_scene(&world.scene, config)
    }

    /// Builds the grid covering `scene.bounds` with `config`.
    pub fn from_scene(scene: &Scene, config: GridConfig) -> crate::Result<CostGrid> {
        let [x0, y0, x1, y1] = scene.bounds;
        if !(config.resolution > 0.0 && x1 > x0 && y1 > y0) {
            return Err(crate::Error::Argument(format!(
                "cost grid: need resolution > 0 and non-empty bounds, got resolution {} and bounds {:?}",
                config.resolution, scene.bounds
            )));
        }
        let (width, height) = grid_size(scene.bounds, config.resolution).map_err(|m| crate::Error::Argument(format!("cost grid: {m}")))?;
        let footprints: Vec<Footprint> = scene.solids.iter().filter_map(|s| Footprint::of_solid(s, config.height_band)).collect();
        let mut grid = CostGrid {
            config,
            origin: [x0, y0],
            width,
            height,
            footprints,
            bounds: scene.bounds,
            dist: vec![0.0; width * height],
            cost: vec![0; width * height],
        };
        for row in 0..height {
            for col in 0..width {
                let [x, y] = grid.cell_center((col, row));
                let d = grid.exact_distance(x, y);
                let i = row * width + col;
                grid.dist[i] = d;
                grid.cost[i] = config.cost_of_distance(d);
            }
        }
        Ok(grid)
    }

    /// Exact signed distance from (x, y) to the nearest obstacle (or arena wall), m.
    pub fn exact_distance(&self, x: f32, y: f32) -> f32 {
        let mut d = f32::INFINITY;
        if self.config.bounds_are_walls {
            let [x0, y0, x1, y1] = self.bounds;
            d = (x - x0).min(x1 - x).min(y - y0).min(y1 - y);
        }
        for f in &self.footprints {
            d = d.min(f.distance(x, y));
        }
        d
    }

    /// The world (x, y) of a cell's centre.
    pub fn cell_center(&self, (col, row): Cell) -> [f32; 2] {
        let r = self.config.resolution;
        [self.origin[0] + (col as f32 + 0.5) * r, self.origin[1] + (row as f32 + 0.5) * r]
    }

    /// The cell containing (x, y), or `None` outside the grid.
    pub fn cell_of(&self, x: f32, y: f32) -> Option<Cell> {
        let r = self.config.resolution;
        let fx = (x - self.origin[0]) / r;
        let fy = (y - self.origin[1]) / r;
        if fx >= 0.0 && fy >= 0.0 && (fx as usize) < self.width && (fy as usize) < self.height {
            Some((fx as usize, fy as usize))
        } else {
            None
        }
    }

    /// The cell nearest to (x, y), clamped into the grid.
    pub fn clamped_cell_of(&self, x: f32, y: f32) -> Cell {
        let r = self.config.resolution;
        let fx = ((x - self.origin[0]) / r).max(0.0) as usize;
        let fy = ((y - self.origin[1]) / r).max(0.0) as usize;
        (fx.min(self.width - 1), fy.min(self.height - 1))
    }

    /// Linear index of a cell (row-major, row 0 at y_min).
    pub fn index(&self, (col, row): Cell) -> usize {
        row * self.width + col
    }

    /// Cost at (x, y): the containing cell's, [`LETHAL`] outside the grid.
    pub fn cost_at(&self, x: f32, y: f32) -> u8 {
        self.cell_of(x, y).map_or(LETHAL, |c| self.cost[self.index(c)])
    }

    /// Clearance at (x, y): the containing cell's distance, m (−1 outside the grid).
    pub fn distance_at(&self, x: f32, y: f32) -> f32 {
        self.cell_of(x, y).map_or(-1.0, |c| self.dist[self.index(c)])
    }

    /// Per-cell costs, row-major `[height, width]`.
    pub fn costs(&self) -> &[u8] {
        &self.cost
    }

    /// Per-cell clearances, m, row-major `[height, width]`.
    pub fn distances(&self) -> &[f32] {
        &self.dist
    }

    /// The nearest cell (by centre distance, within `max_radius` m) to `cell` whose
    /// cost is below [`INSCRIBED`]; `cell` itself when it is free.
    pub fn nearest_free(&self, cell: Cell, max_radius: f32) -> Option<Cell> {
        let reach = (max_radius / self.config.resolution).ceil() as i64;
        let (c0, r0) = (cell.0 as i64, cell.1 as i64);
        let mut best: Option<(i64, Cell)> = None;
        for dr in -reach..=reach {
            for dc in -reach..=reach {
                let (c, r) = (c0 + dc, r0 + dr);
                if c < 0 || r < 0 || c >= self.width as i64 || r >= self.height as i64 {
                    continue;
                }
                let d2 = dc * dc + dr * dr;
                if d2 > reach * reach || self.cost[r as usize * self.width + c as usize] >= INSCRIBED {
                    continue;
                }
                if best.is_none_or(|(b, _)| d2 < b) {
                    best = Some((d2, (c as usize, r as usize)));
                }
            }
        }
        best.map(|(_, c)| c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_with(solids: Vec<Solid>) -> Scene {
        Scene { bounds: [0.0, 0.0, 2.0, 1.0], solids, floor: true }
    }

    #[test]
    fn cost_formula_matches_ros_inflation() {
        let cfg = GridConfig::default();
        assert_eq!(cfg.cost_of_distance(-0.1), LETHAL);
        assert_eq!(cfg.cost_of_distance(0.1), INSCRIBED);
        assert_eq!(cfg.cost_of_distance(0.176), 252);
        // 252·exp(−5·(0.376 − 0.176)) = 252·e^−1 = 92.7
        assert_eq!(cfg.cost_of_distance(0.376), 92);
        assert_eq!(cfg.cost_of_distance(0.51), 0);
    }

    #[test]
    fn rotated_box_distance_is_exact() {
        let s = Solid { shape: Shape::Cuboid { half_extents: [0.5, 0.1, 0.2] }, center: [1.0, 0.5, 0.2], yaw: std::f32::consts::FRAC_PI_2 };
        let f = Footprint::of_solid(&s, [0.0, 0.5]).unwrap();
        // Rotated 90°: long axis along y. A point 0.3 m east of centre is 0.2 m from the face.
        assert!((f.distance(1.3, 0.5) - 0.2).abs() < 1e-6);
        assert!((f.distance(1.0, 1.2) - 0.2).abs() < 1e-6);
        assert!((f.distance(1.0, 0.5) + 0.1).abs() < 1e-6);
    }

    #[test]
    fn height_band_filters_solids() {
        let top = Solid { shape: Shape::Cuboid { half_extents: [0.5, 0.5, 0.02] }, center: [1.0, 0.5, 0.7], yaw: 0.0 };
        assert!(Footprint::of_solid(&top, [0.0, 0.5]).is_none());
        let ball = Solid { shape: Shape::Sphere { radius: 0.3 }, center: [1.0, 0.5, 0.7], yaw: 0.0 };
        // 0.2 m above the band's top: section radius √(0.09 − 0.04).
        match Footprint::of_solid(&ball, [0.0, 0.5]).unwrap() {
            Footprint::Circle { radius, .. } => assert!((radius - 0.05f32.sqrt()).abs() < 1e-6),
            other => panic!("expected a circle, got {other:?}"),
        }
    }

    #[test]
    fn grid_marks_obstacles_walls_and_gradient() {
        let pole = Solid { shape: Shape::Cylinder { radius: 0.1, half_height: 0.5 }, center: [1.0, 0.5, 0.5], yaw: 0.0 };
        let grid = CostGrid::from_scene(&scene_with(vec![pole]), GridConfig::default()).unwrap();
        assert_eq!((grid.width, grid.height), (40, 20));
        assert_eq!(grid.cost_at(1.0, 0.5), LETHAL);
        assert_eq!(grid.cost_at(1.2, 0.5), INSCRIBED);
        assert_eq!(grid.cost_at(0.01, 0.5), INSCRIBED, "arena bound acts as a wall");
        assert_eq!(grid.cost_at(-0.1, 0.5), LETHAL, "outside the grid");
        let near = grid.cost_at(1.0 + 0.1 + 0.2, 0.5);
        let far = grid.cost_at(1.0 + 0.1 + 0.3, 0.5);
        assert!(near > far && far > 0, "cost decreases away from the pole: {near} {far}");
        let free = grid.nearest_free(grid.cell_of(1.0, 0.5).unwrap(), 1.0).unwrap();
        assert!(grid.costs()[grid.index(free)] < INSCRIBED);
    }
}
