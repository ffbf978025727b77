//! The fused cloud as PLY (`x y z nx ny nz red green blue label confidence`), per-object crops, and the
//! conversion to the registration stage's [`PointCloud`].

use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Unit, Vector3};

use crate::cloud::{PointCloud, Viewpoint};
use crate::fusion::error::FusionError;
use crate::fusion::map::SurfelMap;
use crate::fusion::surfel::{Surfel, NO_LABEL};

/// Writes surfels with confidence ≥ `min_confidence` as binary little-endian PLY: `float x y z` (world,
/// metres), `float nx ny nz`, `uchar red green blue`, `uchar label` (255 = unlabelled), `float confidence`.
/// Returns the number of points written.
///
/// # Errors
/// Write errors.
pub fn write_surfels_ply<W: Write>(
    surfels: &[Surfel],
    min_confidence: f32,
    mut out: W,
) -> std::io::Result<usize> {
    let n = surfels.iter().filter(|s| s.confidence >= min_confidence).count();
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment segicp-dsr fused surfel map (world frame, metres)\n\
         element vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\n\
         property float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
         property uchar label\nproperty float confidence\nend_header\n"
    );
    out.write_all(header.as_bytes())?;
    let mut buf = Vec::with_capacity(n * 32);
    for s in surfels.iter().filter(|s| s.confidence >= min_confidence) {
        for c in s.position.iter().chain(s.normal.iter()) {
            buf.extend_from_slice(&c.to_le_bytes());
        }
        buf.extend_from_slice(&s.color);
        buf.push(s.label);
        buf.extend_from_slice(&s.confidence.to_le_bytes());
    }
    out.write_all(&buf)?;
    out.flush()?;
    Ok(n)
}

/// [`write_surfels_ply`] to a file.
///
/// # Errors
/// [`FusionError::Io`] naming the file.
pub fn write_surfels_ply_file(
    surfels: &[Surfel],
    min_confidence: f32,
    path: &Path,
) -> Result<usize, FusionError> {
    let file = std::fs::File::create(path).map_err(FusionError::io(path))?;
    write_surfels_ply(surfels, min_confidence, std::io::BufWriter::new(file)).map_err(FusionError::io(path))
}

/// Confidence a surfel needs to enter the cloud that registration runs on: about one full-weight observation.
///
/// Not ElasticFusion's stability threshold: an object seen in only a few frames of a head sweep, near the
/// image edge where the radial weight is small, never becomes "stable", and with the stability threshold its
/// crop shrinks to a few dozen points (the demo's funnel: 5348 surfels, 136 stable). Measured on the demo
/// (`dsr demo --calibration oracle`, seed 0): funnel SegICP-DSR 20% → 96.7% success, oil bottle 76.7% → 93.3%.
pub const REGISTRATION_MIN_CONFIDENCE: f32 = 1.0;

/// The map's surfels with confidence ≥ `min_confidence` (and, with `label`, only that label) as a world-frame
/// [`PointCloud`] with normals and labels, seen from `origin` with +z up.
pub fn map_to_cloud(
    map: &SurfelMap,
    min_confidence: f32,
    label: Option<u8>,
    origin: Point3<f64>,
) -> PointCloud {
    let keep = |s: &&Surfel| s.confidence >= min_confidence && label.is_none_or(|l| s.label == l);
    let sel: Vec<&Surfel> = map.surfels().iter().filter(keep).collect();
    let f = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    PointCloud {
        points: sel.iter().map(|s| Point3::from(f(s.position))).collect(),
        normals: Some(sel.iter().map(|s| f(s.normal)).collect()),
        labels: Some(sel.iter().map(|s| s.label).collect()),
        viewpoint: Viewpoint { origin, up: Unit::new_unchecked(Vector3::z()) },
    }
}

/// Writes one PLY per label present among surfels with confidence ≥ `min_confidence`, named
/// `{stem}_{class}.ply` in `dir` (class from `scenes::ObjectClass`, `label{id}` for other ids,
/// `unlabelled` for none). Returns (label, path, points) per file.
///
/// # Errors
/// [`FusionError::Io`] naming the file.
pub fn write_crops(
    map: &SurfelMap,
    min_confidence: f32,
    dir: &Path,
    stem: &str,
) -> Result<Vec<(u8, PathBuf, usize)>, FusionError> {
    let mut labels: Vec<u8> =
        map.surfels().iter().filter(|s| s.confidence >= min_confidence).map(|s| s.label).collect();
    labels.sort_unstable();
    labels.dedup();
    let mut out = Vec::new();
    for l in labels {
        let name = match (l, scenes::ObjectClass::from_id(l)) {
            (NO_LABEL, _) => "unlabelled".to_string(),
            (_, Some(c)) => c.name().to_lowercase(),
            (_, None) => format!("label{l}"),
        };
        let sel: Vec<Surfel> = map
            .surfels()
            .iter()
            .filter(|s| s.confidence >= min_confidence && s.label == l)
            .copied()
            .collect();
        let path = dir.join(format!("{stem}_{name}.ply"));
        let n = write_surfels_ply_file(&sel, min_confidence, &path)?;
        out.push((l, path, n));
    }
    Ok(out)
}
