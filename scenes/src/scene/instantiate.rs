//! Turning a [`Scene`] into concrete object poses: fixed placements, seated caps, seeded collision-free
//! random placement and random clutter.

use super::footprint::Footprint;
use super::model::{Light, ObjectSpec, Placement, RandomRegion, RobotPlacement, Spot};
use super::{CameraTrajectory, Scene, SceneError};
use crate::appearance::Texture;
use crate::objects::cap::t_engine_cap_seated;
use crate::objects::clutter::{random_clutter_color, random_clutter_of};
use crate::{ObjectClass, ObjectKind, TriMesh};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::sync::Arc;

/// Clearance kept between randomly placed objects (and between them and fixed ones), metres.
pub const PLACEMENT_MARGIN_M: f64 = 0.01;

/// A scene with every pose decided.
#[derive(Clone, Debug)]
pub struct SceneInstance {
    /// Scene name.
    pub name: String,
    /// The seed this instance was made with.
    pub seed: u64,
    /// Every object: the file's objects in file order, then the clutter batches' objects.
    pub objects: Vec<PlacedObject>,
    /// Robot placement and initial joint state.
    pub robot: RobotPlacement,
    /// Ambient light, 0..1.
    pub ambient: f32,
    /// Directional lights.
    pub lights: Vec<Light>,
    /// Head trajectory.
    pub camera_trajectory: CameraTrajectory,
}

/// One object with its pose and appearance.
#[derive(Clone, Debug)]
pub struct PlacedObject {
    /// Unique name.
    pub name: String,
    /// Kind and shape parameters.
    pub kind: ObjectKind,
    /// Semantic class (label id in label images).
    pub class: ObjectClass,
    /// Instance id in instance images: 1, 2, .. in `objects` order; 0 means "no object".
    pub instance_id: u16,
    /// Mesh in the object frame, metres.
    pub mesh: Arc<TriMesh>,
    /// `T_world_object`.
    pub t_world_object: Isometry3<f64>,
    /// Albedo, linear RGB 0..1.
    pub color: [f32; 3],
    /// Optional procedural texture, evaluated in the object frame.
    pub texture: Option<Texture>,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Restitution, 0..1.
    pub restitution: f64,
    /// Fixed in the world.
    pub is_static: bool,
}

impl SceneInstance {
    /// The object called `name`.
    pub fn object(&self, name: &str) -> Option<&PlacedObject> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// The first object of `class`.
    pub fn first_of_class(&self, class: ObjectClass) -> Option<&PlacedObject> {
        self.objects.iter().find(|o| o.class == class)
    }

    /// The object with instance id `id` (ids start at 1).
    pub fn by_instance_id(&self, id: u16) -> Option<&PlacedObject> {
        id.checked_sub(1).and_then(|i| self.objects.get(i as usize)).filter(|o| o.instance_id == id)
    }
}

/// An object waiting for its pose.
struct Pending {
    spec: ObjectSpec,
    mesh: Arc<TriMesh>,
    /// Colour drawn for clutter (the spec has none).
    color: Option<[f32; 3]>,
    /// The error location for random placement: (line, field).
    at: (usize, String),
    pose: Option<Isometry3<f64>>,
    footprint: Option<Footprint>,
}

impl Scene {
    /// Decides every pose: same scene and seed, identical instance. Random placements and clutter draw
    /// from one ChaCha8 stream seeded with `seed`, in file order.
    pub fn instantiate(&self, seed: u64) -> Result<SceneInstance, SceneError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pending: Vec<Pending> = self
            .objects
            .iter()
            .map(|o| Pending {
                mesh: Arc::new(o.kind.mesh()),
                color: None,
                at: match &o.placement {
                    Placement::On { spot: Spot::Random(r), .. } => (r.line, format!("{}.random", o.field)),
                    Placement::On { .. } => (o.placement_line, format!("{}.at", o.field)),
                    _ => (o.placement_line, o.field.clone()),
                },
                spec: o.clone(),
                pose: None,
                footprint: None,
            })
            .collect();
        for c in &self.clutter {
            let n = rng.random_range(c.count.0..=c.count.1);
            for k in 0..n {
                let kind_name = &c.kinds[rng.random_range(0..c.kinds.len())];
                let kind =
                    random_clutter_of(kind_name, &mut rng).unwrap_or(ObjectKind::Box { size: [0.1; 3] });
                let color = random_clutter_color(&mut rng);
                let spec = ObjectSpec {
                    name: format!("{}_{k}", c.name_prefix),
                    placement: Placement::On {
                        support: c.support.clone(),
                        spot: Spot::Random(c.region.clone()),
                    },
                    color: None,
                    texture: None,
                    mass_kg: None,
                    friction: None,
                    restitution: None,
                    is_static: false,
                    line: c.line,
                    placement_line: c.line,
                    field: c.field.clone(),
                    kind,
                };
                pending.push(Pending {
                    mesh: Arc::new(spec.kind.mesh()),
                    color: Some(color),
                    at: (c.line, c.field.clone()),
                    spec,
                    pose: None,
                    footprint: None,
                });
            }
        }
        if let Some(dup) = duplicate_name(&pending) {
            return Err(SceneError::Invalid {
                file: self.source.clone(),
                line: pending[dup].at.0,
                field: format!("{}.name_prefix", pending[dup].at.1),
                message: format!("clutter name `{}` clashes with another object", pending[dup].spec.name),
            });
        }
        // Fixed placements first (so random ones avoid all of them), then one random placement at a time.
        loop {
            let mut progress = false;
            for i in 0..pending.len() {
                if pending[i].pose.is_none() && !is_random(&pending[i].spec.placement) {
                    progress |= self.place_fixed(&mut pending, i)?;
                }
            }
            if progress {
                continue;
            }
            let next = (0..pending.len()).find(|&i| {
                pending[i].pose.is_none()
                    && is_random(&pending[i].spec.placement)
                    && support_ready(&pending, i)
            });
            match next {
                Some(i) => self.place_random(&mut pending, i, &mut rng)?,
                None => break,
            }
        }
        if let Some(p) = pending.iter().find(|p| p.pose.is_none()) {
            return Err(SceneError::BadTarget {
                file: self.source.clone(),
                line: p.at.0,
                field: p.at.1.clone(),
                message: format!("`{}` cannot be placed: its support is never placed (a cycle)", p.spec.name),
            });
        }
        let objects = pending
            .into_iter()
            .enumerate()
            .map(|(i, p)| {
                let d = p.spec.kind.default_physics();
                PlacedObject {
                    class: p.spec.kind.class(),
                    instance_id: (i + 1) as u16,
                    t_world_object: p.pose.unwrap_or_else(Isometry3::identity),
                    color: p.spec.color.or(p.color).unwrap_or_else(|| p.spec.kind.default_color()),
                    texture: p.spec.texture.clone(),
                    mass_kg: p.spec.mass_kg.unwrap_or(d.mass_kg),
                    friction: p.spec.friction.unwrap_or(d.friction),
                    restitution: p.spec.restitution.unwrap_or(d.restitution),
                    is_static: p.spec.is_static,
                    mesh: p.mesh,
                    name: p.spec.name,
                    kind: p.spec.kind,
                }
            })
            .collect();
        Ok(SceneInstance {
            name: self.name.clone(),
            seed,
            objects,
            robot: self.robot.clone(),
            ambient: self.ambient,
            lights: self.lights.clone(),
            camera_trajectory: self.camera_trajectory.clone(),
        })
    }

    /// Places a pose, `at` or seated object once what it depends on is placed; false when not yet possible.
    fn place_fixed(&self, pending: &mut [Pending], i: usize) -> Result<bool, SceneError> {
        let placement = pending[i].spec.placement.clone();
        match placement {
            Placement::Pose(t) => {
                pending[i].footprint = Some(Footprint::of_world_aabb(&pending[i].mesh, &t));
                pending[i].pose = Some(t);
            }
            Placement::SeatedIn { target } => {
                let Some(t_world_engine) = find(pending, &target).and_then(|j| pending[j].pose) else {
                    return Ok(false);
                };
                let t = t_world_engine * t_engine_cap_seated();
                pending[i].footprint = Some(Footprint::of_world_aabb(&pending[i].mesh, &t));
                pending[i].pose = Some(t);
            }
            Placement::On { support, spot: Spot::Fixed { xy, yaw } } => {
                let Some(s) = find(pending, &support).filter(|&j| pending[j].pose.is_some()) else {
                    return Ok(false);
                };
                let top = support_top(&pending[s]);
                let (t, fp) = resting_pose(&pending[i].mesh, xy, yaw, top);
                // Fixed spots must not overlap anything already on the same support.
                if let Some(j) = (0..pending.len())
                    .find(|&j| j != i && j != s && pending[j].footprint.is_some_and(|f| f.collides(&fp, 0.0)))
                {
                    let (line, field) = pending[i].at.clone();
                    return Err(SceneError::Invalid {
                        file: self.source.clone(),
                        line,
                        field,
                        message: format!("`{}` overlaps `{}`", pending[i].spec.name, pending[j].spec.name),
                    });
                }
                pending[i].footprint = Some(fp);
                pending[i].pose = Some(t);
            }
            Placement::On { spot: Spot::Random(_), .. } => return Ok(false),
        }
        Ok(true)
    }

    /// Seeded rejection sampling of a collision-free resting pose inside the region and on the support.
    fn place_random(
        &self,
        pending: &mut [Pending],
        i: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<(), SceneError> {
        let Placement::On { support, spot: Spot::Random(region) } = pending[i].spec.placement.clone() else {
            return Ok(());
        };
        let s = find(pending, &support).unwrap_or(i);
        let top = support_top(&pending[s]);
        let support_fp = pending[s].footprint;
        let RandomRegion { region_min, region_max, random_yaw, tries, .. } = region;
        for _ in 0..tries {
            let x = region_min[0] + (region_max[0] - region_min[0]) * rng.random::<f64>();
            let y = region_min[1] + (region_max[1] - region_min[1]) * rng.random::<f64>();
            let yaw = if random_yaw { 2.0 * PI * rng.random::<f64>() } else { 0.0 };
            let (t, fp) = resting_pose(&pending[i].mesh, [x, y], yaw, top);
            if support_fp.is_some_and(|sf| !fp.inside(&sf)) {
                continue;
            }
            let clash = (0..pending.len()).any(|j| {
                j != i && j != s && pending[j].footprint.is_some_and(|f| f.collides(&fp, PLACEMENT_MARGIN_M))
            });
            if !clash {
                pending[i].pose = Some(t);
                pending[i].footprint = Some(fp);
                return Ok(());
            }
        }
        let (line, field) = pending[i].at.clone();
        Err(SceneError::Placement {
            file: self.source.clone(),
            line,
            field,
            object: pending[i].spec.name.clone(),
            tries,
        })
    }
}

fn is_random(p: &Placement) -> bool {
    matches!(p, Placement::On { spot: Spot::Random(_), .. })
}

fn find(pending: &[Pending], name: &str) -> Option<usize> {
    pending.iter().position(|p| p.spec.name == name)
}

fn support_ready(pending: &[Pending], i: usize) -> bool {
    match &pending[i].spec.placement {
        Placement::On { support, .. } => find(pending, support).is_some_and(|j| pending[j].pose.is_some()),
        _ => true,
    }
}

fn duplicate_name(pending: &[Pending]) -> Option<usize> {
    let mut seen = std::collections::HashSet::new();
    pending.iter().position(|p| !seen.insert(p.spec.name.as_str()))
}

/// Top of the support's world bounding box, metres (the table's top surface).
fn support_top(support: &Pending) -> f64 {
    support.footprint.map_or(0.0, |f| f.z.1)
}

/// `T_world_object` resting on a surface at height `top` at world (x, y) turned by `yaw`, and its footprint.
fn resting_pose(mesh: &TriMesh, xy: [f64; 2], yaw: f64, top: f64) -> (Isometry3<f64>, Footprint) {
    let min_z = mesh.aabb().map_or(0.0, |(lo, _)| lo.z);
    let t = Isometry3::from_parts(
        Translation3::new(xy[0], xy[1], top - min_z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
    );
    let fp = Footprint::of_yawed(mesh, &t, yaw);
    (t, fp)
}
