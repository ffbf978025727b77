//! A single-cylinder motorcycle engine block with an open oil fill port on top.
//!
//! Engine frame: origin at the bottom centre of the crankcase, resting on z = 0; x forward (towards the
//! exhaust), y left, z up. About 0.34 (x) x 0.25 (y) x 0.28 (z) m. Parts: crankcase (a chamfered side
//! profile extruded across), a cylinder barrel tilted 12° forward with squared cooling fins and a head with
//! exhaust and intake stubs, clutch cover (right, −y) and stator cover (left, +y) with bolt heads, a front
//! sprocket cover, engine mounts, and the oil filler neck at the rear of the crankcase top.
//!
//! The oil fill port is a blind bore of radius [`PORT_RADIUS_M`] and depth [`PORT_DEPTH_M`] inside a raised
//! boss (the filler neck); the bore is part of the boss's closed surface, so the mesh stays watertight and
//! the bore is empty (a funnel can enter it). The mesh is a union of closed shells that overlap where
//! parts join (e.g. the barrel base inside the crankcase); each shell is closed and outward, so the whole is
//! watertight edge-wise, but faces inside the overlaps exist and `signed_volume` counts overlaps twice.

use crate::primitives::{cuboid, cylinder, extrude, lathe, lathe_shaped};
use crate::TriMesh;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// Radius of the oil fill port bore, metres (the paper's 11.5 mm).
pub const PORT_RADIUS_M: f64 = 0.0115;
/// Depth of the fill port bore below its rim, metres (≥ the 21 mm funnel travel of the experiment).
pub const PORT_DEPTH_M: f64 = 0.035;
/// Outer radius of the filler neck at its rim, metres (the rim annulus is 4 mm wide).
pub const PORT_BOSS_RADIUS_M: f64 = 0.0155;
/// Port rim centre in the engine frame (x, y, z), metres.
pub const PORT_RIM_CENTRE_M: [f64; 3] = [-0.085, 0.035, 0.205];
/// Segments around the bore; its vertices lie on [`PORT_RADIUS_M`], so the narrowest radius is
/// `PORT_RADIUS_M · cos(π / PORT_SEGMENTS)` (11.494 mm).
pub const PORT_SEGMENTS: usize = 96;
/// Height of the crankcase top surface, metres.
const CRANKCASE_TOP_M: f64 = 0.155;
/// Half width of the crankcase across y, metres.
const CRANKCASE_HALF_WIDTH_M: f64 = 0.085;

/// The engine mesh and its named frames.
#[derive(Clone, Debug)]
pub struct EngineModel {
    /// Watertight mesh, engine frame, metres.
    pub mesh: TriMesh,
    /// `T_engine_port`: origin at the centre of the port rim, z out of the port (up), x and y as the engine's.
    pub t_engine_port: Isometry3<f64>,
}

impl EngineModel {
    /// Builds the engine (about 10.6k triangles; about a millisecond).
    pub fn new() -> EngineModel {
        EngineModel { mesh: engine_mesh(), t_engine_port: t_engine_port() }
    }
}

impl Default for EngineModel {
    fn default() -> Self {
        Self::new()
    }
}

/// `T_engine_port`: the fill port frame in the engine frame (origin at the rim centre, z up out of the port).
pub fn t_engine_port() -> Isometry3<f64> {
    let [x, y, z] = PORT_RIM_CENTRE_M;
    Isometry3::translation(x, y, z)
}

/// `T_engine_port_bottom`: the bottom centre of the bore, z up (the bore spans z ∈ [0, PORT_DEPTH_M] here).
pub fn t_engine_port_bottom() -> Isometry3<f64> {
    t_engine_port() * Isometry3::translation(0.0, 0.0, -PORT_DEPTH_M)
}

/// The engine mesh in the engine frame.
pub fn engine_mesh() -> TriMesh {
    let mut mesh = body();
    mesh.append(&filler_neck());
    mesh
}

/// Everything but the filler neck.
fn body() -> TriMesh {
    let mut mesh = crankcase();
    mesh.append(&barrel_and_head());
    mesh.append(&side_covers());
    mesh.append(&mounts_and_sprocket_cover());
    mesh
}

/// Number of wedges the port wall is split into for collision.
pub const PORT_COLLISION_WEDGES: usize = 24;

/// Pieces for physics, engine frame: closed meshes each meant to be used through its convex hull (every
/// body shell, whose hull fills fin gaps and cover steps), with the filler neck split so that the bore stays
/// open: a solid base below the bore and [`PORT_COLLISION_WEDGES`] convex wedges around it whose inner faces
/// are tangent to the bore radius [`PORT_RADIUS_M`] (so the collision bore is never narrower than the port).
pub fn engine_collision_parts() -> Vec<TriMesh> {
    let body = body();
    let mut parts: Vec<TriMesh> = body.shells().iter().map(|s| body.submesh(s)).collect();
    let [x, y, z_rim] = PORT_RIM_CENTRE_M;
    let z_base = CRANKCASE_TOP_M - 0.005;
    let z_bottom = z_rim - PORT_DEPTH_M;
    let t = Isometry3::translation(x, y, 0.0);
    let base = [(0.0, z_base), (0.024, z_base), (0.024, z_base + 0.005), (0.020, z_base + 0.008)];
    let base: Vec<(f64, f64)> =
        base.into_iter().chain([(0.016, z_base + 0.012), (0.016, z_bottom), (0.0, z_bottom)]).collect();
    parts.push(lathe(&base, 48).transformed(&t));
    let k = PORT_COLLISION_WEDGES;
    let half = PI / k as f64;
    let r_in = PORT_RADIUS_M / half.cos();
    let r_out = PORT_BOSS_RADIUS_M / half.cos();
    for i in 0..k {
        let (a0, a1) = (2.0 * PI * i as f64 / k as f64, 2.0 * PI * (i + 1) as f64 / k as f64);
        let quad = [
            [r_in * a0.cos(), r_in * a0.sin()],
            [r_out * a0.cos(), r_out * a0.sin()],
            [r_out * a1.cos(), r_out * a1.sin()],
            [r_in * a1.cos(), r_in * a1.sin()],
        ];
        parts.push(extrude(&quad, z_bottom, z_rim).transformed(&t));
    }
    parts
}

/// The crankcase: a chamfered side profile (x, z) extruded across y.
fn crankcase() -> TriMesh {
    let profile = [
        [-0.13, 0.0],
        [0.11, 0.0],
        [0.17, 0.05],
        [0.17, 0.115],
        [0.135, CRANKCASE_TOP_M],
        [-0.115, CRANKCASE_TOP_M],
        [-0.17, 0.10],
        [-0.17, 0.04],
    ];
    // Extrude along local z, then turn local z into −y (rotation about x by +90°: (u, v, e) → (u, −e, v)).
    extrude(&profile, -CRANKCASE_HALF_WIDTH_M, CRANKCASE_HALF_WIDTH_M).transformed(&rot_x(PI / 2.0))
}

/// Direction on a superellipse |x|^p + |y|^p = 1 at polar angle θ (a rounded square for p = 4).
fn squircle(theta: f64, p: f64) -> [f64; 2] {
    let (c, s) = (theta.cos(), theta.sin());
    let k = (c.abs().powf(p) + s.abs().powf(p)).powf(-1.0 / p);
    [c * k, s * k]
}

/// Cylinder barrel with seven squared cooling fins and the head, one lathe solid, tilted 12° forward.
fn barrel_and_head() -> TriMesh {
    let barrel_r = 0.042;
    let fin_r = 0.062;
    let mut profile = vec![(0.0, -0.012), (0.050, -0.012), (0.050, 0.006), (barrel_r, 0.008)];
    let mut fin_rings = Vec::new();
    for k in 0..7 {
        let z = 0.014 + 0.010 * k as f64;
        profile.push((barrel_r, z));
        fin_rings.push(profile.len());
        profile.push((fin_r, z + 0.0005));
        fin_rings.push(profile.len());
        profile.push((fin_r, z + 0.0025));
        profile.push((barrel_r, z + 0.003));
    }
    let head_start = profile.len();
    profile.extend([(barrel_r, 0.086), (0.054, 0.088), (0.054, 0.100), (0.040, 0.106), (0.0, 0.108)]);
    let shape = move |i: usize, t: f64| {
        if fin_rings.contains(&i) || (head_start + 1..head_start + 3).contains(&i) {
            squircle(t, 4.0)
        } else {
            [t.cos(), t.sin()]
        }
    };
    let barrel = lathe_shaped(&profile, 96, shape);
    let t_engine_barrel = Isometry3::from_parts(
        Translation3::new(0.05, 0.0, CRANKCASE_TOP_M - 0.004),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 12f64.to_radians()),
    );
    let mut mesh = barrel;
    // Exhaust stub (front, +x) and intake stub (rear, −x) on the head, axes along x in the barrel frame.
    let stub = |r: f64, len: f64, x: f64| {
        cylinder(r, len, 32).transformed(&(Isometry3::translation(x, 0.0, 0.094) * rot_y(PI / 2.0)))
    };
    mesh.append(&stub(0.018, 0.045, 0.072));
    mesh.append(&stub(0.016, 0.040, -0.068));
    // Spark plug boss on the head top, offset and tilted.
    mesh.append(
        &cylinder(0.009, 0.025, 24).transformed(&(Isometry3::translation(0.012, 0.015, 0.108) * rot_y(0.3))),
    );
    mesh.transformed(&t_engine_barrel)
}

/// A cover of radius `r` and depth `d` along its local z: a flat bolting flange, then a dome, with `bolts`
/// hex bolt heads on the flange. The base sits 3 mm below z = 0 (inside the crankcase wall).
fn cover(r: f64, d: f64, bolts: usize) -> TriMesh {
    let flange = 0.25 * d;
    let profile = [
        (0.0, -0.003),
        (r, -0.003),
        (r, flange),
        (0.82 * r, flange),
        (0.78 * r, 0.8 * d),
        (0.4 * r, d),
        (0.0, d),
    ];
    let mut mesh = lathe(&profile, 72);
    for k in 0..bolts {
        let a = 2.0 * PI * (k as f64 + 0.5) / bolts as f64;
        let rb = 0.9 * r;
        mesh.append(&cylinder(0.0055, 0.008, 6).transformed(&Isometry3::translation(
            rb * a.cos(),
            rb * a.sin(),
            flange + 0.002,
        )));
    }
    mesh
}

/// Clutch cover (right, −y) and stator cover (left, +y).
fn side_covers() -> TriMesh {
    let y = CRANKCASE_HALF_WIDTH_M;
    // Local z → −y: rotation about x by +90°; local z → +y: by −90°.
    let mut mesh =
        cover(0.07, 0.045, 8).transformed(&(Isometry3::translation(-0.01, -y, 0.08) * rot_x(PI / 2.0)));
    mesh.append(
        &cover(0.062, 0.034, 6).transformed(&(Isometry3::translation(-0.075, y, 0.08) * rot_x(-PI / 2.0))),
    );
    mesh
}

/// Front sprocket cover (left) and two engine mounts (tubes across y).
fn mounts_and_sprocket_cover() -> TriMesh {
    let mut mesh = cuboid(Vector3::new(0.07, 0.022, 0.05)).transformed(&Isometry3::translation(
        0.085,
        CRANKCASE_HALF_WIDTH_M + 0.009,
        0.045,
    ));
    for (x, z) in [(0.15, 0.03), (-0.155, 0.13)] {
        mesh.append(
            &cylinder(0.014, 0.2, 24).transformed(&(Isometry3::translation(x, 0.0, z) * rot_x(PI / 2.0))),
        );
    }
    mesh
}

/// The oil filler neck: a boss with a flared base and the blind port bore, one lathe solid. Its base sits
/// 5 mm inside the crankcase; the bore bottom is 15 mm above the crankcase top, so the bore is empty.
fn filler_neck() -> TriMesh {
    let [x, y, z_rim] = PORT_RIM_CENTRE_M;
    let z_base = CRANKCASE_TOP_M - 0.005;
    let h = z_rim - z_base;
    let bottom = h - PORT_DEPTH_M;
    let rb = PORT_BOSS_RADIUS_M;
    let profile = [
        (0.0, bottom),
        (PORT_RADIUS_M, bottom),
        (PORT_RADIUS_M, h),
        (rb - 0.0005, h),
        (rb, h - 0.0005),
        (rb + 0.0005, 0.012),
        (0.020, 0.008),
        (0.024, 0.005),
        (0.024, 0.0),
        (0.0, 0.0),
    ];
    lathe(&profile, PORT_SEGMENTS).transformed(&Isometry3::translation(x, y, z_base))
}

fn rot_x(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a))
}

fn rot_y(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn engine_is_watertight_sized_and_detailed() {
        let engine = EngineModel::new();
        assert!(engine.mesh.is_watertight());
        assert!(engine.mesh.signed_volume() > 0.005);
        let n = engine.mesh.num_triangles();
        assert!((5_000..=20_000).contains(&n), "{n} triangles");
        let (lo, hi) = engine.mesh.aabb().unwrap();
        let size = hi - lo;
        assert!(lo.z.abs() < 1e-9, "rests on z = 0");
        assert!((0.32..0.36).contains(&size.x) && (0.23..0.28).contains(&size.y), "{size:?}");
        assert!((0.24..0.29).contains(&size.z), "{size:?}");
    }

    #[test]
    fn port_bore_has_the_specified_radius_and_depth_and_is_open() {
        let mesh = engine_mesh();
        let t = t_engine_port();
        // Straight down the axis from above: first hit is the bore bottom.
        let above = t * Point3::new(0.0, 0.0, 0.05);
        let hit = mesh.ray_cast(&above, &-Vector3::z()).unwrap();
        assert!((hit.t - 0.05 - PORT_DEPTH_M).abs() < 1e-9, "bore bottom at {}", hit.t - 0.05);
        // Sideways from the axis at several depths and angles: the wall is at the port radius.
        let min_r = PORT_RADIUS_M * (PI / PORT_SEGMENTS as f64).cos();
        for depth in [0.001, 0.010, 0.021, 0.034] {
            for k in 0..12 {
                let a = 2.0 * PI * k as f64 / 12.0 + 0.01;
                let origin = t * Point3::new(0.0, 0.0, -depth);
                let dir = t.rotation * Vector3::new(a.cos(), a.sin(), 0.0);
                let r = mesh.ray_cast(&origin, &dir).unwrap().t;
                assert!(r >= min_r - 1e-9 && r <= PORT_RADIUS_M + 1e-9, "depth {depth} angle {a}: r = {r}");
            }
        }
        // Nothing inside the bore: a cylinder of radius min_r − 0.1 mm down to 21 mm sees no triangle.
        let probe = min_r - 1e-4;
        for p in &mesh.vertices {
            let q = t.inverse() * p;
            let inside = (q.x * q.x + q.y * q.y).sqrt() < probe && q.z < -1e-6 && q.z > -PORT_DEPTH_M + 1e-6;
            assert!(!inside, "vertex {q:?} inside the bore");
        }
    }

    #[test]
    fn exterior_samples_skip_the_faces_hidden_where_parts_join() {
        let mesh = engine_mesh();
        let samples = mesh.sample_exterior_surface(2000, 7);
        assert_eq!(samples.len(), 2000);
        // None lies strictly inside the crankcase block (e.g. on the barrel's embedded base).
        let crankcase = crankcase();
        for (p, n) in &samples {
            assert!(!crankcase.contains_point(&(p + n * 1e-6)), "{p:?}");
        }
        // ...while the plain sampler does put some there.
        let hidden = mesh
            .sample_surface(2000, 7)
            .iter()
            .filter(|(p, n)| crankcase.contains_point(&(p + n * 1e-6)))
            .count();
        assert!(hidden > 0);
    }

    #[test]
    fn collision_parts_keep_the_bore_open() {
        let parts = engine_collision_parts();
        assert!(parts.len() > PORT_COLLISION_WEDGES + 5);
        let t = t_engine_port();
        let axis_points = [t * Point3::new(0.0, 0.0, -0.001), t * Point3::new(0.0, 0.0, -PORT_DEPTH_M / 2.0)];
        for part in &parts {
            assert!(part.is_watertight() && part.signed_volume() > 0.0);
            let (lo, hi) = part.aabb().unwrap();
            for p in &axis_points {
                assert!(!(0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a]), "a part's box covers the bore axis");
            }
            for p in &part.vertices {
                let q = t.inverse() * p;
                let r = (q.x * q.x + q.y * q.y).sqrt();
                assert!(
                    !(r < PORT_RADIUS_M - 1e-9 && q.z > -PORT_DEPTH_M + 1e-9 && q.z < 0.0),
                    "{q:?} in the bore"
                );
            }
        }
        // The wedge inner faces are tangent to the port radius: their midpoints sit on it.
        let wedge = &parts[parts.len() - 1];
        let q: Vec<_> = wedge.vertices.iter().map(|p| t.inverse() * p).collect();
        let inner: Vec<_> =
            q.iter().filter(|p| (p.x * p.x + p.y * p.y).sqrt() < PORT_RADIUS_M * 1.05).collect();
        let mid = (inner[0].coords + inner[1].coords) / 2.0;
        assert!(((mid.x * mid.x + mid.y * mid.y).sqrt() - PORT_RADIUS_M).abs() < 1e-9);
    }

    #[test]
    fn port_frame_points_up_at_the_rim() {
        let t = t_engine_port();
        assert!((t.rotation * Vector3::z() - Vector3::z()).norm() < 1e-12);
        // The rim annulus is surface: a ray down just outside the bore hits at the rim height.
        let p = t * Point3::new(PORT_RADIUS_M + 0.002, 0.0, 0.02);
        let hit = engine_mesh().ray_cast(&p, &-Vector3::z()).unwrap();
        assert!((hit.t - 0.02).abs() < 1e-9);
    }
}
