//! The scene file as written (TOML), before validation. Every field that can be wrong on its own carries
//! its source span, so errors can name the line. See `scenes/README.md` for the format.

use serde::Deserialize;
use toml::Spanned;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub name: Spanned<String>,
    #[serde(default)]
    pub description: Option<String>,
    #[serde(default)]
    pub seed: Option<Spanned<i64>>,
    #[serde(default)]
    pub robot: Option<RobotFile>,
    #[serde(default)]
    pub ambient: Option<Spanned<f64>>,
    #[serde(default)]
    pub lights: Vec<LightFile>,
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectFile>>,
    #[serde(default)]
    pub clutter: Vec<Spanned<ClutterFile>>,
    #[serde(default)]
    pub camera_trajectory: Option<Spanned<TrajectoryFile>>,
}

/// `pose = { xyz = [..], rpy = [..] }`: metres and radians (roll, pitch, yaw about fixed x, y, z).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseFile {
    pub xyz: Spanned<[f64; 3]>,
    #[serde(default)]
    pub rpy: Option<Spanned<[f64; 3]>>,
}

/// `[robot]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    #[serde(default)]
    pub base_pose: Option<PoseFile>,
    #[serde(default)]
    pub head: Option<HeadFile>,
    #[serde(default)]
    pub arm_q: Option<Spanned<Vec<f64>>>,
}

/// `head = { pan = .., tilt = .. }`, radians.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadFile {
    pub pan: Spanned<f64>,
    pub tilt: Spanned<f64>,
}

/// `[[lights]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightFile {
    #[serde(default)]
    pub kind: Option<Spanned<String>>,
    pub direction: Spanned<[f64; 3]>,
    pub intensity: Spanned<f64>,
}

/// `params = { .. }`: the shape parameters of parametric kinds; which ones apply depends on the kind.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsFile {
    #[serde(default)]
    pub size: Option<Spanned<toml::Value>>,
    #[serde(default)]
    pub radius: Option<Spanned<f64>>,
    #[serde(default)]
    pub height: Option<Spanned<f64>>,
    #[serde(default)]
    pub length: Option<Spanned<f64>>,
    #[serde(default)]
    pub seed: Option<Spanned<i64>>,
}

/// `at = { xy = [..], yaw = .. }`: a fixed spot on the support, world x, y in metres, yaw in radians.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtFile {
    pub xy: Spanned<[f64; 2]>,
    #[serde(default)]
    pub yaw: Option<Spanned<f64>>,
}

/// `random = { region_min = [..], region_max = [..], yaw = true }`: world x, y bounds in metres.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomFile {
    pub region_min: Spanned<[f64; 2]>,
    pub region_max: Spanned<[f64; 2]>,
    #[serde(default)]
    pub yaw: Option<bool>,
    #[serde(default)]
    pub tries: Option<Spanned<i64>>,
}

/// `texture = { kind = "checker" | "stripes" | "noise", .. }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureFile {
    pub kind: Spanned<String>,
    #[serde(default)]
    pub cell: Option<Spanned<f64>>,
    #[serde(default)]
    pub period: Option<Spanned<f64>>,
    #[serde(default)]
    pub color: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    pub axis: Option<Spanned<String>>,
    #[serde(default)]
    pub amplitude: Option<Spanned<f64>>,
    #[serde(default)]
    pub seed: Option<Spanned<i64>>,
}

/// `[[objects]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    pub name: Spanned<String>,
    pub kind: Spanned<String>,
    #[serde(default)]
    pub params: Option<Spanned<ParamsFile>>,
    #[serde(default)]
    pub pose: Option<Spanned<PoseFile>>,
    #[serde(default)]
    pub on: Option<Spanned<String>>,
    #[serde(default)]
    pub at: Option<Spanned<AtFile>>,
    #[serde(default)]
    pub random: Option<Spanned<RandomFile>>,
    #[serde(default)]
    pub seated_in: Option<Spanned<String>>,
    #[serde(default)]
    pub color: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    pub texture: Option<Spanned<TextureFile>>,
    #[serde(default)]
    pub mass: Option<Spanned<f64>>,
    #[serde(default)]
    pub friction: Option<Spanned<f64>>,
    #[serde(default)]
    pub restitution: Option<Spanned<f64>>,
    #[serde(default, rename = "static")]
    pub is_static: Option<bool>,
}

/// `[[clutter]]`: a seeded batch of random clutter objects placed at random on a support.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClutterFile {
    pub on: Spanned<String>,
    pub count: Spanned<toml::Value>,
    pub region_min: Spanned<[f64; 2]>,
    pub region_max: Spanned<[f64; 2]>,
    #[serde(default)]
    pub kinds: Option<Spanned<Vec<String>>>,
    #[serde(default)]
    pub name_prefix: Option<String>,
    #[serde(default)]
    pub tries: Option<Spanned<i64>>,
}

/// `[camera_trajectory]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryFile {
    pub kind: Spanned<String>,
    #[serde(default)]
    pub pan: Option<Spanned<[f64; 2]>>,
    #[serde(default)]
    pub tilt: Option<Spanned<[f64; 2]>>,
    #[serde(default)]
    pub frames: Option<Spanned<i64>>,
    #[serde(default)]
    pub passes: Option<Spanned<i64>>,
    #[serde(default)]
    pub keyframes: Option<Spanned<Vec<[f64; 2]>>>,
}
