//! The wgpu off-screen renderer: the scene uploaded once, many views per submit.
//!
//! Layout of one batch: an atlas texture of `cols × rows` tiles of `W × H`,
//! one tile per view. Every view is drawn in the same render pass with its
//! own viewport and scissor (so no triangle can bleed into a neighbour),
//! selecting its camera by `instance_index` from a storage buffer, and drawing
//! only the index ranges of solids whose bounding circle meets its frustum
//! (on lavapipe vertex work dominates). The colour
//! target receives linear z-depth (R32Float, or R32Uint holding the same bits
//! when the adapter cannot render R32Float); a Depth32Float buffer resolves
//! visibility. The atlas is copied once into a staging buffer with
//! `bytes_per_row` padded to 256, mapped, and the padding stripped while
//! copying into the caller's slice. Textures and buffers grow and are then
//! reused; nothing on the GPU is recreated per call.

use super::mesh::Mesh;
use super::{check_render_args, CameraModel, DepthRenderer};
use crate::sim::{Pose2, Scene, Shape};
use crate::{Error, Result};
use std::sync::{Arc, Mutex};
use wgpu::util::DeviceExt;

/// One view's camera as the shader sees it (`struct View` in depth.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuView {
    origin: [f32; 4],
    axes: [f32; 4],
    proj: [f32; 4],
}

/// Per-size GPU resources, reused while the image size and batch fit.
struct Targets {
    width: usize,
    height: usize,
    cols: usize,
    rows: usize,
    color: wgpu::TextureView,
    color_tex: wgpu::Texture,
    depth: wgpu::TextureView,
    staging: wgpu::Buffer,
    padded_row: usize,
}

/// The wgpu depth renderer (see the module docs).
pub struct WgpuRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    name: String,
    /// The adapter is a software rasteriser (e.g. Mesa's lavapipe), not a GPU.
    software: bool,
    color_format: wgpu::TextureFormat,
    max_dim: usize,
    scene_pipeline: wgpu::RenderPipeline,
    floor_pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    views: wgpu::Buffer,
    views_cap: usize,
    bind_group: wgpu::BindGroup,
    vertices: Option<wgpu::Buffer>,
    indices: Option<wgpu::Buffer>,
    /// Per solid: its index range in the mesh and its bounding circle in the floor plane
    /// (centre x, y, radius), for per-view culling.
    parts: Vec<(std::ops::Range<u32>, [f32; 3])>,
    /// Index ranges of the current view's visible solids, merged (reused).
    runs: Vec<std::ops::Range<u32>>,
    floor: bool,
    targets: Option<Targets>,
    scratch: Vec<GpuView>,
    mapped: Arc<Mutex<Option<std::result::Result<(), wgpu::BufferAsyncError>>>>,
}

/// Points `XDG_RUNTIME_DIR` at a fresh 0700 directory when it is unset, so that
/// the Vulkan loader's window-system probing does not print errors on headless
/// machines. Changing the environment is only sound while no other thread
/// reads it: call this from `main`-like code before spawning threads (the CLI
/// does; tests do it before creating renderers).
pub fn ensure_xdg_runtime_dir() {
    #[cfg(unix)]
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("navrl-xdg-{}", std::process::id()));
        let ok = std::fs::create_dir_all(&dir).is_ok() && {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok()
        };
        if ok {
            std::env::set_var("XDG_RUNTIME_DIR", dir);
        }
    }
}

fn gpu_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Render(format!("wgpu: {what}: {e}"))
}

impl WgpuRenderer {
    /// Whether the adapter is a software rasteriser (a CPU Vulkan driver such as lavapipe).
    pub fn is_software(&self) -> bool {
        self.software
    }

    /// Opens the first adapter wgpu finds (honouring `WGPU_BACKEND`,
    /// `WGPU_ADAPTER_NAME` and `WGPU_POWER_PREF`); `Err` when there is none.
    pub fn new() -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(&instance, None))
            .map_err(|e| gpu_err("no adapter", e))?;
        let info = adapter.get_info();
        let name = format!("wgpu ({}, {:?})", info.name, info.backend);
        let software = info.device_type == wgpu::DeviceType::Cpu;
        let float_ok = adapter
            .get_texture_format_features(wgpu::TextureFormat::R32Float)
            .allowed_usages
            .contains(wgpu::TextureUsages::RENDER_ATTACHMENT);
        let color_format = if float_ok { wgpu::TextureFormat::R32Float } else { wgpu::TextureFormat::R32Uint };
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("navrl depth"),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| gpu_err("request_device", e))?;
        let max_dim = limits.max_texture_dimension_2d.min(8192) as usize;

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("depth.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("depth.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("views"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("depth"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let fs = if float_ok { "fs_float" } else { "fs_uint" };
        let vertex_layout = [Some(wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
        })];
        let make = |vs: &str, buffers: &[Option<wgpu::VertexBufferLayout>]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(vs),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState { module: &shader, entry_point: Some(vs), compilation_options: Default::default(), buffers },
                // No culling: a solid cut by the near plane shows its far wall, as on the CPU.
                primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: wgpu::TextureFormat::Depth32Float,
                    depth_write_enabled: Some(true),
                    // Reversed z: nearer is larger.
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState { format: color_format, blend: None, write_mask: wgpu::ColorWrites::RED })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let scene_pipeline = make("vs_scene", &vertex_layout);
        let floor_pipeline = make("vs_floor", &[]);
        let views_cap = 64;
        let views = Self::views_buffer(&device, views_cap);
        let bind_group = Self::bind(&device, &layout, &views);
        Ok(WgpuRenderer {
            device,
            queue,
            name,
            software,
            color_format,
            max_dim,
            scene_pipeline,
            floor_pipeline,
            layout,
            views,
            views_cap,
            bind_group,
            vertices: None,
            indices: None,
            parts: Vec::new(),
            runs: Vec::new(),
            floor: false,
            targets: None,
            scratch: Vec::new(),
            mapped: Arc::new(Mutex::new(None)),
        })
    }

    /// The colour format in use: R32Float, or R32Uint as the bit-cast fallback.
    pub fn color_format(&self) -> wgpu::TextureFormat {
        self.color_format
    }

    fn views_buffer(device: &wgpu::Device, cap: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("views"),
            size: (cap * std::mem::size_of::<GpuView>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    fn bind(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, views: &wgpu::Buffer) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("views"),
            layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: views.as_entire_binding() }],
        })
    }

    /// Largest batch one atlas holds at this size.
    fn capacity(&self, cam: &CameraModel) -> usize {
        (self.max_dim / cam.width) * (self.max_dim / cam.height)
    }

    /// Makes sure the atlas holds `n` views of `cam`'s size (grow only).
    fn ensure_targets(&mut self, cam: &CameraModel, n: usize) {
        let (w, h) = (cam.width, cam.height);
        if let Some(t) = &self.targets {
            if t.width == w && t.height == h && t.cols * t.rows >= n {
                return;
            }
        }
        let max_cols = self.max_dim / w;
        let cols = n.min(max_cols).max(1);
        let rows = n.div_ceil(cols);
        let (aw, ah) = ((cols * w) as u32, (rows * h) as u32);
        let size = wgpu::Extent3d { width: aw, height: ah, depth_or_array_layers: 1 };
        let color_tex = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth atlas"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.color_format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let depth_tex = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("z-buffer"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize;
        let padded_row = (aw as usize * 4).div_ceil(align) * align;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("depth staging"),
            size: (padded_row * ah as usize) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.targets = Some(Targets {
            width: w,
            height: h,
            cols,
            rows,
            color: color_tex.create_view(&Default::default()),
            depth: depth_tex.create_view(&Default::default()),
            color_tex,
            staging,
            padded_row,
        });
    }

    /// Renders `poses.len() ≤ capacity` views in one submit and reads them back once.
    fn render_batch(&mut self, cam: &CameraModel, poses: &[Pose2], out: &mut [f32]) -> Result<()> {
        let n = poses.len();
        if n > self.views_cap {
            self.views_cap = n.next_power_of_two();
            self.views = Self::views_buffer(&self.device, self.views_cap);
            self.bind_group = Self::bind(&self.device, &self.layout, &self.views);
        }
        self.ensure_targets(cam, n);
        let (th, tv) = (cam.tan_half_h(), cam.tan_half_v());
        self.scratch.clear();
        self.scratch.extend(poses.iter().map(|p| {
            let f = cam.frame(*p);
            GpuView {
                origin: [f.origin[0], f.origin[1], f.origin[2], 0.0],
                axes: [f.forward[0], f.forward[1], f.right[0], f.right[1]],
                proj: [1.0 / th, 1.0 / tv, cam.near, cam.max_range],
            }
        }));
        self.queue.write_buffer(&self.views, 0, bytemuck::cast_slice(&self.scratch));
        let t = self.targets.as_ref().expect("ensure_targets ran");
        let (w, h) = (cam.width, cam.height);
        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("depth") });
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("depth views"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &t.color,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &t.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            for (k, &pose) in poses.iter().enumerate() {
                let (x, y) = ((k % t.cols * w) as u32, (k / t.cols * h) as u32);
                pass.set_viewport(x as f32, y as f32, w as f32, h as f32, 0.0, 1.0);
                pass.set_scissor_rect(x, y, w as u32, h as u32);
                let inst = k as u32..k as u32 + 1;
                if self.floor {
                    pass.set_pipeline(&self.floor_pipeline);
                    pass.draw(0..6, inst.clone());
                }
                if let (Some(vb), Some(ib)) = (&self.vertices, &self.indices) {
                    // Only the solids whose bounding circle meets this view's frustum:
                    // on a software rasteriser, vertex work is most of the cost.
                    visible_runs(cam, &cam.frame(pose), &self.parts, &mut self.runs);
                    if !self.runs.is_empty() {
                        pass.set_pipeline(&self.scene_pipeline);
                        pass.set_vertex_buffer(0, vb.slice(..));
                        pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
                        for r in &self.runs {
                            pass.draw_indexed(r.clone(), 0, inst.clone());
                        }
                    }
                }
            }
        }
        let used_rows = n.div_ceil(t.cols);
        let used_cols = n.min(t.cols);
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &t.color_tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &t.staging,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(t.padded_row as u32), rows_per_image: None },
            },
            wgpu::Extent3d { width: (used_cols * w) as u32, height: (used_rows * h) as u32, depth_or_array_layers: 1 },
        );
        self.queue.submit([enc.finish()]);

        let bytes = (t.padded_row * used_rows * h) as u64;
        let slice = t.staging.slice(..bytes);
        let mapped = Arc::clone(&self.mapped);
        slice.map_async(wgpu::MapMode::Read, move |r| *mapped.lock().unwrap() = Some(r));
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| gpu_err("poll", e))?;
        match self.mapped.lock().unwrap().take() {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(gpu_err("mapping the staging buffer", e)),
            None => return Err(Error::Render("wgpu: staging buffer not mapped after poll".into())),
        }
        {
            let data = slice.get_mapped_range().map_err(|e| gpu_err("get_mapped_range", e))?;
            // Strip the row padding: view k's row j starts at (tile_y·H + j)·padded + tile_x·W·4.
            for (k, img) in out.chunks_exact_mut(w * h).enumerate() {
                let (tx, ty) = (k % t.cols, k / t.cols);
                for (j, row) in img.chunks_exact_mut(w).enumerate() {
                    let start = (ty * h + j) * t.padded_row + tx * w * 4;
                    let src: &[u8] = &data[start..start + w * 4];
                    // R32Float and the R32Uint fallback carry the same bits.
                    for (o, b) in row.iter_mut().zip(src.chunks_exact(4)) {
                        *o = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                    }
                }
            }
        }
        t.staging.unmap();
        Ok(())
    }
}

/// Merged index ranges of the parts whose bounding circle (x, y, r) can be
/// seen by the camera at `fr`: not behind the near plane, not beyond the far
/// limit, not outside the horizontal field of view. Conservative: it never
/// drops a visible part.
fn visible_runs(
    cam: &CameraModel,
    fr: &super::CameraFrame,
    parts: &[(std::ops::Range<u32>, [f32; 3])],
    runs: &mut Vec<std::ops::Range<u32>>,
) {
    runs.clear();
    let th = cam.tan_half_h();
    // Unit normals of the left and right side planes of the frustum, in (z, x) camera coordinates.
    let norm = 1.0 / (1.0 + th * th).sqrt();
    for (range, [x, y, r]) in parts {
        let rel = [x - fr.origin[0], y - fr.origin[1]];
        let zc = rel[0] * fr.forward[0] + rel[1] * fr.forward[1];
        let xc = rel[0] * fr.right[0] + rel[1] * fr.right[1];
        // Signed distances to the planes x = ±th·z (negative = inside).
        let visible = zc + r >= cam.near && zc - r <= cam.max_range && (xc - th * zc) * norm <= *r && (-xc - th * zc) * norm <= *r;
        if !visible {
            continue;
        }
        match runs.last_mut() {
            Some(last) if last.end == range.start => last.end = range.end,
            _ => runs.push(range.clone()),
        }
    }
}

impl DepthRenderer for WgpuRenderer {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn set_scene(&mut self, scene: &Scene) -> Result<()> {
        let mut mesh = Mesh::default();
        self.parts.clear();
        for solid in &scene.solids {
            let start = mesh.indices.len() as u32;
            mesh.add_solid(solid);
            let r = match solid.shape {
                Shape::Cuboid { half_extents: [hx, hy, _] } => (hx * hx + hy * hy).sqrt(),
                Shape::Cylinder { radius, .. } | Shape::Sphere { radius } => radius,
            };
            // Pad by the tessellation's outward error.
            let bound = [solid.center[0], solid.center[1], r * 1.01 + 1e-3];
            self.parts.push((start..mesh.indices.len() as u32, bound));
        }
        self.floor = scene.floor;
        if mesh.indices.is_empty() {
            self.vertices = None;
            self.indices = None;
            return Ok(());
        }
        self.vertices = Some(self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene vertices"),
            contents: bytemuck::cast_slice(&mesh.positions),
            usage: wgpu::BufferUsages::VERTEX,
        }));
        self.indices = Some(self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene indices"),
            contents: bytemuck::cast_slice(&mesh.indices),
            usage: wgpu::BufferUsages::INDEX,
        }));
        Ok(())
    }

    fn render(&mut self, camera: &CameraModel, poses: &[Pose2], out: &mut [f32]) -> Result<()> {
        check_render_args(camera, poses, out)?;
        let cap = self.capacity(camera);
        if cap == 0 {
            return Err(Error::Argument(format!(
                "wgpu renderer: image {}x{} exceeds the texture limit {}",
                camera.width, camera.height, self.max_dim
            )));
        }
        let n = camera.pixels();
        for (chunk, dst) in poses.chunks(cap).zip(out.chunks_mut(cap * n)) {
            self.render_batch(camera, chunk, dst)?;
        }
        Ok(())
    }
}
