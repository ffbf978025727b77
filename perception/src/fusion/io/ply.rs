//! The fused cloud as PLY (`x y z nx ny nz red green blue label confidence`), per-object crops, and the
//! conversion to the registration stage's [`PointCloud`].

use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Unit, Vector3};
use rayon::prelude::*;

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

/// Confidence a surfel needs to enter the cloud that registration runs on: none, every surfel the map holds.
///
/// Not ElasticFusion's stability threshold, nor one full-weight observation: a surfel's first observation has
/// the radial weight exp(-γ²/2σ²) < 1, so after the first frame (and for an object seen only near the image
/// edge for several frames) a gate of 1 leaves an empty crop, and the stability threshold shrinks the demo's
/// funnel to 136 of 5348 surfels. Spurious surfels are bounded anyway: unstable ones are removed after the
/// map's time window, and the crop's main-part filter and robust ICP weights handle the rest. Measured with
/// `dsr exp1 --scenes 3 --frames 50` (CNN labels, calibrated camera, ICP tracking from the kinematic pose,
/// 388 scored object-frames): SegICP-DSR success 93.8 % with a gate of 1 (every failure an empty or tiny crop
/// in the first frames), 96.1 % with 0.5, 97.4 % with none, at the same mean error (1.1-1.2 mm).
pub const REGISTRATION_MIN_CONFIDENCE: f32 = 0.0;

/// The map's surfels with confidence ≥ `min_confidence` (and, with `labels`, only those labels) as a
/// world-frame [`PointCloud`] with normals and labels, seen from `origin` with +z up. Registration passes the
/// labels of the objects it tracks: the table, walls and clutter (most of a map) never reach its crops.
pub fn map_to_cloud(
    map: &SurfelMap,
    min_confidence: f32,
    labels: Option<&[u8]>,
    origin: Point3<f64>,
) -> PointCloud {
    let keep = |s: &&Surfel| s.confidence >= min_confidence && labels.is_none_or(|l| l.contains(&s.label));
    // In parallel (a map holds 10^5 surfels and the perception loop extracts every frame); rayon's collect
    // keeps the map's order.
    let sel: Vec<&Surfel> = map.surfels().par_iter().filter(keep).collect();
    let f = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    PointCloud {
        points: sel.par_iter().map(|s| Point3::from(f(s.position))).collect(),
        normals: Some(sel.par_iter().map(|s| f(s.normal)).collect()),
        labels: Some(sel.iter().map(|s| s.label).collect()),
        viewpoint: Viewpoint { origin, up: Unit::new_unchecked(Vector3::z()), field_of_view: None },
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
