//! All-or-nothing loading of documents into named graphs, with SHACL
//! validation of the result before anything is committed, and the graph
//! registry that records where each graph came from.

use std::collections::{BTreeMap, HashSet};

use oxigraph::model::{GraphName, GraphNameRef, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple};

use super::{QueryOutcome, RdfDocument, Store, StoreError};
use crate::shacl::{self, ValidationReport};
use crate::vocab;

/// How to load.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Put the triples of every document into this graph instead of the one
    /// their model root implies.
    pub graph: Option<NamedNode>,
    /// Replace graphs that exist already (never allowed for execution graphs).
    pub replace: bool,
    /// Leave a graph alone, without error, when the registry shows it was
    /// loaded from identical bytes (what makes `inspect` re-runnable).
    pub skip_unchanged: bool,
}

/// One graph written (or skipped) by a load.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadedGraph {
    pub graph: String,
    pub kind: String,
    pub root: Option<String>,
    pub source: String,
    pub sha256: String,
    pub triples: usize,
    pub replaced: bool,
    pub unchanged: bool,
}

/// What a load did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadReport {
    pub graphs: Vec<LoadedGraph>,
    /// Triples written (unchanged graphs excluded).
    pub triples: usize,
}

/// A registry entry, as `metrograph graphs` shows it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GraphInfo {
    pub graph: String,
    pub kind: Option<String>,
    pub describes: Option<String>,
    pub source: Option<String>,
    pub sha256: Option<String>,
    pub triples: usize,
}

struct PlannedGraph {
    graph: NamedNode,
    kind: &'static str,
    root: Option<NamedNode>,
    source: String,
    sha256: String,
    triples: Vec<Triple>,
    exists: bool,
}

fn nn(iri: &str) -> NamedNode {
    NamedNode::new_unchecked(iri)
}

/// The graph kind and root a set of triples implies.
fn model_root(triples: &[Triple]) -> Result<(Option<NamedNode>, &'static str), String> {
    let rdf_type = nn(vocab::RDF_TYPE);
    let mut roots: Vec<(NamedNode, &'static str)> = Vec::new();
    for t in triples {
        if t.predicate != rdf_type {
            continue;
        }
        for (class, kind) in vocab::MODEL_ROOTS {
            if matches!(&t.object, Term::NamedNode(c) if c.as_str() == vocab::mg(class)) {
                match &t.subject {
                    NamedOrBlankNode::NamedNode(s) => {
                        if !roots.iter().any(|(r, _)| r == s) {
                            roots.push((s.clone(), kind));
                        }
                    }
                    NamedOrBlankNode::BlankNode(_) => {
                        return Err(format!("the mg:{class} is a blank node; model roots need an IRI"));
                    }
                }
            }
        }
    }
    match roots.len() {
        0 => Ok((None, "OtherGraph")),
        1 => {
            let (r, k) = roots.remove(0);
            Ok((Some(r), k))
        }
        _ => {
            // A plan graph may also type its workpiece, an analysis graph its execution:
            // the most downstream model wins (the order of MODEL_ROOTS).
            let order = |k: &str| vocab::MODEL_ROOTS.iter().position(|(_, kk)| *kk == k).unwrap_or(0);
            let best = roots.iter().map(|(_, k)| order(k)).max().unwrap_or(0);
            let of_best: Vec<_> = roots.iter().filter(|(_, k)| order(k) == best).collect();
            if of_best.len() == 1 {
                Ok((Some(of_best[0].0.clone()), of_best[0].1))
            } else {
                let names: Vec<String> = of_best.iter().map(|(r, _)| format!("<{}>", r.as_str())).collect();
                Err(format!("it describes {} model roots ({}); load them from separate files or pass --graph", names.len(), names.join(", ")))
            }
        }
    }
}

/// The graph a root's model goes in: `<root>/graph` for slash IRIs.
fn graph_for_root(root: &NamedNode) -> Result<NamedNode, String> {
    let iri = root.as_str();
    if iri.contains('#') {
        return Err(format!("cannot derive a graph name from <{iri}> (it has a fragment); pass --graph"));
    }
    Ok(nn(&format!("{}/graph", iri.trim_end_matches('/'))))
}

fn is_reserved(graph: &NamedNode) -> bool {
    graph.as_str().starts_with(vocab::GRAPH_BASE)
}

impl Store {
    /// Loads documents as one transaction: every document parses (the
    /// caller has done that), every target graph is allowed, and the store
    /// with the new graphs conforms to the shapes for every node the new
    /// data describe; otherwise nothing is written.
    pub fn load(&self, docs: &[RdfDocument], opts: &LoadOptions) -> Result<LoadReport, StoreError> {
        self.load_inner(docs.to_vec(), opts, false)
    }

    /// [`Store::load`] for documents the caller gives up: their quads move
    /// into the store instead of being copied (what large loads want).
    pub fn load_owned(&self, docs: Vec<RdfDocument>, opts: &LoadOptions) -> Result<LoadReport, StoreError> {
        self.load_inner(docs, opts, false)
    }

    /// Loads the bundled ontology and catalogue (the reserved graphs).
    pub(crate) fn load_reserved(&self, docs: &[RdfDocument], graph: NamedNode) -> Result<LoadReport, StoreError> {
        let opts = LoadOptions { graph: Some(graph), replace: true, skip_unchanged: true };
        self.load_inner(docs.to_vec(), &opts, true)
    }

    fn load_inner(&self, docs: Vec<RdfDocument>, opts: &LoadOptions, reserved_ok: bool) -> Result<LoadReport, StoreError> {
        let timing = crate::util::Timing::new("load");
        let planned = self.plan_graphs(docs, opts, reserved_ok)?;
        timing.mark("plan graphs");
        let registry = self.registry_hashes()?;
        let mut report = LoadReport { graphs: Vec::new(), triples: 0 };
        let mut to_write = Vec::new();
        for p in planned {
            let unchanged = p.exists && opts.skip_unchanged && registry.get(p.graph.as_str()) == Some(&p.sha256);
            if p.exists && !unchanged {
                let kind = self.registered_kind(&p.graph)?;
                if kind.as_deref() == Some("ExecutionGraph") || p.kind == "ExecutionGraph" {
                    return Err(StoreError::GraphExists { graph: p.graph.as_str().to_owned(), why: "it holds an execution; acquired data are never overwritten (give the new execution its own IRI)".into() });
                }
                if !opts.replace {
                    return Err(StoreError::GraphExists { graph: p.graph.as_str().to_owned(), why: format!("loaded from {}; pass --replace to replace it whole", p.source) });
                }
            }
            report.graphs.push(LoadedGraph {
                graph: p.graph.as_str().to_owned(),
                kind: p.kind.to_owned(),
                root: p.root.as_ref().map(|r| r.as_str().to_owned()),
                source: p.source.clone(),
                sha256: p.sha256.clone(),
                triples: p.triples.len(),
                replaced: p.exists && !unchanged,
                unchanged,
            });
            if !unchanged {
                report.triples += p.triples.len();
                to_write.push(p);
            }
        }
        if to_write.is_empty() {
            return Ok(report);
        }
        let replaced: Vec<NamedNode> = to_write.iter().filter(|p| p.exists).map(|p| p.graph.clone()).collect();
        // The triples move into quads (no copy); the focus nodes are their
        // subjects, which parsers emit in runs, so each run is hashed once.
        let mut new_quads: Vec<Quad> = Vec::with_capacity(to_write.iter().map(|p| p.triples.len() + 8).sum());
        let mut focus: HashSet<Term> = HashSet::new();
        for p in &mut to_write {
            let registry = registry_quads(p);
            let mut last: Option<NamedOrBlankNode> = None;
            for t in std::mem::take(&mut p.triples) {
                if last.as_ref() != Some(&t.subject) {
                    last = Some(t.subject.clone());
                    focus.insert(Term::from(t.subject.clone()));
                }
                new_quads.push(t.in_graph(p.graph.clone()));
            }
            new_quads.extend(registry);
        }
        let checks_shapes = !reserved_ok;
        let hidden: HashSet<NamedNode> = replaced.iter().cloned().collect();
        if let Some(local) = self.local() {
            // New graphs only go through Oxigraph's bulk loader, started
            // before validation so that its threads encode and sort while the
            // shapes are checked. Nothing reaches the store before commit,
            // and a loader dropped uncommitted deletes its files. One batch
            // per core: each batch is encoded on its own thread, and the
            // default batch (a million quads) would leave the other core idle.
            let loader = if replaced.is_empty() {
                let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
                let per_thread_kquads = new_quads.len().div_ceil(threads * 1000).max(1);
                let mut loader = local.bulk_loader().with_num_threads(threads).with_max_memory_size_in_megabytes(per_thread_kquads * threads);
                loader.load_quads(new_quads.iter().cloned()).map_err(|e| StoreError::storage(self.location(), e))?;
                Some(loader)
            } else {
                None
            };
            if checks_shapes {
                let context = shacl::graph_quads(local, &nn(vocab::GRAPH_ONTOLOGY))?;
                timing.mark("prepare quads");
                let report = shacl::validate_load(&new_quads, local, hidden, context, &focus)?;
                timing.mark("validate");
                if !report.conforms() {
                    drop(loader);
                    return Err(StoreError::ShapesViolated(Box::new(report.with_sources(&to_write_sources(&to_write, &new_quads)))));
                }
            }
            if let Some(loader) = loader {
                loader.commit().map_err(|e| StoreError::storage(self.location(), e))?;
                timing.mark("bulk load and commit");
            } else {
                let mut tx = local.start_transaction().map_err(|e| StoreError::storage(self.location(), e))?;
                for g in &replaced {
                    tx.clear_graph(g.as_ref()).map_err(|e| StoreError::storage(self.location(), e))?;
                    remove_registry_entry(&mut tx, g).map_err(|e| StoreError::storage(self.location(), e))?;
                }
                tx.extend(new_quads.iter());
                tx.commit().map_err(|e| StoreError::storage(self.location(), e))?;
                timing.mark("transaction commit");
            }
        } else if let Some(endpoint) = self.remote_endpoint() {
            if checks_shapes {
                let snapshot = self.snapshot()?;
                let context = shacl::graph_quads(&snapshot, &nn(vocab::GRAPH_ONTOLOGY))?;
                let report = shacl::validate_load(&new_quads, &snapshot, hidden, context, &focus)?;
                if !report.conforms() {
                    return Err(StoreError::ShapesViolated(Box::new(report.with_sources(&to_write_sources(&to_write, &new_quads)))));
                }
            }
            endpoint.update(&remote_load_update(&replaced, &new_quads))?;
        }
        Ok(report)
    }

    fn plan_graphs(&self, docs: Vec<RdfDocument>, opts: &LoadOptions, reserved_ok: bool) -> Result<Vec<PlannedGraph>, StoreError> {
        let mut by_graph: BTreeMap<String, PlannedGraph> = BTreeMap::new();
        for doc in docs {
            let mut groups: BTreeMap<Option<NamedNode>, Vec<Triple>> = BTreeMap::new();
            if doc.quads.is_empty() {
                return Err(StoreError::Unloadable { source_name: doc.source.clone(), message: "the document holds no triples".into() });
            }
            for q in doc.quads {
                let g = match q.graph_name {
                    GraphName::DefaultGraph => opts.graph.clone(),
                    GraphName::NamedNode(n) => Some(n),
                    GraphName::BlankNode(_) => return Err(StoreError::Unloadable { source_name: doc.source.clone(), message: "a graph is named by a blank node; metrograph graphs need IRIs".into() }),
                };
                groups.entry(g).or_default().push(Triple::new(q.subject, q.predicate, q.object));
            }
            for (g, triples) in groups {
                let (root, kind) = model_root(&triples).map_err(|m| StoreError::Unloadable { source_name: doc.source.clone(), message: m })?;
                let graph = match g {
                    Some(g) => g,
                    None => match &root {
                        Some(r) => graph_for_root(r).map_err(|m| StoreError::Unloadable { source_name: doc.source.clone(), message: m })?,
                        None => {
                            return Err(StoreError::Unloadable {
                                source_name: doc.source.clone(),
                                message: "cannot tell which graph it belongs in: it types no mg:Workpiece, mg:MeasurementPlan, mg:Execution or mg:AnalysisRun; pass --graph IRI".into(),
                            })
                        }
                    },
                };
                if is_reserved(&graph) && !reserved_ok {
                    return Err(StoreError::Unloadable { source_name: doc.source.clone(), message: format!("graph <{}> is reserved for metrograph itself (use `metrograph init`)", graph.as_str()) });
                }
                let kind = if reserved_ok {
                    if graph.as_str() == vocab::GRAPH_ONTOLOGY {
                        "OntologyGraph"
                    } else {
                        "CatalogueGraph"
                    }
                } else {
                    kind
                };
                if let Some(existing) = by_graph.get_mut(graph.as_str()) {
                    if !reserved_ok {
                        return Err(StoreError::Unloadable { source_name: doc.source.clone(), message: format!("{} also goes to graph <{}>; one graph comes from one file", existing.source, graph.as_str()) });
                    }
                    existing.triples.extend(triples);
                    existing.source = format!("{} {}", existing.source, doc.source);
                    existing.sha256 = super::sha256_hex(format!("{}{}", existing.sha256, doc.sha256).as_bytes());
                    continue;
                }
                let exists = self.contains_graph(graph.as_ref())?;
                by_graph.insert(graph.as_str().to_owned(), PlannedGraph { graph, kind, root, source: doc.source.clone(), sha256: doc.sha256.clone(), triples, exists });
            }
        }
        Ok(by_graph.into_values().collect())
    }

    fn registry_hashes(&self) -> Result<BTreeMap<String, String>, StoreError> {
        let q = format!("SELECT ?g ?h WHERE {{ GRAPH <{}> {{ ?g <{}> ?h }} }}", vocab::GRAPH_REGISTRY, vocab::mg("sha256"));
        let mut out = BTreeMap::new();
        if let QueryOutcome::Solutions { rows, .. } = self.query(&q)? {
            for row in rows {
                if let (Some(Term::NamedNode(g)), Some(Term::Literal(h))) = (&row[0], &row[1]) {
                    out.insert(g.as_str().to_owned(), h.value().to_owned());
                }
            }
        }
        Ok(out)
    }

    fn registered_kind(&self, graph: &NamedNode) -> Result<Option<String>, StoreError> {
        Ok(self.graphs()?.into_iter().find(|g| g.graph == graph.as_str()).and_then(|g| g.kind))
    }

    /// Every named graph with what the registry knows of it.
    pub fn graphs(&self) -> Result<Vec<GraphInfo>, StoreError> {
        let q = format!(
            "SELECT ?g (SAMPLE(?k) AS ?kind) (SAMPLE(?r) AS ?root) (SAMPLE(?f) AS ?file) (SAMPLE(?h) AS ?hash) (SAMPLE(?n) AS ?count)
             WHERE {{ GRAPH <{reg}> {{ ?g a <{mg}ModelGraph> .
                 OPTIONAL {{ ?g <{mg}graphKind> ?k }} OPTIONAL {{ ?g <{mg}describes> ?r }}
                 OPTIONAL {{ ?g <{mg}filePath> ?f }} OPTIONAL {{ ?g <{mg}sha256> ?h }} OPTIONAL {{ ?g <{mg}tripleCount> ?n }} }} }}
             GROUP BY ?g",
            reg = vocab::GRAPH_REGISTRY,
            mg = vocab::MG
        );
        let mut known: BTreeMap<String, GraphInfo> = BTreeMap::new();
        if let QueryOutcome::Solutions { rows, .. } = self.query(&q)? {
            for row in rows {
                let text = |t: &Option<Term>| match t {
                    Some(Term::NamedNode(n)) => Some(n.as_str().to_owned()),
                    Some(Term::Literal(l)) => Some(l.value().to_owned()),
                    _ => None,
                };
                let Some(g) = text(&row[0]) else { continue };
                known.insert(
                    g.clone(),
                    GraphInfo {
                        graph: g,
                        kind: text(&row[1]).map(|k| k.trim_start_matches(vocab::MG).to_owned()),
                        describes: text(&row[2]),
                        source: text(&row[3]),
                        sha256: text(&row[4]),
                        triples: text(&row[5]).and_then(|n| n.parse().ok()).unwrap_or(0),
                    },
                );
            }
        }
        let mut out = Vec::new();
        for g in self.graph_names()? {
            if g.as_str() == vocab::GRAPH_REGISTRY {
                continue;
            }
            out.push(known.remove(g.as_str()).unwrap_or(GraphInfo { graph: g.as_str().to_owned(), kind: None, describes: None, source: None, sha256: None, triples: 0 }));
        }
        Ok(out)
    }

    /// Deletes a graph whole, with its registry entry, in one transaction.
    /// Execution graphs are never deleted: acquired data are kept.
    pub fn drop_graph(&self, graph: NamedNodeRef<'_>) -> Result<(), StoreError> {
        if !self.contains_graph(graph)? {
            return Err(StoreError::UnknownGraph(graph.as_str().to_owned()));
        }
        let g = graph.into_owned();
        if self.registered_kind(&g)?.as_deref() == Some("ExecutionGraph") {
            return Err(StoreError::GraphExists { graph: g.as_str().to_owned(), why: "it holds an execution; acquired data are never deleted".into() });
        }
        if is_reserved(&g) {
            return Err(StoreError::Unloadable { source_name: g.as_str().to_owned(), message: "reserved graphs are managed by `metrograph init`".into() });
        }
        if let Some(local) = self.local() {
            let mut tx = local.start_transaction().map_err(|e| StoreError::storage(self.location(), e))?;
            tx.clear_graph(g.as_ref()).map_err(|e| StoreError::storage(self.location(), e))?;
            tx.remove_named_graph(g.as_ref()).map_err(|e| StoreError::storage(self.location(), e))?;
            remove_registry_entry(&mut tx, &g).map_err(|e| StoreError::storage(self.location(), e))?;
            tx.commit().map_err(|e| StoreError::storage(self.location(), e))
        } else {
            self.update(&format!("DROP SILENT GRAPH {g} ; DELETE WHERE {{ GRAPH <{}> {{ {g} ?p ?o }} }}", vocab::GRAPH_REGISTRY))
        }
    }

    /// Validates the whole store against the shapes it holds.
    pub fn validate(&self) -> Result<ValidationReport, StoreError> {
        match self.local() {
            Some(local) => shacl::validate_store(local, None),
            None => shacl::validate_store(&self.snapshot()?, None),
        }
    }
}

/// Each source file with the subjects it brought (to name the file of a
/// violation); read from the quads, as the planned graphs gave theirs up.
fn to_write_sources(planned: &[PlannedGraph], quads: &[Quad]) -> Vec<(String, Vec<Term>)> {
    planned
        .iter()
        .map(|p| {
            let graph = GraphName::NamedNode(p.graph.clone());
            (p.source.clone(), quads.iter().filter(|q| q.graph_name == graph).map(|q| Term::from(q.subject.clone())).collect())
        })
        .collect()
}

fn registry_quads(p: &PlannedGraph) -> Vec<Quad> {
    let reg = GraphName::NamedNode(nn(vocab::GRAPH_REGISTRY));
    let s = p.graph.clone();
    let q = |pred: String, o: Term| Quad::new(s.clone(), nn(&pred), o, reg.clone());
    let mut out = vec![
        q(vocab::RDF_TYPE.into(), nn(&vocab::mg("ModelGraph")).into()),
        q(vocab::mg("graphKind"), nn(&vocab::mg(p.kind)).into()),
        q(vocab::mg("filePath"), Literal::new_simple_literal(&p.source).into()),
        q(vocab::mg("sha256"), Literal::new_simple_literal(&p.sha256).into()),
        q(vocab::mg("tripleCount"), Literal::from(p.triples.len() as i64).into()),
        q(format!("{}generatedAtTime", vocab::PROV), Literal::new_typed_literal(crate::util::now_rfc3339(), nn(&format!("{}dateTime", vocab::XSD))).into()),
    ];
    if let Some(r) = &p.root {
        out.push(q(vocab::mg("describes"), r.clone().into()));
    }
    out
}

fn remove_registry_entry(tx: &mut oxigraph::store::Transaction<'_>, graph: &NamedNode) -> Result<(), oxigraph::store::StorageError> {
    let reg = nn(vocab::GRAPH_REGISTRY);
    let old: Vec<Quad> = tx.quads_for_pattern(Some(graph.as_ref().into()), None, None, Some(GraphNameRef::NamedNode(reg.as_ref()))).collect::<Result<_, _>>()?;
    for q in &old {
        tx.remove(q);
    }
    Ok(())
}

fn remote_load_update(replaced: &[NamedNode], quads: &[Quad]) -> String {
    let mut u = String::new();
    for g in replaced {
        u.push_str(&format!("DROP SILENT GRAPH {g} ;\n"));
        u.push_str(&format!("DELETE WHERE {{ GRAPH <{}> {{ {g} ?p ?o }} }} ;\n", vocab::GRAPH_REGISTRY));
    }
    let mut by_graph: BTreeMap<String, Vec<&Quad>> = BTreeMap::new();
    for q in quads {
        by_graph.entry(q.graph_name.to_string()).or_default().push(q);
    }
    u.push_str("INSERT DATA {\n");
    for (g, qs) in by_graph {
        u.push_str(&format!("GRAPH {g} {{\n"));
        for q in qs {
            // N-Triples syntax of terms is valid SPARQL term syntax.
            u.push_str(&format!("{} {} {} .\n", q.subject, q.predicate, q.object));
        }
        u.push_str("}\n");
    }
    u.push('}');
    u
}
