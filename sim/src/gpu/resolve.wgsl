// Resolve pass: one invocation per output pixel. The pixel's ray through its (undistorted) centre is tested
// exactly against the triangles the visibility pass found in the 3x3 texels around the pixel; the nearest one that the ray hits wins (ties to the lower triangle index, as in the CPU
// renderer). So the winner does not depend on where the hardware put its samples, only on which
// triangles are near, and lens distortion is exact: the ray is the camera model's, not a resampled image.
//
// Coverage uses the signs of r·(p_i × p_j) over the three edges of the camera-frame triangle: exact
// antisymmetry of the cross product makes shared edges watertight, and it needs no projection, so
// triangles crossing the near plane are handled (only the hit point must lie in [near, far]).

const NONE: u32 = 0xffffffffu;

struct Resolve {
    width: u32,
    height: u32,
    vis_w: u32,
    vis_h: u32,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    // Output pixel coordinates of texel (0, 0)'s centre, and texels per pixel.
    ou: f32,
    ov: f32,
    scale: f32,
    near_m: f32,
    far_m: f32,
    transform_base: u32,
    out_base: u32,
    // Triangles at most this long (ideal pixels) are trusted at the pixel's own texel.
    small_px: f32,
    // The second (ideal pinhole space) visibility texture of distorted cameras: texel (0, 0)'s centre in
    // ideal pixel coordinates, and whether it is used.
    ou_ideal: f32,
    ov_ideal: f32,
    use_ideal: u32,
    pad0: u32,
}

@group(0) @binding(0) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read> indices: array<u32>;
@group(0) @binding(2) var<storage, read> tri_info: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> transforms: array<mat4x4<f32>>;
@group(0) @binding(4) var<uniform> P: Resolve;
@group(0) @binding(5) var vis: texture_2d<u32>;
// Undistorted normalised coordinates (x/z, y/z) of each pixel centre.
@group(0) @binding(6) var<storage, read> rays: array<vec2<f32>>;
@group(0) @binding(7) var<storage, read_write> out_tri: array<u32>;
// Camera-frame unit normal (turned towards the camera) and depth z, metres.
@group(0) @binding(8) var<storage, read_write> out_nd: array<vec4<f32>>;
@group(0) @binding(9) var vis_ideal: texture_2d<u32>;

struct Best {
    id: u32,
    z: f32,
    n: vec3<f32>,
    last: u32,
}

// Tests triangle `id` exactly against ray `r`; keeps it in `b` when it is hit nearer.
fn consider(b: ptr<function, Best>, id: u32, r: vec3<f32>) {
    if (id == NONE || id == (*b).last || id == (*b).id) {
        return;
    }
    (*b).last = id;
    let t = transforms[P.transform_base + tri_info[id].x];
    let p0 = cam_vertex(indices[3u * id], t);
    let p1 = cam_vertex(indices[3u * id + 1u], t);
    let p2 = cam_vertex(indices[3u * id + 2u], t);
    let e0 = dot(r, cross(p0, p1));
    let e1 = dot(r, cross(p1, p2));
    let e2 = dot(r, cross(p2, p0));
    let inside = (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) || (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0);
    if (!inside) {
        return;
    }
    let n = cross(p1 - p0, p2 - p0);
    let d = dot(n, p0);
    let den = dot(n, r);
    if (d == 0.0 || den == 0.0) {
        return;
    }
    let z = d / den;
    if (z < P.near_m || z > P.far_m) {
        return;
    }
    if (z < (*b).z || (z == (*b).z && id < (*b).id)) {
        (*b).id = id;
        (*b).z = z;
        (*b).n = n * (-sign(d) / length(n));
    }
}

// Triangles a walk visits at most (see `walk`).
const WALK_STEPS: u32 = 6u;

// Walks the surface from triangle `start` (the one rasterised at the pixel) towards the ray: while the ray
// passes outside the current triangle, steps across the edge it is furthest outside of (never straight
// back), and considers the first triangle whose edges enclose the ray. This finds slivers thinner than a
// texel, which cover no texel centre and so are in none of the gathered texels, between the rasterised
// triangle and the ray.
fn walk(b: ptr<function, Best>, start: u32, r: vec3<f32>) {
    var id = start;
    var prev = NONE;
    for (var step = 0u; step < WALK_STEPS; step = step + 1u) {
        if (id == NONE) {
            return;
        }
        let info = tri_info[id];
        let t = transforms[P.transform_base + info.x];
        let p0 = cam_vertex(indices[3u * id], t);
        let p1 = cam_vertex(indices[3u * id + 1u], t);
        let p2 = cam_vertex(indices[3u * id + 2u], t);
        let e = vec3<f32>(dot(r, cross(p0, p1)), dot(r, cross(p1, p2)), dot(r, cross(p2, p0)));
        // Orientation of the triangle seen along the ray (e.x + e.y + e.z = r · n).
        let es = e * sign(e.x + e.y + e.z);
        if (es.x >= 0.0 && es.y >= 0.0 && es.z >= 0.0) {
            consider(b, id, r);
            return;
        }
        var next = NONE;
        var worst = 0.0;
        for (var k = 0u; k < 3u; k = k + 1u) {
            let nb = info[k + 1u];
            if (es[k] < worst && nb != prev) {
                worst = es[k];
                next = nb;
            }
        }
        prev = id;
        id = next;
    }
}

fn cam_vertex(v: u32, t: mat4x4<f32>) -> vec3<f32> {
    return (t * vec4<f32>(positions[v].xyz, 1.0)).xyz;
}

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) g: vec3<u32>) {
    if (g.x >= P.width || g.y >= P.height) {
        return;
    }
    let pix = g.y * P.width + g.x;
    let xn = rays[pix];
    let r = vec3<f32>(xn, 1.0);
    let fu = (f32(g.x) - P.ou) * P.scale;
    let fv = (f32(g.y) - P.ov) * P.scale;
    let ti = i32(floor(fu + 0.5));
    let tj = i32(floor(fv + 0.5));
    var b = Best(NONE, 3.4e38, vec3<f32>(0.0, 0.0, 0.0), NONE);
    // Triangles around the pixel in the distorted-space texture (exact for small triangles) ...
    for (var dj = -1; dj <= 1; dj = dj + 1) {
        for (var di = -1; di <= 1; di = di + 1) {
            let x = clamp(ti + di, 0, i32(P.vis_w) - 1);
            let y = clamp(tj + dj, 0, i32(P.vis_h) - 1);
            consider(&b, textureLoad(vis, vec2<i32>(x, y), 0).x, r);
        }
    }
    // ... and around the pixel's ideal sample in the pinhole-space texture, where straight edges stay
    // straight (exact for large triangles, whose edges bend in the distorted texture).
    if (P.use_ideal != 0u) {
        let iu = i32(floor((P.fx * xn.x + P.cx - P.ou_ideal) * P.scale + 0.5));
        let iv = i32(floor((P.fy * xn.y + P.cy - P.ov_ideal) * P.scale + 0.5));
        for (var dj = -1; dj <= 1; dj = dj + 1) {
            for (var di = -1; di <= 1; di = di + 1) {
                let x = clamp(iu + di, 0, i32(P.vis_w) - 1);
                let y = clamp(iv + dj, 0, i32(P.vis_h) - 1);
                consider(&b, textureLoad(vis_ideal, vec2<i32>(x, y), 0).x, r);
            }
        }
    }
    // ... and the surface next to the triangles rasterised at the pixel, for slivers no texel caught.
    let c = textureLoad(vis, vec2<i32>(ti, tj), 0).x;
    if (c != NONE && c != b.id) {
        walk(&b, c, r);
    }
    if (P.use_ideal != 0u) {
        let iu = i32(floor((P.fx * xn.x + P.cx - P.ou_ideal) * P.scale + 0.5));
        let iv = i32(floor((P.fy * xn.y + P.cy - P.ov_ideal) * P.scale + 0.5));
        let ci = textureLoad(vis_ideal, vec2<i32>(iu, iv), 0).x;
        if (ci != NONE && ci != b.id && ci != c) {
            walk(&b, ci, r);
        }
    }
    var best = b.id;
    var best_z = b.z;
    var best_n = b.n;
    // The texel at the pixel itself: the visibility pass put vertices through the distortion, so for a
    // small triangle its coverage there is exact up to rounding. When no triangle found by the exact test
    // lies in front of that texel's triangle (it was missed: a sub-pixel triangle whose texel went to a
    // neighbour, or the sample sits on a shared edge), trust the texel, with depth from its plane along the
    // ray. Large triangles are not trusted this way: their straight edges bend under distortion.
    if (c != NONE && c != best) {
        let t = transforms[P.transform_base + tri_info[c].x];
        let p0 = cam_vertex(indices[3u * c], t);
        let p1 = cam_vertex(indices[3u * c + 1u], t);
        let p2 = cam_vertex(indices[3u * c + 2u], t);
        let n = cross(p1 - p0, p2 - p0);
        let d = dot(n, p0);
        let den = dot(n, r);
        if (d != 0.0 && den != 0.0 && min(p0.z, min(p1.z, p2.z)) >= P.near_m) {
            let z = d / den;
            let f = vec2<f32>(P.fx, P.fy);
            let q0 = f * p0.xy / p0.z;
            let q1 = f * p1.xy / p1.z;
            let q2 = f * p2.xy / p2.z;
            let extent = max(distance(q0, q1), max(distance(q1, q2), distance(q2, q0)));
            if (extent < P.small_px && z >= P.near_m && z <= P.far_m && z < best_z) {
                best = c;
                best_z = z;
                best_n = n * (-sign(d) / length(n));
            }
        }
    }
    let o = P.out_base + pix;
    out_tri[o] = best;
    if (best == NONE) {
        out_nd[o] = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    } else {
        out_nd[o] = vec4<f32>(best_n, best_z);
    }
}
