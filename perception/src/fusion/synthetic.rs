//! Analytic test scenes (boxes and spheres with labels and colours), ray-cast exactly through any camera
//! model, with a seeded Kinect-like depth noise: sequences for benchmarks and unit tests that need no
//! renderer, and exact surface distances and labels for scoring.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::sensor::DepthImage;
use robots::CameraModel;

use super::camera::FusionCamera;

/// Kind of an analytic primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A box with these half extents along its own axes, metres.
    Cuboid([f64; 3]),
    /// A sphere of this radius, metres.
    Sphere(f64),
}

/// One primitive of a synthetic scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    /// Geometry in its own frame (centred on the origin).
    pub shape: Shape,
    /// `T_world_primitive`.
    pub pose: Isometry3<f64>,
    /// Label id.
    pub label: u8,
    /// Base colour, 8-bit RGB.
    pub color: [u8; 3],
    /// Checker cell size, metres (0: plain colour); the checker alternates the colour with its half.
    pub checker_m: f64,
}

impl Primitive {
    /// Radius of a sphere about the primitive's origin that holds it, metres.
    fn bounding_radius(&self) -> f64 {
        match self.shape {
            Shape::Sphere(r) => r,
            Shape::Cuboid(h) => (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt(),
        }
    }

    /// Ray parameter of the nearest hit of the ray `ol + s·dl` in the primitive's own frame (`dl` unit), if
    /// any.
    fn intersect_local(&self, ol: &Point3<f64>, dl: &Vector3<f64>) -> Option<f64> {
        match self.shape {
            Shape::Sphere(r) => {
                let b = ol.coords.dot(dl);
                let c = ol.coords.norm_squared() - r * r;
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let s = -b - disc.sqrt();
                (s > 1e-6).then_some(s)
            }
            Shape::Cuboid(h) => {
                let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
                for k in 0..3 {
                    if dl[k].abs() < 1e-15 {
                        if ol[k].abs() > h[k] {
                            return None;
                        }
                        continue;
                    }
                    let (a, b) = ((-h[k] - ol[k]) / dl[k], (h[k] - ol[k]) / dl[k]);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
                (t0 <= t1 && t0 > 1e-6).then_some(t0)
            }
        }
    }

    /// Unsigned distance from a world point to the surface, metres.
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        let pl = self.pose.inverse() * p;
        match self.shape {
            Shape::Sphere(r) => (pl.coords.norm() - r).abs(),
            Shape::Cuboid(h) => {
                let q = Vector3::new(pl.x.abs() - h[0], pl.y.abs() - h[1], pl.z.abs() - h[2]);
                let outside = q.map(|x| x.max(0.0)).norm();
                let inside = q.x.max(q.y).max(q.z).min(0.0);
                (outside + inside).abs()
            }
        }
    }

    fn color_at(&self, p: &Point3<f64>) -> [u8; 3] {
        if self.checker_m <= 0.0 {
            return self.color;
        }
        let pl = self.pose.inverse() * p;
        let c = |x: f64| (x / self.checker_m).floor() as i64;
        if (c(pl.x) + c(pl.y) + c(pl.z)).rem_euclid(2) == 0 {
            self.color
        } else {
            self.color.map(|x| x / 2)
        }
    }
}

/// A primitive prepared for rays from one origin.
#[derive(Clone, Copy, Debug)]
struct PreparedPrimitive {
    rot: nalgebra::Matrix3<f64>,
    origin: Point3<f64>,
    centre: Vector3<f64>,
    radius: f64,
}

/// A scene of analytic primitives.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SyntheticScene {
    /// Everything in the scene.
    pub primitives: Vec<Primitive>,
}

/// One rendered view: depth, labels and colour of the same camera, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntheticView {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Depth along the optical axis, metres (0: nothing hit).
    pub depth_m: Vec<f32>,
    /// Label id (0 where nothing is hit).
    pub labels: Vec<u8>,
    /// Colour, RGB bytes (3 per pixel).
    pub rgb: Vec<u8>,
}

impl SyntheticView {
    /// The depth as a Kinect-style 16-bit millimetre image, with seeded noise σ = `noise_k`·z² (m) before
    /// rounding to whole millimetres (`noise_k` = 0: exact up to the rounding).
    pub fn depth_image(&self, noise_k: f64, seed: u64) -> DepthImage {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let data = self
            .depth_m
            .iter()
            .map(|&z| {
                if z <= 0.0 {
                    return 0u16;
                }
                let z = z as f64;
                let n = if noise_k > 0.0 { gaussian(&mut rng) * noise_k * z * z } else { 0.0 };
                ((z + n) * 1000.0).round().clamp(0.0, 65534.0) as u16
            })
            .collect();
        DepthImage::from_raw(self.width, self.height, data).expect("buffer matches its size")
    }

    /// The label image.
    pub fn label_image(&self) -> image::GrayImage {
        image::GrayImage::from_raw(self.width, self.height, self.labels.clone())
            .expect("buffer matches its size")
    }

    /// The colour image.
    pub fn rgb_image(&self) -> image::RgbImage {
        image::RgbImage::from_raw(self.width, self.height, self.rgb.clone()).expect("buffer matches its size")
    }
}

/// A standard normal sample (Box-Muller), so only `rand` is needed.
pub fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

impl SyntheticScene {
    /// A tabletop like the oil-change scene's, in the world frame (REP-103, z up): a floor, a table whose
    /// top is at z = 0.72 spanning x 0.35..1.15, y -0.6..0.6 (label 0, checkered), and `objects` seeded
    /// boxes and spheres of 3-15 cm on it with labels 1..=4 and checker textures.
    pub fn tabletop(objects: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut primitives = vec![
            Primitive {
                shape: Shape::Cuboid([3.0, 3.0, 0.01]),
                pose: Isometry3::translation(0.5, 0.0, -0.01),
                label: 0,
                color: [120, 110, 100],
                checker_m: 0.25,
            },
            Primitive {
                shape: Shape::Cuboid([0.4, 0.6, 0.02]),
                pose: Isometry3::translation(0.75, 0.0, 0.70),
                label: 0,
                color: [200, 180, 140],
                checker_m: 0.05,
            },
        ];
        for k in 0..objects {
            let x = rng.random_range(0.50..1.0);
            let y = rng.random_range(-0.40..0.40);
            let label = 1 + (k % 4) as u8;
            let color = [rng.random_range(60..250), rng.random_range(60..250), rng.random_range(60..250)];
            let prim = if k % 3 == 2 {
                let r = rng.random_range(0.03..0.07);
                Primitive {
                    shape: Shape::Sphere(r),
                    pose: Isometry3::translation(x, y, 0.72 + r),
                    label,
                    color,
                    checker_m: 0.02,
                }
            } else {
                let h = [
                    rng.random_range(0.02..0.075),
                    rng.random_range(0.02..0.075),
                    rng.random_range(0.02..0.075),
                ];
                let yaw = rng.random_range(-1.5..1.5);
                Primitive {
                    shape: Shape::Cuboid(h),
                    pose: Isometry3::new(Vector3::new(x, y, 0.72 + h[2]), Vector3::new(0.0, 0.0, yaw)),
                    label,
                    color,
                    checker_m: 0.02,
                }
            };
            primitives.push(prim);
        }
        Self { primitives }
    }

    /// The nearest hit of a world ray: (distance along the unit direction, primitive index).
    pub fn cast(&self, o: &Point3<f64>, d: &Vector3<f64>) -> Option<(f64, usize)> {
        self.cast_with(&self.prepare(o), o, d)
    }

    /// Per-primitive data for rays from `o`: the world-to-primitive rotation, `o` in the primitive's frame
    /// and a bounding sphere.
    fn prepare(&self, o: &Point3<f64>) -> Vec<PreparedPrimitive> {
        self.primitives
            .iter()
            .map(|p| {
                let inv = p.pose.inverse();
                PreparedPrimitive {
                    rot: *inv.rotation.to_rotation_matrix().matrix(),
                    origin: inv * o,
                    centre: p.pose.translation.vector,
                    radius: p.bounding_radius(),
                }
            })
            .collect()
    }

    fn cast_with(
        &self,
        prep: &[PreparedPrimitive],
        o: &Point3<f64>,
        d: &Vector3<f64>,
    ) -> Option<(f64, usize)> {
        let mut best: Option<(f64, usize)> = None;
        for (i, (p, pp)) in self.primitives.iter().zip(prep).enumerate() {
            // Bounding-sphere rejection: the ray misses the sphere, or the sphere lies behind the best hit.
            let oc = pp.centre - o.coords;
            let tca = oc.dot(d);
            if tca + pp.radius < 0.0 || oc.norm_squared() - tca * tca > pp.radius * pp.radius {
                continue;
            }
            if best.is_some_and(|(b, _)| b < tca - pp.radius) {
                continue;
            }
            if let Some(s) = p.intersect_local(&pp.origin, &(pp.rot * d)) {
                if best.is_none_or(|(b, _)| s < b) {
                    best = Some((s, i));
                }
            }
        }
        best
    }

    /// Distance from a world point to the nearest surface and that primitive's label.
    pub fn nearest_surface(&self, p: &Point3<f64>) -> (f64, u8) {
        let mut best = (f64::INFINITY, 0u8);
        for prim in &self.primitives {
            let d = prim.distance(p);
            if d < best.0 {
                best = (d, prim.label);
            }
        }
        best
    }

    /// Renders `camera` at `t_world_camera` (pixel centres through the exact, distorted camera model).
    pub fn render(&self, camera: &CameraModel, t_world_camera: &Isometry3<f64>) -> SyntheticView {
        self.render_with(&FusionCamera::new(camera), t_world_camera)
    }

    /// [`SyntheticScene::render`] with a prepared camera (its ray table is built once).
    pub fn render_with(&self, fc: &FusionCamera, t_world_camera: &Isometry3<f64>) -> SyntheticView {
        use rayon::prelude::*;
        let (w, h) = (fc.width(), fc.height());
        let o = Point3::from(t_world_camera.translation.vector);
        let prep = self.prepare(&o);
        let rows: Vec<(Vec<f32>, Vec<u8>, Vec<u8>)> = (0..h)
            .into_par_iter()
            .map(|v| {
                let (mut d, mut l, mut c) =
                    (Vec::with_capacity(w), Vec::with_capacity(w), Vec::with_capacity(3 * w));
                for u in 0..w {
                    let r = fc.ray(v * w + u);
                    let dir_c = Vector3::new(r[0] as f64, r[1] as f64, 1.0);
                    let len = dir_c.norm();
                    let dir = t_world_camera.rotation * (dir_c / len);
                    match self.cast_with(&prep, &o, &dir) {
                        Some((s, i)) => {
                            d.push((s / len) as f32);
                            l.push(self.primitives[i].label);
                            c.extend_from_slice(&self.primitives[i].color_at(&(o + dir * s)));
                        }
                        None => {
                            d.push(0.0);
                            l.push(0);
                            c.extend_from_slice(&[0, 0, 0]);
                        }
                    }
                }
                (d, l, c)
            })
            .collect();
        let mut view = SyntheticView {
            width: w as u32,
            height: h as u32,
            depth_m: Vec::with_capacity(w * h),
            labels: Vec::with_capacity(w * h),
            rgb: Vec::with_capacity(3 * w * h),
        };
        for (d, l, c) in rows {
            view.depth_m.extend(d);
            view.labels.extend(l);
            view.rgb.extend(c);
        }
        view
    }
}

/// `T_world_camera` of an optical camera at `eye` looking at `target`, with world +z up in the image.
pub fn look_at(eye: Point3<f64>, target: Point3<f64>) -> Isometry3<f64> {
    let z = (target - eye).normalize();
    let up = Vector3::z();
    let x = z.cross(&up);
    let x = if x.norm() < 1e-9 { Vector3::x() } else { x.normalize() };
    let y = z.cross(&x);
    let rot = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
    Isometry3::from_parts(eye.into(), nalgebra::UnitQuaternion::from_rotation_matrix(&rot))
}

/// A head-like sweep: a camera at `eye` (the Kinect on the robot's head) looking at points moving along
/// the table in a smooth arc, `n` poses.
pub fn head_sweep(n: usize, eye: Point3<f64>, amplitude_m: f64) -> Vec<Isometry3<f64>> {
    (0..n)
        .map(|k| {
            let s = k as f64 / (n.max(2) - 1) as f64;
            let a = (2.0 * std::f64::consts::PI * s).sin();
            let b = (std::f64::consts::PI * s).sin();
            let target = Point3::new(0.75 + 0.1 * b, amplitude_m * a, 0.72);
            let e = eye + Vector3::new(0.0, 0.05 * a, 0.03 * b);
            look_at(e, target)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use robots::Intrinsics;

    #[test]
    fn renders_the_table_at_the_right_depth() {
        let scene = SyntheticScene { primitives: SyntheticScene::tabletop(0, 1).primitives };
        let cam = CameraModel::pinhole(Intrinsics {
            width: 64,
            height: 48,
            fx: 60.0,
            fy: 60.0,
            cx: 31.5,
            cy: 23.5,
        });
        // Straight down from 1.0 m above the table top.
        let pose = look_at(Point3::new(0.75, 0.0, 1.72), Point3::new(0.75, 0.0001, 0.72));
        let view = scene.render(&cam, &pose);
        let c = view.depth_m[24 * 64 + 32];
        assert!((c - 1.0).abs() < 1e-3, "{c}");
        let (d, l) = scene.nearest_surface(&Point3::new(0.75, 0.0, 0.725));
        assert!((d - 0.005).abs() < 1e-9 && l == 0);
    }
}
