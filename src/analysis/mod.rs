//! The result-analysis model's writing side: a geometry run as the triples
//! of its own analysis graph (`<run>/graph`), recorded in the store.
//!
//! A run names what it read by content hash. Where the store already holds
//! an entity with that hash (a raw data set of an execution, a CAD model,
//! an earlier run's output), the run uses that entity, so the lineage query
//! walks from the registered shape back to the acquisition, its sensor and
//! its calibration; otherwise the file becomes a `prov:Entity` of its own,
//! named by its hash. Recording is one load: the run's graph conforms to
//! the shapes and is written whole, or nothing is written.
//!
//! Knows the vocabulary, the query library and the store's load; knows
//! nothing of the geometry kernel (the CLI hands it numbers and file
//! digests) nor of the command line.

pub mod run_graph;

pub use run_graph::{run_document, GeometryRun, ParamValue, PoseUncertainty, RegisteredTransform, RunResult, SegmentedRegion};

use crate::query::{self, rows::iri};
use crate::store::{LoadOptions, Store, StoreError};

/// Name of the library query that resolves a file by its hash.
const BY_SHA256: &str = "select_entities_with_sha256";

/// A file a run read or wrote, and what the store knows of it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunFile {
    /// The path as the command was given it.
    pub file: String,
    pub sha256: String,
    /// The store's entity with this hash, if any (a raw data set first).
    pub entity: Option<String>,
    /// Its metrograph class (`RawDataSet`, `RegisteredShape`, …), if any.
    pub class: Option<String>,
    /// The execution it comes from: the one whose acquisition produced it,
    /// or the one the run that generated it inspects.
    pub execution: Option<String>,
}

/// Looks a file up by its hash. Of several entities with the hash, a raw
/// data set is taken before anything else, then the first by IRI.
pub fn resolve_file(store: &Store, file: &str, sha256: &str) -> Result<RunFile, StoreError> {
    let bound = query::bind_library(BY_SHA256, &[("sha256".to_owned(), sha256.to_owned())]).map_err(|e| StoreError::Sparql(e.to_string()))?;
    let mut found = RunFile { file: file.to_owned(), sha256: sha256.to_owned(), entity: None, class: None, execution: None };
    let Some(rows) = query::rows::solution_rows(store.query_bound(bound)?) else {
        return Ok(found);
    };
    let raw = crate::vocab::mg("RawDataSet");
    let best = rows.iter().find(|r| iri(r, "class").as_deref() == Some(raw.as_str())).or_else(|| rows.iter().find(|r| iri(r, "entity").is_some()));
    if let Some(row) = best {
        found.entity = iri(row, "entity");
        found.class = iri(row, "class").and_then(|c| c.strip_prefix(crate::vocab::MG).map(str::to_owned));
        // The execution may sit on another row of the same entity (one row per class).
        found.execution = rows.iter().filter(|r| iri(r, "entity") == found.entity).find_map(|r| iri(r, "execution"));
    }
    Ok(found)
}

/// What recording a run wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Recorded {
    pub run: String,
    pub graph: String,
    pub triples: usize,
    /// The entity the run generated (a registered shape, differential
    /// properties, a segmentation).
    pub result: String,
    pub inputs: Vec<RecordedInput>,
}

/// An input as the recorded run names it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RecordedInput {
    pub file: String,
    pub sha256: String,
    /// The entity the run used: the store's, or one named by the hash.
    pub entity: String,
    /// Whether the store held the entity before this run.
    pub known: bool,
    pub class: Option<String>,
    pub execution: Option<String>,
}

/// Writes the run's graph into the store as one load (shapes checked; an
/// existing graph of the same name is never replaced).
pub fn record(store: &Store, run: &GeometryRun) -> Result<Recorded, StoreError> {
    let doc = run_document(run);
    let report = store.load_owned(vec![doc], &LoadOptions { graph: None, replace: false, skip_unchanged: false })?;
    let graph = report.graphs.first().map(|g| g.graph.clone()).unwrap_or_default();
    let inputs = run
        .inputs
        .iter()
        .enumerate()
        .map(|(k, f)| RecordedInput { file: f.file.clone(), sha256: f.sha256.clone(), entity: run.input_node(k).as_str().to_owned(), known: f.entity.is_some(), class: f.class.clone(), execution: f.execution.clone() })
        .collect();
    Ok(Recorded { run: run.iri.clone(), graph, triples: report.triples, result: run.result_iri(), inputs })
}
