//! The thesis' estimator (eq. 3-33, 3-34): the Cohen-Steiner–Morvan tensor
//! over the mixed Voronoi region, each edge weighted by λ_e, the angle
//! between the vertex normal (A/d² weights) and the edge normal (mean of its
//! two face normals), normalised over the vertex's edges. The thesis
//! normalises the weights to sum 1 and says the convergence stays that of
//! Cohen-Steiner's; we read that as weights averaging 1 (λ_e = k θ_e / Σθ for
//! k edges), the only reading that keeps the tensor's scale.

use super::Curvatures;
use crate::geom::mesh::Mesh;

/// Zhao curvatures of every vertex.
pub fn curvature_zhao(mesh: &Mesh) -> Curvatures {
    super::curvature_csm::tensor_curvatures(mesh, true)
}
