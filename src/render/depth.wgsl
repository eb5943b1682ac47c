// Linear z-depth of the scene, one view per atlas tile (see wgpu.rs).
//
// Clip space is "reversed z" with a finite far plane: ndc depth = 1 at the near
// plane and 0 at max_range, so the hardware clips exactly at [near, max_range]
// and Depth32Float keeps its precision where depths are large. The colour
// target receives the camera-space z, interpolated perspective-correctly
// (it is affine in world position, so the interpolation is exact).

struct View {
    // Optical centre (x, y, z), unused w.
    origin: vec4<f32>,
    // forward.xy, right.xy in the floor plane.
    axes: vec4<f32>,
    // 1/tan(hfov/2), 1/tan(vfov/2), near, far.
    proj: vec4<f32>,
};

@group(0) @binding(0) var<storage, read> views: array<View>;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) depth: f32,
};

fn project(v: View, p: vec3<f32>) -> VOut {
    let rel = p - v.origin.xyz;
    let z = rel.x * v.axes.x + rel.y * v.axes.y;
    let x = rel.x * v.axes.z + rel.y * v.axes.w;
    let near = v.proj.z;
    let far = v.proj.w;
    var out: VOut;
    out.clip = vec4<f32>(x * v.proj.x, rel.z * v.proj.y, near * (far - z) / (far - near), z);
    out.depth = z;
    return out;
}

@vertex
fn vs_scene(@location(0) pos: vec3<f32>, @builtin(instance_index) view: u32) -> VOut {
    return project(views[view], pos);
}

// The floor z = 0 as a square of side 4·far centred under the camera: it
// covers every floor point with z-depth <= far (lateral offset < far).
@vertex
fn vs_floor(@builtin(vertex_index) vi: u32, @builtin(instance_index) view: u32) -> VOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0));
    let v = views[view];
    let c = corners[vi] * (2.0 * v.proj.w);
    return project(v, vec3<f32>(v.origin.x + c.x, v.origin.y + c.y, 0.0));
}

@fragment
fn fs_float(in: VOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.depth, 0.0, 0.0, 0.0);
}

// Fallback for adapters that cannot render to R32Float: the same bits as u32.
@fragment
fn fs_uint(in: VOut) -> @location(0) vec4<u32> {
    return vec4<u32>(bitcast<u32>(in.depth), 0u, 0u, 0u);
}
