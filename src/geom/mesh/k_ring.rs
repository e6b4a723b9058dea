//! The k-ring of a vertex: every vertex within k edges, by breadth-first
//! levels over the vertex adjacency. Used by the fitting estimators, a million
//! times per scan, so membership is a generation-stamped mark per vertex
//! (O(1), no sorting, no clearing between calls).

use super::VertexAdjacency;

/// Reusable buffers for [`k_ring`], one per worker task: #V marks (4 bytes
/// per vertex; callers bound the number of tasks, e.g. rayon's
/// `with_min_len`).
#[derive(Debug, Default)]
pub struct KRingScratch {
    mark: Vec<u32>,
    generation: u32,
}

impl KRingScratch {
    /// Starts a new query: afterwards no vertex is marked.
    fn begin(&mut self, n_vertices: usize) {
        if self.mark.len() != n_vertices {
            self.mark = vec![0; n_vertices];
            self.generation = 0;
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.generation = 1;
        }
    }

    /// Marks `w`; false if it already was.
    #[inline(always)]
    fn insert(&mut self, w: u32) -> bool {
        let m = &mut self.mark[w as usize];
        if *m == self.generation {
            false
        } else {
            *m = self.generation;
            true
        }
    }
}

/// The vertices within `k` rings of `v`, without `v`, nearest rings first,
/// into `out`. Where that gives fewer than `min_points`, one more ring is
/// added (once): boundary corners and sparse fans then still get a solvable
/// fit.
pub fn k_ring(adj: &VertexAdjacency, v: u32, k: usize, min_points: usize, s: &mut KRingScratch, out: &mut Vec<u32>) {
    out.clear();
    s.begin(adj.n_vertices());
    s.insert(v);
    let (mut start, mut level) = (0usize, 0usize);
    // The frontier of the current level is out[start..] (for level 0, v).
    while level < k || (level == k && out.len() < min_points) {
        let end = out.len();
        if level == 0 {
            for &w in adj.neighbours(v) {
                if s.insert(w) {
                    out.push(w);
                }
            }
        } else {
            for i in start..end {
                let u = out[i];
                for &w in adj.neighbours(u) {
                    if s.insert(w) {
                        out.push(w);
                    }
                }
            }
        }
        if out.len() == end {
            break;
        }
        start = if level == 0 { 0 } else { end };
        level += 1;
    }
}
