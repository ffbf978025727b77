//! Clutter: boxes, cylinders and tool-like shapes, plus a seeded generator of random clutter.
//!
//! Every clutter mesh has its origin at the bottom centre of its bounding box, resting on z = 0 in a stable
//! pose (tools lie flat, their long axis along x).

use super::ObjectKind;
use crate::primitives::{cuboid, cylinder, extrude, lathe_shaped, sphere};
use crate::TriMesh;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The clutter kinds [`random_clutter`] draws from, by scene-file name.
pub const CLUTTER_KINDS: [&str; 6] = ["box", "cylinder", "wrench", "screwdriver", "hammer", "rag"];

/// A box of `size` (x, y, z) metres, resting on z = 0.
pub fn box_mesh(size: [f64; 3]) -> TriMesh {
    cuboid(Vector3::from(size)).transformed(&Isometry3::translation(0.0, 0.0, size[2] / 2.0))
}

/// An upright cylinder (a can, a spray tin) resting on z = 0.
pub fn cylinder_mesh(radius: f64, height: f64) -> TriMesh {
    cylinder(radius, height, 48).transformed(&Isometry3::translation(0.0, 0.0, height / 2.0))
}

/// Moves a mesh so that its bounding box's bottom centre is at the origin.
fn rest_on_origin(mesh: TriMesh) -> TriMesh {
    match mesh.aabb() {
        Some((lo, hi)) => {
            let c = (lo.coords + hi.coords) / 2.0;
            mesh.transformed(&Isometry3::translation(-c.x, -c.y, -lo.z))
        }
        None => mesh,
    }
}

/// Points of a circular arc (centre, radius, from angle `a0` to `a1`, `n` + 1 points including both ends).
fn arc(cx: f64, cy: f64, r: f64, a0: f64, a1: f64, n: usize) -> Vec<[f64; 2]> {
    (0..=n)
        .map(|i| {
            let a = a0 + (a1 - a0) * i as f64 / n as f64;
            [cx + r * a.cos(), cy + r * a.sin()]
        })
        .collect()
}

/// A flat combination wrench `length` metres long: an open jaw at +x, a ring-shaped end at −x (modelled solid),
/// 6 mm thick, lying flat.
pub fn wrench_mesh(length: f64) -> TriMesh {
    let s = length / 0.2;
    let (rh, rr) = (0.020 * s, 0.016 * s); // jaw head and ring end radii
    let half_w = rh * 20f64.to_radians().sin(); // handle half width, where the handle meets the jaw head
    let (hx, rx) = (length / 2.0 - rh, -length / 2.0 + rr);
    let jaw = 25f64.to_radians();
    let mut outline = Vec::new();
    // Counter-clockwise: jaw head lower arc up to the slot, the slot, upper arc, then the ring end.
    outline.extend(arc(hx, 0.0, rh, -160f64.to_radians(), -jaw, 12));
    let slot_half = rh * jaw.sin();
    outline.push([hx + 0.2 * rh, -slot_half]);
    outline.push([hx + 0.2 * rh, slot_half]);
    outline.extend(arc(hx, 0.0, rh, jaw, 160f64.to_radians(), 12));
    let phi = (half_w / rr).asin();
    outline.extend(arc(rx, 0.0, rr, phi, 2.0 * PI - phi, 20));
    rest_on_origin(extrude(&outline, 0.0, 0.006 * s.sqrt()))
}

/// A screwdriver `length` metres long: a fluted handle and a round shaft, lying along x.
pub fn screwdriver_mesh(length: f64) -> TriMesh {
    let s = length / 0.2;
    let profile: Vec<(f64, f64)> = [
        (0.0, 0.0),
        (0.0015, 0.0),
        (0.003, 0.008),
        (0.003, 0.090),
        (0.006, 0.092),
        (0.006, 0.100),
        (0.011, 0.105),
        (0.013, 0.120),
        (0.013, 0.180),
        (0.011, 0.195),
        (0.006, 0.200),
        (0.0, 0.200),
    ]
    .iter()
    .map(|&(r, z)| (r * s.sqrt(), z * s))
    .collect();
    // Six flutes on the handle's gripping rings.
    let shape = |i: usize, t: f64| {
        let k = if (7..=8).contains(&i) { 1.0 - 0.06 * 0.5 * (1.0 - (6.0 * t).cos()) } else { 1.0 };
        [k * t.cos(), k * t.sin()]
    };
    let mesh = lathe_shaped(&profile, 48, shape).transformed(&rot(Vector3::y_axis(), PI / 2.0));
    rest_on_origin(mesh)
}

/// A claw-less hammer `length` metres long: a round handle along x and a square steel head along y with a
/// round striking face, lying flat.
pub fn hammer_mesh(length: f64) -> TriMesh {
    let s = length / 0.3;
    let r = 0.012 * s.sqrt();
    let head = 0.028 * s.sqrt();
    let mut mesh = cylinder(r, length, 24).transformed(&rot(Vector3::y_axis(), PI / 2.0));
    let x_head = length / 2.0 - head / 2.0;
    mesh.append(
        &cuboid(Vector3::new(head, 0.11 * s, head)).transformed(&Isometry3::translation(x_head, 0.0, 0.0)),
    );
    mesh.append(&cylinder(head * 0.5, 0.02 * s, 24).transformed(
        &(Isometry3::translation(x_head, -0.055 * s - 0.009 * s, 0.0) * rot(Vector3::x_axis(), PI / 2.0)),
    ));
    rest_on_origin(mesh)
}

/// A crumpled rag: a flattened sphere of about `size` metres across with a seeded lumpy surface (radial
/// displacement, so it stays a closed star-shaped solid).
pub fn rag_mesh(size: f64, seed: u64) -> TriMesh {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let waves: Vec<(Vector3<f64>, f64, f64)> = (0..6)
        .map(|_| {
            let dir =
                Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
            (
                dir.normalize() * rng.random_range(3.0..7.0),
                rng.random_range(0.0..2.0 * PI),
                rng.random_range(0.04..0.1),
            )
        })
        .collect();
    let mut mesh = sphere(0.5, 32, 16);
    for p in &mut mesh.vertices {
        let d = p.coords.normalize();
        let bump: f64 = waves.iter().map(|(k, phase, amp)| amp * (k.dot(&d) + phase).sin()).sum();
        let q = d * 0.5 * (1.0 + bump) * size;
        *p = nalgebra::Point3::new(q.x, q.y * 0.8, q.z * 0.35);
    }
    rest_on_origin(mesh)
}

fn rot(axis: nalgebra::Unit<Vector3<f64>>, angle: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&axis, angle))
}

/// One random clutter object, uniformly over [`CLUTTER_KINDS`], with sizes in realistic ranges (boxes 4–15 cm,
/// cans 2–5 cm radius, tools 15–33 cm). Deterministic for a given generator state.
pub fn random_clutter(rng: &mut impl Rng) -> ObjectKind {
    let name = CLUTTER_KINDS[rng.random_range(0..CLUTTER_KINDS.len())];
    random_clutter_of(name, rng).unwrap_or(ObjectKind::Box { size: [0.1; 3] })
}

/// A clutter object of the kind `name` (one of [`CLUTTER_KINDS`]) with random parameters; `None` for any
/// other name.
pub fn random_clutter_of(name: &str, rng: &mut impl Rng) -> Option<ObjectKind> {
    Some(match name {
        "box" => ObjectKind::Box {
            size: [rng.random_range(0.04..0.15), rng.random_range(0.04..0.15), rng.random_range(0.03..0.12)],
        },
        "cylinder" => ObjectKind::Cylinder {
            radius: rng.random_range(0.02..0.05),
            height: rng.random_range(0.05..0.16),
        },
        "wrench" => ObjectKind::Wrench { length: rng.random_range(0.15..0.25) },
        "screwdriver" => ObjectKind::Screwdriver { length: rng.random_range(0.15..0.25) },
        "hammer" => ObjectKind::Hammer { length: rng.random_range(0.25..0.33) },
        "rag" => ObjectKind::Rag { size: rng.random_range(0.08..0.16), seed: rng.random() },
        _ => return None,
    })
}

/// A random muted colour for clutter (linear RGB in 0..1), so clutter does not all look alike.
pub fn random_clutter_color(rng: &mut impl Rng) -> [f32; 3] {
    let base: [f32; 3] =
        [rng.random_range(0.15..0.85), rng.random_range(0.15..0.85), rng.random_range(0.15..0.85)];
    base
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clutter_meshes_are_watertight_and_rest_on_the_origin() {
        let meshes = [
            box_mesh([0.1, 0.05, 0.03]),
            cylinder_mesh(0.03, 0.1),
            wrench_mesh(0.2),
            screwdriver_mesh(0.22),
            hammer_mesh(0.3),
            rag_mesh(0.12, 5),
        ];
        for (i, m) in meshes.iter().enumerate() {
            assert!(m.is_watertight(), "clutter {i}");
            assert!(m.signed_volume() > 0.0, "clutter {i}");
            let (lo, hi) = m.aabb().unwrap();
            assert!(lo.z.abs() < 1e-12, "clutter {i} rests on z = 0");
            assert!(((lo.x + hi.x) / 2.0).abs() < 1e-12 && ((lo.y + hi.y) / 2.0).abs() < 1e-12);
        }
        let (lo, hi) = wrench_mesh(0.2).aabb().unwrap();
        assert!((hi.x - lo.x - 0.2).abs() < 0.005);
    }

    #[test]
    fn generator_is_seeded() {
        let draw = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..20).map(|_| random_clutter(&mut rng)).collect::<Vec<_>>()
        };
        assert_eq!(draw(1), draw(1));
        assert_ne!(draw(1), draw(2));
        let kinds: std::collections::HashSet<&str> = draw(3).iter().map(|k| k.name()).collect();
        assert!(kinds.len() >= 4, "{kinds:?}");
    }
}
