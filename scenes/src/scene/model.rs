//! A validated scene: what a scene file means, before random choices are made.

use super::CameraTrajectory;
use crate::appearance::Texture;
use crate::ObjectKind;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// A validated scene description. Build it with [`Scene::from_toml_str`], [`Scene::load`],
/// [`Scene::resolve`] or [`crate::builtin`]; turn it into concrete poses with [`Scene::instantiate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Scene name (the file's `name`).
    pub name: String,
    /// Free-text description.
    pub description: String,
    /// The file's default seed (use it with `instantiate(scene.seed)` for the canonical instance).
    pub seed: u64,
    /// Where the scene came from (a path or `builtin:<name>`), used in errors.
    pub source: String,
    /// Robot placement and initial joint state.
    pub robot: RobotPlacement,
    /// Ambient light intensity, 0..1 (fraction of albedo lit everywhere).
    pub ambient: f32,
    /// Directional lights.
    pub lights: Vec<Light>,
    /// The objects, in file order.
    pub objects: Vec<ObjectSpec>,
    /// Batches of random clutter, in file order.
    pub clutter: Vec<ClutterSpec>,
    /// The head trajectory for the camera.
    pub camera_trajectory: CameraTrajectory,
}

/// Where the robot stands and how it starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotPlacement {
    /// `T_world_base`: the torso base (`torso_base` link) in the world.
    pub t_world_base: Isometry3<f64>,
    /// Head pan, radians (PTU-E46: ±2.775).
    pub head_pan: f64,
    /// Head tilt, radians (PTU-E46: −0.82..+0.52; negative looks down).
    pub head_tilt: f64,
    /// Initial iiwa14 joint angles J1..J7, radians; `None` leaves the robot model's default.
    pub arm_q: Option<[f64; 7]>,
}

/// A directional light (sun-like; no position, no fall-off).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Light {
    /// Unit direction the light travels, world frame (e.g. (0, 0, −1) shines straight down).
    pub direction: nalgebra::Vector3<f64>,
    /// Intensity, ≥ 0 (1 lights a surface facing it at its full albedo).
    pub intensity: f32,
}

/// One object as the file describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectSpec {
    /// Unique name within the scene.
    pub name: String,
    /// Kind and shape parameters.
    pub kind: ObjectKind,
    /// How its pose is decided.
    pub placement: Placement,
    /// Albedo override, linear RGB 0..1.
    pub color: Option<[f32; 3]>,
    /// Procedural texture.
    pub texture: Option<Texture>,
    /// Mass override, kg.
    pub mass_kg: Option<f64>,
    /// Friction override.
    pub friction: Option<f64>,
    /// Restitution override.
    pub restitution: Option<f64>,
    /// Fixed in the world (the table); default true for tables only.
    pub is_static: bool,
    /// 1-based line of the object's `name` in the file, for errors.
    pub line: usize,
    /// 1-based line of its `pose`, `on` or `seated_in` field, for errors.
    pub placement_line: usize,
    /// Field path of the object, e.g. `objects[2]`.
    pub field: String,
}

/// How an object's pose is decided.
#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// `pose = { xyz, rpy }`: `T_world_object` given outright.
    Pose(Isometry3<f64>),
    /// `on = "<support>"`, resting on the top of the support's bounding box.
    On {
        /// The support object's name.
        support: String,
        /// Where on it.
        spot: Spot,
    },
    /// `seated_in = "<engine>"`: a cap in the engine's fill port.
    SeatedIn {
        /// The engine's name.
        target: String,
    },
}

/// Where on its support an object rests.
#[derive(Clone, Debug, PartialEq)]
pub enum Spot {
    /// `at = { xy, yaw }`: world x, y (metres) and yaw (radians).
    Fixed {
        /// World x, y of the object's origin, metres.
        xy: [f64; 2],
        /// Rotation about world z, radians.
        yaw: f64,
    },
    /// `random = { .. }`: seeded, collision-free.
    Random(RandomRegion),
}

/// A random placement region.
#[derive(Clone, Debug, PartialEq)]
pub struct RandomRegion {
    /// Lower world x, y bound of the object's origin, metres.
    pub region_min: [f64; 2],
    /// Upper world x, y bound, metres.
    pub region_max: [f64; 2],
    /// Draw a uniform yaw in [0, 2π) (otherwise yaw 0).
    pub random_yaw: bool,
    /// Attempts before giving up with [`super::SceneError::Placement`].
    pub tries: usize,
    /// 1-based line of the `random` field, for errors.
    pub line: usize,
}

/// `[[clutter]]`: `count` random clutter objects of `kinds`, placed at random on `support`.
#[derive(Clone, Debug, PartialEq)]
pub struct ClutterSpec {
    /// The support object's name.
    pub support: String,
    /// Inclusive range of the number of objects (a fixed count has min = max).
    pub count: (usize, usize),
    /// Where they go (yaw always random).
    pub region: RandomRegion,
    /// The kind names drawn from (a subset of [`crate::objects::clutter::CLUTTER_KINDS`]).
    pub kinds: Vec<String>,
    /// Object names are `<prefix>_<k>` (k from 0 across the batch).
    pub name_prefix: String,
    /// 1-based line of the batch, for errors.
    pub line: usize,
    /// Field path, e.g. `clutter[0]`.
    pub field: String,
}
