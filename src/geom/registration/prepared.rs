//! A point set made ready for registration: its points in Morton order,
//! their k-d tree, their principal frame, size and spacing, each point's
//! local shape (normal, curvatures, border flag) computed on first read,
//! and what fixes the normals' side. Owns no registration logic: the
//! stages in the sibling modules read it.

use std::sync::OnceLock;

use rayon::prelude::*;

use super::{coarse_pca, rigid, RegistrationError, MIN_MODEL_POINTS, MIN_SCENE_POINTS};
use crate::geom::kdtree::KdTree;
use crate::geom::morton_order::morton_order;
use crate::geom::point_cloud::{point_shape, LocalShape, PointCloud, PointShape, ShapeScratch};
use crate::geom::vec3::*;

/// A point set prepared for registration: k-d tree, local shape, size.
///
/// The local shape of a point is computed when it is first read
/// ([`shape_at`](Self::shape_at)): a registration reads it only on the
/// scene's samples and on the model points that get paired or matched, so
/// computing it for every point of both sets up front was most of the
/// preparation and much of it unused. The shape is a pure function of the
/// point set, so when it is computed changes nothing.
///
/// Invariant: `points` (and every per-point array: local shape, outward
/// normals) are stored in Morton order, not in the input's, so that the
/// model points a run of nearby queries reads, and the neighbours a local
/// shape reads, sit together in memory whatever order the input came in
/// (a scan's lines, or a random draw). Anything that walks a set's points
/// walks them in input order through [`input_strided`](Self::input_strided),
/// so samples, sums and results are those of the input order.
pub struct Prepared {
    /// `#P`, in Morton order (see above); index with a tree answer or
    /// through [`input_strided`](Self::input_strided).
    pub points: Vec<V3>,
    /// `#P`: position in `points` of the input's `i`-th point.
    rank: Vec<u32>,
    pub tree: KdTree,
    shape: Vec<OnceLock<PointShape>>,
    /// Largest side of the axis-aligned bounding box (l_S, l_M of eq. 4-16).
    pub size: f64,
    /// Principal frame: centroid, axes (columns, descending variance) and variances.
    pub centroid: V3,
    pub axes: [V3; 3],
    pub variances: [f64; 3],
    /// Median distance from a point to its nearest neighbour (sampled).
    pub spacing: f64,
    /// What fixes the sign of each point's normal, when the input says.
    pub facing: Facing,
}

/// A point set's principal frame (centroid, axes and variances, as
/// `coarse_pca::principal_frame`, from the points in input order: its sums
/// follow that order) and its size (`bounding_size`).
struct Frame {
    centroid: V3,
    axes: [V3; 3],
    variances: [f64; 3],
    size: f64,
}

impl Frame {
    fn of(input: &[V3]) -> Self {
        let (centroid, axes, variances) = coarse_pca::principal_frame(input);
        Frame { centroid, axes, variances, size: bounding_size(input) }
    }
}

/// What fixes the sign of a point's normal. A k-NN normal is a line; a
/// side is known only from outside the points: a closed mesh's winding, or
/// where the sensor stood. With both sets' sides known, a pose that lays a
/// scan on the model from inside the material (the pump cover's flipped
/// twin: the scan's top on the CAD's bottom face, 2–5 % of the normals
/// agreeing) is refused pair by pair.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Facing {
    /// Unknown: the normals are lines.
    #[default]
    Unknown,
    /// Per point, its outward direction (unit; a CAD mesh's face normal at
    /// each surface sample).
    Outward(Vec<V3>),
    /// A single-view scan: every point faces the sensor, which lies along
    /// this direction (unit) from the part.
    Toward(V3),
}

/// Neighbours per point for normals and curvature.
pub const SHAPE_NEIGHBOURS: usize = 16;

thread_local! {
    static SCRATCH: std::cell::RefCell<ShapeScratch> = std::cell::RefCell::new(ShapeScratch::default());
}

impl Prepared {
    /// Builds the tree; refuses clouds that cannot anchor a rotation (fewer
    /// than 6 points, coincident, collinear).
    pub fn new(cloud: &PointCloud, what: &'static str) -> Result<Self, RegistrationError> {
        Self::from_points(cloud.positions().to_vec(), what)
    }

    /// [`new`](Self::new) from finite points (a cloud's, or a subset of a
    /// prepared set's), no local shape computed yet.
    fn from_points(points: Vec<V3>, what: &'static str) -> Result<Self, RegistrationError> {
        let frame = Self::check(&points, what)?;
        let (order, stored, tree) = Self::store(&points);
        let shape = (0..points.len()).map(|_| OnceLock::new()).collect();
        Ok(Self::assemble(&points, frame, stored, inverse(&order), tree, shape))
    }

    /// The Morton order of `points` (stored position → input index), the
    /// points in it, and their tree.
    fn store(points: &[V3]) -> (Vec<u32>, Vec<V3>, KdTree) {
        let order = morton_order(points);
        let stored: Vec<V3> = order.iter().map(|&i| points[i as usize]).collect();
        let tree = KdTree::build_ordered(&stored);
        (order, stored, tree)
    }

    /// From points and their (already computed) local shape, e.g. a union
    /// of views each shaped on its own. `shape` must have one entry per point.
    pub fn with_shape(points: Vec<V3>, shape: LocalShape, what: &'static str) -> Result<Self, RegistrationError> {
        if shape.len() != points.len() {
            return Err(RegistrationError::ShapeCount { what, points: points.len(), shapes: shape.len() });
        }
        let frame = Self::check(&points, what)?;
        let (order, stored, tree) = Self::store(&points);
        let shape = order.iter().map(|&i| OnceLock::from(shape.get(i as usize))).collect();
        Ok(Self::assemble(&points, frame, stored, inverse(&order), tree, shape))
    }

    /// The positions in [`points`](Self::points) of every `step`-th point
    /// of the input (all of them for 1), in input order.
    #[inline]
    pub fn input_strided(&self, step: usize) -> impl Iterator<Item = usize> + '_ {
        self.rank.iter().step_by(step.max(1)).map(|&k| k as usize)
    }

    /// Every `step`-th point of the input, in input order.
    pub fn points_strided(&self, step: usize) -> Vec<V3> {
        self.input_strided(step).map(|k| self.points[k]).collect()
    }

    /// The same set with its side known. An `Outward` list must have one
    /// unit vector per point, a `Toward` direction must be a unit vector.
    pub fn with_facing(mut self, facing: Facing) -> Result<Self, RegistrationError> {
        let unit = |v: &V3| v.iter().all(|c| c.is_finite()) && (norm(*v) - 1.0).abs() < 1e-6;
        let ok = match &facing {
            Facing::Unknown => true,
            Facing::Outward(n) => n.len() == self.points.len() && n.iter().all(unit),
            Facing::Toward(d) => unit(d),
        };
        if !ok {
            return Err(RegistrationError::BadFacing);
        }
        // Outward normals come in input order; stored in `points`' order.
        self.facing = match facing {
            Facing::Outward(n) => {
                let mut stored = vec![[0.0; 3]; n.len()];
                for (i, &k) in self.rank.iter().enumerate() {
                    stored[k as usize] = n[i];
                }
                Facing::Outward(stored)
            }
            f => f,
        };
        Ok(self)
    }

    /// The normal of point `i` with its sign fixed by [`Facing`], or None
    /// when the side is unknown.
    #[inline]
    pub fn oriented_normal(&self, i: usize) -> Option<V3> {
        let side = match &self.facing {
            Facing::Unknown => return None,
            Facing::Outward(n) => n[i],
            Facing::Toward(d) => *d,
        };
        let n = self.shape_at(i).normal;
        Some(if dot(n, side) < 0.0 { scale(n, -1.0) } else { n })
    }

    /// The oriented normals of every `step`-th point (see
    /// [`oriented_normal`](Self::oriented_normal)), when this set's side is
    /// known and `other`'s too (otherwise no pairing can use them).
    pub fn oriented_normals_strided(&self, step: usize, other: &Prepared) -> Option<Vec<V3>> {
        let idx: Vec<usize> = self.input_strided(step).collect();
        self.oriented_normals_at(idx, other)
    }

    /// [`oriented_normals_strided`](Self::oriented_normals_strided) of the
    /// stored points `idx` (e.g. a list, or `0..n` for all), in that order.
    pub fn oriented_normals_at<I>(&self, idx: I, other: &Prepared) -> Option<Vec<V3>>
    where
        I: IntoParallelIterator<Item = usize>,
        I::Iter: IndexedParallelIterator,
    {
        if matches!(self.facing, Facing::Unknown) || matches!(other.facing, Facing::Unknown) {
            return None;
        }
        idx.into_par_iter().map(|i| self.oriented_normal(i)).collect()
    }

    /// The local shape of point `i` (computed on first use).
    #[inline]
    pub fn shape_at(&self, i: usize) -> &PointShape {
        self.shape[i].get_or_init(|| SCRATCH.with(|s| point_shape(&self.points, &self.tree, SHAPE_NEIGHBOURS, i, &mut s.borrow_mut())))
    }

    /// Every `step`-th point (input order) as a set of its own, with its
    /// own tree and local shape; the facing goes with the points.
    pub fn thinned(&self, step: usize) -> Result<Prepared, RegistrationError> {
        let step = step.max(1);
        let facing = match &self.facing {
            Facing::Outward(n) => Facing::Outward(self.input_strided(step).map(|k| n[k]).collect()),
            f => f.clone(),
        };
        Self::from_points(self.points_strided(step), "thinned model")?.with_facing(facing)
    }

    /// How many points have had their local shape computed so far.
    pub fn shapes_computed(&self) -> usize {
        self.shape.iter().filter(|c| c.get().is_some()).count()
    }

    /// The local shape of every `step`-th point of the input (all of them
    /// for 1), in input order.
    pub fn local_shape_strided(&self, step: usize) -> LocalShape {
        let idx: Vec<usize> = self.input_strided(step).collect();
        self.local_shape_at(idx)
    }

    /// The local shape of the stored points `idx` (e.g. a list, or `0..n`
    /// for all), in that order.
    pub fn local_shape_at<I>(&self, idx: I) -> LocalShape
    where
        I: IntoParallelIterator<Item = usize>,
        I::Iter: IndexedParallelIterator,
    {
        let per: Vec<PointShape> = idx.into_par_iter().map(|i| *self.shape_at(i)).collect();
        per.into_iter().collect()
    }

    /// Refuses a set that cannot anchor a rotation; else its [`Frame`],
    /// which [`assemble`](Self::assemble) keeps (computed once for both).
    fn check(points: &[V3], what: &'static str) -> Result<Frame, RegistrationError> {
        // Both roles' minimum, so that a set one point short and one three
        // short are told the same figure. A model point's tangent plane
        // needs `MIN_NEIGHBOURS` other points (`point_shape`): with fewer,
        // every point is a border point, no pair is kept, and the run ended
        // in `NoOverlap`, which misnames it. Every fit solves for six motions
        // from at least six pairs: three to five scene points ended in
        // `NoOverlap` ("the scene does not overlap the model") too.
        let min = MIN_SCENE_POINTS.max(MIN_MODEL_POINTS);
        if points.len() < min {
            return Err(RegistrationError::TooFewPoints { what, n: points.len(), min });
        }
        let frame = Frame::of(points);
        if frame.size == 0.0 {
            return Err(RegistrationError::Coincident { what });
        }
        if !(frame.variances[1] > 1e-12 * frame.variances[0]) {
            return Err(RegistrationError::Collinear { what });
        }
        Ok(frame)
    }

    /// `input`: the points in input order (for the spacing's sample, whose
    /// picks follow it), `frame` theirs ([`Frame::of`] of `input`);
    /// `points`, `rank`, `tree`, `shape`: stored as [`Prepared`] keeps them.
    fn assemble(input: &[V3], frame: Frame, points: Vec<V3>, rank: Vec<u32>, tree: KdTree, shape: Vec<OnceLock<PointShape>>) -> Self {
        let Frame { centroid, axes, variances, size } = frame;
        let spacing = median_spacing(&tree, input);
        Prepared { points, rank, tree, shape, size, centroid, axes, variances, spacing, facing: Facing::Unknown }
    }

    /// This set moved by `t` (points and normals), re-indexed.
    pub fn moved(&self, t: &rigid::Rigid) -> Prepared {
        let points: Vec<V3> = self.points.iter().map(|p| t.apply(*p)).collect();
        let shape = (0..points.len())
            .into_par_iter()
            .map(|i| {
                let mut s = *self.shape_at(i);
                s.normal = t.rotate(s.normal);
                OnceLock::from(s)
            })
            .collect();
        // (Still in Morton order of the unmoved set: as coherent.)
        let tree = KdTree::build_ordered(&points);
        let input: Vec<V3> = self.input_strided(1).map(|k| points[k]).collect();
        let mut out = Self::assemble(&input, Frame::of(&input), points, self.rank.clone(), tree, shape);
        out.facing = match &self.facing {
            Facing::Unknown => Facing::Unknown,
            Facing::Outward(n) => Facing::Outward(n.iter().map(|v| t.rotate(*v)).collect()),
            Facing::Toward(d) => Facing::Toward(t.rotate(*d)),
        };
        out
    }

    /// The point spacing, but at least 1e-12 of the set's size (the
    /// spacing is 0 when most points have many copies): the unit the coarse
    /// step's reaches are measured in. (An absolute floor of 1e-12 there
    /// was ten thousand spacings with the pump-cover views in units 1e15
    /// times larger, and gave the 180° twin.)
    pub fn spacing_floored(&self) -> f64 {
        self.spacing.max(1e-12 * self.size)
    }

    /// Whether the set is (nearly) planar: its third principal variance
    /// vanishes, so a rotation about the plane normal and sliding in the
    /// plane are only fixed by the shape inside the plane.
    pub fn is_planar(&self) -> bool {
        !(self.variances[2] > 1e-10 * self.variances[0])
    }
}

/// The inverse of a permutation of `0..n`.
fn inverse(order: &[u32]) -> Vec<u32> {
    let mut rank = vec![0u32; order.len()];
    for (k, &i) in order.iter().enumerate() {
        rank[i as usize] = k as u32;
    }
    rank
}

/// Median distance from a point of `points` to its nearest other point in
/// `tree` (built on them), over about 1,000 of them picked by a fixed
/// stride; 0 when there are none. Copies of a point do not count as its
/// nearest point: a model whose every point came three times (a triangle
/// soup's vertices, merged scans) had spacing 0, and every threshold in
/// spacings with it (its fits were "3e299 × the model's point spacing").
/// A point with more than `COPIES` copies is left out of the sample.
pub(crate) fn median_spacing(tree: &KdTree, points: &[V3]) -> f64 {
    const COPIES: usize = 7;
    let step = (points.len() / 1000).max(1);
    let mut buf = Vec::new();
    let mut nn: Vec<f64> = points
        .iter()
        .step_by(step)
        .filter_map(|p| {
            tree.nearest_k(p, COPIES + 2, &mut buf);
            buf.iter().find(|&&(_, d2)| d2 > 0.0).map(|&(_, d2)| d2.sqrt())
        })
        .collect();
    nn.sort_by(f64::total_cmp);
    nn.get(nn.len() / 2).copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stored (Morton) order is invisible: strided samples, outward
    /// normals and local shape come back in input order, for the input's
    /// points, and the tree answers index the stored points.
    #[test]
    fn prepared_set_reads_in_input_order() {
        let mut rng = crate::geom::mesh::generate::SplitMix(9);
        // A sphere's points in random order, each with its outward normal.
        let input: Vec<V3> = (0..3000).map(|_| normalize([rng.symmetric(), rng.symmetric(), rng.symmetric()])).map(|u| scale(u, 10.0)).collect();
        let outward: Vec<V3> = input.iter().map(|p| normalize(*p)).collect();
        let cloud = PointCloud::new(input.clone()).unwrap();
        let p = Prepared::new(&cloud, "scene").unwrap().with_facing(Facing::Outward(outward.clone())).unwrap();
        assert_ne!(p.points, input, "stored in Morton order, not as given");
        assert_eq!(p.points_strided(1), input);
        assert_eq!(p.points_strided(7), input.iter().step_by(7).copied().collect::<Vec<_>>());
        for (i, k) in p.input_strided(13).enumerate() {
            assert_eq!(p.points[k], input[13 * i]);
            let n = p.oriented_normal(k).unwrap();
            assert!(dot(n, outward[13 * i]) > 0.99, "point {}: normal {n:?}", 13 * i);
        }
        let tree = KdTree::build(&input);
        let shape = p.local_shape_strided(1);
        for i in (0..input.len()).step_by(101) {
            let direct = point_shape(&input, &tree, SHAPE_NEIGHBOURS, i, &mut ShapeScratch::default());
            assert_eq!(shape.get(i), direct, "point {i}");
            let (j, _) = p.tree.nearest(&input[i]);
            assert_eq!(p.points[j as usize], input[i]);
        }
    }

    /// A union of views whose shapes do not match its points is refused,
    /// not indexed past its end.
    #[test]
    fn prepared_with_a_shape_per_point_or_an_error() {
        let points: Vec<V3> = (0..50).map(|i| [i as f64, (i * i % 7) as f64, (i % 3) as f64]).collect();
        let cloud = PointCloud::new(points.clone()).unwrap();
        let shape = Prepared::new(&cloud, "views").unwrap().local_shape_strided(1);
        let mut short = shape.clone();
        short.normals.pop();
        short.kappa_max.pop();
        short.kappa_min.pop();
        short.boundary.pop();
        short.abs_shape_index.pop();
        assert_eq!(Prepared::with_shape(points.clone(), short, "views").err(), Some(RegistrationError::ShapeCount { what: "views", points: 50, shapes: 49 }));
        let p = Prepared::with_shape(points.clone(), shape.clone(), "views").unwrap();
        assert_eq!(p.local_shape_strided(1).normals, shape.normals);
    }
}
