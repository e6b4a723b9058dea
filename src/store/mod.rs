//! The store layer: the only module that talks to Oxigraph (and, through
//! [`remote`], to a SPARQL endpoint over HTTP).
//!
//! It owns named graphs, all-or-nothing loading with SHACL validation,
//! query execution over the union of all graphs, and export. It knows
//! nothing about geometry, planning or the CLI.
//!
//! **Invariant:** every write goes through [`Store::load`] or
//! [`Store::drop_graph`]; each is one transaction (one RocksDB write batch,
//! or one SPARQL update request), so a failure leaves the store as it was.

mod document;
mod error;
mod load;
pub mod remote;
pub mod sparql_text;

use std::path::{Path, PathBuf};

use oxigraph::io::{RdfFormat, RdfSerializer};
use oxigraph::model::{GraphName, GraphNameRef, NamedNode, NamedNodeRef, Quad, Term, Triple};
use oxigraph::sparql::{QueryResults, SparqlEvaluator, Variable};

pub use document::{format_for_path, parse_bytes, parse_file, sha256_hex, RdfDocument};
pub use error::StoreError;
pub use load::{GraphInfo, LoadOptions, LoadReport, LoadedGraph};
pub use remote::RemoteEndpoint;

use crate::vocab;

/// The owned result of a query, the same whichever backend answered.
#[derive(Debug, Clone, PartialEq)]
pub enum QueryOutcome {
    Solutions { variables: Vec<Variable>, rows: Vec<Vec<Option<Term>>> },
    Boolean(bool),
    Graph(Vec<Triple>),
}

enum Backend {
    Local(oxigraph::store::Store),
    Remote(RemoteEndpoint),
}

/// A metrograph store: embedded RocksDB, in-memory, or a remote endpoint.
pub struct Store {
    backend: Backend,
    location: String,
}

/// The export formats of `metrograph export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    Turtle,
    TriG,
    NQuads,
    JsonLd,
}

impl Store {
    /// Opens the embedded store in `dir`. With `create`, a missing directory
    /// is created; without it, a missing directory is an error (and nothing
    /// is created).
    pub fn open(dir: &Path, create: bool) -> Result<Self, StoreError> {
        if !create && !dir.is_dir() {
            return Err(StoreError::MissingStore(dir.to_owned()));
        }
        if create {
            // RocksDB makes the last directory only; make the parents too.
            std::fs::create_dir_all(dir).map_err(|e| StoreError::CreateStore { path: dir.to_owned(), source: e })?;
        }
        let location = dir.display().to_string();
        let store = oxigraph::store::Store::open(dir).map_err(|e| StoreError::storage(&location, e))?;
        Ok(Store { backend: Backend::Local(store), location })
    }

    /// A fresh in-memory store (for tests and scratch validation).
    pub fn memory() -> Result<Self, StoreError> {
        let store = oxigraph::store::Store::new().map_err(|e| StoreError::storage("memory", e))?;
        Ok(Store { backend: Backend::Local(store), location: "memory".into() })
    }

    /// A remote SPARQL 1.1 endpoint. It must evaluate queries over the union
    /// of its graphs (for Oxigraph: `oxigraph serve --union-default-graph`).
    pub fn remote(endpoint: RemoteEndpoint) -> Self {
        let location = endpoint.query_url.clone();
        Store { backend: Backend::Remote(endpoint), location }
    }

    /// Where the store is, for messages.
    pub fn location(&self) -> &str {
        &self.location
    }

    /// Default path of the embedded store.
    pub fn default_dir() -> PathBuf {
        PathBuf::from("metrograph-store")
    }

    /// Runs a SPARQL query text over the union of all graphs.
    pub fn query(&self, query: &str) -> Result<QueryOutcome, StoreError> {
        let parsed = spargebra::SparqlParser::new().parse_query(query).map_err(|e| StoreError::Sparql(e.to_string()))?;
        match &self.backend {
            Backend::Local(store) => query_local(store, parsed),
            Backend::Remote(endpoint) => endpoint.query(query, is_graph_query(&parsed)),
        }
    }

    /// Runs a parameter-bound query (see [`crate::query::BoundQuery`]).
    pub fn query_bound(&self, bound: crate::query::BoundQuery) -> Result<QueryOutcome, StoreError> {
        self.query_algebra(bound.algebra)
    }

    /// Runs a parsed query (no parameters).
    pub fn query_algebra(&self, query: spargebra::Query) -> Result<QueryOutcome, StoreError> {
        match &self.backend {
            Backend::Local(store) => query_local(store, query),
            Backend::Remote(endpoint) => endpoint.query(&sparql_text::to_sparql_text(&query), is_graph_query(&query)),
        }
    }

    /// Runs a SPARQL update as one transaction.
    pub fn update(&self, update: &str) -> Result<(), StoreError> {
        match &self.backend {
            Backend::Local(store) => SparqlEvaluator::new().parse_update(update).map_err(|e| StoreError::Sparql(e.to_string()))?.on_store(store).execute().map_err(|e| StoreError::Sparql(e.to_string())),
            Backend::Remote(endpoint) => endpoint.update(update),
        }
    }

    /// The named graphs in the store, sorted.
    pub fn graph_names(&self) -> Result<Vec<NamedNode>, StoreError> {
        let mut names = match &self.backend {
            Backend::Local(store) => {
                let mut v = Vec::new();
                for g in store.named_graphs() {
                    if let oxigraph::model::NamedOrBlankNode::NamedNode(n) = g.map_err(|e| StoreError::storage(&self.location, e))? {
                        v.push(n);
                    }
                }
                v
            }
            Backend::Remote(_) => {
                let out = self.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } }")?;
                let mut v = Vec::new();
                if let QueryOutcome::Solutions { rows, .. } = out {
                    for row in rows {
                        if let Some(Some(Term::NamedNode(n))) = row.into_iter().next() {
                            v.push(n);
                        }
                    }
                }
                v
            }
        };
        names.sort();
        Ok(names)
    }

    /// Whether a named graph exists (holds at least one triple, for remote stores).
    pub fn contains_graph(&self, graph: NamedNodeRef<'_>) -> Result<bool, StoreError> {
        match &self.backend {
            Backend::Local(store) => store.contains_named_graph(graph).map_err(|e| StoreError::storage(&self.location, e)),
            Backend::Remote(_) => {
                let q = format!("ASK {{ GRAPH {graph} {{ ?s ?p ?o }} }}");
                Ok(matches!(self.query(&q)?, QueryOutcome::Boolean(true)))
            }
        }
    }

    /// The triples of one named graph.
    pub fn graph_triples(&self, graph: NamedNodeRef<'_>) -> Result<Vec<Triple>, StoreError> {
        match &self.backend {
            Backend::Local(store) => {
                let mut out = Vec::new();
                for q in store.quads_for_pattern(None, None, None, Some(GraphNameRef::NamedNode(graph))) {
                    out.push(Triple::from(q.map_err(|e| StoreError::storage(&self.location, e))?));
                }
                Ok(out)
            }
            Backend::Remote(endpoint) => {
                let q = format!("CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH {graph} {{ ?s ?p ?o }} }}");
                match endpoint.query(&q, true)? {
                    QueryOutcome::Graph(t) => Ok(t),
                    _ => Err(StoreError::Sparql("CONSTRUCT did not return a graph".into())),
                }
            }
        }
    }

    /// Number of quads in the store.
    pub fn len(&self) -> Result<usize, StoreError> {
        match &self.backend {
            Backend::Local(store) => store.len().map_err(|e| StoreError::storage(&self.location, e)),
            Backend::Remote(_) => {
                let out = self.query("SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }")?;
                if let QueryOutcome::Solutions { rows, .. } = out {
                    if let Some(Some(Term::Literal(l))) = rows.first().and_then(|r| r.first()) {
                        return l.value().parse().map_err(|_| StoreError::Sparql("bad count".into()));
                    }
                }
                Ok(0)
            }
        }
    }

    /// Whether the store holds no quad at all.
    pub fn is_empty(&self) -> Result<bool, StoreError> {
        Ok(self.len()? == 0)
    }

    /// Every quad of the store copied into a fresh in-memory Oxigraph store:
    /// what validation runs on for a remote backend.
    pub(crate) fn snapshot(&self) -> Result<oxigraph::store::Store, StoreError> {
        let scratch = oxigraph::store::Store::new().map_err(|e| StoreError::storage("memory", e))?;
        for g in self.graph_names()? {
            let triples = self.graph_triples(g.as_ref())?;
            let quads = triples.into_iter().map(|t| t.in_graph(g.clone()));
            scratch.extend(quads).map_err(|e| StoreError::storage("memory", e))?;
        }
        Ok(scratch)
    }

    /// For an embedded store: the graphs `keep` accepts (by registry kind:
    /// "ProductGraph", "CatalogueGraph", …; `None` for unregistered graphs)
    /// copied into a fresh in-memory store, for read-only work that runs many
    /// queries over a small part of a large store. A consistent snapshot,
    /// and Oxigraph's in-memory indexes answer these joins several times
    /// faster than RocksDB iterators (docs/planning.md has the figures).
    /// A remote backend gets `None`: its queries stay on the server.
    pub fn snapshot_of(&self, keep: impl Fn(Option<&str>) -> bool) -> Result<Option<Store>, StoreError> {
        let Backend::Local(store) = &self.backend else { return Ok(None) };
        let scratch = oxigraph::store::Store::new().map_err(|e| StoreError::storage("memory", e))?;
        for g in self.graphs()? {
            if !keep(g.kind.as_deref()) {
                continue;
            }
            let graph = NamedNode::new_unchecked(g.graph);
            let quads = store.quads_for_pattern(None, None, None, Some(GraphNameRef::NamedNode(graph.as_ref()))).collect::<Result<Vec<_>, _>>().map_err(|e| StoreError::storage(&self.location, e))?;
            scratch.extend(quads).map_err(|e| StoreError::storage("memory", e))?;
        }
        Ok(Some(Store { backend: Backend::Local(scratch), location: format!("{} (in-memory snapshot)", self.location) }))
    }

    /// Whether the backend is embedded (RocksDB or memory), not a remote endpoint.
    pub fn is_local(&self) -> bool {
        matches!(self.backend, Backend::Local(_))
    }

    /// The local Oxigraph store, when the backend is local.
    pub(crate) fn local(&self) -> Option<&oxigraph::store::Store> {
        match &self.backend {
            Backend::Local(s) => Some(s),
            Backend::Remote(_) => None,
        }
    }

    pub(crate) fn remote_endpoint(&self) -> Option<&RemoteEndpoint> {
        match &self.backend {
            Backend::Local(_) => None,
            Backend::Remote(e) => Some(e),
        }
    }

    /// Serialises one named graph (Turtle, JSON-LD) or the graph with its
    /// name (TriG, N-Quads).
    pub fn export_graph(&self, graph: NamedNodeRef<'_>, format: ExportFormat) -> Result<Vec<u8>, StoreError> {
        if !self.contains_graph(graph)? {
            return Err(StoreError::UnknownGraph(graph.as_str().to_owned()));
        }
        let triples = self.graph_triples(graph)?;
        let rdf_format = match format {
            ExportFormat::Turtle => RdfFormat::Turtle,
            ExportFormat::TriG => RdfFormat::TriG,
            ExportFormat::NQuads => RdfFormat::NQuads,
            ExportFormat::JsonLd => RdfFormat::JsonLd { profile: oxigraph::io::JsonLdProfileSet::empty() },
        };
        let mut serializer = RdfSerializer::from_format(rdf_format);
        if matches!(format, ExportFormat::Turtle | ExportFormat::TriG) {
            for (prefix, iri) in vocab::PREFIXES {
                serializer = serializer.with_prefix(*prefix, *iri).map_err(|e| StoreError::Export(e.to_string()))?;
            }
        }
        let mut writer = serializer.for_writer(Vec::new());
        let graph_name = match format {
            ExportFormat::TriG | ExportFormat::NQuads => GraphName::NamedNode(graph.into_owned()),
            _ => GraphName::DefaultGraph,
        };
        for t in &triples {
            let q = Quad::new(t.subject.clone(), t.predicate.clone(), t.object.clone(), graph_name.clone());
            writer.serialize_quad(&q).map_err(|e| StoreError::Export(e.to_string()))?;
        }
        writer.finish().map_err(|e| StoreError::Export(e.to_string()))
    }
}

fn is_graph_query(q: &spargebra::Query) -> bool {
    matches!(q, spargebra::Query::Construct { .. } | spargebra::Query::Describe { .. })
}

fn query_local(store: &oxigraph::store::Store, parsed: spargebra::Query) -> Result<QueryOutcome, StoreError> {
    let mut prepared = SparqlEvaluator::new().for_query(parsed);
    prepared.dataset_mut().set_default_graph_as_union();
    let results = prepared.on_store(store).execute().map_err(|e| StoreError::Sparql(e.to_string()))?;
    collect_results(results)
}

pub(crate) fn collect_results(results: QueryResults<'_>) -> Result<QueryOutcome, StoreError> {
    match results {
        QueryResults::Boolean(b) => Ok(QueryOutcome::Boolean(b)),
        QueryResults::Solutions(solutions) => {
            let variables = solutions.variables().to_vec();
            let mut rows = Vec::new();
            for s in solutions {
                let s = s.map_err(|e| StoreError::Sparql(e.to_string()))?;
                rows.push(variables.iter().map(|v| s.get(v).cloned()).collect());
            }
            Ok(QueryOutcome::Solutions { variables, rows })
        }
        QueryResults::Graph(triples) => {
            let mut out = Vec::new();
            for t in triples {
                out.push(t.map_err(|e| StoreError::Sparql(e.to_string()))?);
            }
            Ok(QueryOutcome::Graph(out))
        }
    }
}

impl Store {
    /// Loads the bundled ontology, shapes and catalogue into their reserved
    /// graphs (replacing older versions, leaving identical ones alone).
    pub fn init(&self) -> Result<Vec<LoadedGraph>, StoreError> {
        let mut out = Vec::new();
        for (files, graph) in [(crate::ontology_files::ONTOLOGY, vocab::GRAPH_ONTOLOGY), (crate::ontology_files::CATALOGUE, vocab::GRAPH_CATALOGUE)] {
            let docs = files.iter().map(|f| parse_bytes(f.path, f.text.as_bytes(), RdfFormat::Turtle)).collect::<Result<Vec<_>, _>>()?;
            out.extend(self.load_reserved(&docs, NamedNode::new_unchecked(graph))?.graphs);
        }
        Ok(out)
    }
}
