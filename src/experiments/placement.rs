//! Seeded random engine placements within the arm's reach, for the grasp and insertion experiments.
//!
//! The engine goes on the table at a uniformly drawn world (x, y) and yaw inside [`REACH_X_M`], [`REACH_Y_M`]
//! and [`YAW_RAD`] (the workspace the planners are verified on), with its cap seated; the rest of the scene
//! (funnel, oil bottle, clutter) comes from the scene file. A draw whose engine footprint would overlap
//! another object on the table is redrawn, so every placement is physically possible.

use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::scene::Footprint;
use scenes::scene::{Placement, Spot, PLACEMENT_MARGIN_M};
use scenes::{ObjectClass, ObjectKind, Scene, SceneInstance};
use serde::{Deserialize, Serialize};

/// World x range of the engine origin, metres (in front of the robot, within the iiwa's reach).
pub const REACH_X_M: (f64, f64) = (0.60, 0.80);
/// World y range of the engine origin, metres.
pub const REACH_Y_M: (f64, f64) = (-0.15, 0.15);
/// Engine yaw range about world z, radians.
pub const YAW_RAD: (f64, f64) = (-0.6, 0.6);
/// Draws per placement before giving up.
const MAX_DRAWS: usize = 200;

/// One engine placement of an experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnginePlacement {
    /// 0-based index in the experiment's order.
    pub index: usize,
    /// World x, y of the engine origin, metres.
    pub xy: [f64; 2],
    /// Yaw about world z, radians.
    pub yaw: f64,
    /// Seed of the scene instance (clutter placement) and of the sensor noise of the first look.
    pub scene_seed: u64,
}

impl EnginePlacement {
    /// A readable key for manifests, e.g. `pose3(x0.712,y-0.043,yaw0.21)`.
    pub fn key(&self) -> String {
        format!("pose{}(x{:.3},y{:.3},yaw{:.2})", self.index, self.xy[0], self.xy[1], self.yaw)
    }

    /// `scene` with the engine moved to this placement (the cap follows: it is seated in the engine).
    pub fn scene(&self, scene: &Scene) -> anyhow::Result<Scene> {
        let mut s = scene.clone();
        let engine = s
            .objects
            .iter_mut()
            .find(|o| o.kind == ObjectKind::Engine)
            .with_context(|| format!("scene {} has no engine", scene.name))?;
        let support = match &engine.placement {
            Placement::On { support, .. } => support.clone(),
            _ => anyhow::bail!("scene {}: the engine must rest `on` a support (the table)", scene.name),
        };
        engine.placement = Placement::On { support, spot: Spot::Fixed { xy: self.xy, yaw: self.yaw } };
        Ok(s)
    }

    /// The scene instance of this placement.
    pub fn instantiate(&self, scene: &Scene) -> anyhow::Result<SceneInstance> {
        let s = self.scene(scene)?;
        s.instantiate(self.scene_seed)
            .with_context(|| format!("instantiating {} at {}", scene.name, self.key()))
    }
}

/// Whether the engine of `inst` overlaps any other object resting on the table (its cap excepted).
fn engine_overlaps(inst: &SceneInstance) -> bool {
    let Some(engine) = inst.first_of_class(ObjectClass::Engine) else { return true };
    let fe = Footprint::of_world_aabb(&engine.mesh, &engine.t_world_object);
    let yaw = engine.t_world_object.rotation.euler_angles().2;
    let fe_tight = Footprint::of_yawed(&engine.mesh, &engine.t_world_object, yaw);
    inst.objects.iter().filter(|o| o.name != engine.name && o.kind != ObjectKind::Table).any(|o| {
        if o.class == ObjectClass::Cap {
            return false;
        }
        let fo = Footprint::of_world_aabb(&o.mesh, &o.t_world_object);
        fe.collides(&fo, PLACEMENT_MARGIN_M) && fe_tight.collides(&fo, PLACEMENT_MARGIN_M)
    })
}

/// `n` seeded engine placements in `scene` (the same for every shard: trial `k` is placement `k`).
pub fn engine_placements(scene: &Scene, seed: u64, n: usize) -> anyhow::Result<Vec<EnginePlacement>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    for index in 0..n {
        let mut placed = None;
        for _ in 0..MAX_DRAWS {
            let p = EnginePlacement {
                index,
                xy: [rng.random_range(REACH_X_M.0..REACH_X_M.1), rng.random_range(REACH_Y_M.0..REACH_Y_M.1)],
                yaw: rng.random_range(YAW_RAD.0..YAW_RAD.1),
                scene_seed: rng.random(),
            };
            // A draw where the clutter cannot be placed around the engine, or the engine lands on a fixed
            // object, is redrawn.
            match p.instantiate(scene) {
                Ok(inst) if !engine_overlaps(&inst) => {
                    placed = Some(p);
                    break;
                }
                _ => continue,
            }
        }
        out.push(placed.with_context(|| {
            format!("no collision-free engine placement in scene {} after {MAX_DRAWS} draws", scene.name)
        })?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placements_are_seeded_in_reach_and_collision_free() {
        let scene = scenes::builtin("oil_change").unwrap();
        let a = engine_placements(&scene, 7, 6).unwrap();
        assert_eq!(a, engine_placements(&scene, 7, 6).unwrap());
        assert_ne!(a, engine_placements(&scene, 8, 6).unwrap());
        for p in &a {
            assert!((REACH_X_M.0..REACH_X_M.1).contains(&p.xy[0]) && (YAW_RAD.0..YAW_RAD.1).contains(&p.yaw));
            let inst = p.instantiate(&scene).unwrap();
            assert!(!engine_overlaps(&inst), "{}", p.key());
            let engine = inst.object("engine").unwrap().t_world_object;
            let cap = inst.object("cap").unwrap().t_world_object;
            assert!((engine.translation.x - p.xy[0]).abs() < 1e-9);
            assert!((engine.rotation.euler_angles().2 - p.yaw).abs() < 1e-9);
            let seated = engine * scenes::objects::t_engine_cap_seated();
            assert!((cap.translation.vector - seated.translation.vector).norm() < 1e-9, "cap seated");
        }
    }
}
