//! The workpiece as planning sees it: triangles labelled with the B-rep face
//! they came from (PLY `face_id`), under a BVH. Only [`WorkpieceMesh::from_ply`]
//! makes one, so every triangle index is in range, every coordinate finite
//! and every triangle labelled.

use std::collections::HashSet;

use super::PlanError;
use crate::geom::io::ply::read_ply_with_face_label;
use crate::geom::triangle_bvh::TriangleBvh;
use crate::geom::vec3::{cross, norm, scale, sub, V3};

#[derive(Debug, Clone)]
pub struct WorkpieceMesh {
    pub source: String,
    pub sha256: String,
    /// #T triangles' corners (workpiece frame, mm).
    pub tris: Vec<[V3; 3]>,
    /// #T B-rep face id of each triangle.
    pub labels: Vec<i64>,
    /// #T unit normals (zero for degenerate triangles), outward as the file orients them.
    pub normals: Vec<V3>,
    /// #T areas (mm²).
    pub areas: Vec<f64>,
    pub lo: V3,
    pub hi: V3,
    pub bvh: TriangleBvh,
}

impl WorkpieceMesh {
    /// Reads a PLY with a per-face `face_id`.
    pub fn from_ply(source: &str, bytes: &[u8]) -> Result<Self, PlanError> {
        let bad = |m: String| PlanError::Mesh(format!("{source}: {m}"));
        let ((positions, faces), labels) = read_ply_with_face_label(bytes, Some("face_id")).map_err(|e| bad(e.0))?;
        let labels = labels.ok_or_else(|| bad("the faces carry no `face_id` property: planning needs to know which B-rep face each triangle belongs to".into()))?;
        if faces.is_empty() {
            return Err(bad("no faces".into()));
        }
        for (i, p) in positions.iter().enumerate() {
            if p.iter().any(|x| !x.is_finite()) {
                return Err(bad(format!("vertex {i} has a non-finite coordinate")));
            }
        }
        let mut tris = Vec::with_capacity(faces.len());
        for (f, t) in faces.iter().enumerate() {
            if let Some(&i) = t.iter().find(|&&i| i >= positions.len() as u64) {
                return Err(bad(format!("face {f} refers to vertex {i}, but there are only {} vertices", positions.len())));
            }
            tris.push([positions[t[0] as usize], positions[t[1] as usize], positions[t[2] as usize]]);
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for t in &tris {
            for p in t {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        let (normals, areas): (Vec<V3>, Vec<f64>) = tris
            .iter()
            .map(|t| {
                let c = cross(sub(t[1], t[0]), sub(t[2], t[0]));
                let n = norm(c);
                (if n > 0.0 { scale(c, 1.0 / n) } else { [0.0; 3] }, 0.5 * n)
            })
            .unzip();
        let bvh = TriangleBvh::new(&tris);
        Ok(WorkpieceMesh { source: source.to_owned(), sha256: crate::store::sha256_hex(bytes), tris, labels, normals, areas, lo, hi, bvh })
    }

    /// Indices of the (non-degenerate) triangles of the given B-rep faces.
    pub fn triangles_of(&self, faces: &[i64]) -> Vec<u32> {
        let set: HashSet<i64> = faces.iter().copied().collect();
        (0..self.tris.len() as u32).filter(|&i| set.contains(&self.labels[i as usize]) && self.areas[i as usize] > 0.0).collect()
    }

    pub fn centroid(&self, t: u32) -> V3 {
        let [a, b, c] = self.tris[t as usize];
        [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0, (a[2] + b[2] + c[2]) / 3.0]
    }
}
