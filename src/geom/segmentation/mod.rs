//! Shape-index segmentation (thesis chapter 5): per-vertex surface types,
//! sharp-edge detection by curvedness, cluster refining, connected-region
//! labelling, triangle labels and region merging. One file per step:
//! - [`edges_curvedness`]: eq. 5-5, 5-6;
//! - [`edges_dihedral`]: creases by dihedral angle and the band the curvature fit smears (ours);
//! - [`cluster_refine`]: eq. 5-7 to 5-11;
//! - [`regions_connected`]: section 5.6.1, by union-find (linear, not the thesis' O(n²));
//! - [`face_labels`]: fig. 5-12, the dihedral correction of fig. 5-13, and a flood fill of what
//!   is left of edge bands from the typed regions (ours);
//! - [`region_merge`]: eq. 5-12 to 5-17, by a priority queue.
//!
//! It reads a mesh and its curvatures and returns arrays; fitting the
//! regions is [`super::fit`]'s job, naming them against nominal features is
//! [`super::recognition`]'s. Nothing here knows about files or RDF.

pub mod cluster_refine;
pub mod edges_curvedness;
pub mod edges_dihedral;
pub mod face_labels;
pub mod region_merge;
pub mod regions_connected;

use crate::geom::curvature::shape_index::{default_plane_curvedness, surface_type};
use crate::geom::curvature::Curvatures;
use crate::geom::mesh::{Mesh, VertexAdjacency};
use crate::geom::normals::face_normals;

pub use region_merge::{MergeReport, RegionType, Stop};

/// Per-vertex class of a sharp-edge / high-curvature vertex (T_H), convex.
pub const EDGE_CONVEX: i32 = 6;
/// … and concave. Types −4…5 are table 3-1's.
pub const EDGE_CONCAVE: i32 = -6;

/// Segmentation parameters (recorded with every run).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Params {
    /// c_t of eq. 5-1: curvedness below which a vertex is planar, 1/length.
    /// None: [`default_plane_curvedness`] of the mesh.
    pub plane_curvedness: Option<f64>,
    /// δ of eq. 5-6; None: no curvedness edges (the default, see below).
    pub edge_delta: Option<f64>,
    /// Map curvedness to [0, 1] before eq. 5-5 (section 5.5.1).
    pub edge_normalised: bool,
    /// Neighbours of one non-planar type join a region only if their
    /// curvedness differs by at most this factor (ours). None: by type alone.
    pub curvedness_ratio: Option<f64>,
    /// Cluster-refining iterations at most.
    pub max_refine_iterations: usize,
    /// Fig. 5-13's dihedral-angle threshold, radians.
    pub dihedral_threshold: f64,
    /// A mesh edge bent by more than this (radians) is a crease; None: curvedness only (the thesis).
    pub crease_angle: Option<f64>,
    /// Vertices within this many rings of a crease are edge vertices too
    /// (the curvature estimator's neighbourhood: 2 for the default).
    pub crease_rings: usize,
    /// Fill edge bands from the typed regions before merging (else the
    /// thesis: merging absorbs them).
    pub flood_edges: bool,
    pub stop: Stop,
    /// Merge edge regions left at the stop into their best neighbour.
    pub absorb_edges: bool,
    /// Regions of fewer triangles are merged into a neighbour after the stop.
    pub min_region_faces: usize,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            plane_curvedness: None,
            edge_delta: None,
            curvedness_ratio: Some(2.0),
            edge_normalised: true,
            max_refine_iterations: 20,
            dihedral_threshold: 1e-4,
            crease_angle: Some(20f64.to_radians()),
            crease_rings: 2,
            flood_edges: true,
            stop: Stop::Threshold(0.5),
            absorb_edges: false,
            min_region_faces: 20,
        }
    }
}

/// One region of the result.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Region {
    /// The value of the per-face `region` label.
    pub id: u32,
    /// −4…5 (table 3-1), or None for a region of edge vertices only.
    pub surface_type: RegionType,
    /// Total area of its triangles, length².
    pub area: f64,
    pub faces: usize,
}

/// The result: per-vertex and per-face arrays beside the mesh.
#[derive(Debug, Clone)]
pub struct Segmentation {
    /// #V surface types from the curvatures (eq. 5-1, 5-4), before refining;
    /// `i32::MIN` where the curvature is not finite.
    pub vertex_type_initial: Vec<i32>,
    /// #V after edge detection and refining: −4…5, [`EDGE_CONVEX`] or [`EDGE_CONCAVE`].
    pub vertex_type: Vec<i32>,
    /// #V connected-region labels before merging.
    pub vertex_region: Vec<u32>,
    /// #F final region labels, 0..regions.len(), by decreasing area.
    pub face_region: Vec<u32>,
    pub regions: Vec<Region>,
    pub report: Report,
}

/// Counts along the way, for the run record.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    pub plane_curvedness: f64,
    pub non_finite_curvatures: usize,
    pub edge_vertices: usize,
    pub refine_iterations: usize,
    pub connected_regions: usize,
    pub dihedral_fixes: usize,
    /// Triangles given a typed region by the flood fill.
    pub flooded: usize,
    /// Crease-bounded patches no typed region reached, made regions of their own.
    pub crease_patches: u32,
    pub merge: MergeReport,
}

/// Why a mesh cannot be segmented.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SegmentError {
    #[error("the curvature arrays have {got} vertices, the mesh {expected}")]
    Mismatch { expected: usize, got: usize },
    #[error("the mesh has no faces")]
    Empty,
    #[error("no vertex has a finite curvature ({0} vertices): nothing to classify")]
    NoFiniteCurvature(usize),
}

/// A caller's veto on merging two regions, given their triangles and surface types.
pub type MergeTest<'a> = &'a (dyn Fn(&[u32], RegionType, &[u32], RegionType) -> bool + Sync);

/// Runs the whole chapter-5 pipeline, merging on D_ij alone (the thesis).
pub fn segment(mesh: &Mesh, curv: &Curvatures, params: &Params) -> Result<Segmentation, SegmentError> {
    segment_with(mesh, curv, params, None)
}

/// As [`segment`], with a geometric test that may refuse a merge.
pub fn segment_with(mesh: &Mesh, curv: &Curvatures, params: &Params, accept: Option<MergeTest<'_>>) -> Result<Segmentation, SegmentError> {
    let nv = mesh.n_vertices();
    if curv.k1.len() != nv || curv.k2.len() != nv {
        return Err(SegmentError::Mismatch { expected: nv, got: curv.k1.len().min(curv.k2.len()) });
    }
    if mesh.n_faces() == 0 {
        return Err(SegmentError::Empty);
    }
    let non_finite = (0..nv).filter(|&v| !(curv.k1[v].is_finite() && curv.k2[v].is_finite())).count();
    if non_finite == nv {
        return Err(SegmentError::NoFiniteCurvature(nv));
    }
    let plane = params.plane_curvedness.unwrap_or_else(|| default_plane_curvedness(mesh.bbox_diagonal()));
    let initial: Vec<i32> = (0..nv).map(|v| surface_type(curv.k1[v], curv.k2[v], plane)).collect();

    // 1–2: sharp edges and high curvature (eq. 5-5, 5-6).
    let mut edges = match params.edge_delta {
        Some(delta) => edges_curvedness::edges_curvedness(&curv.k1, &curv.k2, delta, params.edge_normalised),
        None => vec![None; nv],
    };
    let adj = VertexAdjacency::of(mesh);
    let mut crease = vec![false; 3 * mesh.n_faces()];
    if let Some(angle) = params.crease_angle {
        let dihedral = crate::geom::dihedral_angles::dihedral_angles(mesh);
        for (c, a) in crease.iter_mut().zip(&dihedral) {
            *c = a.abs() > angle;
        }
        let creases = edges_dihedral::edges_dihedral(mesh, &adj, &dihedral, angle, params.crease_rings);
        for (e, c) in edges.iter_mut().zip(creases) {
            if e.is_none() {
                *e = c;
            }
        }
    }
    let is_edge: Vec<bool> = edges.iter().map(Option::is_some).collect();

    // 3: cluster refining of the other vertices.
    let mut types: Vec<i32> = initial.iter().map(|&t| if t == i32::MIN { 0 } else { t }).collect();
    let refine_iterations = cluster_refine::cluster_refine(&adj, &is_edge, &mut types, params.max_refine_iterations);
    for (v, e) in edges.iter().enumerate() {
        if let Some(convex) = e {
            types[v] = if *convex { EDGE_CONVEX } else { EDGE_CONCAVE };
        }
    }

    // 4: connected regions over one-rings of one class.
    let (vertex_region, n_connected) = match params.curvedness_ratio {
        None => regions_connected::regions_connected(&adj, &types),
        Some(ratio) => {
            let c: Vec<f64> = (0..nv).map(|v| crate::geom::curvature::shape_index::curvedness(curv.k1[v], curv.k2[v])).collect();
            regions_connected::regions_connected_by(&adj, &types, |u, v| {
                let t = types[u as usize];
                if t == cluster_refine::PLANE || t == EDGE_CONVEX || t == EDGE_CONCAVE {
                    return true;
                }
                let (a, b) = (c[u as usize], c[v as usize]);
                a.max(b) <= ratio * a.min(b)
            })
        }
    };
    let mut region_type: Vec<RegionType> = vec![None; n_connected];
    for v in 0..nv {
        let t = types[v];
        region_type[vertex_region[v] as usize] = if t == EDGE_CONVEX || t == EDGE_CONCAVE { None } else { Some(t) };
    }

    // 5: triangle labels, fig. 5-12 and 5-13.
    let mut face_region = face_labels::face_labels_from_vertices(mesh, &vertex_region, &is_edge);
    let normals = face_normals(mesh);
    let region_is_edge: Vec<bool> = region_type.iter().map(Option::is_none).collect();
    let dihedral_fixes = face_labels::face_labels_dihedral_fix(mesh, &normals, &is_edge, &region_is_edge, &mut face_region, params.dihedral_threshold);
    let (flooded, crease_patches) = if params.flood_edges { face_labels::face_labels_flood(mesh, &region_is_edge, &crease, &mut face_region, n_connected as u32) } else { (0, 0) };
    region_type.extend(std::iter::repeat_n(None, crease_patches as usize));
    let mut used = vec![u32::MAX; region_type.len()];

    // Regions that lost every triangle to their neighbours drop out here:
    // compact the labels that faces still carry.
    let mut compact_types = Vec::new();
    for l in face_region.iter_mut() {
        if used[*l as usize] == u32::MAX {
            used[*l as usize] = compact_types.len() as u32;
            compact_types.push(region_type[*l as usize]);
        }
        *l = used[*l as usize];
    }

    // 6: merging.
    let face_area: Vec<f64> = (0..mesh.n_faces()).map(|f| mesh.face_area(f)).collect();
    let (final_types, merge) = region_merge::region_merge(mesh, &mut face_region, &compact_types, &face_area, params.stop, params.absorb_edges, params.min_region_faces, accept);
    let mut regions: Vec<Region> = final_types.iter().enumerate().map(|(i, &t)| Region { id: i as u32, surface_type: t, area: 0.0, faces: 0 }).collect();
    for (f, &l) in face_region.iter().enumerate() {
        regions[l as usize].area += face_area[f];
        regions[l as usize].faces += 1;
    }
    let report = Report { plane_curvedness: plane, non_finite_curvatures: non_finite, edge_vertices: is_edge.iter().filter(|&&e| e).count(), refine_iterations, connected_regions: n_connected, dihedral_fixes, flooded, crease_patches, merge };
    Ok(Segmentation { vertex_type_initial: initial, vertex_type: types, vertex_region, face_region, regions, report })
}
