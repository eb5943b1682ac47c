//! Procedural worlds: a world file whose `[procedural]` table describes a distribution of
//! layouts (arena size, obstacle count, mix of kinds, sizes, yaw, clearances) instead of one
//! layout. A layout is a function of its seed alone, so a run that draws layout seeds from its
//! own seed and episode index stays deterministic and resumes bit for bit.
//!
//! Layout seeds are split by their top two bits so that training never meets an evaluation
//! layout: `00…` training (drawn from the run seed, [`train_layout_seed`]), `01…` the fixed
//! evaluation layouts of a training-distribution file, `1…` test suites (`split = "test"`),
//! which training refuses. Format: docs/WORLDS.md, "Procedural worlds".

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Deserialize;

use super::robot::ROBOT_RADIUS;
use super::scene::{Scene, Solid};
use super::world::{EpisodeRules, World, FREE_POSE_TRIES};
use super::world_file::{arena_solids, expand, positive, Ctx, RawObstacle, KINDS};
use crate::error::{Error, Result};

/// Top bit pattern of the fixed evaluation layouts of a `train` file.
pub const EVAL_LAYOUTS: u64 = 1 << 62;
/// Top bit of every test-suite layout.
pub const TEST_LAYOUTS: u64 = 1 << 63;

/// The training layout seed for a 64-bit hash of (run seed, layout index): its top two bits
/// cleared, so it can never equal an evaluation or test layout's seed.
pub fn train_layout_seed(hash: u64) -> u64 {
    hash >> 2
}

/// `[procedural]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawProcedural {
    arena_size_min: Option<[f32; 2]>,
    obstacles: [u32; 2],
    kinds: Option<BTreeMap<String, f32>>,
    clearance_m: Option<f32>,
    yaw_deg: Option<[f32; 2]>,
    starts: Option<usize>,
    start_clearance_m: Option<f32>,
    pub goals: Option<usize>,
    goal_min_distance_m: Option<f32>,
    resample_every: Option<u64>,
    split: Option<Split>,
    layouts: Option<u64>,
    first_layout: Option<u64>,
    #[serde(default)]
    sizes: BTreeMap<String, RawKindSize>,
}

/// `[procedural.sizes.<kind>]`: ranges of one kind's dimensions.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKindSize {
    size_min: Option<[f32; 3]>,
    size_max: Option<[f32; 3]>,
    radius: Option<[f32; 2]>,
    height: Option<[f32; 2]>,
    length: Option<[f32; 2]>,
}

/// Which layouts a file's fixed episode list plays, and whether training may use it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// A training distribution: training draws layouts from the run seed; evaluation plays
    /// the fixed layouts `EVAL_LAYOUTS | i`.
    Train,
    /// A test suite: evaluation only, layouts `TEST_LAYOUTS | (first_layout + i)`.
    Test,
}

/// The arena keys of the file (its `size` is the largest arena).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ArenaSpec {
    pub size: [f32; 2],
    pub walls: bool,
    pub wall_height: f32,
    pub wall_thickness: f32,
    pub floor: bool,
}

/// Ranges of one kind's dimensions (resolved, defaults filled in).
#[derive(Debug, Clone, Copy, PartialEq)]
struct KindSize {
    size_min: [f32; 3],
    size_max: [f32; 3],
    radius: [f32; 2],
    height: [f32; 2],
    length: [f32; 2],
}

/// Built-in ranges per kind, m: room furniture a Turtlebot meets.
fn default_size(kind: &str) -> KindSize {
    let k = |size_min, size_max, radius, height, length| KindSize { size_min, size_max, radius, height, length };
    match kind {
        "box" => k([0.3, 0.3, 0.3], [0.8, 0.8, 0.6], [0.0; 2], [0.0; 2], [0.0; 2]),
        "cylinder" => k([0.0; 3], [0.0; 3], [0.1, 0.3], [0.3, 0.8], [0.0; 2]),
        "sphere" => k([0.0; 3], [0.0; 3], [0.15, 0.35], [0.0; 2], [0.0; 2]),
        "wall" => k([0.0; 3], [0.0; 3], [0.0; 2], [0.5, 0.5], [0.8, 2.0]),
        "table" => k([0.6, 0.5, 0.45], [1.2, 0.9, 0.75], [0.0; 2], [0.0; 2], [0.0; 2]),
        "l_wall" => k([0.6, 0.6, 0.5], [1.4, 1.4, 0.5], [0.0; 2], [0.0; 2], [0.0; 2]),
        _ => k([0.6, 0.4, 0.5], [1.2, 0.8, 0.5], [0.0; 2], [0.0; 2], [0.0; 2]), // u_wall
    }
}

/// A validated procedural world: everything needed to draw a layout from a seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Procedural {
    name: String,
    path: PathBuf,
    arena: ArenaSpec,
    arena_min: [f32; 2],
    rules: EpisodeRules,
    obstacles: [u32; 2],
    /// (kind, cumulative weight), weights normalised to a total of 1.
    kinds: Vec<(&'static str, f32)>,
    sizes: BTreeMap<&'static str, KindSize>,
    clearance: f32,
    yaw: [f32; 2],
    starts: usize,
    start_clearance: f32,
    goals: usize,
    goal_min_distance: f32,
    /// Episodes per training layout (1: a new layout every episode).
    pub resample_every: u64,
    /// Training distribution or test suite.
    pub split: Split,
    /// Layouts of the fixed evaluation list.
    pub layouts: u64,
    first_layout: u64,
}

/// A world drawn from a [`Procedural`]: the generator and the layout's seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The distribution.
    pub spec: Arc<Procedural>,
    /// The seed this layout was drawn from.
    pub seed: u64,
}

/// Checks `[procedural]`.
pub(super) fn resolve(cx: &Ctx, p: &RawProcedural, arena: ArenaSpec, rules: EpisodeRules) -> Result<Procedural> {
    let arena_min = p.arena_size_min.unwrap_or(arena.size);
    if !(positive(arena_min[0]) && positive(arena_min[1]) && arena_min[0] <= arena.size[0] && arena_min[1] <= arena.size[1]) {
        return Err(
            cx.top("procedural.arena_size_min", format!("must be > 0 m and at most arena.size {:?}, got {arena_min:?}", arena.size))
        );
    }
    if arena.size[0] > 100.0 || arena.size[1] > 100.0 {
        return Err(cx.top("arena.size", format!("a procedural arena is at most 100 m a side, got {:?}", arena.size)));
    }
    let [lo, hi] = p.obstacles;
    if lo > hi || hi > 200 {
        return Err(cx.top("procedural.obstacles", format!("must be [min, max] with min <= max <= 200, got [{lo}, {hi}]")));
    }
    let names: Vec<&'static str> = KINDS.iter().map(|k| k.0).collect();
    let weights: Vec<(&'static str, f32)> = match &p.kinds {
        None => names.iter().map(|&k| (k, 1.0)).collect(),
        Some(m) => {
            let mut w = Vec::new();
            for (k, &v) in m {
                let Some(&kind) = names.iter().find(|n| **n == k.as_str()) else {
                    return Err(cx.top("procedural.kinds", format!("unknown obstacle kind \"{k}\"; expected some of {}", names.join(", "))));
                };
                if !(v.is_finite() && v >= 0.0) {
                    return Err(cx.top("procedural.kinds", format!("weight of {k} must be a finite number >= 0, got {v}")));
                }
                w.push((kind, v));
            }
            w
        }
    };
    let total: f32 = weights.iter().map(|w| w.1).sum();
    if hi > 0 && (total.is_nan() || total <= 0.0) {
        return Err(cx.top("procedural.kinds", "needs at least one kind with a weight > 0"));
    }
    let mut acc = 0.0;
    let kinds = weights.iter().filter(|w| w.1 > 0.0).map(|&(k, w)| {
        acc += w / total;
        (k, acc)
    });
    let kinds: Vec<(&'static str, f32)> = kinds.collect();
    let mut sizes = BTreeMap::new();
    for &k in &names {
        sizes.insert(k, default_size(k));
    }
    for (k, raw) in &p.sizes {
        let Some(&kind) = names.iter().find(|n| **n == k.as_str()) else {
            return Err(
                cx.top(&format!("procedural.sizes.{k}"), format!("unknown obstacle kind \"{k}\"; expected one of {}", names.join(", ")))
            );
        };
        let field = format!("procedural.sizes.{k}");
        let s = sizes.get_mut(kind).expect("every kind has defaults");
        let range = |lo: &[f32], hi: &[f32]| lo.iter().zip(hi).all(|(&a, &b)| positive(a) && a <= b && b <= 50.0);
        s.size_min = raw.size_min.unwrap_or(s.size_min);
        s.size_max = raw.size_max.unwrap_or(s.size_max);
        s.radius = raw.radius.unwrap_or(s.radius);
        s.height = raw.height.unwrap_or(s.height);
        s.length = raw.length.unwrap_or(s.length);
        let ok = match kind {
            "cylinder" => range(&s.radius[..1], &s.radius[1..]) && range(&s.height[..1], &s.height[1..]),
            "sphere" => range(&s.radius[..1], &s.radius[1..]),
            "wall" => range(&s.length[..1], &s.length[1..]) && range(&s.height[..1], &s.height[1..]),
            _ => range(&s.size_min, &s.size_max),
        };
        if !ok {
            return Err(cx.top(
                &field,
                "each range must be [min, max] with 0 < min <= max <= 50 m (size_min/size_max, radius, height, length as the kind takes)",
            ));
        }
    }
    let clearance = p.clearance_m.unwrap_or(0.6);
    if !(clearance.is_finite() && (0.0..=10.0).contains(&clearance)) {
        return Err(cx.top("procedural.clearance_m", format!("must lie in 0..=10 m, got {clearance}")));
    }
    let yaw = p.yaw_deg.unwrap_or([-180.0, 180.0]);
    if !(yaw[0].is_finite() && yaw[1].is_finite() && yaw[0] <= yaw[1] && yaw[1] - yaw[0] <= 360.0) {
        return Err(cx.top("procedural.yaw_deg", format!("must be [min, max] with min <= max and a span of at most 360 °, got {yaw:?}")));
    }
    let starts = p.starts.unwrap_or(4);
    if !(1..=64).contains(&starts) {
        return Err(cx.top("procedural.starts", format!("must lie in 1..=64 starts per layout, got {starts}")));
    }
    let start_clearance = p.start_clearance_m.unwrap_or(0.15);
    if !(start_clearance.is_finite() && (0.0..=2.0).contains(&start_clearance)) {
        return Err(cx.top("procedural.start_clearance_m", format!("must lie in 0..=2 m, got {start_clearance}")));
    }
    let goals = p.goals.unwrap_or(0);
    if goals > 64 {
        return Err(cx.top("procedural.goals", format!("must lie in 0..=64 goals per layout, got {goals}")));
    }
    let goal_min_distance = p.goal_min_distance_m.unwrap_or(1.5);
    if !(goal_min_distance.is_finite() && goal_min_distance >= 0.0) {
        return Err(cx.top("procedural.goal_min_distance_m", format!("must be >= 0 m, got {goal_min_distance}")));
    }
    let resample_every = p.resample_every.unwrap_or(1);
    if resample_every == 0 {
        return Err(cx.top("procedural.resample_every", "must be at least 1 episode per layout"));
    }
    let layouts = p.layouts.unwrap_or(100);
    if !(1..=1_000_000).contains(&layouts) {
        return Err(cx.top("procedural.layouts", format!("must lie in 1..=1000000, got {layouts}")));
    }
    let split = p.split.unwrap_or(Split::Train);
    let first_layout = p.first_layout.unwrap_or(0);
    if split == Split::Train && p.first_layout.is_some() {
        return Err(cx.top("procedural.first_layout", "applies to split = \"test\" only (a training file's evaluation layouts are fixed)"));
    }
    if first_layout.checked_add(layouts).is_none_or(|end| end >= EVAL_LAYOUTS) {
        return Err(
            cx.top("procedural.first_layout", format!("first_layout + layouts must stay below 2^62, got {first_layout} + {layouts}"))
        );
    }
    let spec = Procedural {
        name: String::new(),
        path: cx.path.to_path_buf(),
        arena,
        arena_min,
        rules,
        obstacles: p.obstacles,
        kinds,
        sizes,
        clearance,
        yaw,
        starts,
        start_clearance,
        goals,
        goal_min_distance,
        resample_every,
        split,
        layouts,
        first_layout,
    };
    // A distribution that cannot produce a layout is refused here, not at the first reset.
    spec.generate(spec.eval_layout_seed(0)).map_err(|e| cx.top("procedural", e.to_string()))?;
    Ok(spec)
}

/// Re-rolls of a layout whose starts or goals could not all be placed.
const LAYOUT_TRIES: u64 = 20;
/// Tries to place one obstacle before it is left out of the layout.
const PLACE_TRIES: usize = 40;
/// Cell of the reachability grid, m.
const REACH_CELL: f32 = 0.1;

impl Procedural {
    /// Names the spec and draws its first evaluation layout as the world `World::load` returns.
    pub(super) fn into_world(mut self, name: String, path: &Path) -> Result<World> {
        self.name = name;
        self.path = path.to_path_buf();
        let spec = Arc::new(self);
        spec.layout(spec.eval_layout_seed(0))
    }

    /// Seed of layout `i` of the fixed evaluation list.
    pub fn eval_layout_seed(&self, i: u64) -> u64 {
        match self.split {
            Split::Train => EVAL_LAYOUTS | i,
            Split::Test => TEST_LAYOUTS | (self.first_layout + i),
        }
    }

    /// Whether `other` draws the same layouts from the same seed: every key of the distribution
    /// equal (the rules, the split and the list may differ, as a suite's do from its training file).
    pub fn same_distribution(&self, other: &Procedural) -> bool {
        (self.arena, self.arena_min, self.obstacles, &self.kinds, &self.sizes, self.clearance, self.yaw)
            == (other.arena, other.arena_min, other.obstacles, &other.kinds, &other.sizes, other.clearance, other.yaw)
            && (self.starts, self.start_clearance, self.goals, self.goal_min_distance)
                == (other.starts, other.start_clearance, other.goals, other.goal_min_distance)
    }

    /// Starts per layout.
    pub fn starts_per_layout(&self) -> usize {
        self.starts
    }

    /// Goals per layout.
    pub fn goals_per_layout(&self) -> usize {
        self.goals
    }

    /// The world of layout `seed`.
    pub fn layout(self: &Arc<Self>, seed: u64) -> Result<World> {
        let mut w = self.generate(seed)?;
        w.procedural = Some(Layout { spec: self.clone(), seed });
        Ok(w)
    }

    /// Draws the layout of `seed`: the same seed gives the same world, bit for bit.
    fn generate(&self, seed: u64) -> Result<World> {
        let mut last = String::new();
        for attempt in 0..LAYOUT_TRIES {
            let mut rng = Pcg64Mcg::seed_from_u64(seed ^ attempt.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            match self.try_generate(&mut rng) {
                Ok(w) => return Ok(w),
                Err(why) => last = why,
            }
        }
        Err(Error::Argument(format!(
            "procedural world `{}` ({}): layout {seed:#x} failed {LAYOUT_TRIES} times: {last}; lower the obstacle count or the clearances, or enlarge the arena",
            self.name,
            self.path.display()
        )))
    }

    fn try_generate(&self, rng: &mut Pcg64Mcg) -> std::result::Result<World, String> {
        let size = [rng.random_range(self.arena_min[0]..=self.arena.size[0]), rng.random_range(self.arena_min[1]..=self.arena.size[1])];
        let (bounds, mut solids, _) = arena_solids(size, self.arena.walls, self.arena.wall_height, self.arena.wall_thickness);
        let n = rng.random_range(self.obstacles[0]..=self.obstacles[1]);
        let mut circles: Vec<([f32; 2], f32)> = Vec::new();
        let cx = Ctx { path: &self.path, text: "" };
        for i in 0..n {
            let u: f32 = rng.random();
            let kind = self.kinds.iter().find(|k| u <= k.1).or(self.kinds.last()).map(|k| k.0).unwrap_or("box");
            for _ in 0..PLACE_TRIES {
                let (raw, center, r) = self.draw_obstacle(rng, kind, bounds);
                let inside = center[0] - r - self.clearance >= bounds[0]
                    && center[0] + r + self.clearance <= bounds[2]
                    && center[1] - r - self.clearance >= bounds[1]
                    && center[1] + r + self.clearance <= bounds[3];
                let apart = circles.iter().all(|&(c, rc)| (c[0] - center[0]).hypot(c[1] - center[1]) >= r + rc + self.clearance);
                if inside && apart {
                    let parts = expand(&cx, &(0..0), &format!("procedural obstacle {i} ({kind})"), &raw).map_err(|e| e.to_string())?;
                    solids.extend(parts);
                    circles.push((center, r));
                    break;
                }
            }
        }
        let scene = Scene { bounds, solids, floor: self.arena.floor };
        let mut world = World {
            name: self.name.clone(),
            path: self.path.clone(),
            scene,
            starts: Vec::new(),
            goals: Vec::new(),
            rules: self.rules,
            procedural: None,
        };
        // Starts and goals all lie in one free region (so every goal is reachable from every start).
        let jitter = self.rules.start_jitter.position_m * std::f32::consts::SQRT_2;
        let need = ROBOT_RADIUS + self.rules.collision_distance + self.start_clearance + jitter;
        // The region grid matters only when goals must be reachable (it is most of a layout's cost).
        let grid = (self.goals > 0).then(|| ReachGrid::new(&world.scene, self.rules.collision_distance.max(ROBOT_RADIUS) + 0.02));
        let label = |p: [f32; 2]| grid.as_ref().map_or(Some(0), |g| g.label(p));
        let mut region = None;
        for _ in 0..FREE_POSE_TRIES {
            if world.starts.len() == self.starts {
                break;
            }
            let Some(p) = world.sample_free_pose(rng, need, None) else { break };
            let Some(l) = label([p.x, p.y]) else { continue };
            if *region.get_or_insert(l) == l {
                world.starts.push(p);
            }
        }
        if world.starts.len() < self.starts {
            return Err(format!("placed {} of {} starts", world.starts.len(), self.starts));
        }
        let goal_need = ROBOT_RADIUS.max(self.rules.collision_distance) + 0.05;
        for _ in 0..FREE_POSE_TRIES {
            if world.goals.len() == self.goals {
                break;
            }
            let Some(p) = world.sample_free_pose(rng, goal_need, None) else { break };
            let far = world.starts.iter().all(|s| (s.x - p.x).hypot(s.y - p.y) >= self.goal_min_distance.max(self.rules.goal_radius + 0.5));
            if far && label([p.x, p.y]) == region {
                world.goals.push([p.x, p.y]);
            }
        }
        if world.goals.len() < self.goals {
            return Err(format!(
                "placed {} of {} goals at least {} m from every start and reachable",
                world.goals.len(),
                self.goals,
                self.goal_min_distance
            ));
        }
        Ok(world)
    }

    /// One obstacle of `kind` with dimensions and yaw drawn from their ranges and its centre
    /// uniform in the arena: its file record, the centre and radius of a circle around it.
    fn draw_obstacle(&self, rng: &mut Pcg64Mcg, kind: &'static str, b: [f32; 4]) -> (RawObstacle, [f32; 2], f32) {
        let s = self.sizes[kind];
        let mut uni = |lo: f32, hi: f32| if lo < hi { rng.random_range(lo..=hi) } else { lo };
        let dims = [uni(s.size_min[0], s.size_max[0]), uni(s.size_min[1], s.size_max[1]), uni(s.size_min[2], s.size_max[2])];
        let (radius, height, length) = (uni(s.radius[0], s.radius[1]), uni(s.height[0], s.height[1]), uni(s.length[0], s.length[1]));
        let yaw_deg = uni(self.yaw[0], self.yaw[1]);
        let at = [uni(b[0], b[2]), uni(b[1], b[3])];
        let (c, sn) = (yaw_deg.to_radians().cos(), yaw_deg.to_radians().sin());
        let mut o = RawObstacle { kind: kind.to_string(), ..Default::default() };
        let thick = 0.1f32;
        let (center, r) = match kind {
            "cylinder" => {
                (o.at, o.radius, o.height) = (Some(at), Some(radius), Some(height));
                (at, radius)
            }
            "sphere" => {
                (o.at, o.radius) = (Some(at), Some(radius));
                (at, radius)
            }
            "wall" => {
                let h = length / 2.0;
                (o.from, o.to, o.height) = (Some([at[0] - c * h, at[1] - sn * h]), Some([at[0] + c * h, at[1] + sn * h]), Some(height));
                (at, h + thick)
            }
            "l_wall" => {
                // The corner sits at `at`; the arms run along local +x and +y.
                (o.at, o.size, o.yaw_deg) = (Some(at), Some(dims), Some(yaw_deg));
                let (dx, dy) = (dims[0] / 2.0, dims[1] / 2.0);
                ([at[0] + c * dx - sn * dy, at[1] + sn * dx + c * dy], dx.hypot(dy) + thick)
            }
            _ => {
                // box, table, u_wall: centred on `at`.
                (o.at, o.size, o.yaw_deg) = (Some(at), Some(dims), Some(yaw_deg));
                (at, (dims[0] / 2.0).hypot(dims[1] / 2.0) + if kind == "u_wall" { thick } else { 0.0 })
            }
        };
        (o, center, r)
    }
}

/// Free cells (clearance ≥ `free`) of a scene on a [`REACH_CELL`] grid, labelled by
/// 4-connected region.
struct ReachGrid {
    origin: [f32; 2],
    nx: usize,
    ny: usize,
    labels: Vec<u32>,
}

impl ReachGrid {
    fn new(scene: &Scene, free: f32) -> ReachGrid {
        let b = scene.bounds;
        let nx = (((b[2] - b[0]) / REACH_CELL).ceil() as usize).max(1);
        let ny = (((b[3] - b[1]) / REACH_CELL).ceil() as usize).max(1);
        let solids: Vec<&Solid> = scene.solids.iter().collect();
        let band: Vec<_> = solids.iter().filter_map(|s| s.footprint(0.0, super::robot::ROBOT_HEIGHT)).collect();
        let centre = |i: usize, j: usize| [b[0] + (i as f32 + 0.5) * REACH_CELL, b[1] + (j as f32 + 0.5) * REACH_CELL];
        let open: Vec<bool> = (0..nx * ny)
            .map(|k| {
                let p = centre(k % nx, k / nx);
                let inside = p[0] - free >= b[0] && p[0] + free <= b[2] && p[1] - free >= b[1] && p[1] + free <= b[3];
                inside && band.iter().all(|f| f.signed_distance(p) >= free)
            })
            .collect();
        let mut labels = vec![0u32; nx * ny];
        let mut next = 0u32;
        let mut stack = Vec::new();
        for k in 0..nx * ny {
            if !open[k] || labels[k] != 0 {
                continue;
            }
            next += 1;
            labels[k] = next;
            stack.push(k);
            while let Some(c) = stack.pop() {
                let (i, j) = (c % nx, c / nx);
                let mut visit = |n: usize| {
                    if open[n] && labels[n] == 0 {
                        labels[n] = next;
                        stack.push(n);
                    }
                };
                if i > 0 {
                    visit(c - 1);
                }
                if i + 1 < nx {
                    visit(c + 1);
                }
                if j > 0 {
                    visit(c - nx);
                }
                if j + 1 < ny {
                    visit(c + nx);
                }
            }
        }
        ReachGrid { origin: [b[0], b[1]], nx, ny, labels }
    }

    /// The region of the cell holding `p`, `None` if that cell is not free.
    fn label(&self, p: [f32; 2]) -> Option<u32> {
        let i = ((p[0] - self.origin[0]) / REACH_CELL).floor();
        let j = ((p[1] - self.origin[1]) / REACH_CELL).floor();
        if i < 0.0 || j < 0.0 || i as usize >= self.nx || j as usize >= self.ny {
            return None;
        }
        let l = self.labels[j as usize * self.nx + i as usize];
        (l != 0).then_some(l)
    }
}
