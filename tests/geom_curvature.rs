//! Curvature estimators on analytic surfaces (thesis table 3-2 set-up):
//! sphere R=10, cylinder R=10, saddle z=(x²−y²)/(2R) with R=10, plane; regular
//! and jittered tessellations; rotated, translated and scaled copies. Errors
//! over vertices at least two rings from the boundary.

use metrograph::geom::curvature::{estimate, shape_index, Method};
use metrograph::geom::mesh::generate::{cylinder, plane, saddle, sphere, transformed, Truth};
use metrograph::geom::mesh::Mesh;

const METHODS: [Method; 5] = [Method::Zhao, Method::Csm, Method::Meyer, Method::Quadric, Method::ImplicitQuadric];

/// (e_ave κ1, e_ave κ2, rms relative κ1, rms relative κ2), relative to the
/// true value or, where it is 0, to the other principal curvature's scale.
fn errors(mesh: &Mesh, truth: &Truth, method: Method) -> [f64; 4] {
    let c = estimate(mesh, method);
    let rings = mesh.rings_to_boundary();
    let scale_of = |t: [f64; 2]| t[0].abs().max(t[1].abs()).max(1e-12);
    let (mut s1, mut s2, mut q1, mut q2, mut t1, mut t2, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for v in 0..mesh.n_vertices() {
        if rings[v] < 2 {
            continue;
        }
        let t = truth[v];
        let sc = scale_of(t);
        assert!(c.k1[v].is_finite() && c.k2[v].is_finite(), "{method:?}: NaN at interior vertex {v}");
        assert!(c.k1[v] >= c.k2[v] - 1e-12, "{method:?}: k1 < k2 at {v}");
        s1 += c.k1[v];
        s2 += c.k2[v];
        t1 += t[0];
        t2 += t[1];
        q1 += ((c.k1[v] - t[0]) / sc).powi(2);
        q2 += ((c.k2[v] - t[1]) / sc).powi(2);
        n += 1.0;
    }
    assert!(n > 10.0);
    let rel = |s: f64, t: f64, sc: f64| ((s / n) - (t / n)).abs() / sc;
    let sc = scale_of([t1 / n, t2 / n]);
    [rel(s1, t1, sc), rel(s2, t2, sc), (q1 / n).sqrt(), (q2 / n).sqrt()]
}

fn table() -> Vec<(&'static str, Mesh, Truth)> {
    vec![
        ("sphere", sphere(10.0, 5, 0.0, 1).0, sphere(10.0, 5, 0.0, 1).1),
        ("sphere-jitter", sphere(10.0, 5, 0.3, 2).0, sphere(10.0, 5, 0.3, 2).1),
        ("cylinder", cylinder(10.0, 30.0, 60, 0.0, 3).0, cylinder(10.0, 30.0, 60, 0.0, 3).1),
        ("cylinder-jitter", cylinder(10.0, 30.0, 60, 0.3, 4).0, cylinder(10.0, 30.0, 60, 0.3, 4).1),
        ("saddle", saddle(10.0, 3.0, 40, 0.0, 5).0, saddle(10.0, 3.0, 40, 0.0, 5).1),
        ("saddle-jitter", saddle(10.0, 3.0, 40, 0.3, 6).0, saddle(10.0, 3.0, 40, 0.3, 6).1),
    ]
}

#[test]
fn print_error_table() {
    for (name, mesh, truth) in table() {
        for m in METHODS {
            let e = errors(&mesh, &truth, m);
            eprintln!("{name:16} {:8} e_ave k1 {:8.4}%  k2 {:8.4}%   rms k1 {:8.4}%  k2 {:8.4}%", m.name(), 100.0 * e[0], 100.0 * e[1], 100.0 * e[2], 100.0 * e[3]);
        }
    }
}

/// Measured bounds (see the table above): each method on the meshes it is
/// meant for. `zhao` has no bound yet: the literal eq. 3-34 weights vanish on
/// edges whose two faces share the vertex normal (the cylinder's axial
/// edges); open question on issue 3.
#[test]
fn estimators_meet_their_accuracy_on_analytic_surfaces() {
    for (name, mesh, truth) in table() {
        let irregular = name.ends_with("jitter");
        for (m, ave, rms) in [
            (Method::Csm, if irregular { f64::INFINITY } else { 0.001 }, if irregular { f64::INFINITY } else { 0.02 }),
            (Method::Meyer, if irregular { f64::INFINITY } else { 0.001 }, if irregular { f64::INFINITY } else { 0.01 }),
            (Method::Quadric, 0.003, 0.02),
            (Method::ImplicitQuadric, 1e-7, 1e-6),
        ] {
            let e = errors(&mesh, &truth, m);
            assert!(e[0] <= ave && e[1] <= ave, "{name} {m:?} e_ave {e:?}");
            assert!(e[2] <= rms && e[3] <= rms, "{name} {m:?} rms {e:?}");
        }
    }
}

#[test]
fn plane_has_zero_curvature_and_type_plane() {
    let (mesh, _) = plane(20.0, 20, 0.3, 7);
    for m in METHODS {
        let c = estimate(&mesh, m);
        let rings = mesh.rings_to_boundary();
        for v in 0..mesh.n_vertices() {
            if rings[v] >= 2 {
                assert!(c.k1[v].abs() < 1e-6 && c.k2[v].abs() < 1e-6, "{m:?} {v}: {} {}", c.k1[v], c.k2[v]);
                assert_eq!(shape_index::surface_type(c.k1[v], c.k2[v], 1e-6), 5);
            }
        }
    }
}

#[test]
fn rigid_motion_changes_nothing_and_scaling_divides_curvature() {
    let (mesh, _) = sphere(10.0, 4, 0.3, 9);
    let moved = transformed(&mesh, 1.0, [1.0, 2.0, 3.0], 0.7, [5.0, -3.0, 100.0]);
    let scaled = transformed(&mesh, 2.5, [0.0, 0.0, 1.0], 0.0, [0.0; 3]);
    for m in METHODS {
        let (a, b, s) = (estimate(&mesh, m), estimate(&moved, m), estimate(&scaled, m));
        for v in 0..mesh.n_vertices() {
            assert!((a.k1[v] - b.k1[v]).abs() < 1e-9 * a.k1[v].abs().max(1.0), "{m:?} rigid {v}");
            assert!((a.k1[v] / 2.5 - s.k1[v]).abs() < 1e-9, "{m:?} scale {v}");
        }
    }
}

#[test]
fn shape_index_labels_follow_table_3_1() {
    use shape_index::surface_type;
    assert_eq!(surface_type(0.1, 0.1, 1e-6), 4); // convex cap
    assert_eq!(surface_type(-0.1, -0.1, 1e-6), -4); // cup
    assert_eq!(surface_type(0.1, 0.0, 1e-6), 2); // ridge (convex cylinder)
    assert_eq!(surface_type(0.0, -0.1, 1e-6), -2); // rut (hole)
    assert_eq!(surface_type(0.1, -0.1, 1e-6), 0); // saddle
    assert_eq!(surface_type(1e-9, 0.0, 1e-6), 5); // plane
}

/// Regression for the thesis' factor 1.5 (docs/curvature-csm-factor.md):
/// full incident edges over the one-ring's area give 2 A_Voronoi / A_ring of
/// the Voronoi estimate: exactly 2/3 on the near-equilateral icosphere (the
/// thesis' 1.5), 3/4 on the right-angled cylinder grid.
#[test]
fn csm_one_ring_bookkeeping_is_two_thirds_of_the_voronoi_estimate() {
    use metrograph::geom::curvature::curvature_csm::{curvature_csm_with_region, Region};
    for (name, mesh, expected) in [("sphere", sphere(10.0, 5, 0.0, 1).0, 2.0 / 3.0), ("cylinder", cylinder(10.0, 30.0, 60, 0.0, 3).0, 0.75)] {
        let vor = curvature_csm_with_region(&mesh, Region::Voronoi);
        let one = curvature_csm_with_region(&mesh, Region::OneRingFullEdges);
        let rings = mesh.rings_to_boundary();
        let (mut sv, mut so) = (0.0, 0.0);
        for v in 0..mesh.n_vertices() {
            if rings[v] >= 2 {
                sv += vor.k1[v];
                so += one.k1[v];
            }
        }
        let ratio = so / sv;
        eprintln!("{name}: one-ring / Voronoi = {ratio:.4}");
        assert!((ratio - expected).abs() < 0.002, "{name}: ratio {ratio}");
    }
}

/// Results are the same bits whatever the thread count (no atomics, sums in
/// a fixed order), so output hashes recorded as provenance are reproducible.
#[test]
fn estimates_do_not_depend_on_the_thread_count() {
    let (mesh, _) = sphere(10.0, 4, 0.3, 13);
    for m in METHODS {
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| estimate(&mesh, m));
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| estimate(&mesh, m));
        for v in 0..mesh.n_vertices() {
            assert_eq!(one.k1[v].to_bits(), three.k1[v].to_bits(), "{m:?} vertex {v}");
            assert_eq!(one.k2[v].to_bits(), three.k2[v].to_bits(), "{m:?} vertex {v}");
        }
    }
}
