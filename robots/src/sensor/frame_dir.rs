//! Writing and reading frame directories (PNG images + `frames.jsonl`).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageFormat};

use super::error::FrameDirError;
use super::frame::{DepthImage, Frame, FrameTruth, InstanceImage, ObjectTruth};
use super::record::{FrameRecord, ObjectRecord, PoseRecord};
use crate::camera::CameraModel;
use crate::kinect::Kinect1Rig;

/// Name of the per-frame record file inside a frame directory.
pub const FRAMES_JSONL: &str = "frames.jsonl";

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FrameDirError + '_ {
    move |error| FrameDirError::Io { path: path.to_path_buf(), error }
}

/// Writes frames into a directory, one set of PNGs and one `frames.jsonl` line per frame.
#[derive(Debug)]
pub struct FrameDirWriter {
    dir: PathBuf,
    jsonl: BufWriter<File>,
    count: usize,
}

impl FrameDirWriter {
    /// Creates `dir` (and parents) and starts a fresh `frames.jsonl` (an existing one is truncated).
    ///
    /// # Errors
    /// [`FrameDirError::Io`] naming the directory or file that could not be created.
    pub fn create(dir: impl AsRef<Path>) -> Result<Self, FrameDirError> {
        let dir = dir.as_ref().to_path_buf();
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let path = dir.join(FRAMES_JSONL);
        let file = File::create(&path).map_err(io(&path))?;
        Ok(Self { dir, jsonl: BufWriter::new(file), count: 0 })
    }

    /// The directory written to.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Number of frames written so far.
    pub fn len(&self) -> usize {
        self.count
    }

    /// True before the first frame.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Writes one frame's images and appends its record (flushed, so a partial directory stays readable).
    ///
    /// # Errors
    /// [`FrameDirError::Inconsistent`] if image sizes do not match the rig's cameras (RGB, labels and
    /// instances: RGB camera; depth and IR labels: IR camera); I/O and encoding errors naming the file.
    pub fn write(&mut self, frame: &Frame, truth: &FrameTruth) -> Result<(), FrameDirError> {
        let bad = |message: String| FrameDirError::Inconsistent {
            dir: self.dir.clone(),
            index: frame.index,
            message,
        };
        let size = |c: &CameraModel| (c.width(), c.height());
        let (rgb_size, ir_size) = (size(&truth.rig.rgb), size(&truth.rig.ir));
        for (what, dims, want) in [
            ("rgb", frame.rgb.dimensions(), rgb_size),
            ("depth", frame.depth_mm.dimensions(), ir_size),
            ("RGB labels", truth.labels_rgb.dimensions(), rgb_size),
            ("IR labels", truth.labels_ir.dimensions(), ir_size),
            ("instances", truth.instances_rgb.dimensions(), rgb_size),
        ] {
            if dims != want {
                return Err(bad(format!("{what} image is {dims:?}, its camera is {want:?}")));
            }
        }
        if frame.joints.names.len() != frame.joints.positions.len() {
            return Err(bad("joint state has different numbers of names and positions".into()));
        }
        let stem = format!("frame_{:06}", frame.index);
        let record = FrameRecord {
            index: frame.index,
            time_s: frame.time_s,
            rgb_file: format!("{stem}_rgb.png"),
            depth_file: format!("{stem}_depth.png"),
            label_file: format!("{stem}_label.png"),
            label_ir_file: format!("{stem}_label_ir.png"),
            instance_file: format!("{stem}_instance.png"),
            ir: truth.rig.ir,
            rgb: truth.rig.rgb,
            t_world_ir: truth.t_world_ir.into(),
            t_world_rgb: truth.t_world_rgb.into(),
            t_ir_rgb: truth.rig.t_ir_rgb.into(),
            t_ir_projector: truth.rig.t_ir_projector.into(),
            min_range_m: truth.rig.min_range_m,
            max_range_m: truth.rig.max_range_m,
            joints: frame.joints.clone(),
            objects: truth
                .objects
                .iter()
                .map(|o| ObjectRecord {
                    name: o.name.clone(),
                    class_id: o.class_id,
                    instance_id: o.instance_id,
                    t_world_object: o.t_world_object.into(),
                })
                .collect(),
        };
        self.save(&record.rgb_file, |p| frame.rgb.save_with_format(p, ImageFormat::Png))?;
        self.save(&record.depth_file, |p| frame.depth_mm.save_with_format(p, ImageFormat::Png))?;
        self.save(&record.label_file, |p| truth.labels_rgb.save_with_format(p, ImageFormat::Png))?;
        self.save(&record.label_ir_file, |p| truth.labels_ir.save_with_format(p, ImageFormat::Png))?;
        self.save(&record.instance_file, |p| truth.instances_rgb.save_with_format(p, ImageFormat::Png))?;
        let path = self.dir.join(FRAMES_JSONL);
        // Serialising plain data cannot fail except for non-finite numbers, which JSON cannot hold.
        let line = serde_json::to_string(&record).map_err(|e| FrameDirError::BadRecord {
            path: path.clone(),
            line: self.count + 1,
            message: e.to_string(),
        })?;
        writeln!(self.jsonl, "{line}").and_then(|_| self.jsonl.flush()).map_err(io(&path))?;
        self.count += 1;
        Ok(())
    }

    fn save(
        &self,
        name: &str,
        save: impl FnOnce(&Path) -> Result<(), image::ImageError>,
    ) -> Result<(), FrameDirError> {
        let path = self.dir.join(name);
        save(&path).map_err(|e| FrameDirError::Image { path: path.clone(), message: e.to_string() })
    }
}

/// Reads a frame directory written by [`FrameDirWriter`] (or any producer of the same format).
#[derive(Clone, Debug)]
pub struct FrameDirReader {
    dir: PathBuf,
    records: Vec<FrameRecord>,
}

impl FrameDirReader {
    /// Opens `dir` and parses every line of its `frames.jsonl` (images are read on demand).
    ///
    /// # Errors
    /// [`FrameDirError::Io`] if `frames.jsonl` cannot be read; [`FrameDirError::BadRecord`] naming the line
    /// of the first invalid record (bad JSON, a missing field, a non-unit quaternion, joint names and
    /// positions of different lengths).
    pub fn open(dir: impl AsRef<Path>) -> Result<Self, FrameDirError> {
        let dir = dir.as_ref().to_path_buf();
        let path = dir.join(FRAMES_JSONL);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let mut records = Vec::new();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let bad = |message: String| FrameDirError::BadRecord { path: path.clone(), line: i + 1, message };
            let record: FrameRecord = serde_json::from_str(line).map_err(|e| bad(e.to_string()))?;
            let mut poses: Vec<(String, &PoseRecord)> = vec![
                ("t_world_ir".into(), &record.t_world_ir),
                ("t_world_rgb".into(), &record.t_world_rgb),
                ("t_ir_rgb".into(), &record.t_ir_rgb),
                ("t_ir_projector".into(), &record.t_ir_projector),
            ];
            poses.extend(
                record
                    .objects
                    .iter()
                    .map(|o| (format!("objects[{}].t_world_object", o.name), &o.t_world_object)),
            );
            for (field, pose) in poses {
                if pose.to_isometry().is_none() {
                    return Err(bad(format!("{field}: not a finite pose with a unit quaternion: {pose:?}")));
                }
            }
            if record.joints.names.len() != record.joints.positions.len() {
                return Err(bad("joints: names and positions differ in length".into()));
            }
            records.push(record);
        }
        Ok(Self { dir, records })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// True when the directory holds no frames.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// All records, in file order.
    pub fn records(&self) -> &[FrameRecord] {
        &self.records
    }

    fn record(&self, i: usize) -> Result<&FrameRecord, FrameDirError> {
        self.records.get(i).ok_or(FrameDirError::OutOfRange {
            dir: self.dir.clone(),
            index: i,
            len: self.len(),
        })
    }

    /// Reads the `i`-th frame (file order) without its ground truth: what perception may see.
    ///
    /// # Errors
    /// Missing files, undecodable PNGs, wrong bit depth or size, each naming the file.
    pub fn read_frame(&self, i: usize) -> Result<Frame, FrameDirError> {
        let r = self.record(i)?;
        let rgb = match self.load(&r.rgb_file, &r.rgb, "8-bit RGB")? {
            DynamicImage::ImageRgb8(img) => img,
            other => return Err(self.wrong(&r.rgb_file, "8-bit RGB", &other)),
        };
        let depth_mm: DepthImage = match self.load(&r.depth_file, &r.ir, "16-bit grey")? {
            DynamicImage::ImageLuma16(img) => img,
            other => return Err(self.wrong(&r.depth_file, "16-bit grey", &other)),
        };
        Ok(Frame { index: r.index, time_s: r.time_s, rgb, depth_mm, joints: r.joints.clone() })
    }

    /// Reads the `i`-th frame and its ground truth.
    ///
    /// # Errors
    /// As [`FrameDirReader::read_frame`], for the label and instance images too.
    pub fn read(&self, i: usize) -> Result<(Frame, FrameTruth), FrameDirError> {
        let frame = self.read_frame(i)?;
        let r = self.record(i)?;
        let gray = |file: &str, camera: &CameraModel| match self.load(file, camera, "8-bit grey")? {
            DynamicImage::ImageLuma8(img) => Ok(img),
            other => Err(self.wrong(file, "8-bit grey", &other)),
        };
        let labels_rgb = gray(&r.label_file, &r.rgb)?;
        let labels_ir = gray(&r.label_ir_file, &r.ir)?;
        let instances_rgb: InstanceImage = match self.load(&r.instance_file, &r.rgb, "16-bit grey")? {
            DynamicImage::ImageLuma16(img) => img,
            other => return Err(self.wrong(&r.instance_file, "16-bit grey", &other)),
        };
        // Poses were validated in `open`.
        let pose = |p: &PoseRecord| p.to_isometry().expect("validated on open");
        let rig = Kinect1Rig {
            ir: r.ir,
            rgb: r.rgb,
            t_ir_rgb: pose(&r.t_ir_rgb),
            t_ir_projector: pose(&r.t_ir_projector),
            min_range_m: r.min_range_m,
            max_range_m: r.max_range_m,
        };
        let objects = r
            .objects
            .iter()
            .map(|o| ObjectTruth {
                name: o.name.clone(),
                class_id: o.class_id,
                instance_id: o.instance_id,
                t_world_object: pose(&o.t_world_object),
            })
            .collect();
        let truth = FrameTruth {
            labels_rgb,
            labels_ir,
            instances_rgb,
            rig,
            t_world_ir: pose(&r.t_world_ir),
            t_world_rgb: pose(&r.t_world_rgb),
            objects,
        };
        Ok((frame, truth))
    }

    fn load(&self, file: &str, camera: &CameraModel, kind: &str) -> Result<DynamicImage, FrameDirError> {
        let path = self.dir.join(file);
        let reader = image::ImageReader::open(&path).map_err(io(&path))?;
        let img = reader
            .with_guessed_format()
            .map_err(io(&path))?
            .decode()
            .map_err(|e| FrameDirError::Image { path: path.clone(), message: e.to_string() })?;
        let want = (camera.width(), camera.height());
        let got = (img.width(), img.height());
        if got != want {
            return Err(FrameDirError::WrongImage {
                path,
                expected: format!("{kind} {}x{}", want.0, want.1),
                found: format!("{:?} {}x{}", img.color(), got.0, got.1),
            });
        }
        Ok(img)
    }

    fn wrong(&self, file: &str, expected: &str, found: &DynamicImage) -> FrameDirError {
        FrameDirError::WrongImage {
            path: self.dir.join(file),
            expected: expected.to_string(),
            found: format!("{:?}", found.color()),
        }
    }
}
