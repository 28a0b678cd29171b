//! A reader of PLY triangle meshes: ASCII, `binary_little_endian` and `binary_big_endian`,
//! any scalar property type (`char uchar short ushort int uint float double` and the
//! `int8 uint8 int16 uint16 int32 uint32 float32 float64` spellings, plus `int64`/`uint64`),
//! extra elements and properties skipped, faces as lists of any integer type, polygons
//! fan-triangulated. The whole file is read into memory and parsed from the byte slice.

use std::path::Path;

use crate::error::Error;

/// A triangle mesh read from a PLY file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlyMesh {
    /// Vertex positions (`x y z`).
    pub positions: Vec<[f32; 3]>,
    /// Per-vertex normals (`nx ny nz`), if the file has all three.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-vertex texture coordinates (`u v`, `s t`, `texture_u texture_v` or
    /// `texture_s texture_t`), if the file has them.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Triangle vertex indices, three per triangle (polygons are fan-triangulated; faces
    /// with fewer than 3 vertices are dropped).
    pub indices: Vec<u32>,
}

impl PlyMesh {
    /// The number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// Reads the PLY file at `path`. Errors name the path.
pub fn read_ply(path: &Path) -> Result<PlyMesh, Error> {
    let bytes = crate::error::read_regular_file(path).map_err(|e| Error::io(path, &e))?;
    parse_ply(&bytes).map_err(|m| Error::msg(format!("{}: {m}", path.display())))
}

/// Parses PLY data already in memory (errors do not name a path).
pub fn read_ply_bytes(bytes: &[u8]) -> Result<PlyMesh, Error> {
    parse_ply(bytes).map_err(|m| Error::msg(format!("PLY data: {m}")))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "int64" | "long" => Scalar::I64,
            "uint64" | "ulong" => Scalar::U64,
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
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }
}

#[derive(Debug, Clone)]
enum PropKind {
    Scalar(Scalar),
    List(Scalar, Scalar),
}

#[derive(Debug, Clone)]
struct Prop {
    name: String,
    kind: PropKind,
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Prop>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    Little,
    Big,
}

/// A source of scalar values: binary with an endianness, or ASCII tokens.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    format: Format,
}

impl<'a> Reader<'a> {
    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let s = self
            .data
            .get(self.pos..self.pos + N)
            .ok_or_else(|| format!("truncated file: data ends at byte {}", self.data.len()))?;
        self.pos += N;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if self.format == Format::Big {
            a.reverse();
        }
        Ok(a)
    }

    fn ascii_token(&mut self) -> Result<&'a str, String> {
        let d = self.data;
        while self.pos < d.len() && d[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < d.len() && !d[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err("truncated file: fewer values than the header declares".to_string());
        }
        std::str::from_utf8(&d[start..self.pos]).map_err(|_| format!("invalid bytes in ASCII data at byte {start}"))
    }

    /// Reads one value as f64 (exact for every type except 64-bit integers beyond 2^53).
    fn value(&mut self, t: Scalar) -> Result<f64, String> {
        if self.format == Format::Ascii {
            let tok = self.ascii_token()?;
            return tok
                .parse::<f64>()
                .map_err(|_| format!("invalid number '{tok}' in ASCII data"));
        }
        // take() already reversed big-endian bytes, so decode as little-endian.
        Ok(match t {
            Scalar::I8 => i8::from_le_bytes(self.take::<1>()?) as f64,
            Scalar::U8 => u8::from_le_bytes(self.take::<1>()?) as f64,
            Scalar::I16 => i16::from_le_bytes(self.take::<2>()?) as f64,
            Scalar::U16 => u16::from_le_bytes(self.take::<2>()?) as f64,
            Scalar::I32 => i32::from_le_bytes(self.take::<4>()?) as f64,
            Scalar::U32 => u32::from_le_bytes(self.take::<4>()?) as f64,
            Scalar::I64 => i64::from_le_bytes(self.take::<8>()?) as f64,
            Scalar::U64 => u64::from_le_bytes(self.take::<8>()?) as f64,
            Scalar::F32 => f32::from_le_bytes(self.take::<4>()?) as f64,
            Scalar::F64 => f64::from_le_bytes(self.take::<8>()?),
        })
    }

    /// Reads a value that must be a non-negative integer (list counts, vertex indices).
    fn index(&mut self, t: Scalar, what: &str) -> Result<u64, String> {
        let v = self.value(t)?;
        if !(v >= 0.0 && v.fract() == 0.0 && v < 1.8e19) {
            return Err(format!("invalid {what} {v}"));
        }
        Ok(v as u64)
    }
}

fn parse_header(bytes: &[u8]) -> Result<(Format, Vec<Element>, usize), String> {
    if !bytes.starts_with(b"ply") {
        return Err("not a PLY file (it does not start with 'ply')".to_string());
    }
    let mut pos = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut line_no = 0;
    loop {
        let end = match bytes[pos..].iter().position(|&b| b == b'\n') {
            Some(e) => pos + e,
            None => return Err("truncated header: no 'end_header' line".to_string()),
        };
        line_no += 1;
        let line = std::str::from_utf8(&bytes[pos..end])
            .map_err(|_| format!("header line {line_no} is not valid text"))?
            .trim_end_matches('\r');
        pos = end + 1;
        let mut w = line.split_whitespace();
        let Some(key) = w.next() else { continue };
        let bad = || format!("header line {line_no}: cannot parse '{line}'");
        match key {
            "ply" if line_no == 1 => {}
            "comment" | "obj_info" => {}
            "format" => {
                format = Some(match w.next() {
                    Some("ascii") => Format::Ascii,
                    Some("binary_little_endian") => Format::Little,
                    Some("binary_big_endian") => Format::Big,
                    _ => return Err(format!("header line {line_no}: unknown format in '{line}'")),
                });
            }
            "element" => {
                let name = w.next().ok_or_else(bad)?.to_string();
                let count: u64 = w.next().and_then(|c| c.parse().ok()).ok_or_else(bad)?;
                elements.push(Element {
                    name,
                    count,
                    props: Vec::new(),
                });
            }
            "property" => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| format!("header line {line_no}: property before any element"))?;
                let t = w.next().ok_or_else(bad)?;
                let kind = if t == "list" {
                    let c = w.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    let i = w.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    if matches!(c, Scalar::F32 | Scalar::F64) {
                        return Err(format!(
                            "header line {line_no}: list count type must be an integer type"
                        ));
                    }
                    PropKind::List(c, i)
                } else {
                    PropKind::Scalar(
                        Scalar::parse(t)
                            .ok_or_else(|| format!("header line {line_no}: unknown property type '{t}'"))?,
                    )
                };
                let name = w.next().ok_or_else(bad)?.to_string();
                el.props.push(Prop { name, kind });
            }
            "end_header" => break,
            _ => return Err(format!("header line {line_no}: unknown keyword '{key}'")),
        }
    }
    let format = format.ok_or("header has no 'format' line")?;
    Ok((format, elements, pos))
}

fn parse_ply(bytes: &[u8]) -> Result<PlyMesh, String> {
    let (format, elements, data_start) = parse_header(bytes)?;
    let mut r = Reader {
        data: bytes,
        pos: data_start,
        format,
    };
    let mut mesh = PlyMesh::default();
    let mut have_vertices = false;
    let mut faces_raw: Vec<u32> = Vec::new();
    let mut max_index: Option<(u64, u64)> = None; // (index, face number) of the largest index
    let mut have_faces = false;

    for el in &elements {
        if el.props.is_empty() {
            continue;
        }
        // Each element needs at least one byte per property in ASCII (a digit) and the sum of
        // the fixed sizes in binary: reject counts the file cannot hold before allocating.
        let min_size: u64 = match format {
            Format::Ascii => el.props.len() as u64,
            _ => el
                .props
                .iter()
                .map(|p| match p.kind {
                    PropKind::Scalar(s) => s.size() as u64,
                    PropKind::List(c, _) => c.size() as u64,
                })
                .sum(),
        };
        if el.count.saturating_mul(min_size) > r.remaining() as u64 {
            return Err(format!(
                "truncated file or absurd count: element '{}' declares {} entries, more than the {} bytes of data can hold",
                el.name,
                el.count,
                r.remaining()
            ));
        }
        let n = el.count as usize;
        let find = |name: &str| {
            el.props
                .iter()
                .position(|p| p.name == name && matches!(p.kind, PropKind::Scalar(_)))
        };
        if el.name == "vertex" && !have_vertices {
            have_vertices = true;
            let (Some(ix), Some(iy), Some(iz)) = (find("x"), find("y"), find("z")) else {
                return Err("the vertex element has no x, y and z properties".to_string());
            };
            let normal = match (find("nx"), find("ny"), find("nz")) {
                (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                _ => None,
            };
            let uv = [
                ("u", "v"),
                ("s", "t"),
                ("texture_u", "texture_v"),
                ("texture_s", "texture_t"),
            ]
            .iter()
            .find_map(|(a, b)| Some([find(a)?, find(b)?]));
            let mut vals = vec![0.0f64; el.props.len()];
            mesh.positions.reserve(n);
            let mut normals = Vec::with_capacity(if normal.is_some() { n } else { 0 });
            let mut uvs = Vec::with_capacity(if uv.is_some() { n } else { 0 });
            for _ in 0..n {
                for (k, p) in el.props.iter().enumerate() {
                    match p.kind {
                        PropKind::Scalar(t) => vals[k] = r.value(t)?,
                        PropKind::List(c, t) => skip_list(&mut r, c, t)?,
                    }
                }
                mesh.positions.push([vals[ix] as f32, vals[iy] as f32, vals[iz] as f32]);
                if let Some([a, b, c]) = normal {
                    normals.push([vals[a] as f32, vals[b] as f32, vals[c] as f32]);
                }
                if let Some([a, b]) = uv {
                    uvs.push([vals[a] as f32, vals[b] as f32]);
                }
            }
            mesh.normals = normal.map(|_| normals);
            mesh.uvs = uv.map(|_| uvs);
        } else if el.name == "face" && !have_faces {
            have_faces = true;
            let list = el.props.iter().position(|p| {
                (p.name == "vertex_indices" || p.name == "vertex_index") && matches!(p.kind, PropKind::List(..))
            });
            let Some(list) = list else {
                return Err("the face element has no 'vertex_indices' list property".to_string());
            };
            faces_raw.reserve(n.saturating_mul(3));
            let mut poly: Vec<u64> = Vec::new();
            for face in 0..el.count {
                for (k, p) in el.props.iter().enumerate() {
                    match p.kind {
                        PropKind::Scalar(t) => {
                            r.value(t)?;
                        }
                        PropKind::List(c, t) if k == list => {
                            let cnt = r.index(c, "list count")?;
                            // At least one byte per ASCII value, the type's size per binary one.
                            let min_size = if format == Format::Ascii { 1 } else { t.size() as u64 };
                            if cnt.saturating_mul(min_size) > r.remaining() as u64 {
                                return Err(format!(
                                    "truncated file or bad count: face {face} declares {cnt} vertices, more than the rest of the file holds"
                                ));
                            }
                            poly.clear();
                            for _ in 0..cnt {
                                poly.push(r.index(t, "vertex index")?);
                            }
                            if poly.len() >= 3 {
                                for &i in &poly {
                                    if max_index.is_none_or(|(m, _)| i > m) {
                                        max_index = Some((i, face));
                                    }
                                }
                                for j in 1..poly.len() - 1 {
                                    for &v in &[poly[0], poly[j], poly[j + 1]] {
                                        faces_raw.push(
                                            u32::try_from(v)
                                                .map_err(|_| format!("face {face}: vertex index {v} is too large"))?,
                                        );
                                    }
                                }
                            }
                        }
                        PropKind::List(c, t) => skip_list(&mut r, c, t)?,
                    }
                }
            }
        } else {
            for _ in 0..n {
                for p in &el.props {
                    match p.kind {
                        PropKind::Scalar(t) => {
                            r.value(t)?;
                        }
                        PropKind::List(c, t) => skip_list(&mut r, c, t)?,
                    }
                }
            }
        }
    }
    if !have_vertices {
        return Err("no vertex element".to_string());
    }
    if let Some((i, face)) = max_index {
        if i >= mesh.positions.len() as u64 {
            return Err(format!(
                "face {face}: vertex index {i} is out of range ({} vertices)",
                mesh.positions.len()
            ));
        }
    }
    mesh.indices = faces_raw;
    Ok(mesh)
}

fn skip_list(r: &mut Reader<'_>, c: Scalar, t: Scalar) -> Result<(), String> {
    let cnt = r.index(c, "list count")?;
    if r.format == Format::Ascii {
        if cnt > r.remaining() as u64 {
            return Err(format!("list of {cnt} values is longer than the rest of the file"));
        }
        for _ in 0..cnt {
            r.value(t)?;
        }
    } else {
        let len = cnt.saturating_mul(t.size() as u64);
        if len > r.remaining() as u64 {
            return Err(format!("truncated file: a list of {cnt} values runs past the end"));
        }
        r.pos += len as usize;
    }
    Ok(())
}
