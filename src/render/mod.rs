//! The depth camera: two renderers with one interface, and the preprocessing to network input.
//!
//! [`CpuRenderer`] is exact and fast for the scene's primitives (floor, yawed
//! boxes, vertical cylinders, spheres); [`WgpuRenderer`] rasterises meshes of
//! the same primitives off screen, many views per submit, on any Vulkan/Metal/
//! DX12 adapter including Mesa's lavapipe CPU driver. Both return z-depth in
//! metres and agree within the tolerance stated in `tests/suite/render_agreement.rs`.
//! [`RefRenderer`] casts parry3d rays per pixel: slow, for tests only.
//!
//! ```
//! use navrl::render::{make_renderer, CameraModel, RendererKind};
//! use navrl::sim::{Pose2, Scene};
//! let scene = Scene { bounds: [-5.0, -5.0, 5.0, 5.0], solids: vec![], floor: true };
//! let cam = CameraModel::turtlebot(80, 64);
//! let mut r = make_renderer(RendererKind::Cpu).unwrap();
//! r.set_scene(&scene).unwrap();
//! let mut depth = vec![0.0; cam.pixels()];
//! r.render(&cam, &[Pose2::default()], &mut depth).unwrap();
//! assert_eq!(depth[0], 0.0); // top-left: sky, no return
//! assert!(depth[cam.pixels() - 1] > 0.5); // bottom row: floor
//! ```

pub mod camera;
pub mod cpu;
pub mod map;
pub mod mesh;
pub mod preprocess;
pub mod reference;
pub mod scenes;
pub mod wgpu;

pub use camera::{CameraFrame, CameraModel};
pub use cpu::CpuRenderer;
pub use preprocess::{encode_depth, normalise_depth, DepthEncoding, DepthNoise, DepthProfile};
pub use reference::RefRenderer;
pub use wgpu::WgpuRenderer;

use crate::sim::{Pose2, Scene};
use crate::{Error, Result};
use serde::Deserialize;

/// Which renderer to use (`renderer = "auto" | "wgpu" | "cpu"` in a config).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RendererKind {
    /// wgpu when an adapter exists, else the CPU renderer.
    #[default]
    Auto,
    /// The wgpu off-screen renderer; an error if no adapter exists.
    Wgpu,
    /// The analytic CPU renderer.
    Cpu,
}

impl std::str::FromStr for RendererKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(RendererKind::Auto),
            "wgpu" => Ok(RendererKind::Wgpu),
            "cpu" => Ok(RendererKind::Cpu),
            _ => Err(Error::Argument(format!("renderer `{s}`: expected `auto`, `wgpu` or `cpu`"))),
        }
    }
}

impl std::fmt::Display for RendererKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RendererKind::Auto => "auto",
            RendererKind::Wgpu => "wgpu",
            RendererKind::Cpu => "cpu",
        })
    }
}

/// A depth renderer: a scene set once, then batches of views.
pub trait DepthRenderer: Send {
    /// What renders, e.g. `"cpu"` or `"wgpu (llvmpipe (LLVM 15.0.6, 256 bits), Vulkan)"`.
    fn name(&self) -> String;
    /// The long story behind [`DepthRenderer::name`], if any (e.g. why `auto` did not take
    /// an adapter); `navrl render --verbose` prints it.
    fn detail(&self) -> Option<String> {
        None
    }
    /// Uploads the static geometry; call once per world (again if it changes).
    fn set_scene(&mut self, scene: &Scene) -> Result<()>;
    /// z-depth (metres along the optical axis) for each pose; `out.len()` must be
    /// `poses.len() * width * height`, row-major per image, row 0 = top,
    /// column 0 = left; 0.0 where nothing is hit within `[near, max_range]`.
    fn render(&mut self, camera: &CameraModel, poses: &[Pose2], out: &mut [f32]) -> Result<()>;
}

/// Creates a renderer. `Auto` takes wgpu on a hardware adapter and the CPU renderer when
/// there is none or only a software one; [`DepthRenderer::name`] says which was picked and why.
pub fn make_renderer(kind: RendererKind) -> Result<Box<dyn DepthRenderer>> {
    match kind {
        RendererKind::Cpu => Ok(Box::new(CpuRenderer::new())),
        RendererKind::Wgpu => Ok(Box::new(WgpuRenderer::new()?)),
        // A software adapter (lavapipe) renders these scenes ~50x slower than
        // the exact CPU renderer (benches/render.rs), so `auto` takes wgpu only
        // on a real GPU; `renderer = "wgpu"` still forces it.
        RendererKind::Auto => match WgpuRenderer::new() {
            Ok(r) if !r.is_software() => Ok(Box::new(r)),
            Ok(r) => Ok(Box::new(CpuRenderer::with_note(
                "auto: software GPU adapter only",
                format!(
                    "the only wgpu adapter, {}, is a software rasteriser, slower than the CPU renderer; renderer = \"wgpu\" forces it",
                    r.name()
                ),
            ))),
            Err(e) => Ok(Box::new(CpuRenderer::with_note("auto: no GPU adapter", format!("wgpu found no adapter: {e}")))),
        },
    }
}

/// Checks the arguments every renderer's `render` receives.
pub(crate) fn check_render_args(camera: &CameraModel, poses: &[Pose2], out: &[f32]) -> Result<()> {
    camera.validate()?;
    let want = poses.len() * camera.pixels();
    if out.len() != want {
        return Err(Error::Shape {
            op: "depth render",
            message: format!("out has {} floats, expected {} poses x {}x{} = {want}", out.len(), poses.len(), camera.width, camera.height),
        });
    }
    if let Some((i, p)) = poses.iter().enumerate().find(|(_, p)| !(p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite())) {
        return Err(Error::NonFinite { what: format!("pose {i} of a depth render: {p:?}") });
    }
    Ok(())
}
