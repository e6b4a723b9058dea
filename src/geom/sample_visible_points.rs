//! A laser view simulated on a triangle mesh, for tests and benchmarks:
//! area-uniform random points on the triangles that face the view
//! direction, with Gaussian range noise along it. There is no occlusion
//! test, so walls hidden behind other material are sampled too; a real
//! scanner's shadows are in the simulated scans of `tests/data/multisensor`.

use crate::geom::mesh::generate::SplitMix;
use crate::geom::sample_surface_points::AreaTable;
use crate::geom::vec3::*;

/// Unit laser direction (towards the part) of a view at azimuth `az_deg`
/// about +z from +x and elevation `el_deg` above the xy plane, as in
/// `tests/data/multisensor/pump_cover/ground_truth.json`.
pub fn view_direction(az_deg: f64, el_deg: f64) -> V3 {
    let (a, e) = (az_deg.to_radians(), el_deg.to_radians());
    [-e.cos() * a.cos(), -e.cos() * a.sin(), -e.sin()]
}

/// `n` points on the triangles of `positions` (#V × 3) / `faces` (#F × 3,
/// outward-oriented: counter-clockwise seen from outside) whose outward
/// normal makes an angle under 60° with −`direction` (the unit laser
/// direction, towards the part), each moved by noise N(0, `sigma`²) along
/// `direction`. Same frame and units as `positions`. Deterministic in
/// `seed`. Empty when no triangle faces the view (or `n` is 0).
pub fn sample_visible_points(positions: &[V3], faces: &[[u64; 3]], direction: V3, n: usize, sigma: f64, seed: u64) -> Vec<V3> {
    // Incidence under 60°: cos > 0.5.
    let table = AreaTable::new(positions, faces, |nrm, area2| -dot(nrm, direction) >= 0.5 * area2);
    if table.is_empty() {
        return Vec::new();
    }
    let mut rng = SplitMix(seed);
    let mut u = move || 0.5 * (rng.symmetric() + 1.0);
    (0..n)
        .map(|_| {
            let p = table.pick(&mut u);
            // Box–Muller.
            let g = (-2.0 * u().max(1e-300).ln()).sqrt() * (std::f64::consts::TAU * u()).cos();
            add(p, scale(direction, sigma * g))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square in z = 0 (normal +z), seen from above and from below.
    #[test]
    fn sample_visible_points_on_a_square() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let f = [[0, 1, 2], [0, 2, 3]];
        let down = [0.0, 0.0, -1.0];
        let pts = sample_visible_points(&p, &f, down, 2000, 0.0, 7);
        assert_eq!(pts.len(), 2000);
        assert!(pts.iter().all(|q| (0.0..=1.0).contains(&q[0]) && (0.0..=1.0).contains(&q[1]) && q[2] == 0.0));
        // Area-uniform: about half the points in each half of the square.
        let left = pts.iter().filter(|q| q[0] < 0.5).count();
        assert!((900..1100).contains(&left), "{left}");
        // Noise along the view direction only, with the asked σ.
        let noisy = sample_visible_points(&p, &f, down, 2000, 0.01, 7);
        let rms = (noisy.iter().map(|q| q[2] * q[2]).sum::<f64>() / 2000.0).sqrt();
        assert!((0.009..0.011).contains(&rms), "{rms}");
        // Seen from below, or at grazing incidence (70°), nothing is visible.
        assert!(sample_visible_points(&p, &f, [0.0, 0.0, 1.0], 10, 0.0, 7).is_empty());
        let grazing = [70f64.to_radians().sin(), 0.0, -70f64.to_radians().cos()];
        assert!(sample_visible_points(&p, &f, grazing, 10, 0.0, 7).is_empty());
    }

    /// The simulated pump-cover view 1 (azimuth 0°, elevation 58°) has the
    /// laser direction recorded in its ground truth.
    #[test]
    fn view_direction_matches_the_simulated_scans() {
        let d = view_direction(0.0, 58.0);
        let recorded = [-0.529919264233, 0.0, -0.848048096156];
        assert!(norm(sub(d, recorded)) < 1e-12, "{d:?}");
        let d = view_direction(120.0, 55.0);
        let recorded = [0.286788218176, -0.496731764892, -0.819152044289];
        assert!(norm(sub(d, recorded)) < 1e-12, "{d:?}");
    }
}
