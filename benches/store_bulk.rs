//! Bulk load and the query library on a generated product model with 10,000
//! features (issue 2).
//!
//! `cargo bench --bench store_bulk` — then read the medians with
//! `python3 benches/medians.py`. Baselines measured in the same run:
//! - `load/oxigraph_raw`: Oxigraph's own Turtle loader into a fresh embedded
//!   store, no validation, no registry (what metrograph adds to);
//! - `query/baseline_count_features`: a one-pattern count over the same store.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use metrograph::query;
use metrograph::store::{parse_bytes, parse_file, LoadOptions, Store};
use oxigraph::io::RdfFormat;

const N_FEATURES: usize = 10_000;
const IRI: &str = "https://w3id.org/metrograph/example/synthetic";

fn fresh_store(dir: &tempfile::TempDir) -> Store {
    let store = Store::open(&dir.path().join("store"), true).unwrap();
    store.init().unwrap();
    store
}

fn load(c: &mut Criterion) {
    let text = metrograph::product::synthetic_product_turtle(IRI, N_FEATURES);
    let doc = parse_bytes("synthetic.ttl", text.as_bytes(), RdfFormat::Turtle).unwrap();
    let triples = doc.quads.len() as u64;
    eprintln!("synthetic model: {N_FEATURES} features, {triples} triples, {} bytes", text.len());
    let mut g = c.benchmark_group("load");
    g.sample_size(10).measurement_time(Duration::from_secs(20)).throughput(Throughput::Elements(triples));
    g.bench_function("parse_turtle", |b| b.iter(|| parse_bytes("synthetic.ttl", text.as_bytes(), RdfFormat::Turtle).unwrap()));
    g.bench_function("metrograph_validated_transaction", |b| {
        b.iter_batched(
            || {
                let dir = tempfile::tempdir().unwrap();
                let store = fresh_store(&dir);
                (dir, store)
            },
            |(dir, store)| {
                store.load(std::slice::from_ref(&doc), &LoadOptions::default()).unwrap();
                (dir, store)
            },
            BatchSize::PerIteration,
        )
    });
    g.bench_function("oxigraph_raw", |b| {
        b.iter_batched(
            || {
                let dir = tempfile::tempdir().unwrap();
                let store = oxigraph::store::Store::open(dir.path().join("raw")).unwrap();
                (dir, store)
            },
            |(dir, store)| {
                store.load_from_slice(RdfFormat::Turtle, text.as_bytes()).unwrap();
                (dir, store)
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

fn queries(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let store = fresh_store(&dir);
    let text = metrograph::product::synthetic_product_turtle(IRI, N_FEATURES);
    let doc = parse_bytes("synthetic.ttl", text.as_bytes(), RdfFormat::Turtle).unwrap();
    store.load(&[doc], &LoadOptions::default()).unwrap();
    for f in ["examples/pump-cover/product.ttl", "tests/data/kb/pump-cover-inspection.trig"] {
        store.load(&[parse_file(std::path::Path::new(f)).unwrap()], &LoadOptions::default()).unwrap();
    }
    let mut g = c.benchmark_group("query");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    let baseline = "SELECT (COUNT(?f) AS ?n) WHERE { <https://w3id.org/metrograph/example/synthetic> <https://w3id.org/metrograph#hasFeature> ?f }";
    g.bench_function("baseline_count_features", |b| b.iter(|| store.query(baseline).unwrap()));
    for q in query::library() {
        let doc = q.doc().unwrap();
        // Queries about a workpiece or a feature run on the 10,000-feature
        // model; the others on the example's plan, execution and results.
        let params: Vec<(String, String)> = doc
            .example
            .iter()
            .map(|(k, v)| match k.as_str() {
                "workpiece" => (k.clone(), IRI.to_owned()),
                "feature" => (k.clone(), format!("{IRI}/feature/4001")),
                _ => (k.clone(), v.clone()),
            })
            .collect();
        let bound = query::bind(q.name, q.text, &doc, &params).unwrap();
        g.bench_function(q.name, |b| b.iter(|| store.query_bound(bound.clone()).unwrap()));
    }
    g.finish();
}

criterion_group!(benches, load, queries);
criterion_main!(benches);
