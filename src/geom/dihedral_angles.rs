//! Signed dihedral angle of every edge: the angle between the normals of
//! its two faces, positive where the surface is convex there (bends away
//! from the normals), negative where concave, NaN on a boundary edge. The
//! sharp-edge detector and the segmentation read it.

use rayon::prelude::*;

use super::mesh::{next, Mesh, NONE};
use super::normals::face_normals;
use super::vec3::*;

/// #3F angles in radians, per corner c: the edge opposite c (between the
/// face of c and the face of `mesh.opposite(c)`), so each interior edge
/// appears twice with the same value.
pub fn dihedral_angles(mesh: &Mesh) -> Vec<f64> {
    let p = mesh.positions();
    let n = face_normals(mesh);
    (0..3 * mesh.n_faces() as u32)
        .into_par_iter()
        .map(|c| {
            let o = mesh.opposite(c);
            if o == NONE {
                return f64::NAN;
            }
            let (n1, n2) = (n[(c / 3) as usize], n[(o / 3) as usize]);
            let beta = angle(n1, n2);
            // Convex when the far vertex lies below the near face.
            let on_edge = p[mesh.corner_vertex(next(c)) as usize];
            let far = p[mesh.corner_vertex(o) as usize];
            if dot(sub(far, on_edge), n1) > 0.0 {
                -beta
            } else {
                beta
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::mesh::{build_mesh, BuildOptions};

    #[test]
    fn dihedral_angles_regular_tetrahedron_and_a_flat_pair() {
        let s = 1.0 / 2f64.sqrt();
        let p = vec![[1.0, 0.0, -s], [-1.0, 0.0, -s], [0.0, 1.0, s], [0.0, -1.0, s]];
        let (mesh, _) = build_mesh(p, vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]], BuildOptions::default()).unwrap();
        let expected = (-1.0f64 / 3.0).acos(); // π − the interior angle acos(1/3)
        for a in dihedral_angles(&mesh) {
            assert!((a - expected).abs() < 1e-12, "{a} vs {expected}");
        }
        let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let (mesh, _) = build_mesh(p, vec![[0, 1, 2], [0, 2, 3]], BuildOptions::default()).unwrap();
        let a = dihedral_angles(&mesh);
        assert_eq!(a.iter().filter(|x| x.is_nan()).count(), 4, "{a:?}");
        assert!(a.iter().filter(|x| !x.is_nan()).all(|x| x.abs() < 1e-12));
    }

    #[test]
    fn dihedral_angles_sign_follows_convexity() {
        // A roof (convex) and a valley (concave), normals up.
        for (zr, sign) in [(-0.5, 1.0), (0.5, -1.0)] {
            let p = vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, zr], [-1.0, 0.0, zr]];
            let (mesh, _) = build_mesh(p, vec![[0, 2, 1], [0, 1, 3]], BuildOptions::default()).unwrap();
            let a: Vec<f64> = dihedral_angles(&mesh).into_iter().filter(|x| !x.is_nan()).collect();
            assert_eq!(a.len(), 2);
            assert!(a.iter().all(|x| x.signum() == sign && x.abs() > 0.1), "{a:?} for z = {zr}");
        }
    }
}
