//! PLY (Stanford polygon file) reading and writing.
//!
//! Reads ascii, binary little-endian and binary big-endian files: the `vertex` element's `x`, `y`, `z`
//! and the `face` element's `vertex_indices` (or `vertex_index`) list; other properties (normals, colours,
//! texture coordinates) and other elements are skipped. Polygons are fan-triangulated.
//! Writes vertices as `double` and faces as `uchar`/`int` lists.

use super::MeshError;
use crate::TriMesh;
use nalgebra::Point3;

/// PLY body encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyFormat {
    /// Text, one element per line.
    Ascii,
    /// Binary, little-endian (the common choice).
    BinaryLittleEndian,
    /// Binary, big-endian (read only; written too for completeness).
    BinaryBigEndian,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar { name: String, ty: Scalar },
    List { name: String, count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

struct Header {
    format: PlyFormat,
    elements: Vec<Element>,
    /// Byte offset of the body.
    body_start: usize,
    /// Number of header lines (the body's first line is `lines + 1`).
    lines: usize,
}

fn parse_header(bytes: &[u8], file: &str) -> Result<Header, MeshError> {
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut pos = 0;
    let mut line_no = 0;
    loop {
        if pos >= bytes.len() {
            return Err(MeshError::parse(file, "header", "file ends before `end_header`"));
        }
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |i| pos + i);
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        let at = format!("line {line_no}");
        let line = std::str::from_utf8(raw)
            .map_err(|_| MeshError::parse(file, &at, "header is not ascii text"))?
            .trim_end_matches('\r')
            .trim();
        let words: Vec<&str> = line.split_whitespace().collect();
        if line_no == 1 {
            if line != "ply" {
                return Err(MeshError::parse(file, &at, "not a PLY file (first line must be `ply`)"));
            }
            continue;
        }
        match words.as_slice() {
            [] => {}
            ["comment", ..] | ["obj_info", ..] => {}
            ["format", kind, version] => {
                if *version != "1.0" {
                    return Err(MeshError::parse(file, &at, format!("unsupported PLY version `{version}`")));
                }
                format = Some(match *kind {
                    "ascii" => PlyFormat::Ascii,
                    "binary_little_endian" => PlyFormat::BinaryLittleEndian,
                    "binary_big_endian" => PlyFormat::BinaryBigEndian,
                    other => {
                        return Err(MeshError::parse(file, &at, format!("unknown format `{other}`")));
                    }
                });
            }
            ["element", name, count] => {
                let count = count
                    .parse::<usize>()
                    .map_err(|_| MeshError::parse(file, &at, format!("bad element count `{count}`")))?;
                elements.push(Element { name: name.to_string(), count, properties: Vec::new() });
            }
            ["property", "list", count, item, name] => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| MeshError::parse(file, &at, "property before any element"))?;
                let count_ty = Scalar::parse(count)
                    .filter(|t| t.is_integer())
                    .ok_or_else(|| MeshError::parse(file, &at, format!("bad list count type `{count}`")))?;
                let item_ty = Scalar::parse(item)
                    .ok_or_else(|| MeshError::parse(file, &at, format!("unknown type `{item}`")))?;
                element.properties.push(Property::List {
                    name: name.to_string(),
                    count: count_ty,
                    item: item_ty,
                });
            }
            ["property", ty, name] => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| MeshError::parse(file, &at, "property before any element"))?;
                let ty = Scalar::parse(ty)
                    .ok_or_else(|| MeshError::parse(file, &at, format!("unknown type `{ty}`")))?;
                element.properties.push(Property::Scalar { name: name.to_string(), ty });
            }
            ["end_header"] => break,
            _ => return Err(MeshError::parse(file, &at, format!("unrecognised header line `{line}`"))),
        }
    }
    let format = format.ok_or_else(|| MeshError::parse(file, "header", "missing `format` line"))?;
    Ok(Header { format, elements, body_start: pos, lines: line_no })
}

/// Where the vertex coordinates and the face index list sit in their elements.
struct Layout {
    xyz: [usize; 3],
    face_list: Option<usize>,
}

fn layout(header: &Header, file: &str) -> Result<Layout, MeshError> {
    let vertex = header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .ok_or_else(|| MeshError::parse(file, "header", "no `vertex` element"))?;
    let mut xyz = [0; 3];
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        xyz[k] = vertex
            .properties
            .iter()
            .position(|p| matches!(p, Property::Scalar { name, .. } if name == axis))
            .ok_or_else(|| {
                MeshError::parse(file, "header", format!("vertex element has no scalar `{axis}`"))
            })?;
    }
    let face_list = match header.elements.iter().find(|e| e.name == "face") {
        None => None,
        Some(face) => Some(
            face.properties
                .iter()
                .position(|p| {
                    matches!(p, Property::List { name, .. } if name == "vertex_indices" || name == "vertex_index")
                })
                .ok_or_else(|| MeshError::parse(file, "header", "face element has no `vertex_indices` list"))?,
        ),
    };
    Ok(Layout { xyz, face_list })
}

/// One decoded property value: scalars as a single value, lists as their items.
enum Value {
    Scalar(f64),
    List(Vec<f64>),
}

/// Reads element instances from either body encoding.
trait BodyReader {
    /// Reads one instance of `element`; `what` names it for errors (e.g. `face 3`).
    fn read(&mut self, element: &Element, what: &str) -> Result<Vec<Value>, MeshError>;
}

struct AsciiBody<'a> {
    file: &'a str,
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    first_line: usize,
}

impl BodyReader for AsciiBody<'_> {
    fn read(&mut self, element: &Element, what: &str) -> Result<Vec<Value>, MeshError> {
        // Skip blank lines; each instance is one line.
        let (idx, line) = loop {
            match self.lines.next() {
                None => {
                    return Err(MeshError::parse(
                        self.file,
                        what,
                        "file ends early (fewer elements than the header declares)",
                    ))
                }
                Some((_, l)) if l.trim().is_empty() => {}
                Some(found) => break found,
            }
        };
        let at = format!("line {} ({what})", self.first_line + idx);
        let mut tokens = line.split_whitespace();
        let mut next = |ty: Scalar, label: &str| -> Result<f64, MeshError> {
            let tok = tokens
                .next()
                .ok_or_else(|| MeshError::parse(self.file, &at, format!("missing value for `{label}`")))?;
            let v = if ty.is_integer() {
                tok.parse::<i64>().map(|v| v as f64).ok()
            } else {
                tok.parse::<f64>().ok()
            };
            v.ok_or_else(|| MeshError::parse(self.file, &at, format!("bad value `{tok}` for `{label}`")))
        };
        let mut values = Vec::with_capacity(element.properties.len());
        for p in &element.properties {
            match p {
                Property::Scalar { name, ty } => values.push(Value::Scalar(next(*ty, name)?)),
                Property::List { name, count, item } => {
                    let n = next(*count, name)?;
                    if !(0.0..=1e6).contains(&n) {
                        return Err(MeshError::parse(
                            self.file,
                            &at,
                            format!("bad list length {n} for `{name}`"),
                        ));
                    }
                    let items = (0..n as usize).map(|_| next(*item, name)).collect::<Result<Vec<_>, _>>()?;
                    values.push(Value::List(items));
                }
            }
        }
        if let Some(extra) = tokens.next() {
            return Err(MeshError::parse(self.file, &at, format!("unexpected extra value `{extra}`")));
        }
        Ok(values)
    }
}

struct BinaryBody<'a> {
    file: &'a str,
    bytes: &'a [u8],
    pos: usize,
    little: bool,
}

impl BinaryBody<'_> {
    fn scalar(&mut self, ty: Scalar, what: &str) -> Result<f64, MeshError> {
        let n = ty.size();
        if self.pos + n > self.bytes.len() {
            return Err(MeshError::parse(
                self.file,
                format!("{what} (byte {})", self.pos),
                "file ends early (fewer elements than the header declares)",
            ));
        }
        let mut buf = [0u8; 8];
        buf[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
        if !self.little {
            buf[..n].reverse();
        }
        self.pos += n;
        Ok(match ty {
            Scalar::I8 => buf[0] as i8 as f64,
            Scalar::U8 => buf[0] as f64,
            Scalar::I16 => i16::from_le_bytes([buf[0], buf[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([buf[0], buf[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(buf),
        })
    }
}

impl BodyReader for BinaryBody<'_> {
    fn read(&mut self, element: &Element, what: &str) -> Result<Vec<Value>, MeshError> {
        let mut values = Vec::with_capacity(element.properties.len());
        for p in &element.properties {
            match p {
                Property::Scalar { ty, .. } => values.push(Value::Scalar(self.scalar(*ty, what)?)),
                Property::List { name, count, item } => {
                    let n = self.scalar(*count, what)?;
                    if n < 0.0 {
                        return Err(MeshError::parse(
                            self.file,
                            what,
                            format!("negative list length for `{name}`"),
                        ));
                    }
                    let n = n as usize;
                    if self.pos + n * item.size() > self.bytes.len() {
                        return Err(MeshError::parse(
                            self.file,
                            format!("{what} (byte {})", self.pos),
                            format!("list `{name}` of {n} items runs past the end of the file"),
                        ));
                    }
                    let items = (0..n).map(|_| self.scalar(*item, what)).collect::<Result<Vec<_>, _>>()?;
                    values.push(Value::List(items));
                }
            }
        }
        Ok(values)
    }
}

impl TriMesh {
    /// Parses PLY bytes; `file` names the source in errors.
    pub fn from_ply_bytes(bytes: &[u8], file: &str) -> Result<TriMesh, MeshError> {
        let header = parse_header(bytes, file)?;
        let layout = layout(&header, file)?;
        let body = &bytes[header.body_start..];
        let mut reader: Box<dyn BodyReader + '_> = match header.format {
            PlyFormat::Ascii => {
                let text = std::str::from_utf8(body)
                    .map_err(|_| MeshError::parse(file, "body", "ascii body is not valid text"))?;
                Box::new(AsciiBody { file, lines: text.lines().enumerate(), first_line: header.lines + 1 })
            }
            PlyFormat::BinaryLittleEndian | PlyFormat::BinaryBigEndian => Box::new(BinaryBody {
                file,
                bytes: body,
                pos: 0,
                little: header.format == PlyFormat::BinaryLittleEndian,
            }),
        };
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        // Faces are checked against the vertex count once all elements are read (PLY allows any order).
        let mut face_refs: Vec<(usize, [u32; 3])> = Vec::new();
        for element in &header.elements {
            // Never trust the declared count for allocation.
            let cap = element.count.min(bytes.len());
            if element.name == "vertex" {
                vertices.reserve(cap);
            }
            for i in 0..element.count {
                let what = format!("{} {i}", element.name);
                let values = reader.read(element, &what)?;
                if element.name == "vertex" {
                    let mut p = [0.0; 3];
                    for k in 0..3 {
                        if let Value::Scalar(v) = values[layout.xyz[k]] {
                            p[k] = v;
                        }
                    }
                    if p.iter().any(|v| !v.is_finite()) {
                        return Err(MeshError::parse(file, &what, "non-finite coordinate"));
                    }
                    vertices.push(Point3::new(p[0], p[1], p[2]));
                } else if element.name == "face" {
                    let Some(list_at) = layout.face_list else { continue };
                    let Value::List(items) = &values[list_at] else { continue };
                    if items.len() < 3 {
                        return Err(MeshError::parse(
                            file,
                            &what,
                            format!("face with {} vertices", items.len()),
                        ));
                    }
                    let mut idx = Vec::with_capacity(items.len());
                    for &v in items {
                        if v < 0.0 || v > u32::MAX as f64 || v.fract() != 0.0 {
                            return Err(MeshError::parse(file, &what, format!("bad vertex index {v}")));
                        }
                        idx.push(v as u32);
                    }
                    for k in 1..idx.len() - 1 {
                        face_refs.push((i, [idx[0], idx[k], idx[k + 1]]));
                    }
                }
            }
        }
        for (face, t) in face_refs {
            if let Some(&bad) = t.iter().find(|&&v| v as usize >= vertices.len()) {
                return Err(MeshError::parse(
                    file,
                    format!("face {face}"),
                    format!("vertex index {bad} out of range (the file has {} vertices)", vertices.len()),
                ));
            }
            triangles.push(t);
        }
        Ok(TriMesh::new(vertices, triangles))
    }

    /// Encodes the mesh as PLY (vertices as `double` x, y, z; faces as `uchar` count + `int` indices).
    pub fn to_ply_bytes(&self, format: PlyFormat) -> Vec<u8> {
        let name = match format {
            PlyFormat::Ascii => "ascii",
            PlyFormat::BinaryLittleEndian => "binary_little_endian",
            PlyFormat::BinaryBigEndian => "binary_big_endian",
        };
        let mut out = format!(
            "ply\nformat {name} 1.0\ncomment segicp-dsr scenes, metres\nelement vertex {}\n\
             property double x\nproperty double y\nproperty double z\nelement face {}\n\
             property list uchar int vertex_indices\nend_header\n",
            self.vertices.len(),
            self.triangles.len()
        )
        .into_bytes();
        match format {
            PlyFormat::Ascii => {
                let mut body = String::new();
                for p in &self.vertices {
                    // `{:?}` prints the shortest representation that round-trips exactly.
                    body.push_str(&format!("{:?} {:?} {:?}\n", p.x, p.y, p.z));
                }
                for t in &self.triangles {
                    body.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
                }
                out.extend_from_slice(body.as_bytes());
            }
            PlyFormat::BinaryLittleEndian | PlyFormat::BinaryBigEndian => {
                let little = format == PlyFormat::BinaryLittleEndian;
                for p in &self.vertices {
                    for v in [p.x, p.y, p.z] {
                        out.extend_from_slice(&if little { v.to_le_bytes() } else { v.to_be_bytes() });
                    }
                }
                for t in &self.triangles {
                    out.push(3);
                    for &i in t {
                        let i = i as i32;
                        out.extend_from_slice(&if little { i.to_le_bytes() } else { i.to_be_bytes() });
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::PlyFormat;
    use crate::primitives::sphere;
    use crate::TriMesh;

    #[test]
    fn round_trips_exactly_in_every_format() {
        let mesh = sphere(0.05, 12, 7);
        for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian, PlyFormat::BinaryBigEndian] {
            let bytes = mesh.to_ply_bytes(format);
            let back = TriMesh::from_ply_bytes(&bytes, "mem.ply").unwrap();
            assert_eq!(back, mesh, "{format:?}");
        }
    }

    #[test]
    fn reads_float_vertices_with_extra_properties_and_quads() {
        let text = "ply\nformat ascii 1.0\ncomment x\nelement vertex 4\nproperty float x\nproperty float y\n\
                    property float z\nproperty float nx\nproperty uchar red\nelement face 1\n\
                    property list uchar uint vertex_index\nproperty uchar flags\nend_header\n\
                    0 0 0 1 255\n1 0 0 1 255\n1 1 0 1 255\n0 1 0 1 255\n4 0 1 2 3 7\n";
        let mesh = TriMesh::from_ply_bytes(text.as_bytes(), "quad.ply").unwrap();
        assert_eq!(mesh.vertices.len(), 4);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    fn err(text: &[u8]) -> String {
        TriMesh::from_ply_bytes(text, "bad.ply").unwrap_err().to_string()
    }

    const HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                        property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

    #[test]
    fn malformed_files_name_the_file_and_the_line_or_element() {
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"plx\n".to_vec(), "line 1"),
            (b"ply\nformat ascii 2.0\nend_header\n".to_vec(), "line 2"),
            (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n".to_vec(), "end_header"),
            (b"ply\nformat ascii 1.0\nelement vertex x\nend_header\n".to_vec(), "line 3"),
            (b"ply\nformat ascii 1.0\nproperty float x\nend_header\n".to_vec(), "line 3"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n".to_vec(), "line 4"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n".to_vec(), "`y`"),
            (format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n").into_bytes(), "face 0"),
            (format!("{HEAD}0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n").into_bytes(), "line 11"),
            (format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n").into_bytes(), "face 0"),
            (format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n2 0 1\n").into_bytes(), "face 0"),
            (format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n").into_bytes(), "face 0"),
            (format!("{HEAD}0 0 0\n1 0 0 9\n0 1 0\n3 0 1 2\n").into_bytes(), "line 11"),
            (format!("{HEAD}0 0 0\n1 0 0\n0 1 nan\n3 0 1 2\n").into_bytes(), "vertex 2"),
        ];
        for (bytes, location) in cases {
            let msg = err(&bytes);
            assert!(msg.contains("bad.ply"), "{msg}");
            assert!(msg.contains(location), "expected `{location}` in `{msg}`");
        }
    }

    #[test]
    fn truncated_and_garbled_binary_files_fail_cleanly() {
        let mesh = sphere(0.05, 8, 5);
        let bytes = mesh.to_ply_bytes(PlyFormat::BinaryLittleEndian);
        // Every truncation point and a sweep of corrupted bytes: errors or meshes, never a panic.
        for cut in (0..bytes.len()).step_by(7) {
            let r = TriMesh::from_ply_bytes(&bytes[..cut], "cut.ply");
            let msg = r.expect_err("truncated file accepted").to_string();
            assert!(msg.contains("cut.ply"), "{msg}");
        }
        let header_len = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        for i in (header_len..bytes.len()).step_by(5) {
            let mut garbled = bytes.clone();
            garbled[i] ^= 0xA5;
            if let Err(e) = TriMesh::from_ply_bytes(&garbled, "garbled.ply") {
                assert!(e.to_string().contains("garbled.ply"));
            }
        }
        // A huge declared count must not allocate or panic.
        let huge = b"ply\nformat binary_little_endian 1.0\nelement vertex 999999999999\nproperty float x\n\
                     property float y\nproperty float z\nend_header\n\x00\x00";
        assert!(err(huge).contains("vertex 0"));
    }
}
