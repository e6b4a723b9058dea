//! OFF and Wavefront OBJ (vertices and faces only; polygons fan-triangulated).

use super::ply::{PlyError as IoError, PlyMesh};

fn num(s: &str, line: usize) -> Result<f64, IoError> {
    s.parse().map_err(|_| IoError(format!("line {line}: `{s}` is not a number")))
}

fn fan(idx: &[u64], faces: &mut Vec<[u64; 3]>, line: usize) -> Result<(), IoError> {
    if idx.len() < 3 {
        return Err(IoError(format!("line {line}: a face needs at least 3 vertices")));
    }
    for j in 1..idx.len() - 1 {
        faces.push([idx[0], idx[j], idx[j + 1]]);
    }
    Ok(())
}

/// Parses OFF text. Counts in the header are checked against the lines present.
pub fn read_off(text: &str) -> Result<PlyMesh, IoError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim())).filter(|(_, l)| !l.is_empty());
    let (n0, first) = lines.next().ok_or_else(|| IoError("empty file".into()))?;
    let counts_line = if first == "OFF" {
        lines.next().ok_or_else(|| IoError("no counts line".into()))?
    } else if let Some(rest) = first.strip_prefix("OFF") {
        (n0, rest.trim())
    } else {
        return Err(IoError("not an OFF file (no `OFF` header)".into()));
    };
    let c: Vec<&str> = counts_line.1.split_whitespace().collect();
    if c.len() < 2 {
        return Err(IoError(format!("line {}: `NV NF [NE]`", counts_line.0)));
    }
    let nv: u64 = c[0].parse().map_err(|_| IoError(format!("line {}: vertex count", counts_line.0)))?;
    let nf: u64 = c[1].parse().map_err(|_| IoError(format!("line {}: face count", counts_line.0)))?;
    let remaining = text.lines().count() as u64;
    if nv + nf > remaining {
        return Err(IoError(format!("header claims {nv} vertices and {nf} faces, the file has {remaining} lines")));
    }
    let mut positions = Vec::with_capacity(nv as usize);
    let mut faces = Vec::with_capacity(nf as usize);
    for _ in 0..nv {
        let (ln, l) = lines.next().ok_or_else(|| IoError("truncated: fewer vertices than the header says".into()))?;
        let w: Vec<&str> = l.split_whitespace().collect();
        if w.len() < 3 {
            return Err(IoError(format!("line {ln}: a vertex needs x y z")));
        }
        positions.push([num(w[0], ln)?, num(w[1], ln)?, num(w[2], ln)?]);
    }
    for _ in 0..nf {
        let (ln, l) = lines.next().ok_or_else(|| IoError("truncated: fewer faces than the header says".into()))?;
        let w: Vec<&str> = l.split_whitespace().collect();
        let k: usize = w.first().and_then(|s| s.parse().ok()).ok_or_else(|| IoError(format!("line {ln}: a face starts with its vertex count")))?;
        if w.len() < k + 1 {
            return Err(IoError(format!("line {ln}: face lists {} of {k} indices", w.len() - 1)));
        }
        let idx = w[1..=k].iter().map(|s| s.parse::<u64>().map_err(|_| IoError(format!("line {ln}: `{s}` is not a vertex index")))).collect::<Result<Vec<_>, _>>()?;
        fan(&idx, &mut faces, ln)?;
    }
    Ok((positions, faces))
}

/// Parses OBJ text (`v` and `f` records; `f` indices may be `v/vt/vn` and negative).
pub fn read_obj(text: &str) -> Result<PlyMesh, IoError> {
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first().copied() {
            Some("v") => {
                if w.len() < 4 {
                    return Err(IoError(format!("line {ln}: `v x y z`")));
                }
                positions.push([num(w[1], ln)?, num(w[2], ln)?, num(w[3], ln)?]);
            }
            Some("f") => {
                let mut idx = Vec::with_capacity(w.len() - 1);
                for t in &w[1..] {
                    let s = t.split('/').next().unwrap_or("");
                    let k: i64 = s.parse().map_err(|_| IoError(format!("line {ln}: `{t}` is not a vertex reference")))?;
                    let n = positions.len() as i64;
                    let abs = if k > 0 {
                        k - 1
                    } else if k < 0 {
                        n + k
                    } else {
                        -1
                    };
                    if abs < 0 || abs >= n {
                        return Err(IoError(format!("line {ln}: vertex {k} does not exist ({n} so far)")));
                    }
                    idx.push(abs as u64);
                }
                fan(&idx, &mut faces, ln)?;
            }
            _ => {}
        }
    }
    Ok((positions, faces))
}
