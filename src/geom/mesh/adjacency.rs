//! Vertex-to-vertex adjacency as flat arrays (CSR), built once from the
//! corner table for algorithms that read every one-ring many times (k-ring
//! fits): a slice per vertex instead of a corner walk per visit.

use super::{next, prev, Mesh, NONE};

/// The one-ring of every vertex (the set [`Mesh::one_ring`] gives). Memory: 4 bytes per vertex plus 4 per (directed) neighbour,
/// about 28 bytes per vertex on a closed triangle mesh.
#[derive(Debug, Clone)]
pub struct VertexAdjacency {
    /// #V + 1: neighbours of v are `neighbours[offsets[v]..offsets[v + 1]]`.
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
}

impl VertexAdjacency {
    /// Built from the faces in two sequential scans (count, fill): every
    /// corner gives its vertex the next vertex of the face; where the edge
    /// to the previous vertex is a boundary, that one too (as `one_ring`).
    /// Neighbours come in corner order, not around the fan. (Splitting the
    /// scans over threads by vertex range measured slower on 2 cores; callers
    /// overlap this with parallel work instead.)
    pub fn of(mesh: &Mesh) -> Self {
        let n = mesh.n_vertices();
        let n_corners = 3 * mesh.n_faces() as u32;
        let boundary_prev = |c: u32| mesh.opposite(next(c)) == NONE;
        let mut offsets = vec![0u32; n + 1];
        for c in 0..n_corners {
            let v = mesh.corner_vertex(c) as usize;
            offsets[v + 1] += 1 + boundary_prev(c) as u32;
        }
        for v in 0..n {
            offsets[v + 1] += offsets[v];
        }
        let mut cursor = offsets[..n].to_vec();
        let mut neighbours = vec![0u32; offsets[n] as usize];
        for c in 0..n_corners {
            let v = mesh.corner_vertex(c) as usize;
            neighbours[cursor[v] as usize] = mesh.corner_vertex(next(c));
            cursor[v] += 1;
            if boundary_prev(c) {
                neighbours[cursor[v] as usize] = mesh.corner_vertex(prev(c));
                cursor[v] += 1;
            }
        }
        VertexAdjacency { offsets, neighbours }
    }

    /// The neighbours of `v`.
    #[inline(always)]
    pub fn neighbours(&self, v: u32) -> &[u32] {
        &self.neighbours[self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize]
    }

    pub fn n_vertices(&self) -> usize {
        self.offsets.len() - 1
    }
}
