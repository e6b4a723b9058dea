//! Whether a planar scene (probe points on one face, a scan of a flat
//! plate) lies on a plane of the model, and which other planes of the
//! model parallel to it it would fit as well: a planar scene leaves its
//! spin and slides in that plane to where the face ends, and cannot tell
//! one parallel face from another, so a registration names both instead of
//! a confident pose. Reads a finished pose; changes nothing.

use rayon::prelude::*;

use super::{rigid, undetermined_motions, undetermined_note, Prepared, Undetermined, MIN_SCENE_POINTS};
use crate::geom::vec3::*;

/// A scene thinner than this (its third principal variance over its
/// first, 1 % of its extent at 1e-4) is planar for
/// [`planar_scene_on_a_plane`].
const PLANAR_SCENE: f64 = 1e-4;
/// The share of a planar scene's points (of those within reach of the
/// model) whose nearest model point's normal is within 5° of the scene's
/// plane normal, for it to lie on a plane of the model: a majority. 80
/// probe points on the pump cover's bottom face have 74 of 80 so onto its
/// CAD mesh, but onto scan views 1 and 2, which do not see that face, 17
/// of 22 and 12 of 17 (the face they were put on ends within a few
/// spacings of most of them, where the k-NN normals blend with the walls'),
/// and 80 on a plate's top face 71 of 80: under the 90 % this was first,
/// each was a confident pose 93°, 180° and 180° off. A planar scene across
/// curved or inclined model surfaces (a laser sheet's profile over a part)
/// has the model's normals across its plane: none.
const ON_A_PLANE: f64 = 0.5;
const PARALLEL_COS: f64 = 0.996_194_698; // cos 5°
/// Model points sampled to find the model's planes parallel to a planar
/// scene's, and the fewest of them (with a normal within 5° of the
/// scene's) that make a plane.
const PLANE_SAMPLE: usize = 8000;
const MIN_PLANE_SAMPLES: usize = 20;
/// At most this many of those planes are named, the best fitting first.
const MAX_OTHER_PLANES: usize = 3;

/// A planar scene lying on a plane of the model ([`planar_scene_on_a_plane`]).
pub(super) struct PlanarScene {
    /// Its spin and slides in that plane.
    pub(super) free: Vec<Undetermined>,
    /// Its share within reach of the model at the pose.
    share: f64,
    /// The model's other planes parallel to it that it also fits: (offset
    /// along `normal`, its share within reach when moved there).
    others: Vec<(f64, f64)>,
    normal: V3,
}

/// When the planar scene `s`, at the pose `t`, lies on a plane of the
/// model `m` (judged on its points within `reach` of a model point): its
/// spin and slides in that plane, which nothing but where the model's face
/// ends can fix, and the model's other planes parallel to it where it fits
/// as well. Why not the normal matrix alone: the pairs near the face's
/// rim pair with model points whose k-NN normals blend with the
/// neighbouring walls', and a handful of those reads as the in-plane
/// position known (80 probe points on the pump cover's bottom face onto its
/// CAD mesh: no flat direction and an uncertainty of 0.0128 mm, while they
/// could slide by millimetres on the face). The noise test does not help:
/// the blend is the same from sample to sample, not noise, and probe points
/// are too sparse for it. Why the other planes: nothing in a planar set
/// tells one face from another of the same outline (a plate's top from
/// its bottom, the holes going through both: a scan of the top alone was
/// put on the bottom, 10 mm off along the normal, which none of the free
/// motions names). A planar scene on curved model surfaces (a laser
/// profile across a cylinder) has the model's normals across its plane,
/// and is left alone.
pub(super) fn planar_scene_on_a_plane(s: &Prepared, m: &Prepared, t: &rigid::Rigid, reach: f64) -> Option<PlanarScene> {
    if !(s.variances[2] <= PLANAR_SCENE * s.variances[0]) {
        return None;
    }
    let normal = normalize(t.rotate(s.axes[2]));
    let step = (s.points.len() / 2000).max(1);
    let idx: Vec<usize> = s.input_strided(step).collect();
    // Over the points on the model (within `reach`): the others, off a
    // scan model's edge, pair with nothing of the plane they lie on.
    let reach2 = reach * reach;
    let (near, on) = idx
        .par_iter()
        .map(|&i| match m.tree.nearest_within(&t.apply(s.points[i]), reach2) {
            Some((j, _)) => (1usize, usize::from(dot(m.shape_at(j as usize).normal, normal).abs() >= PARALLEL_COS)),
            None => (0, 0),
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if near < MIN_SCENE_POINTS || (on as f64) < ON_A_PLANE * near as f64 {
        return None;
    }
    let share = near as f64 / idx.len() as f64;
    let centre = t.apply(s.centroid);
    // The model's planes parallel to the scene's: runs of the offsets of
    // its points with a parallel normal, no two consecutive farther apart
    // than `reach`, each tried by moving the scene onto its median.
    let mstep = (m.points.len() / PLANE_SAMPLE).max(1);
    let midx: Vec<usize> = (0..m.points.len()).step_by(mstep).collect();
    let mut offsets: Vec<f64> = midx.par_iter().filter(|&&j| dot(m.shape_at(j).normal, normal).abs() >= PARALLEL_COS).map(|&j| dot(sub(m.points[j], centre), normal)).collect();
    offsets.sort_by(f64::total_cmp);
    let mut planes: Vec<f64> = Vec::new();
    let mut start = 0;
    for k in 1..=offsets.len() {
        if k == offsets.len() || offsets[k] - offsets[k - 1] > reach {
            let run = &offsets[start..k];
            let mid = run[run.len() / 2];
            if run.len() >= MIN_PLANE_SAMPLES && mid.abs() > 2.0 * reach {
                planes.push(mid);
            }
            start = k;
        }
    }
    let share_at = |d: f64| {
        let shift = scale(normal, d);
        let n = idx.par_iter().filter(|&&i| m.tree.nearest_within(&add(t.apply(s.points[i]), shift), reach2).is_some()).count();
        n as f64 / idx.len() as f64
    };
    // As well: within a tenth of the pose's own share.
    let mut others: Vec<(f64, f64)> = planes.into_iter().map(|d| (d, share_at(d))).filter(|&(_, sh)| sh >= 0.9 * share).collect();
    // The best few (a part with many parallel faces would list them all).
    others.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.abs().total_cmp(&b.0.abs())));
    others.truncate(MAX_OTHER_PLANES);
    let free = undetermined_motions::in_plane_motions(normal, t.rotate(s.axes[0]), t.rotate(s.axes[1]), centre);
    Some(PlanarScene { free, share, others, normal })
}

/// The note of a planar scene on a plane of the model: its free motions
/// and, when the model has other planes parallel to it that it fits as
/// well, where (`length`: the model's size, for the digits).
pub(super) fn planar_scene_note(p: &PlanarScene, length: f64) -> Option<String> {
    let mut what = undetermined_note(&p.free, length)? + " (the scene is planar and lies on a plane of the model: only where that face ends fixes them, and nothing in a planar scene tells that face from another it fits)";
    if !p.others.is_empty() {
        let n = undetermined_motions::signed(p.normal);
        let sign = dot(n, p.normal).signum();
        let digits = undetermined_motions::digits_for(length);
        let offsets: Vec<String> = p.others.iter().map(|&(d, _)| undetermined_motions::fixed(sign * d, digits)).collect();
        let shares: Vec<String> = p.others.iter().map(|&(_, sh)| format!("{:.0} %", 100.0 * sh)).collect();
        let planes = if p.others.len() == 1 { "another plane" } else { "other planes" };
        what += &format!("; it fits as well on {planes} of the model parallel to it, {} along {}: {} of it within reach there, {:.0} % here", offsets.join(" and "), undetermined_motions::direction_text(n), shares.join(" and "), 100.0 * p.share);
    }
    Some(what)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The planar scene's note: its free motions, then the other planes it
    /// fits, offsets signed along the printed normal (flipped to have its
    /// largest component positive), one or several.
    #[test]
    fn planar_scene_note_names_the_other_planes_along_the_printed_normal() {
        let down = [0.0, 0.0, -1.0];
        let planar = |others: Vec<(f64, f64)>| PlanarScene { free: undetermined_motions::in_plane_motions(down, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 5.0]), share: 0.8, others, normal: down };
        let none = planar_scene_note(&planar(vec![]), 100.0).unwrap();
        assert!(none.starts_with("3 motions are not determined by the data") && none.ends_with("nothing in a planar scene tells that face from another it fits)"), "{none}");
        // 10 along −z is −10 along the printed +z.
        let one = planar_scene_note(&planar(vec![(10.0, 0.8)]), 100.0).unwrap();
        assert!(one.ends_with("; it fits as well on another plane of the model parallel to it, -10.00 along [0.0000, 0.0000, 1.0000]: 80 % of it within reach there, 80 % here"), "{one}");
        let two = planar_scene_note(&planar(vec![(10.0, 0.8), (-20.0, 0.75)]), 100.0).unwrap();
        assert!(two.ends_with("; it fits as well on other planes of the model parallel to it, -10.00 and 20.00 along [0.0000, 0.0000, 1.0000]: 80 % and 75 % of it within reach there, 80 % here"), "{two}");
    }
}
