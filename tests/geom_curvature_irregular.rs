//! Curvature on irregular and sliver-laden tessellations (issue 3, the
//! "harder set"): random Delaunay samplings of a sphere, a cylinder, a saddle
//! and a plane, and anisotropic grids with randomly spaced rows (aspect up to
//! ~15:1, the long thin triangles of CAD exports). Vertices lie exactly on
//! the surface; only the connectivity is hard. Errors over vertices at least
//! two rings from the boundary.
//!
//! Truths are written here independently of `generate.rs` (the saddle from
//! H = (x² − y²)/(2R³W^{3/2}), K = −1/(R²W²), W = 1 + (x² + y²)/R²).

use metrograph::geom::curvature::{estimate, Method};
use metrograph::geom::mesh::generate::SplitMix;
use metrograph::geom::mesh::{build_mesh, BuildOptions, Mesh};
use spade::{DelaunayTriangulation, Point2, Triangulation};

const R: f64 = 10.0;

type Place = fn(f64, f64) -> ([f64; 3], [f64; 2]);

fn sphere_from_stereographic(u: f64, v: f64) -> ([f64; 3], [f64; 2]) {
    // Inverse stereographic projection from the north pole: the planar
    // Delaunay triangulation of the projected points is the spherical one
    // (circles map to circles), minus a cap around the pole. x is mirrored
    // so that counter-clockwise parameter triangles face outwards.
    let d = 1.0 + u * u + v * v;
    ([-R * 2.0 * u / d, R * 2.0 * v / d, R * (u * u + v * v - 1.0) / d], [1.0 / R, 1.0 / R])
}
fn cylinder_unrolled(u: f64, v: f64) -> ([f64; 3], [f64; 2]) {
    let a = u / R;
    ([R * a.cos(), R * a.sin(), v], [1.0 / R, 0.0])
}
fn saddle(x: f64, y: f64) -> ([f64; 3], [f64; 2]) {
    let w = 1.0 + (x * x + y * y) / (R * R);
    let h = (x * x - y * y) / (2.0 * R.powi(3) * w.powf(1.5));
    let k = -1.0 / (R * R * w * w);
    let s = (h * h - k).sqrt();
    ([x, y, (x * x - y * y) / (2.0 * R)], [h + s, h - s])
}
fn plane(x: f64, y: f64) -> ([f64; 3], [f64; 2]) {
    ([x, y, 0.0], [0.0, 0.0])
}

/// Builds a mesh from parameter points and counter-clockwise parameter
/// triangles, mapped by `place`; the truth per vertex.
fn lift(uv: &[[f64; 2]], faces: Vec<[u64; 3]>, place: Place) -> (Mesh, Vec<[f64; 2]>) {
    let (p, t): (Vec<_>, Vec<_>) = uv.iter().map(|&[u, v]| place(u, v)).unzip();
    let (mesh, report) = build_mesh(p, faces, BuildOptions::default()).expect("valid test mesh");
    assert_eq!(mesh.n_vertices(), uv.len(), "builder kept the vertex order ({report:?})");
    (mesh, t)
}

/// Delaunay triangulation of `n` uniform samples of [u0, u1] × [v0, v1] (the
/// first sample is the box centre). Hull needles along straight borders are
/// dropped (any edge over 6 × the mean spacing).
fn delaunay(n: usize, box_: [f64; 4], seed: u64, place: Place) -> (Mesh, Vec<[f64; 2]>) {
    let mut rng = SplitMix(seed);
    let [u0, u1, v0, v1] = box_;
    let mut uv = vec![[(u0 + u1) / 2.0, (v0 + v1) / 2.0]];
    while uv.len() < n {
        let (a, b) = (0.5 * (rng.symmetric() + 1.0), 0.5 * (rng.symmetric() + 1.0));
        uv.push([u0 + a * (u1 - u0), v0 + b * (v1 - v0)]);
    }
    let spacing = ((u1 - u0) * (v1 - v0) / n as f64).sqrt();
    triangulate(uv, 6.0 * spacing, place)
}

fn triangulate(uv: Vec<[f64; 2]>, max_edge: f64, place: Place) -> (Mesh, Vec<[f64; 2]>) {
    let t = DelaunayTriangulation::<Point2<f64>>::bulk_load(uv.iter().map(|&[u, v]| Point2::new(u, v)).collect()).expect("finite samples");
    // Spade's vertex order is its own: re-read the positions from it.
    let uv: Vec<[f64; 2]> = t.vertices().map(|v| [v.position().x, v.position().y]).collect();
    let len = |a: usize, b: usize| ((uv[a][0] - uv[b][0]).powi(2) + (uv[a][1] - uv[b][1]).powi(2)).sqrt();
    let faces = t.inner_faces().map(|f| f.vertices().map(|v| v.fix().index())).filter(|&[a, b, c]| len(a, b) < max_edge && len(b, c) < max_edge && len(c, a) < max_edge).map(|[a, b, c]| [a as u64, b as u64, c as u64]).collect();
    lift(&uv, faces, place)
}

/// A sphere sampled uniformly (Gaussian directions), stereographically
/// projected, Delaunay-triangulated; the cap z > 0.8 R is left out.
fn sphere_delaunay(n: usize, seed: u64) -> (Mesh, Vec<[f64; 2]>) {
    let mut rng = SplitMix(seed);
    let mut gauss = || {
        let (a, b) = (0.5 * (rng.symmetric() + 1.0), rng.symmetric());
        (-2.0 * (1.0 - a).max(1e-300).ln()).sqrt() * (std::f64::consts::PI * b).cos()
    };
    let mut uv = Vec::new();
    while uv.len() < n {
        let (x, y, z) = (gauss(), gauss(), gauss());
        let r = (x * x + y * y + z * z).sqrt();
        let (x, y, z) = (x / r, y / r, z / r);
        if z < 0.8 {
            uv.push([x / (1.0 - z), y / (1.0 - z)]);
        }
    }
    triangulate(uv, f64::INFINITY, sphere_from_stereographic)
}

/// An anisotropic grid over [u0, u1] × [v0, v1]: `nu` columns, `nv` rows at
/// random heights (the middle one at the box centre), random diagonals.
fn sliver_grid(nu: usize, nv: usize, box_: [f64; 4], seed: u64, place: Place) -> (Mesh, Vec<[f64; 2]>) {
    let mut rng = SplitMix(seed);
    let [u0, u1, v0, v1] = box_;
    let mut rows: Vec<f64> = (0..nv - 3).map(|_| v0 + 0.5 * (rng.symmetric() + 1.0) * (v1 - v0)).collect();
    rows.extend([v0, v1, 0.5 * (v0 + v1)]);
    rows.sort_by(f64::total_cmp);
    rows.dedup();
    let mut uv = Vec::new();
    for &v in &rows {
        for i in 0..nu {
            uv.push([u0 + (u1 - u0) * i as f64 / (nu - 1) as f64, v]);
        }
    }
    let id = |i: usize, j: usize| (j * nu + i) as u64;
    let mut faces = Vec::new();
    for j in 0..rows.len() - 1 {
        for i in 0..nu - 1 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if rng.next_u64() & 1 == 0 {
                faces.extend([[a, b, c], [a, c, d]]);
            } else {
                faces.extend([[a, b, d], [b, c, d]]);
            }
        }
    }
    lift(&uv, faces, place)
}

/// RMS relative error of κ1 and κ2 over interior vertices (relative to the
/// larger |κ| of the truth where a principal curvature is 0).
fn rms_errors(mesh: &Mesh, truth: &[[f64; 2]], method: Method) -> [f64; 2] {
    let c = estimate(mesh, method);
    let rings = mesh.rings_to_boundary();
    let (mut q, mut n) = ([0.0; 2], 0usize);
    for v in (0..mesh.n_vertices()).filter(|&v| rings[v] >= 2) {
        let t = truth[v];
        let sc = t[0].abs().max(t[1].abs()).max(1e-12);
        let sc = if t[0] == 0.0 && t[1] == 0.0 { 1.0 } else { sc };
        q[0] += ((c.k1[v] - t[0]) / sc).powi(2);
        q[1] += ((c.k2[v] - t[1]) / sc).powi(2);
        n += 1;
    }
    assert!(n > 100, "too few interior vertices ({n})");
    [(q[0] / n as f64).sqrt(), (q[1] / n as f64).sqrt()]
}

fn hard_set() -> Vec<(&'static str, (Mesh, Vec<[f64; 2]>))> {
    let half_turn = std::f64::consts::PI * R;
    vec![
        ("sphere_delaunay", sphere_delaunay(6000, 1)),
        ("cylinder_delaunay", delaunay(6000, [0.0, half_turn, 0.0, 30.0], 2, cylinder_unrolled)),
        ("saddle_delaunay", delaunay(6000, [-3.0, 3.0, -3.0, 3.0], 3, saddle)),
        ("plane_delaunay", delaunay(6000, [-3.0, 3.0, -3.0, 3.0], 4, plane)),
        ("cylinder_sliver", sliver_grid(300, 20, [0.0, half_turn, 0.0, 30.0], 5, cylinder_unrolled)),
        ("saddle_sliver", sliver_grid(300, 20, [-3.0, 3.0, -3.0, 3.0], 6, saddle)),
    ]
}

/// Prints the table quoted in docs/benchmarks.md:
/// `cargo test --test geom_curvature_irregular print_hard_set_table -- --nocapture`.
#[test]
fn print_hard_set_table() {
    for (name, (mesh, truth)) in hard_set() {
        for m in [Method::ImplicitQuadric, Method::Quadric, Method::Meyer, Method::Csm, Method::Zhao] {
            let e = rms_errors(&mesh, &truth, m);
            eprintln!("{name:18} {:17} rms k1 {:10.3e} %  k2 {:10.3e} %", m.name(), 100.0 * e[0], 100.0 * e[1]);
        }
    }
}

/// The default estimator is exact on every quadric surface, whatever the
/// tessellation, up to its fixed-point iteration: measured ≤ 4.3e-8
/// relative on the Delaunay samplings, 3.0e-7 on the saddle sliver grid
/// (a ring three rows tall is poorly conditioned).
#[test]
fn issue_3_default_estimator_is_exact_on_irregular_and_sliver_meshes() {
    for (name, (mesh, truth)) in hard_set() {
        let e = rms_errors(&mesh, &truth, Method::ImplicitQuadric);
        let bound = if name.ends_with("sliver") { 1e-5 } else { 1e-7 };
        assert!(e[0] < bound && e[1] < bound, "{name}: rms {e:?}");
    }
}

/// The height quadric stays within 1 % on the Delaunay samplings; on sliver
/// grids its ring is lopsided and it is not bounded here (see the table).
#[test]
fn height_quadric_stays_within_a_percent_on_delaunay_samplings() {
    for (name, (mesh, truth)) in hard_set().into_iter().filter(|(n, _)| n.ends_with("delaunay")) {
        let e = rms_errors(&mesh, &truth, Method::Quadric);
        assert!(e[0] < 0.01 && e[1] < 0.01, "{name}: rms {e:?}");
    }
}

/// The sliver grids really are sliver-laden: a check on the fixture itself.
#[test]
fn sliver_grids_have_needle_triangles() {
    let (mesh, _) = sliver_grid(300, 20, [0.0, std::f64::consts::PI * R, 0.0, 30.0], 5, cylinder_unrolled);
    let p = mesh.positions();
    let mut worst: f64 = 0.0;
    for f in mesh.faces() {
        let e: Vec<f64> = (0..3)
            .map(|i| {
                let (a, b) = (p[f[i] as usize], p[f[(i + 1) % 3] as usize]);
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
            })
            .collect();
        worst = worst.max(e.iter().cloned().fold(0.0, f64::max) / e.iter().cloned().fold(f64::INFINITY, f64::min));
    }
    assert!(worst > 10.0, "longest/shortest edge ratio only {worst}");
}
