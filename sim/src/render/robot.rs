//! The robot's visual geometry as render items: primitives triangulated once, posed per frame by FK.

use std::sync::{Arc, Mutex, OnceLock};

use nalgebra::Isometry3;
use robots::{KinematicTree, Shape};
use scenes::{primitives, ObjectClass, TriMesh};

use super::{is_closed, RenderItem};

/// One visual element of one link.
#[derive(Clone, Debug)]
pub struct RobotPart {
    /// Index of the link in [`KinematicTree::links`].
    pub link: usize,
    /// Name of the link.
    pub link_name: String,
    /// `T_link_geometry`: the element's frame in the link frame.
    pub t_link_geometry: Isometry3<f64>,
    /// The triangulated element, in its geometry frame.
    pub mesh: Arc<TriMesh>,
    /// Linear RGB albedo (the URDF colour, or a neutral grey).
    pub color: [f32; 3],
    /// Whether the mesh is closed (back-face culling is safe).
    pub closed: bool,
}

/// Triangulated visual geometry of a kinematic tree. Building it meshes every primitive; per frame only
/// the poses change ([`RobotGeometry::items`]), so build it once ([`RobotGeometry::cached`]).
#[derive(Clone, Debug)]
pub struct RobotGeometry {
    /// Name of the tree it was built from.
    pub tree_name: String,
    /// Every visual element with a mesh. URDF `<mesh>` visuals are skipped (the builtin models use
    /// primitives only; there is no mesh-file loader in the renderer).
    pub parts: Vec<RobotPart>,
}

/// Neutral grey of links without a URDF colour.
const DEFAULT_LINK_RGB: [f32; 3] = [0.62, 0.62, 0.64];

impl RobotGeometry {
    /// Triangulates the visuals of `tree`: cylinders with 28 sides, spheres and capsules with 20 segments.
    pub fn new(tree: &KinematicTree) -> Self {
        let mut parts = Vec::new();
        for (li, link) in tree.links().iter().enumerate() {
            for g in &link.visuals {
                let mesh = match &g.shape {
                    Shape::Box { size } => primitives::cuboid(*size),
                    Shape::Cylinder { radius, length } => primitives::cylinder(*radius, *length, 28),
                    Shape::Sphere { radius } => primitives::sphere(*radius, 20, 12),
                    Shape::Capsule { radius, length } => primitives::capsule(*radius, *length, 20, 5),
                    Shape::Mesh { .. } => continue,
                };
                let color =
                    g.rgba.map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).unwrap_or(DEFAULT_LINK_RGB);
                parts.push(RobotPart {
                    link: li,
                    link_name: link.name.clone(),
                    t_link_geometry: g.t_link_geometry,
                    closed: is_closed(&mesh),
                    mesh: Arc::new(mesh),
                    color,
                });
            }
        }
        Self { tree_name: tree.name().to_string(), parts }
    }

    /// The geometry of `tree`, built on first use and shared afterwards (keyed by tree name and link count).
    pub fn cached(tree: &KinematicTree) -> Arc<RobotGeometry> {
        type Entries = Vec<(usize, Arc<RobotGeometry>)>;
        static CACHE: OnceLock<Mutex<Entries>> = OnceLock::new();
        let cache = CACHE.get_or_init(Default::default);
        let mut entries = cache.lock().unwrap_or_else(|e| e.into_inner());
        let key = tree.links().len();
        if let Some((_, g)) = entries.iter().find(|(n, g)| *n == key && g.tree_name == tree.name()) {
            return g.clone();
        }
        let g = Arc::new(RobotGeometry::new(tree));
        entries.push((key, g.clone()));
        g
    }

    /// Total number of triangles.
    pub fn num_triangles(&self) -> usize {
        self.parts.iter().map(|p| p.mesh.num_triangles()).sum()
    }

    /// Render items of every part, class [`ObjectClass::Robot`], with instance ids `first_instance_id`,
    /// `first_instance_id + 1`, … (one per part). `t_world_links[i]` is the world pose of link `i`
    /// (`T_world_root · T_root_link`, e.g. from `KinematicTree::link_poses`).
    pub fn items(&self, t_world_links: &[Isometry3<f64>], first_instance_id: u16) -> Vec<RenderItem> {
        self.parts
            .iter()
            .enumerate()
            .map(|(k, p)| RenderItem {
                name: p.link_name.clone(),
                mesh: p.mesh.clone(),
                t_world_item: t_world_links[p.link] * p.t_link_geometry,
                class_id: ObjectClass::Robot.id(),
                instance_id: first_instance_id.saturating_add(k as u16),
                color: p.color,
                texture: None,
                is_robot: true,
                backface_culling: p.closed,
            })
            .collect()
    }
}
