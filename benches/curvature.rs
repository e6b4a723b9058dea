//! Curvature estimators on a 1,000,000-vertex mesh (issue 3): a jittered
//! 999 × 999-cell saddle patch. Baseline in the same run: A/d²-weighted
//! vertex normals (one pass over every fan). `cargo bench --bench curvature`,
//! then `python3 benches/medians.py`.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use metrograph::geom::curvature::{estimate, Method};
use metrograph::geom::mesh::generate::saddle;
use metrograph::geom::normals::{vertex_normals, NormalWeighting};

fn curvature(c: &mut Criterion) {
    let (mesh, _) = saddle(10.0, 3.0, 999, 0.3, 11);
    eprintln!("mesh: {} vertices, {} faces, {} rayon threads", mesh.n_vertices(), mesh.n_faces(), rayon::current_num_threads());
    let mut g = c.benchmark_group("curvature_1m");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("baseline_vertex_normals", |b| b.iter(|| vertex_normals(&mesh, NormalWeighting::AreaOverDistanceSquared)));
    for m in [Method::Meyer, Method::Csm, Method::Zhao, Method::Quadric, Method::ImplicitQuadric] {
        g.bench_function(m.name(), |b| b.iter(|| estimate(&mesh, m)));
    }
    g.finish();
}

criterion_group!(benches, curvature);
criterion_main!(benches);
