//! `navrl render`: one depth image from a world's start pose, and a top-down map.

use crate::render::map::{depth_image, draw_map, MapMarks};
use crate::render::{make_renderer, normalise_depth, CameraModel, DepthProfile, RendererKind};
use crate::sim::robot::ROBOT_RADIUS;
use crate::sim::World;
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `navrl render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// World name (./worlds/NAME.toml, else the shipped one; `navrl list worlds`) or path to a world file.
    #[arg(long, default_value = "obstacles")]
    pub world: String,
    /// Index of the start pose the robot stands at (0-based, into the world's `starts`).
    #[arg(long, default_value_t = 0)]
    pub start: usize,
    /// Renderer: `auto` (wgpu on a hardware GPU, else cpu: faster than a software Vulkan adapter), `wgpu` or `cpu`.
    #[arg(long, default_value = "auto")]
    pub renderer: String,
    /// Image size in pixels, WIDTHxHEIGHT (80x64 standard, 160x128 for the "L" agents).
    #[arg(long, default_value = "80x64")]
    pub size: String,
    /// Depth profile: `gazebo` (0.05–8 m) or `xtion` (0.8–3.5 m, outside reads 0).
    #[arg(long, default_value = "gazebo")]
    pub profile: String,
    /// Output depth PNG (greyscale: black = no return, white = nearest, dark grey = far clip),
    /// each pixel upscaled by --scale (nearest neighbour) so it can be seen.
    #[arg(long)]
    pub out: PathBuf,
    /// Upscaling factor of the depth PNG (1 = one PNG pixel per camera pixel).
    #[arg(long, default_value_t = 4)]
    pub scale: usize,
    /// Also write a top-down map PNG: obstacles (boxes grey, cylinders blue, spheres brown;
    /// darker = taller), starts (green rings with a heading tick), goals (red dots in a ring of the goal radius) and the
    /// robot at the start pose (orange) with its heading and the camera's FOV (2 m lines).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Map resolution, pixels per metre.
    #[arg(long, default_value_t = 80.0)]
    pub map_scale: f32,
    /// Also say why `auto` picked the renderer it did (the adapters it found).
    #[arg(long)]
    pub verbose: bool,
    /// Procedural worlds: draw the layout of this seed (any u64; training draws seeds below 2^62).
    #[arg(long, conflicts_with = "layout")]
    pub layout_seed: Option<u64>,
    /// Procedural worlds: draw layout I of the file's fixed evaluation list (default 0).
    #[arg(long)]
    pub layout: Option<u64>,
}

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> anyhow::Result<(usize, usize)> {
    let (w, h) = s.split_once(['x', 'X']).with_context(|| format!("--size `{s}`: expected WIDTHxHEIGHT, e.g. 80x64"))?;
    let w: usize = w.trim().parse().with_context(|| format!("--size `{s}`: width `{w}` is not a whole number"))?;
    let h: usize = h.trim().parse().with_context(|| format!("--size `{s}`: height `{h}` is not a whole number"))?;
    anyhow::ensure!(w >= 1 && h >= 1 && w <= 4096 && h <= 4096, "--size `{s}`: each side must be 1..=4096");
    Ok((w, h))
}

/// Runs `navrl render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let kind: RendererKind = args.renderer.parse()?;
    let profile: DepthProfile = args.profile.parse()?;
    let (w, h) = parse_size(&args.size)?;
    anyhow::ensure!(args.scale >= 1 && args.scale <= 64, "--scale {}: must be 1..=64", args.scale);
    anyhow::ensure!(
        args.map_scale.is_finite() && args.map_scale >= 1.0 && args.map_scale <= 1000.0,
        "--map-scale {}: must be 1..=1000 pixels per metre",
        args.map_scale
    );
    // The PNG is built in memory: gray pixels, and as much again while it is encoded.
    let png_bytes = 2 * (w * args.scale) as u64 * (h * args.scale) as u64;
    if let Some(msg) = crate::resources::exceeds_memory(png_bytes, &format!("--size {} at --scale {}", args.size, args.scale)) {
        anyhow::bail!("{msg}");
    }
    crate::render::wgpu::ensure_xdg_runtime_dir();
    let mut world = World::load(&args.world)?;
    if let Some(l) = world.procedural.clone() {
        let seed = match (args.layout_seed, args.layout) {
            (Some(seed), _) => seed,
            (None, Some(i)) => {
                anyhow::ensure!(
                    i < l.spec.layouts,
                    "--layout {i}: world `{}` lists {} evaluation layouts (0..{})",
                    world.name,
                    l.spec.layouts,
                    l.spec.layouts
                );
                l.spec.eval_layout_seed(i)
            }
            (None, None) => l.seed,
        };
        world = l.spec.layout(seed)?;
        println!(
            "world {}: layout seed {seed} ({} solids with the walls, {} starts, {} goals)",
            world.name,
            world.scene.solids.len(),
            world.starts.len(),
            world.goals.len()
        );
    } else if args.layout_seed.is_some() || args.layout.is_some() {
        anyhow::bail!("--layout-seed / --layout: world `{}` is not procedural (it has one layout)", world.name);
    }
    if args.map.is_some() {
        let [x0, y0, x1, y1] = world.scene.bounds.map(f64::from);
        let side = |a: f64, b: f64| ((b - a) * args.map_scale as f64).ceil();
        // RGB pixels, and as much again while encoding.
        let map_bytes = 6.0 * side(x0, x1) * side(y0, y1);
        let what =
            format!("a map of the {:.0} × {:.0} m arena of world `{}` at --map-scale {}", x1 - x0, y1 - y0, world.name, args.map_scale);
        if let Some(msg) = crate::resources::exceeds_memory(map_bytes.min(u64::MAX as f64) as u64, &what) {
            anyhow::bail!("{msg}; lower --map-scale");
        }
    }
    let pose = *world.starts.get(args.start).with_context(|| {
        format!("--start {}: world `{}` has {} starts (0..{})", args.start, world.name, world.starts.len(), world.starts.len())
    })?;

    let mut cam = CameraModel::turtlebot(w, h);
    cam.max_range = profile.far();
    let mut renderer = make_renderer(kind)?;
    renderer.set_scene(&world.scene)?;
    let mut raw = vec![0.0; cam.pixels()];
    renderer.render(&cam, &[pose], &mut raw)?;
    let mut norm = vec![0.0; raw.len()];
    normalise_depth(profile, &raw, &mut norm);

    let png = encode(depth_image(&norm, w, h, args.scale).into())?;
    crate::fsutil::atomic_write(&args.out, &png)?;
    let hits: Vec<f32> = raw.iter().copied().filter(|z| *z > 0.0).collect();
    let (lo, hi) = hits.iter().fold((f32::INFINITY, 0.0f32), |(a, b), &z| (a.min(z), b.max(z)));
    println!(
        "world {} start {} pose ({:.3}, {:.3}, {:.1}°), renderer {}, {w}x{h} {profile}",
        world.name,
        args.start,
        pose.x,
        pose.y,
        pose.yaw.to_degrees(),
        renderer.name()
    );
    if let (true, Some(detail)) = (args.verbose, renderer.detail()) {
        println!("renderer: {detail}");
    }
    if hits.is_empty() {
        println!("depth: no returns");
    } else {
        println!("depth: {} of {} pixels hit, {lo:.3}..{hi:.3} m", hits.len(), raw.len());
    }
    println!("wrote {} ({}x{} PNG, x{} nearest)", args.out.display(), w * args.scale, h * args.scale, args.scale);

    if let Some(map_path) = &args.map {
        let marks = MapMarks {
            starts: &world.starts,
            goals: &world.goals,
            goal_radius: world.rules.goal_radius.max(0.05),
            robot: Some(pose),
            robot_radius: ROBOT_RADIUS,
            camera: &cam,
        };
        let img = draw_map(&world.scene, &marks, args.map_scale);
        let (mw, mh) = (img.width(), img.height());
        crate::fsutil::atomic_write(map_path, &encode(img.into())?)?;
        println!("wrote {} ({mw}x{mh} PNG map)", map_path.display());
    }
    Ok(())
}

fn encode(img: image::DynamicImage) -> anyhow::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).context("encoding PNG")?;
    Ok(bytes)
}
