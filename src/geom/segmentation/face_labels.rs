//! Triangle region labels from vertex labels (thesis fig. 5-12, the four
//! cases) and the dihedral-angle correction of fig. 5-13.

use std::collections::VecDeque;

use crate::geom::mesh::{Mesh, NONE};
use crate::geom::vec3::*;

/// #F labels. `vertex_label`: #V region labels; `is_edge`: #V, whether the
/// vertex is a sharp-edge / high-curvature vertex (T_H).
///
/// (a) three equal labels: that label; (b) no T_H vertex: the smallest
/// label (a smooth border rather than a zigzag); (c) T_H and T_N mixed: the
/// smallest label of the T_N vertices; (d) all T_H: the smallest label.
pub fn face_labels_from_vertices(mesh: &Mesh, vertex_label: &[u32], is_edge: &[bool]) -> Vec<u32> {
    mesh.faces()
        .iter()
        .map(|t| {
            let l = t.map(|v| vertex_label[v as usize]);
            if l[0] == l[1] && l[1] == l[2] {
                return l[0];
            }
            let normal: Vec<u32> = (0..3).filter(|&k| !is_edge[t[k] as usize]).map(|k| l[k]).collect();
            if normal.is_empty() {
                *l.iter().min().unwrap()
            } else {
                *normal.iter().min().unwrap()
            }
        })
        .collect()
}

/// Fig. 5-13: a triangle whose three vertices are T_H and whose label is an
/// edge region takes the label of an adjacent triangle (of a non-edge
/// region) whose normal is within `max_angle` radians of its own. Run as a
/// propagation, so a strip of such triangles on a plane is filled from its
/// sides; each triangle is visited a bounded number of times (linear).
///
/// `face_normals`: #F unit normals; `region_is_edge`: per label, whether it
/// is a region of T_H vertices. Returns how many triangles changed.
pub fn face_labels_dihedral_fix(mesh: &Mesh, face_normals: &[V3], vertex_is_edge: &[bool], region_is_edge: &[bool], labels: &mut [u32], max_angle: f64) -> usize {
    let all_edge = |f: usize| mesh.faces()[f].iter().all(|&v| vertex_is_edge[v as usize]);
    let pending = |f: usize, labels: &[u32]| all_edge(f) && region_is_edge[labels[f] as usize];
    let mut queue: VecDeque<u32> = (0..mesh.n_faces() as u32).filter(|&f| pending(f as usize, labels)).collect();
    let mut changed = 0;
    while let Some(f) = queue.pop_front() {
        let f = f as usize;
        if !pending(f, labels) {
            continue;
        }
        let mut best: Option<(f64, u32)> = None;
        for k in 0..3 {
            let o = mesh.opposite(3 * f as u32 + k);
            if o == NONE {
                continue;
            }
            let g = (o / 3) as usize;
            if region_is_edge[labels[g] as usize] {
                continue;
            }
            let a = angle(face_normals[f], face_normals[g]);
            if a < max_angle && best.is_none_or(|(b, _)| a < b) {
                best = Some((a, labels[g]));
            }
        }
        if let Some((_, l)) = best {
            labels[f] = l;
            changed += 1;
            for k in 0..3 {
                let o = mesh.opposite(3 * f as u32 + k);
                if o != NONE && pending((o / 3) as usize, labels) {
                    queue.push_back(o / 3);
                }
            }
        }
    }
    changed
}

/// Triangles still in an edge region after fig. 5-13 take the label of the
/// nearest typed region, by breadth-first search over edge-adjacent
/// triangles from every typed triangle at once, never across a crease
/// (`crease[c]`: the edge opposite corner c is one). A band around a
/// crease is then split at the crease; a band between two smooth faces
/// where the two fronts meet, in its middle. Triangles no typed region
/// reaches (a narrow face wholly inside crease bands, as a 10 mm plate
/// side on a 1 mm mesh) become new regions, one per crease-bounded
/// component, numbered from `n_labels`. The thesis instead leaves edge
/// regions to region merging, which gives a whole band to one side.
/// Returns (triangles changed, new regions).
pub fn face_labels_flood(mesh: &Mesh, region_is_edge: &[bool], crease: &[bool], labels: &mut [u32], n_labels: u32) -> (usize, u32) {
    let nf = mesh.n_faces();
    let mut done: Vec<bool> = (0..nf).map(|f| !region_is_edge[labels[f] as usize]).collect();
    let mut queue: VecDeque<u32> = (0..nf as u32).filter(|&f| done[f as usize]).collect();
    let mut changed = 0;
    let mut fill = |queue: &mut VecDeque<u32>, done: &mut Vec<bool>, labels: &mut [u32]| {
        while let Some(f) = queue.pop_front() {
            for k in 0..3 {
                let c = 3 * f + k;
                let o = mesh.opposite(c);
                if o == NONE || crease[c as usize] {
                    continue;
                }
                let g = (o / 3) as usize;
                if !done[g] {
                    done[g] = true;
                    labels[g] = labels[f as usize];
                    changed += 1;
                    queue.push_back(g as u32);
                }
            }
        }
    };
    fill(&mut queue, &mut done, labels);
    let mut next_label = n_labels;
    for f in 0..nf {
        if !done[f] {
            done[f] = true;
            labels[f] = next_label;
            queue.push_back(f as u32);
            fill(&mut queue, &mut done, labels);
            next_label += 1;
        }
    }
    (changed, next_label - n_labels)
}
