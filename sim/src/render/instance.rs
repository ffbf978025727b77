//! Building a [`RenderScene`] from a scene instance and the robot at a joint configuration.

use std::sync::{Arc, Mutex, OnceLock};

use nalgebra::Isometry3;
use robots::SystemModel;
use scenes::{SceneInstance, TriMesh};

use super::robot::RobotGeometry;
use super::{is_closed, DirectionalLight, ItemTexture, RenderItem, RenderScene};

/// Background colour of the room (linear RGB), for pixels that see nothing.
pub const ROOM_RGB: [f32; 3] = [0.05, 0.05, 0.06];

/// Whether a shared mesh is closed, computed once per mesh (the meshes of a scene instance are shared
/// `Arc`s, so per-frame rebuilding of the render scene costs no topology pass).
fn closed_cached(mesh: &Arc<TriMesh>) -> bool {
    type Entries = Vec<(Arc<TriMesh>, bool)>;
    static CACHE: OnceLock<Mutex<Entries>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    let mut entries = cache.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, c)) = entries.iter().find(|(m, _)| Arc::ptr_eq(m, mesh)) {
        return *c;
    }
    let c = is_closed(mesh);
    if entries.len() >= 512 {
        entries.clear();
    }
    entries.push((mesh.clone(), c));
    c
}

impl RenderScene {
    /// The scene's objects plus the robot at system configuration `q` (see `SystemModel::compose_q`) with
    /// its base at the instance's `robot.t_world_base`. Robot parts get class Robot and instance ids after
    /// the largest object instance id. Lights and ambient come from the scene.
    pub fn from_instance(instance: &SceneInstance, system: &SystemModel, q: &[f64]) -> RenderScene {
        let mut items: Vec<RenderItem> = instance
            .objects
            .iter()
            .map(|o| RenderItem {
                name: o.name.clone(),
                mesh: o.mesh.clone(),
                t_world_item: o.t_world_object,
                class_id: o.class.id(),
                instance_id: o.instance_id,
                color: o.color,
                texture: o.texture.clone().map(ItemTexture::Scene),
                is_robot: false,
                backface_culling: closed_cached(&o.mesh),
            })
            .collect();
        let first_robot_id = items.iter().map(|i| i.instance_id).max().unwrap_or(0).saturating_add(1);
        items.extend(robot_items(system, &instance.robot.t_world_base, q, first_robot_id));
        RenderScene {
            items,
            ambient: instance.ambient,
            lights: instance
                .lights
                .iter()
                .map(|l| DirectionalLight {
                    direction_world: l.direction,
                    intensity: l.intensity,
                    color: [1.0; 3],
                })
                .collect(),
            background_rgb: ROOM_RGB,
        }
    }

    /// Moves the robot items (those with `is_robot`) to configuration `q` with the base at `t_world_base`,
    /// keeping everything else; cheaper than rebuilding the scene.
    pub fn set_robot(&mut self, system: &SystemModel, t_world_base: &Isometry3<f64>, q: &[f64]) {
        let first = self.items.iter().filter(|i| i.is_robot).map(|i| i.instance_id).min();
        let first = first.unwrap_or_else(|| self.items.iter().map(|i| i.instance_id).max().unwrap_or(0) + 1);
        self.items.retain(|i| !i.is_robot);
        self.items.extend(robot_items(system, t_world_base, q, first));
    }
}

/// The robot's render items at `q`, base at `t_world_base`.
fn robot_items(
    system: &SystemModel,
    t_world_base: &Isometry3<f64>,
    q: &[f64],
    first_id: u16,
) -> Vec<RenderItem> {
    let geometry = RobotGeometry::cached(&system.tree);
    let t_world_links: Vec<Isometry3<f64>> =
        system.tree.link_poses(q).iter().map(|t| t_world_base * t).collect();
    geometry.items(&t_world_links, first_id)
}
