// Visibility pass: every triangle of the scene rasterised into an R32Uint target holding the global triangle
// index of the nearest surface at each texel centre. Vertices go through the lens distortion, so texel
// centres are the output pixels' own samples (exact for the small triangles of dense meshes, whose edges
// barely bend); the straight edges of large triangles are off by up to a fraction of a pixel, which the
// exact ray test of the resolve pass corrects.
// Vertices are pulled from storage buffers (non-indexed draw, 3 invocations per triangle), so no
// primitive-index feature is needed.

struct View {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    // Output pixel coordinates (u, v) to NDC: x = sx * u + tx, y = sy * v + ty.
    ndc_sx: f32,
    ndc_tx: f32,
    ndc_sy: f32,
    ndc_ty: f32,
    // Brown-Conrady coefficients, as robots::Distortion.
    k1: f32,
    k2: f32,
    p1: f32,
    p2: f32,
    k3: f32,
    // Largest squared normalised radius the distortion polynomial is evaluated at; beyond it the
    // displacement of the point at that radius is used (the polynomial folds over far outside the image).
    r2max: f32,
    near_m: f32,
    far_m: f32,
    // First transform of this view in `transforms`.
    transform_base: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

fn distort(x: vec2<f32>) -> vec2<f32> {
    let r2 = dot(x, x);
    var s = 1.0;
    if (r2 > view.r2max) {
        s = sqrt(view.r2max / r2);
    }
    let c = x * s;
    let q2 = dot(c, c);
    let radial = 1.0 + q2 * (view.k1 + q2 * (view.k2 + q2 * view.k3));
    let dx = 2.0 * view.p1 * c.x * c.y + view.p2 * (q2 + 2.0 * c.x * c.x);
    let dy = view.p1 * (q2 + 2.0 * c.y * c.y) + 2.0 * view.p2 * c.x * c.y;
    return x + (c * radial + vec2<f32>(dx, dy) - c);
}

@group(0) @binding(0) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read> indices: array<u32>;
@group(0) @binding(2) var<storage, read> tri_info: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> transforms: array<mat4x4<f32>>;
@group(0) @binding(4) var<uniform> view: View;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) tri: u32,
};

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> VsOut {
    let tri = vi / 3u;
    let p_item = positions[indices[vi]].xyz;
    let t = transforms[view.transform_base + tri_info[tri].x];
    let p = (t * vec4<f32>(p_item, 1.0)).xyz;
    // Depth maps near..far to 0..1, so the hardware clips exactly at z = near and z = far.
    let zc = view.far_m / (view.far_m - view.near_m) * (p.z - view.near_m);
    // In front of the near plane: the distorted projection. Behind it (only triangles the hardware clips
    // at the near plane) the pinhole one, which stays linear in p as clipping needs.
    var xd = p.xy;
    if (p.z >= view.near_m) {
        xd = distort(p.xy / p.z) * p.z;
    }
    let u = view.fx * xd.x + view.cx * p.z;
    let v = view.fy * xd.y + view.cy * p.z;
    var out: VsOut;
    out.clip = vec4<f32>(view.ndc_sx * u + view.ndc_tx * p.z, view.ndc_sy * v + view.ndc_ty * p.z, zc, p.z);
    out.tri = tri;
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) u32 {
    return in.tri;
}
