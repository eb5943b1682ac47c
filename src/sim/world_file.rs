//! The world TOML format (raw serde structs) and its expansion into a [`Scene`].
//!
//! The format is documented for users in `docs/WORLDS.md`. Parsing is two
//! steps, as for every navrl file: serde into these raw structs (unknown keys
//! are errors with line and column), then [`resolve`] checks values and builds
//! the typed [`World`](super::World), with errors naming the file, the line
//! and the entity (`obstacle[3] "crate"`, `starts[2]`).

use std::f32::consts::PI;
use std::ops::Range;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::robot::{ROBOT_HEIGHT, ROBOT_RADIUS};
use super::scene::{Pose2, Scene, Shape, Solid};
use super::world::{EpisodeRules, StartJitter, World};
use crate::error::{Error, Result};
use crate::tomlfile::line_column;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawWorld {
    name: Option<String>,
    #[allow(dead_code)]
    description: Option<String>,
    arena: RawArena,
    rules: RawRules,
    #[serde(default)]
    obstacle: Vec<Spanned<RawObstacle>>,
    starts: Option<Spanned<Vec<Spanned<[f32; 3]>>>>,
    #[serde(default)]
    goals: Vec<Spanned<[f32; 2]>>,
    /// A distribution of layouts instead of one (docs/WORLDS.md, "Procedural worlds").
    procedural: Option<super::procedural::RawProcedural>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawArena {
    size: [f32; 2],
    walls: Option<bool>,
    wall_height: Option<f32>,
    wall_thickness: Option<f32>,
    floor: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRules {
    max_steps: usize,
    collision_distance: f32,
    goal_radius: Option<f32>,
    collision_ends_episode: bool,
    eval_episodes: usize,
    start_jitter_m: Option<f32>,
    start_jitter_yaw_deg: Option<f32>,
}

/// One `[[obstacle]]`: a flat record whose meaningful keys depend on `kind`
/// (checked in [`expand`], so that a key that does not apply is an error too).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObstacle {
    pub kind: String,
    pub name: Option<String>,
    pub at: Option<[f32; 2]>,
    pub yaw_deg: Option<f32>,
    pub z: Option<f32>,
    pub size: Option<[f32; 3]>,
    pub radius: Option<f32>,
    pub height: Option<f32>,
    pub from: Option<[f32; 2]>,
    pub to: Option<[f32; 2]>,
    pub thickness: Option<f32>,
    pub top_thickness: Option<f32>,
    pub leg: Option<f32>,
}

/// Obstacle kinds: (kind, required keys, optional keys).
pub(super) const KINDS: &[(&str, &[&str], &[&str])] = &[
    ("box", &["at", "size"], &["yaw_deg", "z"]),
    ("cylinder", &["at", "radius", "height"], &["z"]),
    ("sphere", &["at", "radius"], &["z"]),
    ("wall", &["from", "to"], &["thickness", "height"]),
    ("table", &["at", "size"], &["yaw_deg", "top_thickness", "leg"]),
    ("l_wall", &["at", "size"], &["yaw_deg", "thickness"]),
    ("u_wall", &["at", "size"], &["yaw_deg", "thickness"]),
];

/// Default wall/arm thickness, m.
const WALL_THICKNESS: f32 = 0.1;
/// Default height of walls, m.
const WALL_HEIGHT: f32 = 0.5;
/// Extra clearance a goal needs beyond the robot radius or collision distance, m: none.
const GOAL_MARGIN: f32 = 0.0;

impl RawObstacle {
    fn present(&self) -> Vec<&'static str> {
        let mut keys = Vec::new();
        let mut add = |k: &'static str, p: bool| {
            if p {
                keys.push(k)
            }
        };
        add("at", self.at.is_some());
        add("yaw_deg", self.yaw_deg.is_some());
        add("z", self.z.is_some());
        add("size", self.size.is_some());
        add("radius", self.radius.is_some());
        add("height", self.height.is_some());
        add("from", self.from.is_some());
        add("to", self.to.is_some());
        add("thickness", self.thickness.is_some());
        add("top_thickness", self.top_thickness.is_some());
        add("leg", self.leg.is_some());
        keys
    }
}

/// Error context for one file.
pub(super) struct Ctx<'a> {
    pub path: &'a Path,
    pub text: &'a str,
}

impl Ctx<'_> {
    fn line(&self, offset: usize) -> usize {
        line_column(self.text, offset).0
    }
    /// Line of `key = ...` in the table that starts at `span` (up to the next
    /// table header; toml's span of an array-of-tables element may cover only
    /// its header), else the table's first line.
    fn key_line(&self, span: &Range<usize>, key: &str) -> usize {
        let start = span.start.min(self.text.len());
        let mut offset = 0;
        for (n, l) in self.text[start..].split_inclusive('\n').enumerate() {
            if n > 0 && l.trim_start().starts_with('[') {
                break;
            }
            if let Some((lhs, _)) = l.split_once('=') {
                if lhs.trim() == key {
                    return self.line(start + offset);
                }
            }
            offset += l.len();
        }
        self.line(start)
    }
    pub fn err(&self, line: Option<usize>, field: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Invalid { path: self.path.to_path_buf(), line, field: field.into(), message: message.into() }
    }
    pub fn top(&self, field: &str, message: impl Into<String>) -> Error {
        crate::tomlfile::invalid(self.path, self.text, field, message)
    }
}

pub(super) fn positive(x: f32) -> bool {
    x.is_finite() && x > 0.0
}

/// The largest obstacle dimension a world may give, m: far beyond any room, and small enough
/// that squared distances stay finite in f32 (a 1e30 m box made every clearance NaN).
const MAX_OBSTACLE_M: f32 = 10_000.0;

/// A positive obstacle dimension no larger than [`MAX_OBSTACLE_M`].
fn dimension(x: f32) -> bool {
    positive(x) && x <= MAX_OBSTACLE_M
}

/// Checks `raw` and builds the [`World`]; `path`/`text` are for messages.
pub(super) fn resolve(raw: RawWorld, path: &Path, text: &str) -> Result<World> {
    let cx = Ctx { path, text };
    let name = raw.name.clone().unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());

    // Rules.
    let r = &raw.rules;
    if r.max_steps == 0 {
        return Err(cx.top("rules.max_steps", "must be at least 1 step"));
    }
    if !positive(r.collision_distance) {
        return Err(cx.top("rules.collision_distance", format!("must be > 0 m, got {}", r.collision_distance)));
    }
    if r.eval_episodes == 0 {
        return Err(cx.top("rules.eval_episodes", "must be at least 1 episode"));
    }
    let has_goals = !raw.goals.is_empty() || raw.procedural.as_ref().is_some_and(|p| p.goals.unwrap_or(0) > 0);
    let goal_radius = match (r.goal_radius, !has_goals) {
        (Some(g), _) if !positive(g) => return Err(cx.top("rules.goal_radius", format!("must be > 0 m, got {g}"))),
        (Some(g), _) => g,
        (None, true) => 0.0,
        (None, false) => return Err(cx.top("rules.goal_radius", "is required when the world has goals (m)")),
    };
    let jitter_m = r.start_jitter_m.unwrap_or(0.0);
    if !(jitter_m.is_finite() && (0.0..=0.5).contains(&jitter_m)) {
        return Err(cx.top("rules.start_jitter_m", format!("must lie in 0..=0.5 m, got {jitter_m}")));
    }
    let jitter_yaw = r.start_jitter_yaw_deg.unwrap_or(0.0);
    if !(jitter_yaw.is_finite() && (0.0..=180.0).contains(&jitter_yaw)) {
        return Err(cx.top("rules.start_jitter_yaw_deg", format!("must lie in 0..=180 °, got {jitter_yaw}")));
    }
    let rules = EpisodeRules {
        start_jitter: StartJitter { position_m: jitter_m, yaw_rad: jitter_yaw.to_radians() },
        max_steps: r.max_steps,
        collision_distance: r.collision_distance,
        goal_radius,
        collision_ends_episode: r.collision_ends_episode,
        eval_episodes: r.eval_episodes,
    };

    // Arena and walls.
    let a = &raw.arena;
    if !(positive(a.size[0]) && positive(a.size[1])) {
        return Err(cx.top("arena.size", format!("must be > 0 m in x and y, got {:?}", a.size)));
    }
    let wall_h = a.wall_height.unwrap_or(WALL_HEIGHT);
    let wall_t = a.wall_thickness.unwrap_or(WALL_THICKNESS);
    if !positive(wall_h) {
        return Err(cx.top("arena.wall_height", format!("must be > 0 m, got {wall_h}")));
    }
    if !positive(wall_t) {
        return Err(cx.top("arena.wall_thickness", format!("must be > 0 m, got {wall_t}")));
    }
    let (bounds, mut solids, mut owners) = arena_solids(a.size, a.walls.unwrap_or(true), wall_h, wall_t);

    if let Some(p) = &raw.procedural {
        // Everything but the arena and the rules is drawn per layout.
        if let Some(st) = &raw.starts {
            return Err(cx.err(
                Some(cx.line(st.span().start)),
                "starts",
                "a procedural world samples its starts per layout; remove `starts` (see [procedural] starts)",
            ));
        }
        if let Some(g) = raw.goals.first() {
            return Err(cx.err(
                Some(cx.line(g.span().start)),
                "goals",
                "a procedural world samples its goals per layout; remove `goals` (see [procedural] goals)",
            ));
        }
        if let Some(o) = raw.obstacle.first() {
            return Err(cx.err(
                Some(cx.line(o.span().start)),
                "obstacle",
                "a procedural world draws its obstacles; remove the [[obstacle]] tables (see [procedural] obstacles)",
            ));
        }
        let arena = super::procedural::ArenaSpec {
            size: a.size,
            walls: a.walls.unwrap_or(true),
            wall_height: wall_h,
            wall_thickness: wall_t,
            floor: a.floor.unwrap_or(true),
        };
        let spec = super::procedural::resolve(&cx, p, arena, rules)?;
        return spec.into_world(name, path);
    }

    // Obstacles.
    for (i, o) in raw.obstacle.iter().enumerate() {
        let span = o.span();
        let o = o.get_ref();
        let label = match &o.name {
            Some(n) => format!("obstacle[{i}] \"{n}\""),
            None => format!("obstacle[{i}] ({})", o.kind),
        };
        let parts = expand(&cx, &span, &label, o)?;
        for s in parts {
            solids.push(s);
            owners.push(label.clone());
        }
    }
    let scene = Scene { bounds, solids, floor: a.floor.unwrap_or(true) };

    // Starts.
    let Some(raw_starts) = &raw.starts else {
        return Err(cx.top("starts", "is required: a list of [x m, y m, yaw °] (or a [procedural] table that samples them)"));
    };
    if raw_starts.get_ref().is_empty() {
        return Err(cx.err(
            Some(cx.line(raw_starts.span().start)),
            "starts",
            "the start list is empty; expected at least one [x, y, yaw_deg]",
        ));
    }
    // A jittered start may sit anywhere in its ±start_jitter_m square: the corners are √2·j away.
    let jitter_reach = rules.start_jitter.position_m * std::f32::consts::SQRT_2;
    let need = ROBOT_RADIUS + rules.collision_distance + jitter_reach;
    let mut starts = Vec::new();
    for (i, s) in raw_starts.get_ref().iter().enumerate() {
        let line = Some(cx.line(s.span().start));
        let [x, y, yaw_deg] = *s.get_ref();
        let field = format!("starts[{i}]");
        if !(x.is_finite() && y.is_finite() && yaw_deg.is_finite()) {
            return Err(cx.err(line, field, "must be finite numbers [x m, y m, yaw °]"));
        }
        inside_arena(&cx, line, &field, bounds, [x, y], "start")?;
        if let Some((d, who)) = nearest(&scene, &owners, [x, y]) {
            if d.is_nan() || d < need {
                return Err(cx.err(
                    line,
                    field,
                    format!(
                        "start ({x}, {y}) is {d:.3} m from {who}; expected at least {need:.3} m \
                         (robot radius {ROBOT_RADIUS} m + collision distance {} m + start jitter reach {jitter_reach:.3} m)",
                        rules.collision_distance
                    ),
                ));
            }
        }
        starts.push(Pose2 { x, y, yaw: wrap_deg(yaw_deg) });
    }

    // Goals.
    let goal_need = ROBOT_RADIUS.max(rules.collision_distance) + GOAL_MARGIN;
    let mut goals = Vec::new();
    for (i, g) in raw.goals.iter().enumerate() {
        let line = Some(cx.line(g.span().start));
        let [x, y] = *g.get_ref();
        let field = format!("goals[{i}]");
        if !(x.is_finite() && y.is_finite()) {
            return Err(cx.err(line, field, "must be finite numbers [x m, y m]"));
        }
        inside_arena(&cx, line, &field, bounds, [x, y], "goal")?;
        if let Some((d, who)) = nearest(&scene, &owners, [x, y]) {
            if d.is_nan() || d < goal_need {
                return Err(cx.err(
                    line,
                    field,
                    format!("goal ({x}, {y}) is {d:.3} m from {who}; expected at least {goal_need:.3} m so the robot can stand on it"),
                ));
            }
        }
        goals.push([x, y]);
    }

    Ok(World { name, path: path.to_path_buf(), scene, starts, goals, rules, procedural: None })
}

/// The arena's bounds and its four walls (when `walls`): inner faces on the bounds, the walls
/// overlapping at the corners so that no gap shows.
pub(super) fn arena_solids(size: [f32; 2], walls: bool, wall_h: f32, wall_t: f32) -> ([f32; 4], Vec<Solid>, Vec<String>) {
    let (hx, hy) = (size[0] / 2.0, size[1] / 2.0);
    let bounds = [-hx, -hy, hx, hy];
    let mut solids = Vec::new();
    let mut owners: Vec<String> = Vec::new();
    if walls {
        let t = wall_t / 2.0;
        let hz = wall_h / 2.0;
        for (c, h) in [
            ([hx + t, 0.0], [t, hy + wall_t]),
            ([-hx - t, 0.0], [t, hy + wall_t]),
            ([0.0, hy + t], [hx + wall_t, t]),
            ([0.0, -hy - t], [hx + wall_t, t]),
        ] {
            solids.push(Solid { shape: Shape::Cuboid { half_extents: [h[0], h[1], hz] }, center: [c[0], c[1], hz], yaw: 0.0 });
            owners.push("the arena wall".into());
        }
    }
    (bounds, solids, owners)
}

/// Yaw in degrees -> radians in (−π, π].
fn wrap_deg(deg: f32) -> f32 {
    let mut a = deg.to_radians() % (2.0 * PI);
    if a <= -PI {
        a += 2.0 * PI;
    } else if a > PI {
        a -= 2.0 * PI;
    }
    a
}

fn inside_arena(cx: &Ctx, line: Option<usize>, field: &str, b: [f32; 4], p: [f32; 2], what: &str) -> Result<()> {
    let r = ROBOT_RADIUS;
    if p[0] - r < b[0] || p[0] + r > b[2] || p[1] - r < b[1] || p[1] + r > b[3] {
        return Err(cx.err(
            line,
            field,
            format!(
                "{what} ({}, {}) is outside the arena; expected x in [{}, {}] and y in [{}, {}] (the robot disc inside the walls)",
                p[0],
                p[1],
                b[0] + r,
                b[2] - r,
                b[1] + r,
                b[3] - r
            ),
        ));
    }
    Ok(())
}

/// Smallest clearance from `p` to any solid in the robot's height band, and that solid's owner.
fn nearest<'a>(scene: &Scene, owners: &'a [String], p: [f32; 2]) -> Option<(f32, &'a str)> {
    let mut best: Option<(f32, &str)> = None;
    for (s, who) in scene.solids.iter().zip(owners) {
        if let Some(sec) = s.footprint(0.0, ROBOT_HEIGHT) {
            let d = sec.signed_distance(p);
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, who.as_str()));
            }
        }
    }
    best
}

/// Expands one obstacle into solids (world frame), checking its keys and sizes.
pub(super) fn expand(cx: &Ctx, span: &Range<usize>, label: &str, o: &RawObstacle) -> Result<Vec<Solid>> {
    let at_line = |key: &str| Some(cx.key_line(span, key));
    let Some(&(kind, required, optional)) = KINDS.iter().find(|k| k.0 == o.kind) else {
        let names: Vec<&str> = KINDS.iter().map(|k| k.0).collect();
        return Err(cx.err(
            at_line("kind"),
            format!("{label}.kind"),
            format!("unknown obstacle kind \"{}\"; expected one of {}", o.kind, names.join(", ")),
        ));
    };
    let present = o.present();
    for key in &present {
        if !required.contains(key) && !optional.contains(key) {
            return Err(cx.err(
                at_line(key),
                format!("{label}.{key}"),
                format!(
                    "`{key}` does not apply to a {kind}; a {kind} takes {}{}",
                    required.join(", "),
                    optional.iter().map(|k| format!(", {k} (optional)")).collect::<String>()
                ),
            ));
        }
    }
    for key in required {
        if !present.contains(key) {
            return Err(cx.err(Some(cx.line(span.start)), format!("{label}.{key}"), format!("a {kind} needs `{key}`")));
        }
    }
    let check = |key: &str, v: f32| -> Result<f32> {
        if dimension(v) {
            Ok(v)
        } else {
            Err(cx.err(at_line(key), format!("{label}.{key}"), format!("must be > 0 m and at most {MAX_OBSTACLE_M} m, got {v}")))
        }
    };
    let size = match o.size {
        Some(s) => {
            if !s.iter().all(|&v| dimension(v)) {
                return Err(cx.err(
                    at_line("size"),
                    format!("{label}.size"),
                    format!("every size must be > 0 m and at most {MAX_OBSTACLE_M} m, got {s:?}"),
                ));
            }
            s
        }
        None => [0.0; 3],
    };
    let at = o.at.unwrap_or([0.0, 0.0]);
    if !(at[0].is_finite() && at[1].is_finite()) {
        return Err(cx.err(at_line("at"), format!("{label}.at"), "must be finite [x m, y m]"));
    }
    let yaw = wrap_deg(o.yaw_deg.unwrap_or(0.0));
    let z0 = o.z.unwrap_or(0.0);
    if !(z0.is_finite() && z0 >= 0.0) {
        return Err(cx.err(at_line("z"), format!("{label}.z"), format!("must be >= 0 m (above the floor), got {z0}")));
    }
    let thickness = check("thickness", o.thickness.unwrap_or(WALL_THICKNESS))?;
    // A box with local centre offset (dx, dy), half extents h, bottom at z, rotated with the obstacle.
    let (c, s) = (yaw.cos(), yaw.sin());
    let part = |dx: f32, dy: f32, h: [f32; 3], z: f32| Solid {
        shape: Shape::Cuboid { half_extents: h },
        center: [at[0] + c * dx - s * dy, at[1] + s * dx + c * dy, z + h[2]],
        yaw,
    };
    Ok(match kind {
        "box" => vec![part(0.0, 0.0, [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0], z0)],
        "cylinder" => {
            let radius = check("radius", o.radius.unwrap_or(0.0))?;
            let h = check("height", o.height.unwrap_or(0.0))? / 2.0;
            vec![Solid { shape: Shape::Cylinder { radius, half_height: h }, center: [at[0], at[1], z0 + h], yaw: 0.0 }]
        }
        "sphere" => {
            let radius = check("radius", o.radius.unwrap_or(0.0))?;
            let z = o.z.unwrap_or(radius);
            vec![Solid { shape: Shape::Sphere { radius }, center: [at[0], at[1], z], yaw: 0.0 }]
        }
        "wall" => {
            let (f, t) = (o.from.unwrap_or_default(), o.to.unwrap_or_default());
            let height = check("height", o.height.unwrap_or(WALL_HEIGHT))?;
            let (dx, dy) = (t[0] - f[0], t[1] - f[1]);
            let len = (dx * dx + dy * dy).sqrt();
            if !dimension(len) {
                return Err(cx.err(
                    at_line("to"),
                    format!("{label}.to"),
                    format!("must differ from `from`, at most {MAX_OBSTACLE_M} m away (a wall needs a length > 0 m), got {len} m"),
                ));
            }
            // The wall extends by half its thickness past both ends, so walls meeting at a corner close it.
            let h = [len / 2.0 + thickness / 2.0, thickness / 2.0, height / 2.0];
            vec![Solid { shape: Shape::Cuboid { half_extents: h }, center: [f[0] + dx / 2.0, f[1] + dy / 2.0, h[2]], yaw: dy.atan2(dx) }]
        }
        "table" => {
            let top = check("top_thickness", o.top_thickness.unwrap_or(0.04))?;
            let leg = check("leg", o.leg.unwrap_or(0.05))?;
            let [sx, sy, h] = size;
            if top >= h || 2.0 * leg > sx.min(sy) {
                return Err(cx.err(at_line("size"), format!("{label}.size"), format!("a table of size {size:?} cannot hold a {top} m top on {leg} m legs; expected height > top_thickness and sides >= 2 × leg")));
            }
            let leg_h = [leg / 2.0, leg / 2.0, (h - top) / 2.0];
            let (lx, ly) = (sx / 2.0 - leg / 2.0, sy / 2.0 - leg / 2.0);
            vec![
                part(0.0, 0.0, [sx / 2.0, sy / 2.0, top / 2.0], h - top),
                part(lx, ly, leg_h, 0.0),
                part(-lx, ly, leg_h, 0.0),
                part(lx, -ly, leg_h, 0.0),
                part(-lx, -ly, leg_h, 0.0),
            ]
        }
        "l_wall" => {
            // Corner at `at`; one arm along local +x, one along local +y.
            let [ax, ay, h] = size;
            let t = thickness / 2.0;
            vec![part(ax / 2.0 - t, 0.0, [ax / 2.0 + t, t, h / 2.0], 0.0), part(0.0, ay / 2.0 - t, [t, ay / 2.0 + t, h / 2.0], 0.0)]
        }
        "u_wall" => {
            // Centred on `at`; the base runs along local x at y = -depth/2, the arms along +y, open towards +y.
            let [w, d, h] = size;
            let t = thickness / 2.0;
            vec![
                part(0.0, -d / 2.0, [w / 2.0 + t, t, h / 2.0], 0.0),
                part(-w / 2.0, 0.0, [t, d / 2.0 + t, h / 2.0], 0.0),
                part(w / 2.0, 0.0, [t, d / 2.0 + t, h / 2.0], 0.0),
            ]
        }
        other => return Err(cx.err(at_line("kind"), format!("{label}.kind"), format!("obstacle kind \"{other}\" has no expansion"))),
    })
}
