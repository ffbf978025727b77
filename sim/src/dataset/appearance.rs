//! Appearance randomisation: object colours and textures, the floor and wall around the table, and lights.

use std::sync::Arc;

use nalgebra::{Isometry3, Vector3};
use rand::Rng;
use scenes::{primitives, ObjectClass, SceneInstance, Texture};

use crate::render::{is_closed, DirectionalLight, ItemTexture, RenderItem, RenderScene};

/// Multiplies each channel of `c` by an independent factor in `1 ± amount`, clamped to [0.02, 1].
fn jitter(c: [f32; 3], amount: f32, rng: &mut impl Rng) -> [f32; 3] {
    c.map(|x| (x * (1.0 + rng.random_range(-amount..=amount))).clamp(0.02, 1.0))
}

fn random_color(rng: &mut impl Rng) -> [f32; 3] {
    [rng.random_range(0.05..0.9), rng.random_range(0.05..0.9), rng.random_range(0.05..0.9)]
}

/// A random texture with probability `p` (checker or value noise), else none.
fn random_texture(p: f64, rng: &mut impl Rng) -> Option<ItemTexture> {
    if !rng.random_bool(p) {
        return None;
    }
    Some(if rng.random_bool(0.3) {
        ItemTexture::Checker { cell_m: rng.random_range(0.01..0.06), other: random_color(rng) }
    } else {
        ItemTexture::Noise {
            scale_m: rng.random_range(0.005..0.05),
            amplitude: rng.random_range(0.1..0.4),
            seed: rng.random(),
        }
    })
}

/// The scene's own texture in the renderer's terms (stripes have no renderer counterpart and are dropped).
fn scene_texture(t: &Texture) -> Option<ItemTexture> {
    match t {
        Texture::Checker { cell_m, color } => Some(ItemTexture::Checker { cell_m: *cell_m, other: *color }),
        Texture::Noise { cell_m, amplitude, seed } => {
            Some(ItemTexture::Noise { scale_m: *cell_m, amplitude: *amplitude, seed: *seed })
        }
        Texture::Stripes { .. } => None,
    }
}

/// Colour and texture of one scene object: task objects keep their real colour most of the time (jittered,
/// sometimes textured), one time in five a random colour; clutter and the table get random looks.
fn object_look(class: ObjectClass, base: [f32; 3], rng: &mut impl Rng) -> ([f32; 3], Option<ItemTexture>) {
    match class {
        ObjectClass::Engine | ObjectClass::Funnel | ObjectClass::OilBottle | ObjectClass::Cap => {
            let color = if rng.random_bool(0.2) { random_color(rng) } else { jitter(base, 0.25, rng) };
            (color, random_texture(0.35, rng))
        }
        _ => (jitter(base, 0.3, rng), random_texture(0.4, rng)),
    }
}

/// Render items of every scene object with randomised looks, plus a floor and a wall behind the table
/// (background), instance ids as in the scene.
pub(crate) fn scene_items(inst: &SceneInstance, rng: &mut impl Rng) -> Vec<RenderItem> {
    let mut items: Vec<RenderItem> = inst
        .objects
        .iter()
        .map(|o| {
            let (color, texture) = object_look(o.class, o.color, rng);
            let texture = texture.or_else(|| o.texture.as_ref().and_then(scene_texture));
            RenderItem {
                name: o.name.clone(),
                mesh: o.mesh.clone(),
                t_world_item: o.t_world_object,
                class_id: o.class.id(),
                instance_id: o.instance_id,
                color,
                texture,
                is_robot: false,
                backface_culling: is_closed(&o.mesh),
            }
        })
        .collect();
    let next_id = items.iter().map(|i| i.instance_id).max().unwrap_or(0) + 1;
    // Floor: a thin slab under everything; wall: a slab 2-3.5 m in front of the robot (world +x).
    let floor = primitives::cuboid(Vector3::new(8.0, 8.0, 0.02));
    let wall_x = rng.random_range(2.0..3.5);
    let wall = primitives::cuboid(Vector3::new(0.02, 8.0, 4.0));
    for (name, mesh, pose, id) in [
        ("floor", floor, Isometry3::translation(1.0, 0.0, -0.01), next_id),
        ("wall", wall, Isometry3::translation(wall_x, 0.0, 2.0), next_id + 1),
    ] {
        items.push(RenderItem {
            name: name.to_string(),
            mesh: Arc::new(mesh),
            t_world_item: pose,
            class_id: ObjectClass::Background.id(),
            instance_id: id,
            color: random_color(rng),
            texture: random_texture(0.5, rng),
            is_robot: false,
            backface_culling: true,
        });
    }
    items
}

/// Random lighting: ambient 0.12-0.45 and 1-3 directional lights shining downwards at random angles with
/// slightly tinted colours.
pub(crate) fn random_lighting(scene: &mut RenderScene, rng: &mut impl Rng) {
    scene.ambient = rng.random_range(0.12..0.45);
    let n = rng.random_range(1..=3);
    scene.lights = (0..n)
        .map(|_| {
            let d = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..-0.2),
            );
            DirectionalLight {
                direction_world: d.normalize(),
                intensity: rng.random_range(0.2..0.8),
                color: jitter([1.0, 1.0, 1.0], 0.1, rng),
            }
        })
        .collect();
    scene.background_rgb = random_color(rng);
}
