//! The only way to make a [`Mesh`]: validate, repair what can be repaired
//! and count every repair, build the corner table.

use std::collections::HashMap;

use super::corner_table::{next, prev, Mesh, NONE};

/// What the builder changed, by count. Nothing is changed silently.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct RepairReport {
    /// Vertices merged into an earlier coincident one (welding).
    pub welded_vertices: usize,
    /// Faces dropped for repeating a vertex or having (near) zero area.
    pub degenerate_faces: usize,
    /// Faces dropped for repeating another face's vertices.
    pub duplicate_faces: usize,
    /// Faces flipped to agree with their neighbours' orientation.
    pub flipped_faces: usize,
    /// Edges shared by more than two faces (left open on every side).
    pub non_manifold_edges: usize,
    /// Edges whose two faces could not be oriented consistently (Möbius-like), left open.
    pub unorientable_edges: usize,
    /// Vertices whose faces form several fans, split into one vertex per fan.
    pub non_manifold_vertices: usize,
    /// Vertices used by no face.
    pub isolated_vertices: usize,
}

/// What is wrong with mesh input that cannot be repaired.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    #[error("vertex {vertex} has a non-finite coordinate ({value})")]
    NonFinite { vertex: usize, value: f64 },
    #[error("face {face} refers to vertex {index}, but there are only {n_vertices} vertices")]
    IndexOutOfRange { face: usize, index: u64, n_vertices: usize },
    #[error("no faces left ({0})")]
    NoFaces(String),
    #[error("{0} elements exceed the 2^32-1 metrograph supports")]
    TooLarge(usize),
    #[error(transparent)]
    Range(#[from] crate::geom::coordinate_range::RangeError),
}

/// Builder options.
#[derive(Debug, Clone, Copy, Default)]
pub struct BuildOptions {
    /// Merge vertices closer than this fraction of the bounding-box diagonal
    /// (STL is a bucket of facets); `None` keeps vertices as given.
    pub weld_relative: Option<f64>,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn bbox_diag(p: &[[f64; 3]]) -> f64 {
    let (lo, hi) = crate::geom::vec3::bounding_box(p);
    norm(sub(hi, lo))
}

/// Merges vertices within `tol` of each other (grid hashing, 27 cells).
fn weld(positions: &[[f64; 3]], tol: f64) -> (Vec<[f64; 3]>, Vec<u32>, usize) {
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut out: Vec<[f64; 3]> = Vec::new();
    let mut remap = Vec::with_capacity(positions.len());
    let key = |p: [f64; 3]| [(p[0] / tol).floor() as i64, (p[1] / tol).floor() as i64, (p[2] / tol).floor() as i64];
    let mut merged = 0;
    for &p in positions {
        let k = key(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for &i in list {
                            if norm(sub(out[i as usize], p)) <= tol {
                                found = Some(i);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        match found {
            Some(i) => {
                remap.push(i);
                merged += 1;
            }
            None => {
                let i = out.len() as u32;
                out.push(p);
                grid.entry(k).or_default().push(i);
                remap.push(i);
            }
        }
    }
    (out, remap, merged)
}

/// Calls `f` with each run of corners facing the same undirected edge
/// (`edges` sorted by (lo, hi)): one corner on the boundary, two for a
/// manifold edge, more for a non-manifold one.
fn for_each_edge(edges: &[(u32, u32, u32)], mut f: impl FnMut(&[(u32, u32, u32)])) {
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        f(&edges[i..j]);
        i = j;
    }
}

/// Validates and repairs `positions` (#V × 3) and `faces` (#F × 3 vertex
/// indices, counter-clockwise) into a [`Mesh`], with the count of every repair.
pub fn build_mesh(positions: Vec<[f64; 3]>, faces: Vec<[u64; 3]>, options: BuildOptions) -> Result<(Mesh, RepairReport), MeshError> {
    let mut report = RepairReport::default();
    if positions.len() >= NONE as usize {
        return Err(MeshError::TooLarge(positions.len()));
    }
    if faces.len() * 3 >= NONE as usize {
        return Err(MeshError::TooLarge(faces.len()));
    }
    for (i, p) in positions.iter().enumerate() {
        for &x in p {
            if !x.is_finite() {
                return Err(MeshError::NonFinite { vertex: i, value: x });
            }
        }
    }
    crate::geom::coordinate_range::check_coordinate_range(&positions)?;
    for (f, face) in faces.iter().enumerate() {
        for &i in face {
            if i >= positions.len() as u64 {
                return Err(MeshError::IndexOutOfRange { face: f, index: i, n_vertices: positions.len() });
            }
        }
    }
    let diag = bbox_diag(&positions);
    let (mut positions, remap) = match options.weld_relative {
        Some(rel) if diag > 0.0 => {
            let (p, r, merged) = weld(&positions, rel * diag);
            report.welded_vertices = merged;
            (p, Some(r))
        }
        _ => (positions, None),
    };
    let map = |i: u64| -> u32 { remap.as_ref().map_or(i as u32, |r| r[i as usize]) };

    // Degenerate and duplicate faces.
    let area_eps = (diag * 1e-12).powi(2);
    let n_input_faces = faces.len();
    let mut kept: Vec<[u32; 3]> = Vec::with_capacity(faces.len());
    for f in &faces {
        let t = [map(f[0]), map(f[1]), map(f[2])];
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            report.degenerate_faces += 1;
            continue;
        }
        let (a, b, c) = (positions[t[0] as usize], positions[t[1] as usize], positions[t[2] as usize]);
        if norm(cross(sub(b, a), sub(c, a))) <= area_eps {
            report.degenerate_faces += 1;
            continue;
        }
        kept.push(t);
    }
    drop(faces);
    // Duplicates (same vertices, any order): sort sorted-vertex keys, keep the first.
    let mut keys: Vec<([u32; 3], u32)> = kept
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let mut k = *t;
            k.sort_unstable();
            (k, i as u32)
        })
        .collect();
    keys.sort_unstable();
    let mut duplicate = vec![false; kept.len()];
    for w in keys.windows(2) {
        if w[0].0 == w[1].0 {
            duplicate[w[1].1 as usize] = true;
        }
    }
    drop(keys);
    let mut i = 0;
    kept.retain(|_| {
        let d = duplicate[i];
        i += 1;
        if d {
            report.duplicate_faces += 1;
        }
        !d
    });
    if kept.is_empty() {
        return Err(MeshError::NoFaces(format!("{} degenerate and {} duplicate faces dropped of {}", report.degenerate_faces, report.duplicate_faces, n_input_faces)));
    }
    let mut faces = kept;

    // Undirected edges: (lo, hi, corner opposite the edge), sorted.
    let edge_list = |faces: &[[u32; 3]]| {
        let mut e: Vec<(u32, u32, u32)> = Vec::with_capacity(faces.len() * 3);
        for (f, t) in faces.iter().enumerate() {
            for k in 0..3u32 {
                let (a, b) = (t[((k + 1) % 3) as usize], t[((k + 2) % 3) as usize]);
                e.push((a.min(b), a.max(b), 3 * f as u32 + k));
            }
        }
        e.sort_unstable();
        e
    };
    let corner_dir = |faces: &[[u32; 3]], c: u32| -> (u32, u32) {
        let t = faces[(c / 3) as usize];
        let k = c % 3;
        (t[((k + 1) % 3) as usize], t[((k + 2) % 3) as usize])
    };

    // Orient consistently: breadth-first over manifold edges, flipping a face
    // whose shared edge runs the same way as its neighbour's.
    // pair[c]: the corner across c's edge when exactly two faces share it.
    let edges = edge_list(&faces);
    let mut pair = vec![NONE; faces.len() * 3];
    for_each_edge(&edges, |group| match group {
        [a, b] => {
            pair[a.2 as usize] = b.2;
            pair[b.2 as usize] = a.2;
        }
        [_] => {}
        _ => report.non_manifold_edges += 1,
    });
    drop(edges);
    let mut flipped = vec![false; faces.len()];
    let mut visited = vec![false; faces.len()];
    let mut queue = std::collections::VecDeque::new();
    for seed in 0..faces.len() {
        if visited[seed] {
            continue;
        }
        visited[seed] = true;
        queue.push_back(seed);
        while let Some(f) = queue.pop_front() {
            for k in 0..3u32 {
                let cf = 3 * f as u32 + k;
                let cg = pair[cf as usize];
                if cg == NONE || visited[(cg / 3) as usize] {
                    continue;
                }
                let g = (cg / 3) as usize;
                let (a1, b1) = corner_dir(&faces, cf);
                let (a2, b2) = corner_dir(&faces, cg);
                // g must run the shared edge against f's final direction:
                // flip g when its direction equals f's (after f's own flip).
                let same_as_f = if flipped[f] { a1 == b2 && b1 == a2 } else { a1 == a2 && b1 == b2 };
                flipped[g] = same_as_f;
                visited[g] = true;
                queue.push_back(g);
            }
        }
    }
    drop(pair);
    for (f, t) in faces.iter_mut().enumerate() {
        if flipped[f] {
            t.swap(1, 2);
            report.flipped_faces += 1;
        }
    }
    // Keep the majority orientation per mesh: if more than half were flipped,
    // flip everything back (the seed's orientation was the odd one out).
    if report.flipped_faces * 2 > faces.len() {
        for t in faces.iter_mut() {
            t.swap(1, 2);
        }
        report.flipped_faces = faces.len() - report.flipped_faces;
    }

    // Corner table on the oriented faces.
    let edges = edge_list(&faces);
    let mut opposite = vec![NONE; faces.len() * 3];
    for_each_edge(&edges, |group| {
        if let [a, b] = group {
            let (c1, c2) = (a.2, b.2);
            let (a1, b1) = corner_dir(&faces, c1);
            let (a2, b2) = corner_dir(&faces, c2);
            if a1 == b2 && b1 == a2 {
                opposite[c1 as usize] = c2;
                opposite[c2 as usize] = c1;
            } else {
                report.unorientable_edges += 1;
            }
        }
    });

    // Fans: split vertices with several fans, then pick each fan's start.
    let n_v = positions.len();
    // Corners of each vertex, as one flat array with offsets (no Vec per vertex).
    let mut offsets = vec![0u32; n_v + 1];
    for t in &faces {
        for &v in t {
            offsets[v as usize + 1] += 1;
        }
    }
    for v in 0..n_v {
        offsets[v + 1] += offsets[v];
    }
    let mut fill = offsets.clone();
    let mut flat = vec![0u32; faces.len() * 3];
    for (f, t) in faces.iter().enumerate() {
        for k in 0..3 {
            let v = t[k] as usize;
            flat[fill[v] as usize] = 3 * f as u32 + k as u32;
            fill[v] += 1;
        }
    }
    drop(fill);
    let mut vertex_corner = vec![NONE; n_v];
    let mut assigned = vec![false; faces.len() * 3];
    for v in 0..n_v {
        let corners = &flat[offsets[v] as usize..offsets[v + 1] as usize];
        if corners.is_empty() {
            report.isolated_vertices += 1;
            continue;
        }
        let mut first_fan = true;
        for &c0 in corners {
            if assigned[c0 as usize] {
                continue;
            }
            // Walk clockwise to the fan start (or all the way round).
            let mut start = c0;
            loop {
                let o = opposite[prev(start) as usize];
                if o == NONE {
                    break;
                }
                let p = prev(o);
                if p == c0 {
                    break;
                }
                start = p;
            }
            // Collect the fan counter-clockwise.
            let mut fan = Vec::new();
            let mut c = start;
            loop {
                fan.push(c);
                let o = opposite[next(c) as usize];
                if o == NONE {
                    break;
                }
                let nc = next(o);
                if nc == start {
                    break;
                }
                c = nc;
            }
            let target = if first_fan {
                v as u32
            } else {
                let nv = positions.len() as u32;
                positions.push(positions[v]);
                vertex_corner.push(NONE);
                nv
            };
            for &fc in &fan {
                assigned[fc as usize] = true;
                faces[(fc / 3) as usize][(fc % 3) as usize] = target;
            }
            vertex_corner[target as usize] = start;
            if !first_fan {
                report.non_manifold_vertices += 1;
            }
            first_fan = false;
        }
    }
    if positions.len() >= NONE as usize {
        return Err(MeshError::TooLarge(positions.len()));
    }
    Ok((Mesh { positions, faces, opposite, vertex_corner }, report))
}
