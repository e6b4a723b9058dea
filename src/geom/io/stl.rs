//! STL, ASCII and binary: a bucket of facets. Positions come out one per
//! facet corner; the caller welds them (`BuildOptions::weld_relative`).
//! A binary file's facet count must match its length exactly.

use super::ply::{PlyError as IoError, PlyMesh};

fn err<T>(m: impl Into<String>) -> Result<T, IoError> {
    Err(IoError(m.into()))
}

/// Parses STL bytes (ASCII when they start with `solid` and parse as such).
pub fn read_stl(bytes: &[u8]) -> Result<PlyMesh, IoError> {
    let looks_ascii = bytes.starts_with(b"solid") && std::str::from_utf8(&bytes[..bytes.len().min(1024)]).is_ok_and(|s| s.contains("facet") || bytes.len() < 84);
    if looks_ascii {
        if let Ok(text) = std::str::from_utf8(bytes) {
            return read_ascii(text);
        }
    }
    read_binary(bytes)
}

fn read_binary(b: &[u8]) -> Result<PlyMesh, IoError> {
    if b.len() < 84 {
        return err(format!("binary STL needs an 84-byte header, the file has {} bytes", b.len()));
    }
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as u64;
    let expected = 84 + 50 * n;
    if expected != b.len() as u64 {
        return err(format!("binary STL header claims {n} facets ({expected} bytes), the file has {} bytes", b.len()));
    }
    let mut positions = Vec::with_capacity(3 * n as usize);
    let mut faces = Vec::with_capacity(n as usize);
    for f in 0..n as usize {
        let base = 84 + 50 * f + 12; // skip the normal
        for k in 0..3 {
            let o = base + 12 * k;
            let c = |i: usize| f32::from_le_bytes([b[o + 4 * i], b[o + 4 * i + 1], b[o + 4 * i + 2], b[o + 4 * i + 3]]) as f64;
            positions.push([c(0), c(1), c(2)]);
        }
        let v = 3 * f as u64;
        faces.push([v, v + 1, v + 2]);
    }
    Ok((positions, faces))
}

fn read_ascii(text: &str) -> Result<PlyMesh, IoError> {
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut corner = 0;
    for (i, line) in text.lines().enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first().copied() {
            Some("vertex") => {
                if w.len() != 4 {
                    return err(format!("line {}: `vertex X Y Z`", i + 1));
                }
                let mut p = [0.0; 3];
                for k in 0..3 {
                    p[k] = w[k + 1].parse().map_err(|_| IoError(format!("line {}: `{}` is not a number", i + 1, w[k + 1])))?;
                }
                positions.push(p);
                corner += 1;
            }
            Some("endloop") => {
                if corner != 3 {
                    return err(format!("line {}: a facet has {corner} vertices, STL facets have 3", i + 1));
                }
                let v = positions.len() as u64 - 3;
                faces.push([v, v + 1, v + 2]);
                corner = 0;
            }
            _ => {}
        }
    }
    if faces.is_empty() {
        return err("no facets");
    }
    Ok((positions, faces))
}
