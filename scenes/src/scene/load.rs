//! From TOML text to a validated [`Scene`]: parsing, defaults and every range and reference check.

use super::error::SourceMap;
use super::model::{ClutterSpec, Light, ObjectSpec, Placement, RandomRegion, RobotPlacement, Spot};
use super::schema::{self, SceneFile};
use super::{CameraTrajectory, Scene, SceneError};
use crate::appearance::{Axis, Texture};
use crate::objects::clutter::CLUTTER_KINDS;
use crate::ObjectKind;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;
use toml::Spanned;

/// Pan limits of the PTU-E46 head, radians.
pub const HEAD_PAN_LIMIT_RAD: f64 = 2.775;
/// Tilt limits of the PTU-E46 head (min, max), radians; negative looks down.
pub const HEAD_TILT_LIMITS_RAD: (f64, f64) = (-0.82, 0.52);
/// iiwa14 joint limits |q_i| ≤ limit, radians.
pub const IIWA_JOINT_LIMITS_RAD: [f64; 7] = [2.967, 2.094, 2.967, 2.094, 2.967, 2.094, 3.054];
/// Default random-placement attempts per object.
pub const DEFAULT_PLACEMENT_TRIES: usize = 500;

type Result<T> = std::result::Result<T, SceneError>;

impl Scene {
    /// Parses and validates scene TOML; `source` names it in errors (a path, or e.g. `builtin:oil_change`).
    pub fn from_toml_str(text: &str, source: &str) -> Result<Scene> {
        let map = SourceMap::new(text, source);
        let file: SceneFile = toml::from_str(text).map_err(|e| map.syntax(&e))?;
        Validator { map: &map }.scene(file)
    }

    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|source| SceneError::Io { file: file.clone(), source })?;
        Scene::from_toml_str(&text, &file)
    }

    /// A builtin scene by name (see [`crate::builtin_names`]) or else a scene file path.
    pub fn resolve(name_or_path: &str) -> Result<Scene> {
        if crate::builtin_names().contains(&name_or_path) {
            return crate::builtin(name_or_path);
        }
        let path = Path::new(name_or_path);
        if path.exists() || name_or_path.ends_with(".toml") {
            Scene::load(path)
        } else {
            crate::builtin(name_or_path)
        }
    }
}

struct Validator<'a> {
    map: &'a SourceMap,
}

impl Validator<'_> {
    fn finite<const N: usize>(&self, v: &Spanned<[f64; N]>, field: &str) -> Result<[f64; N]> {
        let a = *v.get_ref();
        match a.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(self.map.out_of_range(v.span().start, field, x, "finite numbers")),
            None => Ok(a),
        }
    }

    fn in_range(&self, v: &Spanned<f64>, field: &str, lo: f64, hi: f64, lo_open: bool) -> Result<f64> {
        let x = *v.get_ref();
        let ok = x.is_finite() && x <= hi && if lo_open { x > lo } else { x >= lo };
        if ok {
            Ok(x)
        } else {
            let range = if lo_open { format!("> {lo} and ≤ {hi}") } else { format!("{lo} ..= {hi}") };
            Err(self.map.out_of_range(v.span().start, field, x, &range))
        }
    }

    fn count(&self, v: &Spanned<i64>, field: &str, lo: i64, hi: i64) -> Result<usize> {
        let x = *v.get_ref();
        if (lo..=hi).contains(&x) {
            Ok(x as usize)
        } else {
            Err(self.map.out_of_range(v.span().start, field, x, &format!("{lo} ..= {hi}")))
        }
    }

    fn color(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<[f32; 3]> {
        let c = self.finite(v, field)?;
        if let Some(x) = c.iter().find(|x| !(0.0..=1.0).contains(*x)) {
            return Err(self.map.out_of_range(v.span().start, field, x, "0 ..= 1 per channel"));
        }
        Ok(c.map(|x| x as f32))
    }

    fn pose(&self, p: &schema::PoseFile, field: &str) -> Result<Isometry3<f64>> {
        let xyz = self.finite(&p.xyz, &format!("{field}.xyz"))?;
        let rpy = match &p.rpy {
            Some(r) => self.finite(r, &format!("{field}.rpy"))?,
            None => [0.0; 3],
        };
        Ok(Isometry3::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        ))
    }

    fn head_pan(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        self.in_range(v, field, -HEAD_PAN_LIMIT_RAD, HEAD_PAN_LIMIT_RAD, false)
    }

    fn head_tilt(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        self.in_range(v, field, HEAD_TILT_LIMITS_RAD.0, HEAD_TILT_LIMITS_RAD.1, false)
    }

    fn scene(&self, file: SceneFile) -> Result<Scene> {
        let name = file.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(self.map.invalid(file.name.span().start, "name", "must not be empty"));
        }
        let seed = match &file.seed {
            Some(s) => self.count(s, "seed", 0, i64::MAX)? as u64,
            None => 0,
        };
        let robot = self.robot(file.robot.as_ref())?;
        let ambient = match &file.ambient {
            Some(a) => self.in_range(a, "ambient", 0.0, 1.0, false)? as f32,
            None => 0.3,
        };
        let lights =
            file.lights.iter().enumerate().map(|(i, l)| self.light(l, i)).collect::<Result<Vec<_>>>()?;
        let objects =
            file.objects.iter().enumerate().map(|(i, o)| self.object(o, i)).collect::<Result<Vec<_>>>()?;
        let clutter =
            file.clutter.iter().enumerate().map(|(i, c)| self.clutter(c, i)).collect::<Result<Vec<_>>>()?;
        self.check_references(&objects, &clutter)?;
        let camera_trajectory = match &file.camera_trajectory {
            Some(t) => self.trajectory(t)?,
            None => CameraTrajectory::Keyframes {
                keyframes: vec![(robot.head_pan, robot.head_tilt)],
                frames: None,
            },
        };
        Ok(Scene {
            name,
            description: file.description.unwrap_or_default(),
            seed,
            source: self.map.file.clone(),
            robot,
            ambient,
            lights,
            objects,
            clutter,
            camera_trajectory,
        })
    }

    fn robot(&self, robot: Option<&schema::RobotFile>) -> Result<RobotPlacement> {
        let mut out = RobotPlacement {
            t_world_base: Isometry3::identity(),
            head_pan: 0.0,
            head_tilt: -0.6,
            arm_q: None,
        };
        let Some(r) = robot else { return Ok(out) };
        if let Some(p) = &r.base_pose {
            out.t_world_base = self.pose(p, "robot.base_pose")?;
        }
        if let Some(h) = &r.head {
            out.head_pan = self.head_pan(&h.pan, "robot.head.pan")?;
            out.head_tilt = self.head_tilt(&h.tilt, "robot.head.tilt")?;
        }
        if let Some(q) = &r.arm_q {
            let at = q.span().start;
            if q.get_ref().len() != 7 {
                return Err(self.map.invalid(
                    at,
                    "robot.arm_q",
                    format!("needs 7 joint angles, got {}", q.get_ref().len()),
                ));
            }
            let mut arm = [0.0; 7];
            for (i, (&v, &lim)) in q.get_ref().iter().zip(IIWA_JOINT_LIMITS_RAD.iter()).enumerate() {
                if !v.is_finite() || v.abs() > lim {
                    return Err(self.map.out_of_range(
                        at,
                        &format!("robot.arm_q[{i}]"),
                        v,
                        &format!("-{lim} ..= {lim}"),
                    ));
                }
                arm[i] = v;
            }
            out.arm_q = Some(arm);
        }
        Ok(out)
    }

    fn light(&self, l: &schema::LightFile, i: usize) -> Result<Light> {
        let field = format!("lights[{i}]");
        if let Some(k) = &l.kind {
            if k.get_ref() != "directional" {
                return Err(self.map.unknown_kind(
                    k.span().start,
                    &format!("{field}.kind"),
                    k.get_ref(),
                    &["directional"],
                ));
            }
        }
        let d = Vector3::from(self.finite(&l.direction, &format!("{field}.direction"))?);
        if d.norm() < 1e-9 {
            return Err(self.map.invalid(
                l.direction.span().start,
                &format!("{field}.direction"),
                "must not be zero",
            ));
        }
        let intensity = self.in_range(&l.intensity, &format!("{field}.intensity"), 0.0, 10.0, false)? as f32;
        Ok(Light { direction: d.normalize(), intensity })
    }

    fn kind(&self, o: &schema::ObjectFile, field: &str) -> Result<ObjectKind> {
        let kind_name = o.kind.get_ref().as_str();
        let mut kind = ObjectKind::with_defaults(kind_name).ok_or_else(|| {
            self.map.unknown_kind(
                o.kind.span().start,
                &format!("{field}.kind"),
                kind_name,
                &ObjectKind::NAMES,
            )
        })?;
        let Some(params) = &o.params else { return Ok(kind) };
        let p = params.get_ref();
        let pf = |name: &str| format!("{field}.params.{name}");
        let length = |v: &Spanned<f64>, name: &str| self.in_range(v, &pf(name), 0.0, 3.0, true);
        // Which parameters the kind takes; any other given parameter is an error.
        let allowed: &[&str] = match kind {
            ObjectKind::Box { .. } => &["size"],
            ObjectKind::Cylinder { .. } => &["radius", "height"],
            ObjectKind::Wrench { .. } | ObjectKind::Screwdriver { .. } | ObjectKind::Hammer { .. } => {
                &["length"]
            }
            ObjectKind::Rag { .. } => &["size", "seed"],
            _ => &[],
        };
        let given: [(&str, Option<usize>); 5] = [
            ("size", p.size.as_ref().map(|v| v.span().start)),
            ("radius", p.radius.as_ref().map(|v| v.span().start)),
            ("height", p.height.as_ref().map(|v| v.span().start)),
            ("length", p.length.as_ref().map(|v| v.span().start)),
            ("seed", p.seed.as_ref().map(|v| v.span().start)),
        ];
        for (name, at) in given {
            if let Some(at) = at {
                if !allowed.contains(&name) {
                    let takes = if allowed.is_empty() { "no params".to_string() } else { allowed.join(", ") };
                    return Err(self.map.invalid(at, &pf(name), format!("kind `{kind_name}` takes {takes}")));
                }
            }
        }
        match &mut kind {
            ObjectKind::Box { size } => {
                if let Some(v) = &p.size {
                    *size = self.size3(v, &pf("size"))?;
                }
            }
            ObjectKind::Cylinder { radius, height } => {
                if let Some(v) = &p.radius {
                    *radius = length(v, "radius")?;
                }
                if let Some(v) = &p.height {
                    *height = length(v, "height")?;
                }
            }
            ObjectKind::Wrench { length: l }
            | ObjectKind::Screwdriver { length: l }
            | ObjectKind::Hammer { length: l } => {
                if let Some(v) = &p.length {
                    *l = self.in_range(v, &pf("length"), 0.05, 1.0, false)?;
                }
            }
            ObjectKind::Rag { size, seed } => {
                if let Some(v) = &p.size {
                    let at = v.span().start;
                    let x = v.get_ref().as_float().or_else(|| v.get_ref().as_integer().map(|i| i as f64));
                    let x = x.ok_or_else(|| {
                        self.map.invalid(at, &pf("size"), "must be a number (metres across)")
                    })?;
                    *size = self.in_range(&Spanned::new(at..at, x), &pf("size"), 0.0, 1.0, true)?;
                }
                if let Some(v) = &p.seed {
                    *seed = self.count(v, &pf("seed"), 0, i64::MAX)? as u64;
                }
            }
            _ => {}
        }
        Ok(kind)
    }

    /// A `[x, y, z]` size, each in (0, 3] metres.
    fn size3(&self, v: &Spanned<toml::Value>, field: &str) -> Result<[f64; 3]> {
        let at = v.span().start;
        let bad = || self.map.invalid(at, field, "must be an array of 3 numbers [x, y, z] in metres");
        let arr = v.get_ref().as_array().ok_or_else(bad)?;
        if arr.len() != 3 {
            return Err(bad());
        }
        let mut out = [0.0; 3];
        for (k, x) in arr.iter().enumerate() {
            let x = x.as_float().or_else(|| x.as_integer().map(|i| i as f64)).ok_or_else(bad)?;
            out[k] = self.in_range(&Spanned::new(at..at, x), field, 0.0, 3.0, true)?;
        }
        Ok(out)
    }

    fn region(
        &self,
        min: &Spanned<[f64; 2]>,
        max: &Spanned<[f64; 2]>,
        tries: Option<&Spanned<i64>>,
        field: &str,
    ) -> Result<([f64; 2], [f64; 2], usize)> {
        let lo = self.finite(min, &format!("{field}.region_min"))?;
        let hi = self.finite(max, &format!("{field}.region_max"))?;
        if lo[0] > hi[0] || lo[1] > hi[1] {
            return Err(self.map.invalid(
                max.span().start,
                &format!("{field}.region_max"),
                "must be ≥ region_min in x and y",
            ));
        }
        let tries = match tries {
            Some(t) => self.count(t, &format!("{field}.tries"), 1, 1_000_000)?,
            None => DEFAULT_PLACEMENT_TRIES,
        };
        Ok((lo, hi, tries))
    }

    fn object(&self, o: &Spanned<schema::ObjectFile>, i: usize) -> Result<ObjectSpec> {
        let field = format!("objects[{i}]");
        let at = o.span().start;
        let o = o.get_ref();
        let name = o.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(self.map.invalid(o.name.span().start, &format!("{field}.name"), "must not be empty"));
        }
        let kind = self.kind(o, &field)?;
        let chosen = [o.pose.is_some(), o.on.is_some(), o.seated_in.is_some()].iter().filter(|&&b| b).count();
        if chosen != 1 {
            let message = if chosen == 0 {
                "needs one of `pose`, `on` or `seated_in`"
            } else {
                "give only one of `pose`, `on` and `seated_in`"
            };
            return Err(self.map.invalid(o.name.span().start, &format!("{field}.pose"), message));
        }
        if o.on.is_none() {
            if let Some(a) = &o.at {
                return Err(self.map.invalid(a.span().start, &format!("{field}.at"), "`at` needs `on`"));
            }
            if let Some(r) = &o.random {
                return Err(self.map.invalid(
                    r.span().start,
                    &format!("{field}.random"),
                    "`random` needs `on`",
                ));
            }
        }
        let placement = if let Some(p) = &o.pose {
            Placement::Pose(self.pose(p.get_ref(), &format!("{field}.pose"))?)
        } else if let Some(target) = &o.seated_in {
            Placement::SeatedIn { target: target.get_ref().clone() }
        } else {
            let support = o.on.as_ref().map(|s| s.get_ref().clone()).unwrap_or_default();
            let spot = match (&o.at, &o.random) {
                (Some(a), None) => {
                    let a = a.get_ref();
                    let xy = self.finite(&a.xy, &format!("{field}.at.xy"))?;
                    let yaw = match &a.yaw {
                        Some(y) => self.in_range(y, &format!("{field}.at.yaw"), -10.0, 10.0, false)?,
                        None => 0.0,
                    };
                    Spot::Fixed { xy, yaw }
                }
                (None, Some(r)) => {
                    let line = self.map.line(r.span().start);
                    let rf = r.get_ref();
                    let (region_min, region_max, tries) = self.region(
                        &rf.region_min,
                        &rf.region_max,
                        rf.tries.as_ref(),
                        &format!("{field}.random"),
                    )?;
                    Spot::Random(RandomRegion {
                        region_min,
                        region_max,
                        random_yaw: rf.yaw.unwrap_or(true),
                        tries,
                        line,
                    })
                }
                (Some(a), Some(_)) => {
                    return Err(self.map.invalid(
                        a.span().start,
                        &format!("{field}.at"),
                        "give either `at` or `random`, not both",
                    ))
                }
                (None, None) => {
                    let on = o.on.as_ref().map_or(at, |s| s.span().start);
                    return Err(self.map.invalid(
                        on,
                        &format!("{field}.on"),
                        "`on` needs `at = {{ xy = [..] }}` or `random = {{ .. }}`",
                    ));
                }
            };
            Placement::On { support, spot }
        };
        let color = o.color.as_ref().map(|c| self.color(c, &format!("{field}.color"))).transpose()?;
        let texture = o.texture.as_ref().map(|t| self.texture(t, &format!("{field}.texture"))).transpose()?;
        let mass_kg = o
            .mass
            .as_ref()
            .map(|m| self.in_range(m, &format!("{field}.mass"), 0.0, 1000.0, true))
            .transpose()?;
        let friction = o
            .friction
            .as_ref()
            .map(|m| self.in_range(m, &format!("{field}.friction"), 0.0, 10.0, false))
            .transpose()?;
        let restitution = o
            .restitution
            .as_ref()
            .map(|m| self.in_range(m, &format!("{field}.restitution"), 0.0, 1.0, false))
            .transpose()?;
        let is_static = o.is_static.unwrap_or(matches!(kind, ObjectKind::Table));
        let placement_at = o
            .pose
            .as_ref()
            .map(|p| p.span().start)
            .or(o.on.as_ref().map(|p| p.span().start))
            .or(o.seated_in.as_ref().map(|p| p.span().start))
            .unwrap_or(at);
        Ok(ObjectSpec {
            name,
            kind,
            placement,
            color,
            texture,
            mass_kg,
            friction,
            restitution,
            is_static,
            line: self.map.line(o.name.span().start),
            placement_line: self.map.line(placement_at),
            field,
        })
    }

    fn texture(&self, t: &Spanned<schema::TextureFile>, field: &str) -> Result<Texture> {
        let tf = t.get_ref();
        let kind = tf.kind.get_ref().as_str();
        let allowed: &[&str] = match kind {
            "checker" => &["cell", "color"],
            "stripes" => &["period", "color", "axis"],
            "noise" => &["cell", "amplitude", "seed"],
            _ => {
                return Err(self.map.unknown_kind(
                    tf.kind.span().start,
                    &format!("{field}.kind"),
                    kind,
                    &["checker", "stripes", "noise"],
                ))
            }
        };
        let given = [
            ("cell", tf.cell.as_ref().map(|v| v.span().start)),
            ("period", tf.period.as_ref().map(|v| v.span().start)),
            ("color", tf.color.as_ref().map(|v| v.span().start)),
            ("axis", tf.axis.as_ref().map(|v| v.span().start)),
            ("amplitude", tf.amplitude.as_ref().map(|v| v.span().start)),
            ("seed", tf.seed.as_ref().map(|v| v.span().start)),
        ];
        for (name, at) in given {
            if let (Some(at), false) = (at, allowed.contains(&name)) {
                return Err(self.map.invalid(
                    at,
                    &format!("{field}.{name}"),
                    format!("not used by a `{kind}` texture"),
                ));
            }
        }
        let len = |v: &Option<Spanned<f64>>, name: &str, default: f64| -> Result<f64> {
            v.as_ref().map_or(Ok(default), |v| self.in_range(v, &format!("{field}.{name}"), 0.0, 10.0, true))
        };
        let color = tf
            .color
            .as_ref()
            .map(|c| self.color(c, &format!("{field}.color")))
            .transpose()?
            .unwrap_or([0.9, 0.9, 0.9]);
        Ok(match kind {
            "checker" => Texture::Checker { cell_m: len(&tf.cell, "cell", 0.02)?, color },
            "stripes" => {
                let axis = match tf.axis.as_ref().map(|a| (a.get_ref().as_str(), a.span().start)) {
                    None | Some(("z", _)) => Axis::Z,
                    Some(("x", _)) => Axis::X,
                    Some(("y", _)) => Axis::Y,
                    Some((other, at)) => {
                        return Err(self.map.unknown_kind(
                            at,
                            &format!("{field}.axis"),
                            other,
                            &["x", "y", "z"],
                        ))
                    }
                };
                Texture::Stripes { period_m: len(&tf.period, "period", 0.02)?, color, axis }
            }
            _ => {
                Texture::Noise {
                    cell_m: len(&tf.cell, "cell", 0.01)?,
                    amplitude: tf.amplitude.as_ref().map_or(Ok(0.2), |a| {
                        self.in_range(a, &format!("{field}.amplitude"), 0.0, 1.0, false)
                    })? as f32,
                    seed: tf
                        .seed
                        .as_ref()
                        .map_or(Ok(0), |s| self.count(s, &format!("{field}.seed"), 0, i64::MAX))?
                        as u64,
                }
            }
        })
    }

    fn clutter(&self, c: &Spanned<schema::ClutterFile>, i: usize) -> Result<ClutterSpec> {
        let field = format!("clutter[{i}]");
        let line = self.map.line(c.span().start);
        let cf = c.get_ref();
        let at = cf.count.span().start;
        let bad = || {
            self.map.invalid(
                at,
                &format!("{field}.count"),
                "must be an integer or [min, max] with 0 ≤ min ≤ max ≤ 100",
            )
        };
        let count = match cf.count.get_ref() {
            toml::Value::Integer(n) if (0..=100).contains(n) => (*n as usize, *n as usize),
            toml::Value::Array(a) if a.len() == 2 => match (a[0].as_integer(), a[1].as_integer()) {
                (Some(lo), Some(hi)) if 0 <= lo && lo <= hi && hi <= 100 => (lo as usize, hi as usize),
                _ => return Err(bad()),
            },
            _ => return Err(bad()),
        };
        let kinds = match &cf.kinds {
            Some(k) => {
                if k.get_ref().is_empty() {
                    return Err(self.map.invalid(
                        k.span().start,
                        &format!("{field}.kinds"),
                        "must not be empty",
                    ));
                }
                for name in k.get_ref() {
                    if !CLUTTER_KINDS.contains(&name.as_str()) {
                        return Err(self.map.unknown_kind(
                            k.span().start,
                            &format!("{field}.kinds"),
                            name,
                            &CLUTTER_KINDS,
                        ));
                    }
                }
                k.get_ref().clone()
            }
            None => CLUTTER_KINDS.iter().map(|s| s.to_string()).collect(),
        };
        let (region_min, region_max, tries) =
            self.region(&cf.region_min, &cf.region_max, cf.tries.as_ref(), &field)?;
        Ok(ClutterSpec {
            support: cf.on.get_ref().clone(),
            count,
            region: RandomRegion { region_min, region_max, random_yaw: true, tries, line },
            kinds,
            name_prefix: cf.name_prefix.clone().unwrap_or_else(|| format!("clutter{i}")),
            line,
            field,
        })
    }

    fn trajectory(&self, t: &Spanned<schema::TrajectoryFile>) -> Result<CameraTrajectory> {
        let f = "camera_trajectory";
        let tf = t.get_ref();
        let frames =
            tf.frames.as_ref().map(|v| self.count(v, &format!("{f}.frames"), 1, 100_000)).transpose()?;
        match tf.kind.get_ref().as_str() {
            "head_sweep" => {
                let need = |name: &str| {
                    self.map.invalid(
                        t.span().start,
                        &format!("{f}.{name}"),
                        format!("a head_sweep needs `{name}`"),
                    )
                };
                let pan = tf.pan.as_ref().ok_or_else(|| need("pan"))?;
                let tilt = tf.tilt.as_ref().ok_or_else(|| need("tilt"))?;
                let pa = *pan.get_ref();
                let ta = *tilt.get_ref();
                for (k, v) in pa.iter().enumerate() {
                    self.head_pan(&Spanned::new(pan.span(), *v), &format!("{f}.pan[{k}]"))?;
                }
                for (k, v) in ta.iter().enumerate() {
                    self.head_tilt(&Spanned::new(tilt.span(), *v), &format!("{f}.tilt[{k}]"))?;
                }
                let frames = frames.ok_or_else(|| need("frames"))?;
                let passes = tf
                    .passes
                    .as_ref()
                    .map(|p| self.count(p, &format!("{f}.passes"), 1, 1000))
                    .transpose()?
                    .unwrap_or(1);
                Ok(CameraTrajectory::HeadSweep { pan: pa, tilt: ta, frames, passes })
            }
            "keyframes" => {
                let kf = tf.keyframes.as_ref().ok_or_else(|| {
                    self.map.invalid(
                        t.span().start,
                        &format!("{f}.keyframes"),
                        "a keyframes trajectory needs `keyframes = [[pan, tilt], ..]`",
                    )
                })?;
                if kf.get_ref().is_empty() {
                    return Err(self.map.invalid(
                        kf.span().start,
                        &format!("{f}.keyframes"),
                        "must not be empty",
                    ));
                }
                let mut out = Vec::new();
                for (k, [pan, tilt]) in kf.get_ref().iter().enumerate() {
                    let pan =
                        self.head_pan(&Spanned::new(kf.span(), *pan), &format!("{f}.keyframes[{k}][0]"))?;
                    let tilt =
                        self.head_tilt(&Spanned::new(kf.span(), *tilt), &format!("{f}.keyframes[{k}][1]"))?;
                    out.push((pan, tilt));
                }
                Ok(CameraTrajectory::Keyframes { keyframes: out, frames })
            }
            other => Err(self.map.unknown_kind(
                tf.kind.span().start,
                &format!("{f}.kind"),
                other,
                &["head_sweep", "keyframes"],
            )),
        }
    }

    /// Unique names; `on` and `seated_in` name existing objects that can hold this one; no support cycles.
    fn check_references(&self, objects: &[ObjectSpec], clutter: &[ClutterSpec]) -> Result<()> {
        let line_start = |line: usize| self.map.offset_of_line(line);
        let mut by_name: HashMap<&str, &ObjectSpec> = HashMap::new();
        for o in objects {
            if by_name.insert(o.name.as_str(), o).is_some() {
                return Err(self.map.invalid(
                    line_start(o.line),
                    &format!("{}.name", o.field),
                    format!("duplicate object name `{}`", o.name),
                ));
            }
        }
        let known = || {
            let mut names: Vec<&str> = objects.iter().map(|o| o.name.as_str()).collect();
            names.sort();
            names.join(", ")
        };
        for o in objects {
            match &o.placement {
                Placement::Pose(_) => {}
                Placement::On { support, .. } => {
                    let field = format!("{}.on", o.field);
                    let line_start = |_: usize| self.map.offset_of_line(o.placement_line);
                    if !by_name.contains_key(support.as_str()) {
                        return Err(self.map.bad_target(
                            line_start(o.line),
                            &field,
                            format!("no object named `{support}` (objects: {})", known()),
                        ));
                    }
                    // Follow the support chain; coming back to this object is a cycle.
                    let mut cur = support.as_str();
                    for _ in 0..=objects.len() {
                        if cur == o.name {
                            return Err(self.map.bad_target(
                                line_start(o.line),
                                &field,
                                format!("`{}` ends up resting on itself", o.name),
                            ));
                        }
                        match by_name.get(cur).map(|s| &s.placement) {
                            Some(Placement::On { support, .. }) => cur = support,
                            Some(Placement::SeatedIn { target }) => cur = target,
                            _ => break,
                        }
                    }
                }
                Placement::SeatedIn { target } => {
                    let field = format!("{}.seated_in", o.field);
                    let line_start = |_: usize| self.map.offset_of_line(o.placement_line);
                    let Some(t) = by_name.get(target.as_str()) else {
                        return Err(self.map.bad_target(
                            line_start(o.line),
                            &field,
                            format!("no object named `{target}` (objects: {})", known()),
                        ));
                    };
                    if t.kind != ObjectKind::Engine || o.kind != ObjectKind::Cap {
                        return Err(self.map.bad_target(
                            line_start(o.line),
                            &field,
                            format!("only a cap can be seated, and only in an engine (`{}` is a {} seated in `{target}`, a {})", o.name, o.kind.name(), t.kind.name()),
                        ));
                    }
                }
            }
        }
        for c in clutter {
            if !by_name.contains_key(c.support.as_str()) {
                return Err(self.map.bad_target(
                    line_start(c.line),
                    &format!("{}.on", c.field),
                    format!("no object named `{}` (objects: {})", c.support, known()),
                ));
            }
        }
        Ok(())
    }
}
