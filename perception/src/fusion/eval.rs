//! Scoring: absolute trajectory error (ATE) against reference poses, and fused-surface accuracy and label
//! accuracy against the true geometry.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use scenes::TriMesh;
use serde::Serialize;

use super::surfel::{Surfel, NO_LABEL};

/// Absolute trajectory error of a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AteReport {
    /// Poses compared.
    pub frames: usize,
    /// RMS position error, metres.
    pub rmse_m: f64,
    /// Mean position error, metres.
    pub mean_m: f64,
    /// Largest position error, metres.
    pub max_m: f64,
    /// RMS rotation error, degrees (θ = acos(2⟨q1,q2⟩² − 1)).
    pub rot_rmse_deg: f64,
    /// Whether the estimate was rigidly aligned to the reference first (Horn); otherwise both are taken in
    /// the same world frame (the first pose anchored to the reference).
    pub aligned: bool,
}

/// Rotation angle between two orientations, radians: acos(2⟨q1,q2⟩² − 1).
pub fn rotation_error_rad(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d = a.coords.dot(&b.coords);
    (2.0 * d * d - 1.0).clamp(-1.0, 1.0).acos()
}

/// The rigid `T_ref_est` minimising Σ |ref_i − T est_i|² (Horn / Kabsch by SVD).
pub fn align_rigid(est: &[Point3<f64>], reference: &[Point3<f64>]) -> Isometry3<f64> {
    let n = est.len().min(reference.len());
    if n == 0 {
        return Isometry3::identity();
    }
    let ce = est[..n].iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    let cr = reference[..n].iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    let mut h = Matrix3::zeros();
    for (e, r) in est[..n].iter().zip(&reference[..n]) {
        h += (e.coords - ce) * (r.coords - cr).transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else { return Isometry3::identity() };
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r));
    let t = cr - rot * ce;
    Isometry3::from_parts(Translation3::from(t), rot)
}

/// ATE of `est` against `reference` (same length and order; `T_world_camera` each).
pub fn ate(est: &[Isometry3<f64>], reference: &[Isometry3<f64>], align: bool) -> Option<AteReport> {
    let n = est.len().min(reference.len());
    if n == 0 {
        return None;
    }
    let pe: Vec<Point3<f64>> = est[..n].iter().map(|t| Point3::from(t.translation.vector)).collect();
    let pr: Vec<Point3<f64>> = reference[..n].iter().map(|t| Point3::from(t.translation.vector)).collect();
    let a = if align { align_rigid(&pe, &pr) } else { Isometry3::identity() };
    let (mut s2, mut s, mut mx, mut r2) = (0.0, 0.0, 0.0f64, 0.0);
    for k in 0..n {
        let e = ((a * pe[k]) - pr[k]).norm();
        s2 += e * e;
        s += e;
        mx = mx.max(e);
        let th = rotation_error_rad(&(a.rotation * est[k].rotation), &reference[k].rotation);
        r2 += th * th;
    }
    Some(AteReport {
        frames: n,
        rmse_m: (s2 / n as f64).sqrt(),
        mean_m: s / n as f64,
        max_m: mx,
        rot_rmse_deg: (r2 / n as f64).sqrt().to_degrees(),
        aligned: align,
    })
}

/// Accuracy of a fused cloud.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SurfaceScore {
    /// Surfels scored.
    pub points: usize,
    /// Median distance to the true surface, millimetres.
    pub median_mm: f64,
    /// 90th percentile distance, millimetres.
    pub p90_mm: f64,
    /// Mean distance, millimetres.
    pub mean_mm: f64,
    /// Share of labelled surfels whose label is the true one (surfels within 1 cm of the truth only).
    pub label_accuracy: f64,
    /// Labelled surfels within 1 cm scored for labels.
    pub labelled: usize,
}

/// Scores surfels with confidence ≥ `min_confidence` against `truth(p) -> (distance m, true label)`.
pub fn score_surface<F>(surfels: &[Surfel], min_confidence: f32, truth: F) -> SurfaceScore
where
    F: Fn(&Point3<f64>) -> (f64, u8) + Sync,
{
    let res: Vec<(f64, Option<bool>)> = surfels
        .par_iter()
        .filter(|s| s.confidence >= min_confidence)
        .map(|s| {
            let p = Point3::new(s.position[0] as f64, s.position[1] as f64, s.position[2] as f64);
            let (d, l) = truth(&p);
            let ok = (s.label != NO_LABEL && d < 0.01).then_some(s.label == l);
            (d, ok)
        })
        .collect();
    let mut d: Vec<f64> = res.iter().map(|r| r.0 * 1e3).collect();
    d.sort_by(f64::total_cmp);
    let q = |f: f64| if d.is_empty() { f64::NAN } else { d[((d.len() - 1) as f64 * f).round() as usize] };
    let labelled = res.iter().filter(|r| r.1.is_some()).count();
    let correct = res.iter().filter(|r| r.1 == Some(true)).count();
    SurfaceScore {
        points: d.len(),
        median_mm: q(0.5),
        p90_mm: q(0.9),
        mean_mm: if d.is_empty() { f64::NAN } else { d.iter().sum::<f64>() / d.len() as f64 },
        label_accuracy: if labelled == 0 { f64::NAN } else { correct as f64 / labelled as f64 },
        labelled,
    }
}

/// True surfaces from meshes, for [`score_surface`]: a dense seeded surface sample in a kd-tree; the
/// distance is to the tangent plane of the nearest sample (exact on planes, within spacing²/2R on curves).
#[derive(Debug)]
pub struct MeshTruth {
    tree: ImmutableKdTree<f64, 3>,
    points: Vec<Point3<f64>>,
    normals: Vec<Vector3<f64>>,
    labels: Vec<u8>,
    spacing_m: f64,
}

impl MeshTruth {
    /// Samples every `(mesh in the world frame, label)` at about one point per `spacing_m`².
    pub fn new(meshes: &[(TriMesh, u8)], spacing_m: f64, seed: u64) -> Self {
        let (mut points, mut normals, mut labels) = (Vec::new(), Vec::new(), Vec::new());
        for (k, (mesh, label)) in meshes.iter().enumerate() {
            let n = ((mesh.area() / (spacing_m * spacing_m)).ceil() as usize).max(16);
            for (p, nrm) in mesh.sample_surface(n, seed.wrapping_add(k as u64)) {
                points.push(p);
                normals.push(nrm);
                labels.push(*label);
            }
        }
        let arrays: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = ImmutableKdTree::new_from_slice(&arrays).expect("non-empty finite sample");
        Self { tree, points, normals, labels, spacing_m }
    }

    /// (distance to the true surface m, label of the nearest surface) of a world point.
    pub fn nearest(&self, p: &Point3<f64>) -> (f64, u8) {
        let r = self.tree.query(&[p.x, p.y, p.z]).nearest_one::<SquaredEuclidean<f64>>().execute();
        let i = r.item as usize;
        let d = p - self.points[i];
        let dist = if d.norm() < 2.0 * self.spacing_m { self.normals[i].dot(&d).abs() } else { d.norm() };
        (dist, self.labels[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_recovers_a_rigid_motion_and_ate_is_zero_after_it() {
        let t = Isometry3::new(Vector3::new(0.3, -0.1, 0.2), Vector3::new(0.1, -0.2, 0.3));
        let reference: Vec<Isometry3<f64>> = (0..20)
            .map(|k| {
                Isometry3::new(
                    Vector3::new(k as f64 * 0.01, (k as f64 * 0.3).sin() * 0.1, 0.02 * k as f64),
                    Vector3::new(0.0, 0.01 * k as f64, 0.0),
                )
            })
            .collect();
        let est: Vec<Isometry3<f64>> = reference.iter().map(|r| t * r).collect();
        let raw = ate(&est, &reference, false).unwrap();
        assert!(raw.rmse_m > 0.1);
        let al = ate(&est, &reference, true).unwrap();
        assert!(al.rmse_m < 1e-9 && al.rot_rmse_deg < 1e-5, "{al:?}");
        assert!(ate(&[], &reference, true).is_none());
    }
}
