//! The fine step onto a part's nominal surfaces: the analytic faces of its
//! CAD model (planes, spheres, cylinders, cones, tori), as a metrology
//! lab's best fit to nominal does it. Each measured point is paired with
//! the surface it lies on and its residual is its signed orthogonal
//! distance to that surface, so the fit sees the exact geometry instead of
//! samples or tangent planes, whose edge and curvature errors bias every
//! sample-based pairing (docs/registration.md, *The translation bias*).
//!
//! Which surface a point lies on comes from dense samples of the CAD mesh,
//! each labelled with its triangle's B-rep face: of the faces among the
//! point's nearest samples, the one it is closest to. Far from edges that
//! is its own face; within a noise width of an edge both faces pass through
//! the point, so either is right.
//!
//! Knows nothing of files or JSON: the caller gives the samples, their
//! labels and the surfaces.

use rayon::prelude::*;

use super::icp::{flat_directions, normal_matrix_directions};
use super::pose_covariance::{pose_covariance, PoseCovariance};
use super::rigid::{fit_point_to_plane, Rigid};
use super::undetermined_motions::{undetermined_motions, Undetermined};
use super::{median_spacing, RegistrationError};
use crate::geom::fit::Primitive;
use crate::geom::kdtree::KdTree;
use crate::geom::sample_surface_points::sample_surface_points_with_triangles;
use crate::geom::vec3::*;

/// A part's nominal surfaces with the labelled samples that say where each
/// one is bounded. Only [`NominalSurfaces::new`] makes one, so every label
/// names a surface and every sample is finite.
pub struct NominalSurfaces {
    /// `#S` samples on the part's surface (model frame, input units).
    samples: Vec<V3>,
    /// `#S`: index in `surfaces` of the surface each sample lies on, or
    /// `NONE` on a face without one (a free-form face: its points pair
    /// with nothing rather than with a neighbouring face's extension).
    labels: Vec<u32>,
    surfaces: Vec<Primitive>,
    tree: KdTree,
    /// Median distance from a sample to its nearest other sample (sampled).
    spacing: f64,
    /// Largest side of the samples' bounding box.
    size: f64,
}

/// The label of a sample on a face without a nominal surface.
const NONE: u32 = u32::MAX;

/// Why nominal surfaces cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NominalError {
    #[error("{samples} surface samples but {labels} labels: one label per sample is needed")]
    LabelCount { samples: usize, labels: usize },
    #[error("sample {sample} is labelled with surface {label}, but there are only {surfaces} surfaces")]
    UnknownSurface { sample: usize, label: usize, surfaces: usize },
    #[error("surface sample {0} is not finite")]
    NotFinite(usize),
    #[error("{0} surface samples; at least 3 are needed")]
    TooFewSamples(usize),
    #[error("surface {0} is not finite")]
    BadSurface(usize),
    #[error("{triangles} triangles but {labels} face labels: one label per triangle is needed")]
    TriangleLabels { triangles: usize, labels: usize },
    #[error("two nominal surfaces have the face label {0}")]
    DuplicateLabel(i64),
    #[error("no triangle of the mesh carries the label of a nominal surface: the labels and the surfaces do not belong together")]
    NoneLabelled,
}

impl NominalSurfaces {
    /// Largest side of the samples' bounding box (input units).
    pub fn size(&self) -> f64 {
        self.size
    }

    /// From a CAD mesh whose triangles carry a face label (`positions` #V × 3,
    /// `faces` #F × 3, `face_labels` #F, e.g. PLY `face_id`) and the nominal
    /// surfaces keyed by that label: `n` area-uniform samples (seeded as
    /// [`sample_surface_points_with_triangles`]), each on its triangle's
    /// surface, or on none where a label has no surface. Also returns how
    /// many samples lie on no surface.
    pub fn from_labelled_mesh(positions: &[V3], faces: &[[u64; 3]], face_labels: &[i64], surfaces: &[(i64, Primitive)], n: usize, seed: u64) -> Result<(Self, usize), NominalError> {
        if faces.len() != face_labels.len() {
            return Err(NominalError::TriangleLabels { triangles: faces.len(), labels: face_labels.len() });
        }
        let mut index = std::collections::HashMap::new();
        for (k, (label, _)) in surfaces.iter().enumerate() {
            if index.insert(*label, k).is_some() {
                return Err(NominalError::DuplicateLabel(*label));
            }
        }
        let (samples, tri) = sample_surface_points_with_triangles(positions, faces, n, seed);
        let labels: Vec<Option<usize>> = tri.iter().map(|&t| index.get(&face_labels[t]).copied()).collect();
        let without = labels.iter().filter(|l| l.is_none()).count();
        if without == labels.len() {
            return Err(NominalError::NoneLabelled);
        }
        let primitives = surfaces.iter().map(|(_, p)| *p).collect();
        Ok((Self::new(samples, labels, primitives)?, without))
    }

    /// From `samples` (#S × 3) on the part's surface, `labels` (#S: the index
    /// in `surfaces` of the surface each lies on, None on a face without
    /// one) and the surfaces.
    pub fn new(samples: Vec<V3>, labels: Vec<Option<usize>>, surfaces: Vec<Primitive>) -> Result<Self, NominalError> {
        if samples.len() != labels.len() {
            return Err(NominalError::LabelCount { samples: samples.len(), labels: labels.len() });
        }
        if samples.len() < 3 {
            return Err(NominalError::TooFewSamples(samples.len()));
        }
        if let Some(i) = samples.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(NominalError::NotFinite(i));
        }
        // A surface whose distance is NaN everywhere would pair nothing and
        // say nothing; refuse it by its parameters (a point is enough: the
        // distance is finite wherever its parameters are).
        for (k, s) in surfaces.iter().enumerate() {
            if !s.distance(samples[0]).is_finite() {
                return Err(NominalError::BadSurface(k));
            }
        }
        let mut packed = Vec::with_capacity(labels.len());
        for (i, &l) in labels.iter().enumerate() {
            match l.map(u32::try_from) {
                None => packed.push(NONE),
                Some(Ok(v)) if v != NONE && (v as usize) < surfaces.len() => packed.push(v),
                Some(_) => return Err(NominalError::UnknownSurface { sample: i, label: l.unwrap_or_default(), surfaces: surfaces.len() }),
            }
        }
        let tree = KdTree::build(&samples);
        let (spacing, size) = (median_spacing(&tree, &samples), bounding_size(&samples));
        Ok(NominalSurfaces { samples, labels: packed, surfaces, tree, spacing, size })
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Median distance between neighbouring samples.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// The surface `q` lies on: among the labels of its `k` nearest samples
    /// (none within `near`: None), the surface of the smallest |distance|,
    /// with that signed distance and its gradient.
    fn pair(&self, q: V3, k: usize, near2: f64, buf: &mut Vec<(u32, f64)>) -> Option<(u32, f64, V3)> {
        self.tree.nearest_k(&q, k, buf);
        if !buf.first().is_some_and(|&(_, d2)| d2 <= near2) {
            return None;
        }
        let mut best: Option<(u32, f64, V3)> = None;
        for (i, &(s, _)) in buf.iter().enumerate() {
            let label = self.labels[s as usize];
            if label == NONE || buf[..i].iter().any(|&(t, _)| self.labels[t as usize] == label) {
                continue;
            }
            let Some((d, n)) = self.surfaces[label as usize].distance_and_gradient(q) else { continue };
            if best.is_none_or(|(_, b, _)| d.abs() < b.abs()) {
                best = Some((label, d, n));
            }
        }
        best
    }
}

/// Settings of [`refine_onto_nominal`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NominalParams {
    pub max_iterations: usize,
    /// Nearest samples whose surfaces a point chooses from.
    pub candidates: usize,
    /// A point with no sample within this many sample spacings is off the
    /// part (a fixture, a stray reflection) and is not paired.
    pub near_spacings: f64,
    /// After the first pairing, pairs beyond this many times the last rmse
    /// are dropped (a symmetric cut: it trims outliers without biasing
    /// Gaussian noise).
    pub cut: f64,
}

impl Default for NominalParams {
    fn default() -> Self {
        NominalParams { max_iterations: 50, candidates: 6, near_spacings: 3.0, cut: 3.0 }
    }
}

/// The outcome of [`refine_onto_nominal`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct NominalFit {
    /// Maps scene coordinates into the model (CAD) frame.
    pub transform: Rigid,
    /// RMS signed distance of the kept points to their surfaces (input units).
    pub rmse: f64,
    pub pairs: usize,
    pub iterations: usize,
    /// How many of the surfaces hold at least one kept point.
    pub surfaces: usize,
    /// The flattest direction of the final normal matrix (unit (ω·L, t))
    /// and its eigenvalue over the largest.
    pub flattest: Option<([f64; 6], f64)>,
    /// The motions of its eigenvalues below `icp::FLAT_SHARE` of the
    /// largest: what the surfaces leave undetermined.
    pub undetermined: Vec<Undetermined>,
    /// None when a motion is undetermined.
    pub covariance: Option<PoseCovariance>,
}

/// Moves `scene` (#P × 3, scene frame) from the pose `init` (scene → model,
/// near the truth: a registration's result) to the least-squares fit of
/// its points' orthogonal distances to `nominal`'s surfaces (Gauss–Newton
/// on the linearised motion, each point re-paired every iteration). Stops
/// when a step moves no point by more than 1e-9 of the part's size.
pub fn refine_onto_nominal(scene: &[V3], nominal: &NominalSurfaces, init: Rigid, p: &NominalParams) -> Result<NominalFit, RegistrationError> {
    if scene.len() < 7 {
        return Err(RegistrationError::TooFewPoints { what: "scene", n: scene.len(), min: 7 });
    }
    let near2 = (p.near_spacings * nominal.spacing).powi(2);
    let size = nominal.size.max(1e-300);
    let k = p.candidates.max(1);
    // The pairs at pose `t` with |distance| within `reach`: moved points,
    // their feet on the surfaces, the surfaces' normals there, and labels.
    let pairs_at = |t: &Rigid, reach: f64| -> (Vec<V3>, Vec<V3>, Vec<V3>, Vec<u32>) {
        let found: Vec<(V3, f64, V3, u32)> = scene
            .par_iter()
            .map_init(Vec::new, |buf, s| {
                let q = t.apply(*s);
                let (label, d, n) = nominal.pair(q, k, near2, buf)?;
                (d.abs() <= reach).then_some((q, d, n, label))
            })
            .flatten()
            .collect();
        let mut out = (Vec::with_capacity(found.len()), Vec::with_capacity(found.len()), Vec::with_capacity(found.len()), Vec::with_capacity(found.len()));
        for (q, d, n, label) in found {
            out.0.push(q);
            out.1.push(sub(q, scale(n, d)));
            out.2.push(n);
            out.3.push(label);
        }
        out
    };
    let rms = |src: &[V3], dst: &[V3]| (src.iter().zip(dst).map(|(a, b)| dot(sub(*a, *b), sub(*a, *b))).sum::<f64>() / src.len().max(1) as f64).sqrt();
    let mut t = init;
    // The first pairing reaches as far as the samples do.
    let mut reach = p.near_spacings * nominal.spacing;
    let mut iterations = 0;
    for _ in 0..p.max_iterations {
        let (src, dst, normals, _) = pairs_at(&t, reach);
        if src.len() < 7 {
            return Err(RegistrationError::NoOverlap);
        }
        iterations += 1;
        reach = (p.cut * rms(&src, &dst)).max(1e-12 * size);
        let (step, _) = fit_point_to_plane(&src, &dst, &normals, size).ok_or(RegistrationError::Degenerate)?;
        t = step.after(&t);
        // The step's largest displacement over the paired points' extent.
        let moved = src.iter().map(|q| norm(sub(step.apply(*q), *q))).fold(0.0, f64::max);
        if moved <= 1e-9 * size {
            break;
        }
    }
    let (src, dst, normals, labels) = pairs_at(&t, reach);
    if src.len() < 7 {
        return Err(RegistrationError::NoOverlap);
    }
    let rmse = rms(&src, &dst);
    let (flattest, undetermined) = match fit_point_to_plane(&src, &dst, &normals, size) {
        Some((_, m)) => {
            let directions = normal_matrix_directions(&m);
            (Some(directions[0]), undetermined_motions(&flat_directions(&directions), crate::geom::fit::centroid(&src), size))
        }
        None => (None, Vec::new()),
    };
    let covariance = undetermined.is_empty().then(|| pose_covariance(&src, &dst, &normals)).flatten();
    let mut used = vec![false; nominal.surfaces.len()];
    for l in labels {
        used[l as usize] = true;
    }
    Ok(NominalFit { transform: t, rmse, pairs: src.len(), iterations, surfaces: used.iter().filter(|&&u| u).count(), flattest, undetermined, covariance })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::mesh::generate::SplitMix;

    /// A box [0, a] × [0, b] × [0, c] as six planes, with `n` samples per
    /// face (labelled) and its outward normals.
    fn box_surfaces(dims: V3, n: usize, seed: u64) -> (Vec<V3>, Vec<Option<usize>>, Vec<Primitive>) {
        let mut rng = SplitMix(seed);
        let mut u = move || 0.5 * (rng.symmetric() + 1.0);
        let (mut samples, mut labels, mut planes) = (Vec::new(), Vec::new(), Vec::new());
        for axis in 0..3 {
            for side in [0.0, 1.0] {
                let mut normal = [0.0; 3];
                normal[axis] = if side == 0.0 { -1.0 } else { 1.0 };
                let mut point = [0.0; 3];
                point[axis] = side * dims[axis];
                for _ in 0..n {
                    let mut q = [u() * dims[0], u() * dims[1], u() * dims[2]];
                    q[axis] = point[axis];
                    samples.push(q);
                    labels.push(Some(planes.len()));
                }
                planes.push(Primitive::Plane { point, normal });
            }
        }
        (samples, labels, planes)
    }

    /// The box's measurement: 3,000 points a face on five faces (not the
    /// bottom), noise σ 0.005 along each face's normal, and with `strays`
    /// every 20th point of the box's (the bottom's included in the count)
    /// pushed 0.05–0.2 further out along its face's normal.
    fn measured_box(dims: V3, seed: u64, strays: bool) -> Vec<V3> {
        let (pts, plabels, _) = box_surfaces(dims, 3000, 2);
        let mut rng = SplitMix(seed);
        let mut measured = Vec::new();
        for (k, (p, &l)) in pts.iter().zip(&plabels).enumerate() {
            if l == Some(4) {
                continue;
            }
            let mut q = *p;
            let (axis, outward) = (l.unwrap_or(0) / 2, if l.unwrap_or(0) % 2 == 0 { -1.0 } else { 1.0 });
            let g = (0..12).map(|_| 0.5 * (rng.symmetric() + 1.0)).sum::<f64>() - 6.0;
            q[axis] += 0.005 * g;
            if strays && k % 20 == 0 {
                q[axis] += outward * (0.05 + 0.075 * (rng.symmetric() + 1.0));
            }
            measured.push(q);
        }
        measured
    }

    /// `measured` (part frame) as a scene in a frame of its own, the true
    /// scene → part motion, and a start 0.3° and 0.2–0.25 length units off it.
    fn in_own_frame_off_by_a_little(measured: &[V3]) -> (Vec<V3>, Rigid, Rigid) {
        let truth = Rigid { t: [5.0, -3.0, 2.0], ..Rigid::rotation([1.0, 2.0, 0.5], 0.4) };
        let scene = measured.iter().map(|p| truth.inverse().apply(*p)).collect();
        let mut start = Rigid::rotation([0.3, -0.2, 0.9], 0.3f64.to_radians()).after(&truth);
        start.t = add(start.t, [0.2, -0.1, 0.15]);
        (scene, truth, start)
    }

    /// How far `found` is from `truth`: degrees, and the translation error
    /// at the centroid of `on` (part frame).
    fn pose_error(found: &Rigid, truth: &Rigid, on: &[V3]) -> (f64, f64) {
        let err = found.after(&truth.inverse());
        let c = crate::geom::fit::centroid(on);
        (err.angle_deg(), norm(sub(err.apply(c), c)))
    }

    /// A box measured on five faces with noise along the normals, moved
    /// off by 0.3° and 0.2 length units, comes back to the truth within its
    /// noise (check: rotation error in degrees, translation error at the
    /// points' centroid, both against bounds).
    #[test]
    fn refine_onto_nominal_recovers_a_box() {
        let dims = [40.0, 30.0, 20.0];
        let (samples, labels, planes) = box_surfaces(dims, 20_000, 1);
        let nominal = NominalSurfaces::new(samples, labels, planes).unwrap();
        let measured = measured_box(dims, 3, false);
        let (scene, truth, start) = in_own_frame_off_by_a_little(&measured);
        let fit = refine_onto_nominal(&scene, &nominal, start, &NominalParams::default()).unwrap();
        let (deg, shift) = pose_error(&fit.transform, &truth, &measured);
        assert!(deg < 2e-3 && shift < 1e-3, "{deg}° {shift}");
        assert!((fit.rmse - 0.005).abs() < 0.001, "rmse {}", fit.rmse);
        // Five faces measured; points within a noise width of the bottom's
        // edges may take the bottom's plane, which passes through them too.
        assert!((5..=6).contains(&fit.surfaces), "{}", fit.surfaces);
        assert!(fit.undetermined.is_empty(), "{:?}", fit.undetermined);
        assert!(fit.covariance.is_some());
    }

    /// Strays do not pull the fit: 5 % of the points 0.05–0.2 length units
    /// off their faces (reflections, dust), and a fixture block beside the
    /// part, leave the pose within the noise-only bounds of the test above.
    #[test]
    fn refine_onto_nominal_ignores_strays_and_a_fixture() {
        let dims = [40.0, 30.0, 20.0];
        let (samples, labels, planes) = box_surfaces(dims, 20_000, 1);
        let nominal = NominalSurfaces::new(samples, labels, planes).unwrap();
        let mut measured = measured_box(dims, 5, true);
        // The fixture: a block 2 units below the part's bottom face, which
        // was not measured; more than 3 sample spacings from any sample.
        measured.extend((0..2000).map(|i| [(i % 50) as f64 * 0.8, (i / 50) as f64 * 0.75, -2.0]));
        let (scene, truth, start) = in_own_frame_off_by_a_little(&measured);
        let fit = refine_onto_nominal(&scene, &nominal, start, &NominalParams::default()).unwrap();
        let on_part = &measured[..measured.len() - 2000];
        let (deg, shift) = pose_error(&fit.transform, &truth, on_part);
        assert!(deg < 2e-3 && shift < 1e-3, "{deg}° {shift}");
        // Neither the fixture nor the far strays are among the kept pairs.
        assert!(fit.pairs < on_part.len() * 96 / 100, "{} of {}", fit.pairs, on_part.len());
        assert!(fit.rmse < 0.007, "rmse {}", fit.rmse);
        // Without the cut the strays stay in and the rmse shows them.
        let uncut = refine_onto_nominal(&scene, &nominal, start, &NominalParams { cut: f64::INFINITY, ..NominalParams::default() }).unwrap();
        assert!(uncut.rmse > 3.0 * fit.rmse, "uncut rmse {}", uncut.rmse);
    }

    /// One face alone leaves its in-plane slide and spin undetermined: the
    /// fit says so (three flat directions) and reports no covariance.
    #[test]
    fn refine_onto_nominal_on_one_plane_reports_the_free_motions() {
        let dims = [40.0, 30.0, 20.0];
        let (samples, labels, planes) = box_surfaces(dims, 20_000, 1);
        let nominal = NominalSurfaces::new(samples, labels, planes).unwrap();
        let scene: Vec<V3> = (0..2000).map(|i| [5.0 + (i % 40) as f64 * 0.5, 5.0 + (i / 40) as f64 * 0.4, 20.0]).collect();
        let fit = refine_onto_nominal(&scene, &nominal, Rigid::IDENTITY, &NominalParams::default()).unwrap();
        assert_eq!(fit.undetermined.len(), 3, "{:?}", fit.undetermined);
        assert!(fit.covariance.is_none());
        assert!(fit.rmse < 1e-9);
    }

    #[test]
    fn nominal_surfaces_refuse_bad_labels_and_samples() {
        let plane = Primitive::Plane { point: [0.0; 3], normal: [0.0, 0.0, 1.0] };
        let pts = vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let check = |samples: Vec<V3>, labels: Vec<Option<usize>>, surfaces: Vec<Primitive>, expected: NominalError| {
            assert_eq!(NominalSurfaces::new(samples, labels, surfaces).err(), Some(expected));
        };
        let on = |l: &[usize]| l.iter().map(|&k| Some(k)).collect::<Vec<_>>();
        check(pts.clone(), on(&[0, 0]), vec![plane], NominalError::LabelCount { samples: 3, labels: 2 });
        check(pts.clone(), on(&[0, 1, 0]), vec![plane], NominalError::UnknownSurface { sample: 1, label: 1, surfaces: 1 });
        check(vec![[0.0; 3], [f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]], on(&[0, 0, 0]), vec![plane], NominalError::NotFinite(1));
        check(pts[..2].to_vec(), on(&[0, 0]), vec![plane], NominalError::TooFewSamples(2));
        let bad = Primitive::Sphere { center: [f64::NAN, 0.0, 0.0], radius: 1.0 };
        check(pts, on(&[0, 0, 0]), vec![plane, bad], NominalError::BadSurface(1));
        // Mesh labels: one per triangle, one surface per label, and some
        // triangle on a surface.
        let (p, f) = ([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[0u64, 1, 2]]);
        let from = |labels: &[i64], surfaces: &[(i64, Primitive)]| NominalSurfaces::from_labelled_mesh(&p, &f, labels, surfaces, 100, 1).err();
        assert_eq!(from(&[], &[(0, plane)]), Some(NominalError::TriangleLabels { triangles: 1, labels: 0 }));
        assert_eq!(from(&[0], &[(0, plane), (0, plane)]), Some(NominalError::DuplicateLabel(0)));
        assert_eq!(from(&[7], &[(0, plane)]), Some(NominalError::NoneLabelled));
        assert_eq!(from(&[0], &[(0, plane)]), None);
        // A scene off the part pairs nothing.
        let nominal = NominalSurfaces::new(vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]], on(&[0; 4]), vec![plane]).unwrap();
        let far: Vec<V3> = (0..10).map(|i| [100.0 + i as f64, 0.0, 0.0]).collect();
        assert_eq!(refine_onto_nominal(&far, &nominal, Rigid::IDENTITY, &NominalParams::default()).err(), Some(RegistrationError::NoOverlap));
    }
}
