//! PLY triangle meshes: ASCII and binary (little and big endian) reading of
//! vertex positions and face index lists, skipping any other property;
//! binary little-endian writing with per-vertex float and int properties.
//!
//! Untrusted input: element counts in the header are checked against the
//! bytes actually present before anything is allocated for them, so a header
//! that claims 10^10 vertices in a 1 kB file is an error, not an allocation.

use std::io::Write;

/// What is wrong with a PLY file; the caller adds the file name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlyError(pub String);

fn err<T>(m: impl Into<String>) -> Result<T, PlyError> {
    Err(PlyError(m.into()))
}

#[derive(Debug, Clone, Copy, PartialEq)]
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
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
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
}

#[derive(Debug, Clone)]
enum Property {
    Scalar { name: String, ty: Scalar },
    List { name: String, count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    BinaryLe,
    BinaryBe,
}

/// Positions (#V × 3) and faces (#F × 3, polygons fan-triangulated).
pub type PlyMesh = (Vec<[f64; 3]>, Vec<[u64; 3]>);

/// Parses a PLY file's bytes.
pub fn read_ply(bytes: &[u8]) -> Result<PlyMesh, PlyError> {
    read_ply_with_face_label(bytes, None).map(|(m, _)| m)
}

/// Parses a PLY file's bytes and, when `label` names a scalar property of
/// the face element (e.g. `face_id`, the B-rep face a triangle came from),
/// returns it per output triangle (#F, repeated over a polygon's fan);
/// `None` when the file has no such property.
pub fn read_ply_with_face_label(bytes: &[u8], label: Option<&str>) -> Result<(PlyMesh, Option<Vec<i64>>), PlyError> {
    let header_end = find_header_end(bytes)?;
    let header = std::str::from_utf8(&bytes[..header_end]).map_err(|_| PlyError("header is not text".into()))?;
    let body = &bytes[header_end..];
    let mut lines = header.lines();
    if lines.next().map(str::trim) != Some("ply") {
        return err("not a PLY file (first line is not `ply`)");
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in lines.enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let at = |m: &str| PlyError(format!("header line {}: {m}", i + 2));
        match w.first().copied() {
            Some("format") => {
                format = Some(match w.get(1).copied() {
                    Some("ascii") => Format::Ascii,
                    Some("binary_little_endian") => Format::BinaryLe,
                    Some("binary_big_endian") => Format::BinaryBe,
                    _ => return Err(at("unknown format")),
                })
            }
            Some("element") => {
                let (Some(name), Some(count)) = (w.get(1), w.get(2)) else { return Err(at("`element NAME COUNT`")) };
                let count: u64 = count.parse().map_err(|_| at("element count is not a number"))?;
                elements.push(Element { name: name.to_string(), count, props: Vec::new() });
            }
            Some("property") => {
                let el = elements.last_mut().ok_or_else(|| at("property before any element"))?;
                if w.get(1) == Some(&"list") {
                    let (Some(c), Some(t), Some(n)) = (w.get(2), w.get(3), w.get(4)) else { return Err(at("`property list COUNT ITEM NAME`")) };
                    let count = Scalar::parse(c).ok_or_else(|| at("unknown list count type"))?;
                    let item = Scalar::parse(t).ok_or_else(|| at("unknown list item type"))?;
                    el.props.push(Property::List { name: n.to_string(), count, item });
                } else {
                    let (Some(t), Some(n)) = (w.get(1), w.get(2)) else { return Err(at("`property TYPE NAME`")) };
                    let ty = Scalar::parse(t).ok_or_else(|| at("unknown property type"))?;
                    el.props.push(Property::Scalar { name: n.to_string(), ty });
                }
            }
            Some("comment") | Some("obj_info") | Some("end_header") | None => {}
            // Before the first element nothing in the header shapes the
            // body, so a stray line there is metadata: the Stanford
            // repository's original range scans (happyStandRight_0.ply,
            // _48.ply) carry lines reading `bye` among their `obj_info`
            // lines. From the first element on, an unknown line could be a
            // misspelt declaration, and reading past it would misread the
            // body: refused.
            Some(_) if elements.is_empty() => {}
            Some(other) => return Err(at(&format!("unknown header keyword `{other}`"))),
        }
    }
    let format = format.ok_or_else(|| PlyError("no format line".into()))?;
    let mut reader = Body { bytes: body, pos: 0, format };
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut labels: Option<Vec<i64>> = None;
    for el in &elements {
        // Every record takes at least one byte (binary) or two (ASCII): a
        // count beyond that cannot be true, whatever the header says.
        let min_record: u64 = match format {
            Format::Ascii => 2,
            _ => el
                .props
                .iter()
                .map(|p| match p {
                    Property::Scalar { ty, .. } => ty.size(),
                    Property::List { count, .. } => count.size(),
                } as u64)
                .sum::<u64>()
                .max(1),
        };
        let remaining = (body.len() - reader.pos) as u64;
        if el.count > remaining / min_record {
            return err(format!("element `{}` claims {} records, but only {} bytes follow the header", el.name, el.count, remaining));
        }
        let is_vertex = el.name == "vertex";
        let is_face = el.name == "face";
        let xyz: Vec<Option<usize>> = ["x", "y", "z"].iter().map(|n| el.props.iter().position(|p| matches!(p, Property::Scalar { name, .. } if name == n))).collect();
        if is_vertex && xyz.iter().any(Option::is_none) {
            return err("vertex element lacks x, y or z");
        }
        if is_vertex {
            positions.reserve(el.count as usize);
        }
        let label_at = if is_face { label.and_then(|l| el.props.iter().position(|p| matches!(p, Property::Scalar { name, .. } if name == l))) } else { None };
        if label_at.is_some() {
            labels = Some(Vec::new());
        }
        for r in 0..el.count {
            let mut p = [0.0; 3];
            let faces_before = faces.len();
            let mut this_label = 0i64;
            for (k, prop) in el.props.iter().enumerate() {
                match prop {
                    Property::Scalar { ty, .. } => {
                        let v = reader.scalar(*ty).map_err(|m| PlyError(format!("{} {r}: {m}", el.name)))?;
                        if label_at == Some(k) {
                            if v.fract() != 0.0 || v.abs() > 9.0e15 {
                                return err(format!("{} {r}: label {v} is not an integer", el.name));
                            }
                            this_label = v as i64;
                        }
                        if is_vertex {
                            for c in 0..3 {
                                if xyz[c] == Some(k) {
                                    p[c] = v;
                                }
                            }
                        }
                    }
                    Property::List { name, count, item } => {
                        let n = reader.scalar(*count).map_err(|m| PlyError(format!("{} {r}: {m}", el.name)))?;
                        if !(0.0..=1e6).contains(&n) || n.fract() != 0.0 {
                            return err(format!("{} {r}: list length {n} is not a count", el.name));
                        }
                        let n = n as usize;
                        let mut idx = Vec::with_capacity(n.min(64));
                        for _ in 0..n {
                            let v = reader.scalar(*item).map_err(|m| PlyError(format!("{} {r}: {m}", el.name)))?;
                            if v < 0.0 || v.fract() != 0.0 {
                                return err(format!("{} {r}: index {v} is not a vertex index", el.name));
                            }
                            idx.push(v as u64);
                        }
                        if is_face && (name == "vertex_indices" || name == "vertex_index") {
                            if idx.len() < 3 {
                                return err(format!("face {r} has {} vertices", idx.len()));
                            }
                            for j in 1..idx.len() - 1 {
                                faces.push([idx[0], idx[j], idx[j + 1]]);
                            }
                        }
                    }
                }
            }
            if is_vertex {
                positions.push(p);
            }
            if let Some(l) = labels.as_mut().filter(|_| label_at.is_some()) {
                l.extend(std::iter::repeat_n(this_label, faces.len() - faces_before));
            }
            if format == Format::Ascii {
                reader.end_line().map_err(|m| PlyError(format!("{} {r}: {m}", el.name)))?;
            }
        }
    }
    // Checked here, not only by the mesh builder: a reader that keeps just
    // the points (a registration scene) must not pass a broken file as good.
    if let Some(v) = faces.iter().flatten().find(|&&v| v >= positions.len() as u64) {
        return err(format!("a face refers to vertex {v}, but the file has {} vertices", positions.len()));
    }
    Ok(((positions, faces), labels))
}

fn find_header_end(bytes: &[u8]) -> Result<usize, PlyError> {
    let limit = bytes.len().min(1 << 20);
    let hay = &bytes[..limit];
    let key = b"end_header";
    let at = hay.windows(key.len()).position(|w| w == key).ok_or_else(|| PlyError("no end_header in the first MiB".into()))?;
    let mut end = at + key.len();
    if hay.get(end) == Some(&b'\r') {
        end += 1;
    }
    if hay.get(end) == Some(&b'\n') {
        end += 1;
    }
    Ok(end)
}

struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    format: Format,
}

impl Body<'_> {
    fn scalar(&mut self, ty: Scalar) -> Result<f64, String> {
        if self.format == Format::Ascii {
            while self.pos < self.bytes.len() && (self.bytes[self.pos] == b' ' || self.bytes[self.pos] == b'\t') {
                self.pos += 1;
            }
            let start = self.pos;
            while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            if start == self.pos {
                return Err("truncated: a value is missing".into());
            }
            let s = std::str::from_utf8(&self.bytes[start..self.pos]).map_err(|_| "a value is not text")?;
            return s.parse::<f64>().map_err(|_| format!("`{s}` is not a number"));
        }
        let n = ty.size();
        let b = self.bytes.get(self.pos..self.pos + n).ok_or("truncated binary data")?;
        self.pos += n;
        let le = self.format == Format::BinaryLe;
        let a = |k: usize| -> [u8; 8] {
            let mut out = [0u8; 8];
            out[..k].copy_from_slice(&b[..k]);
            if !le {
                out[..k].reverse();
            }
            out
        };
        Ok(match ty {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a(2)[0], a(2)[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a(2)[0], a(2)[1]]) as f64,
            Scalar::I32 => {
                let x = a(4);
                i32::from_le_bytes([x[0], x[1], x[2], x[3]]) as f64
            }
            Scalar::U32 => {
                let x = a(4);
                u32::from_le_bytes([x[0], x[1], x[2], x[3]]) as f64
            }
            Scalar::F32 => {
                let x = a(4);
                f32::from_le_bytes([x[0], x[1], x[2], x[3]]) as f64
            }
            Scalar::F64 => f64::from_le_bytes(a(8)),
        })
    }

    fn end_line(&mut self) -> Result<(), String> {
        while self.pos < self.bytes.len() && self.bytes[self.pos] != b'\n' {
            if !self.bytes[self.pos].is_ascii_whitespace() {
                return Err("more values on the line than the header declares".into());
            }
            self.pos += 1;
        }
        if self.pos < self.bytes.len() {
            self.pos += 1;
        }
        Ok(())
    }
}

/// A per-vertex property to write.
pub enum VertexProperty<'a> {
    Float(&'a str, &'a [f64]),
    Int(&'a str, &'a [i32]),
}

/// Writes a binary little-endian PLY: positions as double x, y, z, the given
/// per-vertex properties, and faces as `list uchar int vertex_indices`.
pub fn write_ply(out: &mut impl Write, positions: &[[f64; 3]], faces: &[[u32; 3]], props: &[VertexProperty<'_>]) -> std::io::Result<()> {
    write_ply_with_faces(out, positions, faces, props, &[])
}

/// As [`write_ply`], with per-face int properties after the vertex list.
pub fn write_ply_with_faces(out: &mut impl Write, positions: &[[f64; 3]], faces: &[[u32; 3]], props: &[VertexProperty<'_>], face_props: &[(&str, &[i32])]) -> std::io::Result<()> {
    writeln!(out, "ply\nformat binary_little_endian 1.0\ncomment written by metrograph")?;
    writeln!(out, "element vertex {}\nproperty double x\nproperty double y\nproperty double z", positions.len())?;
    for p in props {
        match p {
            VertexProperty::Float(n, _) => writeln!(out, "property float {n}")?,
            VertexProperty::Int(n, _) => writeln!(out, "property int {n}")?,
        }
    }
    writeln!(out, "element face {}\nproperty list uchar int vertex_indices", faces.len())?;
    for (n, _) in face_props {
        writeln!(out, "property int {n}")?;
    }
    writeln!(out, "end_header")?;
    // Record by record through the caller's (buffered) writer: no copy of the whole mesh.
    let mut rec = Vec::with_capacity(24 + 4 * props.len());
    for (i, p) in positions.iter().enumerate() {
        rec.clear();
        for c in p {
            rec.extend_from_slice(&c.to_le_bytes());
        }
        for prop in props {
            match prop {
                VertexProperty::Float(_, v) => rec.extend_from_slice(&(v[i] as f32).to_le_bytes()),
                VertexProperty::Int(_, v) => rec.extend_from_slice(&v[i].to_le_bytes()),
            }
        }
        out.write_all(&rec)?;
    }
    for (k, f) in faces.iter().enumerate() {
        rec.clear();
        rec.push(3);
        for &i in f {
            rec.extend_from_slice(&(i as i32).to_le_bytes());
        }
        for (_, v) in face_props {
            rec.extend_from_slice(&v[k].to_le_bytes());
        }
        out.write_all(&rec)?;
    }
    Ok(())
}
