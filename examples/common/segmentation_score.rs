//! Scoring a segmentation against a ground-truth B-rep face per triangle,
//! shared by the segmentation examples (not an example itself: cargo only
//! builds `examples/*.rs`).

use std::collections::{BTreeMap, BTreeSet};

use metrograph::geom::mesh::Mesh;

/// Each region's majority face by area.
pub struct Score {
    /// Region → (majority face, its area in the region).
    pub majority: BTreeMap<u32, (i32, f64)>,
    pub total: f64,
}

impl Score {
    /// `face_region`: #F region labels; `truth(t)`: triangle t's true face.
    pub fn of(mesh: &Mesh, face_region: &[u32], truth: impl Fn(usize) -> i32) -> Score {
        let mut by: BTreeMap<(u32, i32), f64> = BTreeMap::new();
        let mut total = 0.0;
        for t in 0..mesh.n_faces() {
            let a = mesh.face_area(t);
            *by.entry((face_region[t], truth(t))).or_default() += a;
            total += a;
        }
        let mut majority: BTreeMap<u32, (i32, f64)> = BTreeMap::new();
        for (&(r, id), &a) in &by {
            let e = majority.entry(r).or_insert((id, a));
            if a > e.1 {
                *e = (id, a);
            }
        }
        Score { majority, total }
    }

    /// Share of the area in a region whose majority face is its own face.
    pub fn area_correct(&self) -> f64 {
        self.majority.values().map(|x| x.1).sum::<f64>() / self.total
    }

    /// How many distinct true faces are some region's majority.
    pub fn faces_found(&self) -> usize {
        self.majority.values().map(|x| x.0).collect::<BTreeSet<i32>>().len()
    }
}
