//! Mesh files: PLY (ascii, binary little/big endian) and Wavefront OBJ, read and written.
//!
//! Readers treat files as user input: every problem is a [`MeshError`] naming the file and the line (ascii)
//! or element (binary), never a panic.

mod error;
mod obj;
mod ply;

pub use error::MeshError;
pub use ply::PlyFormat;

use super::TriMesh;
use std::path::Path;

impl TriMesh {
    /// Reads a `.ply` or `.obj` file (chosen by extension, case-insensitive).
    pub fn load(path: &Path) -> Result<TriMesh, MeshError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| MeshError::Io { file: file.clone(), source })?;
        match extension(path).as_deref() {
            Some("ply") => TriMesh::from_ply_bytes(&bytes, &file),
            Some("obj") => {
                let text = std::str::from_utf8(&bytes)
                    .map_err(|e| MeshError::parse(&file, "file", format!("not UTF-8 text: {e}")))?;
                TriMesh::from_obj_str(text, &file)
            }
            _ => Err(MeshError::UnknownFormat { file }),
        }
    }

    /// Writes a `.ply` (binary little-endian) or `.obj` file, chosen by extension.
    pub fn save(&self, path: &Path) -> Result<(), MeshError> {
        let file = path.display().to_string();
        let bytes = match extension(path).as_deref() {
            Some("ply") => self.to_ply_bytes(PlyFormat::BinaryLittleEndian),
            Some("obj") => self.to_obj_string().into_bytes(),
            _ => return Err(MeshError::UnknownFormat { file }),
        };
        std::fs::write(path, bytes).map_err(|source| MeshError::Io { file, source })
    }
}

fn extension(path: &Path) -> Option<String> {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase())
}
