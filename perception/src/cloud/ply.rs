//! PLY export (binary little-endian), for inspecting clouds and for running other libraries on the same data.

use super::{CloudError, PointCloud};
use std::io::Write;
use std::path::Path;

/// Writes a cloud as binary little-endian PLY: `x y z` as doubles, `nx ny nz` (doubles) when the cloud has
/// normals, `label` (uchar) when it has labels.
pub fn write_ply<W: Write>(cloud: &PointCloud, mut out: W) -> std::io::Result<()> {
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment segicp-dsr perception\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\n",
        cloud.len()
    );
    if cloud.normals.is_some() {
        header.push_str("property double nx\nproperty double ny\nproperty double nz\n");
    }
    if cloud.labels.is_some() {
        header.push_str("property uchar label\n");
    }
    header.push_str("end_header\n");
    out.write_all(header.as_bytes())?;
    let mut buf = Vec::with_capacity(cloud.len() * 49);
    for (i, p) in cloud.points.iter().enumerate() {
        for c in p.coords.iter() {
            buf.extend_from_slice(&c.to_le_bytes());
        }
        if let Some(n) = &cloud.normals {
            for c in n[i].iter() {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        if let Some(l) = &cloud.labels {
            buf.push(l[i]);
        }
    }
    out.write_all(&buf)?;
    out.flush()
}

/// [`write_ply`] to a file; the error names the path.
pub fn write_ply_file(cloud: &PointCloud, path: &Path) -> Result<(), CloudError> {
    let io = |source| CloudError::Io { path: path.display().to_string(), source };
    let file = std::fs::File::create(path).map_err(io)?;
    write_ply(cloud, std::io::BufWriter::new(file)).map_err(io)
}
