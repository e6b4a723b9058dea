//! A validated triangle mesh with corner-table connectivity.
//!
//! Corner `c = 3 f + k` is vertex `k` of face `f`. `opposite[c]` is the
//! corner facing the same edge from the neighbouring face (the edge opposite
//! a corner is the one not touching it), or `NONE` on the boundary. With
//! `next(c) = 3 f + (k + 1) % 3`, one-ring, boundary, opposite-face and edge
//! queries are all O(1) per step. A `Mesh` exists only as made by
//! [`super::builder::build_mesh`], which guarantees: indices in range,
//! finite coordinates, no degenerate or duplicate faces, every edge shared
//! by at most two faces with opposite orientation, and `vertex_corner[v]`
//! the start of `v`'s fan (a corner whose `prev` edge is on the boundary,
//! for boundary vertices), so downstream code never re-checks.

/// No opposite corner: the edge is on the boundary.
pub const NONE: u32 = u32::MAX;

/// A manifold, consistently oriented triangle mesh (possibly with boundary).
#[derive(Debug, Clone)]
pub struct Mesh {
    /// #V positions, in the input's units and frame.
    pub(crate) positions: Vec<[f64; 3]>,
    /// #F faces, counter-clockwise seen from outside.
    pub(crate) faces: Vec<[u32; 3]>,
    /// #3F: the opposite corner of each corner, or [`NONE`].
    pub(crate) opposite: Vec<u32>,
    /// #V: a corner at each vertex (start of its fan); [`NONE`] if isolated.
    pub(crate) vertex_corner: Vec<u32>,
}

#[inline]
pub fn next(c: u32) -> u32 {
    if c % 3 == 2 {
        c - 2
    } else {
        c + 1
    }
}

#[inline]
pub fn prev(c: u32) -> u32 {
    if c.is_multiple_of(3) {
        c + 2
    } else {
        c - 1
    }
}

impl Mesh {
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }
    /// The vertex at corner `c`.
    #[inline]
    pub fn corner_vertex(&self, c: u32) -> u32 {
        self.faces[(c / 3) as usize][(c % 3) as usize]
    }
    #[inline]
    pub fn opposite(&self, c: u32) -> u32 {
        self.opposite[c as usize]
    }

    /// Corners around vertex `v`, one per incident face, in order
    /// (counter-clockwise). Starts at the fan start, so a boundary vertex's
    /// walk covers all its faces.
    pub fn corners_around(&self, v: u32) -> CornerFan<'_> {
        let start = self.vertex_corner[v as usize];
        CornerFan { mesh: self, start, current: start, done: start == NONE }
    }

    /// Whether `v` lies on the boundary.
    pub fn is_boundary_vertex(&self, v: u32) -> bool {
        let c = self.vertex_corner[v as usize];
        // The fan starts at the corner whose edge (v, next vertex) is on the boundary.
        c == NONE || self.opposite[prev(c) as usize] == NONE
    }

    /// Neighbour vertices of `v` (the one-ring), counter-clockwise; for a
    /// boundary vertex the last one closes the open fan.
    pub fn one_ring(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        let mut last = NONE;
        for c in self.corners_around(v) {
            out.push(self.corner_vertex(next(c)));
            last = c;
        }
        if last != NONE && self.opposite[next(last) as usize] == NONE {
            out.push(self.corner_vertex(prev(last)));
        }
    }

    /// Per vertex, its distance in rings to the boundary (0 on the
    /// boundary; `u32::MAX` on a closed component).
    pub fn rings_to_boundary(&self) -> Vec<u32> {
        let mut dist = vec![u32::MAX; self.n_vertices()];
        let mut queue = std::collections::VecDeque::new();
        for v in 0..self.n_vertices() as u32 {
            if self.vertex_corner[v as usize] != NONE && self.is_boundary_vertex(v) {
                dist[v as usize] = 0;
                queue.push_back(v);
            }
        }
        let mut ring = Vec::new();
        while let Some(v) = queue.pop_front() {
            self.one_ring(v, &mut ring);
            for &w in &ring {
                if dist[w as usize] == u32::MAX {
                    dist[w as usize] = dist[v as usize] + 1;
                    queue.push_back(w);
                }
            }
        }
        dist
    }

    /// The area of face `f`, in the input's length unit squared.
    pub fn face_area(&self, f: usize) -> f64 {
        use crate::geom::vec3::{cross, norm, sub};
        let [a, b, c] = self.faces[f].map(|v| self.positions[v as usize]);
        0.5 * norm(cross(sub(b, a), sub(c, a)))
    }

    /// Whether every edge has two faces (no boundary): the mesh encloses a volume.
    pub fn is_closed(&self) -> bool {
        (0..self.n_vertices() as u32).all(|v| !self.is_boundary_vertex(v))
    }

    /// The signed volume enclosed, by the faces' winding (positive when
    /// they are counter-clockwise seen from outside, i.e. their normals
    /// point outward); meaningful for a closed mesh only. Input length
    /// unit cubed; summed about the centroid of the vertices, so that a
    /// part far from the origin loses no digits.
    pub fn signed_volume(&self) -> f64 {
        use crate::geom::vec3::{cross, dot, scale, sub};
        let n = self.positions.len().max(1) as f64;
        let c = scale(self.positions.iter().fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]), 1.0 / n);
        self.faces
            .iter()
            .map(|f| {
                let [a, b, d] = f.map(|v| sub(self.positions[v as usize], c));
                dot(a, cross(b, d))
            })
            .sum::<f64>()
            / 6.0
    }

    /// Axis-aligned bounding box diagonal length.
    pub fn bbox_diagonal(&self) -> f64 {
        let (lo, hi) = crate::geom::vec3::bounding_box(&self.positions);
        ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
    }
}

/// Iterator over the corners of a vertex fan.
pub struct CornerFan<'a> {
    mesh: &'a Mesh,
    start: u32,
    current: u32,
    done: bool,
}

impl Iterator for CornerFan<'_> {
    type Item = u32;
    fn next(&mut self) -> Option<u32> {
        if self.done {
            return None;
        }
        let c = self.current;
        // Swing counter-clockwise across the edge (prev vertex, v): the
        // corner facing it is opposite next(c); its next corner is at v.
        let o = self.mesh.opposite[next(c) as usize];
        if o == NONE {
            self.done = true;
        } else {
            let nc = next(o);
            if nc == self.start {
                self.done = true;
            }
            self.current = nc;
        }
        Some(c)
    }
}
