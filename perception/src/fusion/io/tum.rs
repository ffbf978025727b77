//! TUM RGB-D sequences (`rgb.txt`, `depth.txt`, `groundtruth.txt`) and TUM trajectory files
//! (`timestamp tx ty tz qx qy qz qw` per line).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use robots::{CameraModel, Intrinsics};

use super::images::{load_depth, load_rgb};
use super::{Sequence, SequenceFrame};
use crate::fusion::error::FusionError;
use crate::fusion::pipeline::SensorSetup;

/// Largest time difference when pairing depth with colour and reference poses, seconds.
const MAX_DT_S: f64 = 0.02;

/// Parses a `timestamp value...` list (comments start with `#`), returning (time, fields, line number).
fn parse_list(path: &Path, min_fields: usize) -> Result<Vec<(f64, Vec<String>, usize)>, FusionError> {
    let text = std::fs::read_to_string(path).map_err(FusionError::io(path))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < min_fields + 1 {
            return Err(FusionError::Parse {
                path: path.to_path_buf(),
                line: k + 1,
                message: format!(
                    "expected a timestamp and {min_fields} fields, found {} fields",
                    fields.len()
                ),
            });
        }
        let t: f64 = fields[0].parse().map_err(|_| FusionError::Parse {
            path: path.to_path_buf(),
            line: k + 1,
            message: format!("bad timestamp {:?}", fields[0]),
        })?;
        out.push((t, fields[1..].iter().map(|s| s.to_string()).collect(), k + 1));
    }
    Ok(out)
}

fn parse_pose(path: &Path, line: usize, f: &[String]) -> Result<Isometry3<f64>, FusionError> {
    let mut v = [0.0f64; 7];
    for (k, x) in v.iter_mut().enumerate() {
        *x = f[k].parse().map_err(|_| FusionError::Parse {
            path: path.to_path_buf(),
            line,
            message: format!("bad number {:?}", f[k]),
        })?;
    }
    let q = Quaternion::new(v[6], v[3], v[4], v[5]);
    if !(q.norm() > 0.5 && q.norm() < 1.5) || v.iter().any(|x| !x.is_finite()) {
        return Err(FusionError::Parse {
            path: path.to_path_buf(),
            line,
            message: "not a finite pose with a unit quaternion".into(),
        });
    }
    Ok(Isometry3::from_parts(Translation3::new(v[0], v[1], v[2]), UnitQuaternion::from_quaternion(q)))
}

/// Reads a TUM trajectory file: (timestamp s, `T_world_camera`) per line.
///
/// # Errors
/// I/O errors and malformed lines, naming file and line.
pub fn read_tum_trajectory(path: &Path) -> Result<Vec<(f64, Isometry3<f64>)>, FusionError> {
    parse_list(path, 7)?.into_iter().map(|(t, f, line)| Ok((t, parse_pose(path, line, &f)?))).collect()
}

fn nearest(list: &[(f64, usize)], t: f64) -> Option<usize> {
    let i = list.partition_point(|(s, _)| *s < t);
    let mut best: Option<(f64, usize)> = None;
    for j in [i.saturating_sub(1), i] {
        if let Some(&(s, k)) = list.get(j) {
            let d = (s - t).abs();
            if d <= MAX_DT_S && best.is_none_or(|(b, _)| d < b) {
                best = Some((d, k));
            }
        }
    }
    best.map(|(_, k)| k)
}

/// A TUM RGB-D sequence: depth (16-bit, 5000 units per metre) registered to the colour camera, so one camera
/// serves both; reference poses from `groundtruth.txt` when present.
#[derive(Debug)]
pub struct TumSequence {
    dir: PathBuf,
    camera: CameraModel,
    frames: Vec<TumFrame>,
}

/// (time stamp, depth file, colour file, reference pose) of one TUM frame.
type TumFrame = (f64, String, Option<String>, Option<Isometry3<f64>>);

impl TumSequence {
    /// The ROS default camera TUM recommends for its registered depth: 640x480, f = 525, c = (319.5, 239.5).
    pub fn default_camera() -> CameraModel {
        CameraModel::pinhole(Intrinsics {
            width: 640,
            height: 480,
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        })
    }

    /// Opens `dir`; `camera` overrides [`TumSequence::default_camera`].
    ///
    /// # Errors
    /// Missing or malformed lists, naming file and line; [`FusionError::NoFrames`] for an empty `depth.txt`.
    pub fn open(dir: &Path, camera: Option<CameraModel>) -> Result<Self, FusionError> {
        let depth = parse_list(&dir.join("depth.txt"), 1)?;
        if depth.is_empty() {
            return Err(FusionError::NoFrames {
                path: dir.to_path_buf(),
                what: "entries in depth.txt".into(),
            });
        }
        let rgb_path = dir.join("rgb.txt");
        let rgb = if rgb_path.is_file() { parse_list(&rgb_path, 1)? } else { Vec::new() };
        let gt_path = dir.join("groundtruth.txt");
        let gt = if gt_path.is_file() { parse_list(&gt_path, 7)? } else { Vec::new() };
        let mut gt_poses = Vec::with_capacity(gt.len());
        for (t, f, line) in &gt {
            gt_poses.push((*t, parse_pose(&gt_path, *line, f)?));
        }
        let rgb_t: Vec<(f64, usize)> = rgb.iter().enumerate().map(|(k, r)| (r.0, k)).collect();
        let gt_t: Vec<(f64, usize)> = gt_poses.iter().enumerate().map(|(k, g)| (g.0, k)).collect();
        let frames = depth
            .iter()
            .map(|(t, f, _)| {
                let rgb_file = nearest(&rgb_t, *t).map(|k| rgb[k].1[0].clone());
                let pose = nearest(&gt_t, *t).map(|k| gt_poses[k].1);
                (*t, f[0].clone(), rgb_file, pose)
            })
            .collect();
        Ok(Self { dir: dir.to_path_buf(), camera: camera.unwrap_or_else(Self::default_camera), frames })
    }
}

impl Sequence for TumSequence {
    fn describe(&self) -> String {
        format!("TUM RGB-D sequence {}", self.dir.display())
    }

    fn len(&self) -> usize {
        self.frames.len()
    }

    fn setup(&self) -> SensorSetup {
        SensorSetup::registered(self.camera)
    }

    fn read(&self, i: usize) -> Result<SequenceFrame, FusionError> {
        let (t, depth_file, rgb_file, pose) = self.frames.get(i).ok_or_else(|| FusionError::NoFrames {
            path: self.dir.clone(),
            what: format!("frame {i} (the sequence has {})", self.frames.len()),
        })?;
        let depth = load_depth(&self.dir.join(depth_file))?;
        let rgb = match rgb_file {
            Some(f) => Some(load_rgb(&self.dir.join(f))?),
            None => None,
        };
        Ok(SequenceFrame {
            index: i as u64,
            time_s: *t,
            depth,
            depth_scale_m: 1.0 / 5000.0,
            rgb,
            labels: None,
            t_world_camera_truth: *pose,
            t_world_prior: None,
            joints: None,
        })
    }
}

/// Writes a TUM trajectory line by line, flushed after every pose, so the file is complete up to the last
/// processed frame even if the process stops (ElasticFusion writes its poses only at shutdown).
#[derive(Debug)]
pub struct TrajectoryWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl TrajectoryWriter {
    /// Creates (truncates) `path` and writes the format comment.
    ///
    /// # Errors
    /// [`FusionError::Io`] naming the file.
    pub fn create(path: &Path) -> Result<Self, FusionError> {
        let file = File::create(path).map_err(FusionError::io(path))?;
        let mut w = Self { path: path.to_path_buf(), out: BufWriter::new(file) };
        writeln!(w.out, "# timestamp tx ty tz qx qy qz qw (T_world_camera, depth camera)")
            .and_then(|_| w.out.flush())
            .map_err(FusionError::io(&w.path))?;
        Ok(w)
    }

    /// Appends one pose and flushes.
    ///
    /// # Errors
    /// [`FusionError::Io`] naming the file.
    pub fn write(&mut self, time_s: f64, t_world_camera: &Isometry3<f64>) -> Result<(), FusionError> {
        let t = t_world_camera.translation.vector;
        let q = t_world_camera.rotation;
        writeln!(
            self.out,
            "{time_s:.6} {:.6} {:.6} {:.6} {:.7} {:.7} {:.7} {:.7}",
            t.x, t.y, t.z, q.i, q.j, q.k, q.w
        )
        .and_then(|_| self.out.flush())
        .map_err(FusionError::io(&self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_round_trips_and_lists_pair_by_time() {
        let dir = std::env::temp_dir().join(format!("fusion_tum_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("traj.txt");
        let pose =
            Isometry3::new(nalgebra::Vector3::new(0.1, -0.2, 0.3), nalgebra::Vector3::new(0.1, 0.2, -0.3));
        {
            let mut w = TrajectoryWriter::create(&path).unwrap();
            w.write(1.5, &pose).unwrap();
            w.write(1.6, &Isometry3::identity()).unwrap();
        }
        let back = read_tum_trajectory(&path).unwrap();
        assert_eq!(back.len(), 2);
        assert!((back[0].1.translation.vector - pose.translation.vector).norm() < 1e-5);
        assert!(back[0].1.rotation.angle_to(&pose.rotation) < 1e-5);
        std::fs::write(dir.join("bad.txt"), "1.0 0 0 0 0 0 0 1\n2.0 0 0 x 0 0 0 1\n").unwrap();
        let err = read_tum_trajectory(&dir.join("bad.txt")).unwrap_err().to_string();
        assert!(err.contains("line 2"), "{err}");
        let list = [(1.0, 0usize), (1.05, 1), (2.0, 2)];
        assert_eq!(nearest(&list, 1.04), Some(1));
        assert_eq!(nearest(&list, 1.5), None);
        std::fs::remove_dir_all(&dir).ok();
    }
}
