//! Connected-region labelling (thesis section 5.6.1): vertices joined
//! through one-ring neighbours of the same class get one label.
//!
//! The thesis relabels by searching the whole mesh whenever two labels meet
//! (case (c)), which is O(n²) (about 4,000 s for 928,840 vertices, its
//! table 5-4). The partition it produces is exactly the connected
//! components of the graph "same class and one-ring neighbours", so here a
//! union-find with path halving and union by size gives it in near-linear
//! time. Labels are then numbered in order of each component's lowest
//! vertex, as the thesis' "minimum label" rule would number them.

use crate::geom::mesh::VertexAdjacency;

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[parent[x as usize] as usize];
        parent[x as usize] = p;
        x = p;
    }
    x
}

/// #V compact labels 0..n and n. `class`: #V, any integer per vertex;
/// neighbours join only when their classes are equal.
pub fn regions_connected(adj: &VertexAdjacency, class: &[i32]) -> (Vec<u32>, usize) {
    regions_connected_by(adj, class, |_, _| true)
}

/// As [`regions_connected`], joining two same-class neighbours only where
/// `join(u, v)` also holds.
pub fn regions_connected_by(adj: &VertexAdjacency, class: &[i32], join: impl Fn(u32, u32) -> bool) -> (Vec<u32>, usize) {
    let n = class.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut size = vec![1u32; n];
    for v in 0..n as u32 {
        for &u in adj.neighbours(v) {
            if u <= v || class[u as usize] != class[v as usize] || !join(u, v) {
                continue;
            }
            let (a, b) = (find(&mut parent, v), find(&mut parent, u));
            if a == b {
                continue;
            }
            let (big, small) = if size[a as usize] >= size[b as usize] { (a, b) } else { (b, a) };
            parent[small as usize] = big;
            size[big as usize] += size[small as usize];
        }
    }
    let mut label = vec![u32::MAX; n];
    let mut root_label = vec![u32::MAX; n];
    let mut count = 0u32;
    for v in 0..n as u32 {
        let r = find(&mut parent, v) as usize;
        if root_label[r] == u32::MAX {
            root_label[r] = count;
            count += 1;
        }
        label[v as usize] = root_label[r];
    }
    (label, count as usize)
}
