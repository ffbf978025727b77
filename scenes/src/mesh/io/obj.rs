//! Wavefront OBJ reading and writing (geometry only).
//!
//! Reads `v x y z [w]` and `f` lines (indices as `i`, `i/t`, `i//n` or `i/t/n`, 1-based, negative = relative
//! to the end); polygons are fan-triangulated. `vn`, `vt`, groups, objects, materials and smoothing lines
//! are skipped; any other statement is an error, so a wrong file type is caught early.

use super::MeshError;
use crate::TriMesh;
use nalgebra::Point3;

impl TriMesh {
    /// Parses OBJ text; `file` names the source in errors.
    pub fn from_obj_str(text: &str, file: &str) -> Result<TriMesh, MeshError> {
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let at = format!("line {}", i + 1);
            let line = raw.split('#').next().unwrap_or("").trim();
            let mut words = line.split_whitespace();
            let Some(keyword) = words.next() else { continue };
            match keyword {
                "v" => {
                    let coords: Vec<&str> = words.collect();
                    if coords.len() != 3 && coords.len() != 4 {
                        return Err(MeshError::parse(
                            file,
                            &at,
                            format!("`v` needs 3 coordinates, got {}", coords.len()),
                        ));
                    }
                    let mut p = [0.0; 3];
                    for k in 0..3 {
                        p[k] = coords[k].parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                            MeshError::parse(file, &at, format!("bad coordinate `{}`", coords[k]))
                        })?;
                    }
                    vertices.push(Point3::new(p[0], p[1], p[2]));
                }
                "f" => {
                    let mut idx = Vec::new();
                    for word in words {
                        let first = word.split('/').next().unwrap_or("");
                        let v: i64 = first
                            .parse()
                            .map_err(|_| MeshError::parse(file, &at, format!("bad face index `{word}`")))?;
                        let n = vertices.len() as i64;
                        // OBJ may only reference vertices defined above the face.
                        let resolved = if v > 0 { v - 1 } else { n + v };
                        if v == 0 || resolved < 0 || resolved >= n {
                            return Err(MeshError::parse(
                                file,
                                &at,
                                format!("face index {v} out of range ({n} vertices defined so far)"),
                            ));
                        }
                        idx.push(resolved as u32);
                    }
                    if idx.len() < 3 {
                        return Err(MeshError::parse(file, &at, format!("face with {} vertices", idx.len())));
                    }
                    for k in 1..idx.len() - 1 {
                        triangles.push([idx[0], idx[k], idx[k + 1]]);
                    }
                }
                "vn" | "vt" | "vp" | "o" | "g" | "s" | "usemtl" | "mtllib" | "l" | "p" => {}
                other => return Err(MeshError::parse(file, &at, format!("unknown statement `{other}`"))),
            }
        }
        Ok(TriMesh::new(vertices, triangles))
    }

    /// Encodes the mesh as OBJ text (`v` lines with round-trip-exact coordinates, then 1-based `f` lines).
    pub fn to_obj_string(&self) -> String {
        let mut out = String::from("# segicp-dsr scenes mesh, metres\n");
        for p in &self.vertices {
            out.push_str(&format!("v {:?} {:?} {:?}\n", p.x, p.y, p.z));
        }
        for t in &self.triangles {
            out.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::capsule;
    use crate::TriMesh;

    #[test]
    fn round_trips_exactly() {
        let mesh = capsule(0.02, 0.1, 10, 4);
        let back = TriMesh::from_obj_str(&mesh.to_obj_string(), "m.obj").unwrap();
        assert_eq!(back, mesh);
    }

    #[test]
    fn reads_slashed_negative_indices_and_polygons() {
        let text = "# quad\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\nvn 0 0 1\nvt 0 0\ng a\n\
                    f 1/1/1 2/2/1 3//1 -1\n";
        let mesh = TriMesh::from_obj_str(text, "q.obj").unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn malformed_files_name_the_file_and_the_line() {
        let cases = [
            ("v 0 0\n", "line 1"),
            ("v 0 0 0\nv 1 0 x\n", "line 2"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n", "line 5"),
            ("v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", "line 4"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 a 3\n", "line 4"),
            ("solid stl\n", "line 1"),
            ("v 1e999 0 0\n", "line 1"),
        ];
        for (text, location) in cases {
            let msg = TriMesh::from_obj_str(text, "bad.obj").unwrap_err().to_string();
            assert!(msg.contains("bad.obj") && msg.contains(location), "expected `{location}` in `{msg}`");
        }
    }

    #[test]
    fn truncated_files_never_panic() {
        let text = capsule(0.02, 0.1, 6, 2).to_obj_string();
        for cut in 0..text.len() {
            if let Err(e) = TriMesh::from_obj_str(&text[..cut], "cut.obj") {
                assert!(e.to_string().contains("cut.obj"));
            }
        }
    }

    #[test]
    fn load_and_save_dispatch_by_extension() {
        let dir = std::env::temp_dir().join(format!("scenes_mesh_io_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mesh = capsule(0.02, 0.1, 8, 3);
        for name in ["a.ply", "b.OBJ"] {
            let path = dir.join(name);
            mesh.save(&path).unwrap();
            assert_eq!(TriMesh::load(&path).unwrap(), mesh);
        }
        let msg = TriMesh::load(&dir.join("missing.ply")).unwrap_err().to_string();
        assert!(msg.contains("missing.ply"), "{msg}");
        assert!(mesh.save(&dir.join("x.stl")).unwrap_err().to_string().contains("x.stl"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
