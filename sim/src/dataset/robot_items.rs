//! The robot's visual geometry (URDF primitives) as render items, labelled robot.

use std::sync::Arc;

use nalgebra::Isometry3;
use robots::kinematics::Shape;
use robots::SystemModel;
use scenes::{primitives, ObjectClass, TriMesh};

use crate::render::{is_closed, RenderItem};

/// One visual element: link index, `T_link_geometry`, mesh, colour, closed (safe to cull back faces).
type Part = (usize, Isometry3<f64>, Arc<TriMesh>, [f32; 3], bool);

/// Meshes of every visual element of a [`SystemModel`], built once.
#[derive(Clone, Debug)]
pub struct RobotMeshes {
    parts: Vec<Part>,
}

impl RobotMeshes {
    /// Meshes the visuals of `system` (boxes, cylinders, spheres, capsules; mesh files are skipped: the
    /// builtin URDFs have none).
    pub fn new(system: &SystemModel) -> Self {
        let mut parts = Vec::new();
        for (li, link) in system.tree.links().iter().enumerate() {
            for g in &link.visuals {
                let mesh = match &g.shape {
                    Shape::Box { size } => primitives::cuboid(*size),
                    Shape::Cylinder { radius, length } => primitives::cylinder(*radius, *length, 24),
                    Shape::Sphere { radius } => primitives::sphere(*radius, 16, 10),
                    Shape::Capsule { radius, length } => primitives::capsule(*radius, *length, 16, 4),
                    Shape::Mesh { .. } => continue,
                };
                let color =
                    g.rgba.map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).unwrap_or([0.6, 0.6, 0.62]);
                let closed = is_closed(&mesh);
                parts.push((li, g.t_link_geometry, Arc::new(mesh), color, closed));
            }
        }
        Self { parts }
    }

    /// Number of visual parts.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// True when the robot has no visual geometry.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }
}

/// Render items of the robot at link poses `t_world_links` (one per link of the tree, world frame),
/// class [`ObjectClass::Robot`], instance ids from `first_instance_id` on.
pub fn robot_render_items(
    meshes: &RobotMeshes,
    system: &SystemModel,
    t_world_links: &[Isometry3<f64>],
    first_instance_id: u16,
) -> Vec<RenderItem> {
    meshes
        .parts
        .iter()
        .enumerate()
        .map(|(k, (li, t_link_geometry, mesh, color, closed))| RenderItem {
            name: system.tree.links()[*li].name.clone(),
            mesh: mesh.clone(),
            t_world_item: t_world_links[*li] * t_link_geometry,
            class_id: ObjectClass::Robot.id(),
            instance_id: first_instance_id.saturating_add(k as u16),
            color: *color,
            texture: None,
            is_robot: true,
            backface_culling: *closed,
        })
        .collect()
}
