//! Read access to RDF data for the engine.
//!
//! [`IndexedView`] holds quads in hash indexes (by subject, object and
//! predicate), optionally layered over a committed Oxigraph store: what a
//! load validates is "the store as it would be after the load" without
//! writing anything. The base store is consulted only for IRIs it actually
//! mentions (one seek each, cached); blank nodes of new data are fresh and
//! never looked up there.

use std::cell::RefCell;
use std::collections::HashSet;

use rustc_hash::FxHashMap as HashMap;

use oxigraph::model::{GraphNameRef, NamedNode, NamedNodeRef, NamedOrBlankNodeRef, Quad, Term, TermRef};
use oxigraph::sparql::SparqlEvaluator;

use crate::store::{collect_results, QueryOutcome, StoreError};

pub(crate) trait View {
    /// Objects of `(s, p, ?)` in any graph, deduplicated.
    fn objects(&self, s: &Term, p: &NamedNode) -> Result<Vec<Term>, StoreError>;
    /// Subjects of `(?, p, o)` in any graph, deduplicated.
    fn subjects(&self, p: &NamedNode, o: &Term) -> Result<Vec<Term>, StoreError>;
    /// All `(p, o)` of subject `s`.
    fn predicate_objects(&self, s: &Term) -> Result<Vec<(NamedNode, Term)>, StoreError>;
    /// All `(s, o)` with predicate `p`.
    fn with_predicate(&self, p: &NamedNode) -> Result<Vec<(Term, Term)>, StoreError>;
    /// Runs a SELECT over the view (SPARQL-based constraints, `$this` free).
    fn select_all(&self, query: &str) -> Result<QueryOutcome, StoreError>;
}

fn storage(e: oxigraph::store::StorageError) -> StoreError {
    StoreError::storage("validation", e)
}

fn subject_ref(t: &Term) -> Option<NamedOrBlankNodeRef<'_>> {
    match t {
        Term::NamedNode(n) => Some(n.as_ref().into()),
        Term::BlankNode(b) => Some(b.as_ref().into()),
        _ => None,
    }
}

fn push_unique<T: PartialEq>(v: &mut Vec<T>, x: T) {
    if !v.contains(&x) {
        v.push(x);
    }
}

fn select_on(store: &oxigraph::store::Store, query: &str) -> Result<QueryOutcome, StoreError> {
    let mut prepared = SparqlEvaluator::new().parse_query(query).map_err(|e| StoreError::Shapes(format!("SPARQL constraint does not parse: {e}")))?;
    prepared.dataset_mut().set_default_graph_as_union();
    let results = prepared.on_store(store).execute().map_err(|e| StoreError::Sparql(e.to_string()))?;
    collect_results(results)
}

/// A committed store seen without some of its graphs (those a load replaces).
pub(crate) struct Base<'a> {
    pub store: &'a oxigraph::store::Store,
    pub hidden: HashSet<NamedNode>,
}

impl Base<'_> {
    fn visible(&self, q: &Quad) -> bool {
        match &q.graph_name {
            oxigraph::model::GraphName::NamedNode(g) => !self.hidden.contains(g),
            _ => true,
        }
    }
}

/// Quads in memory, optionally over a committed base store. The indexes
/// borrow the caller's quads (no term is copied to build them: a 250,000-
/// quad plan graph indexes in a fraction of the time owned keys took).
pub(crate) struct IndexedView<'a> {
    by_subject: HashMap<TermRef<'a>, Vec<(NamedNodeRef<'a>, TermRef<'a>)>>,
    by_object: HashMap<TermRef<'a>, Vec<(NamedNodeRef<'a>, TermRef<'a>)>>,
    by_predicate: HashMap<NamedNodeRef<'a>, Vec<(TermRef<'a>, TermRef<'a>)>>,
    base: Option<Base<'a>>,
    /// For SPARQL constraints: the store to run them on, or (over a base)
    /// a scratch store built on first use from `sparql_context` and the new quads.
    sparql_store: Option<&'a oxigraph::store::Store>,
    new: &'a [Quad],
    sparql_context: Vec<Quad>,
    scratch: RefCell<Option<oxigraph::store::Store>>,
    in_base_as_subject: RefCell<HashMap<Term, bool>>,
    in_base_as_object: RefCell<HashMap<Term, bool>>,
    base_objects: RefCell<HashMap<(Term, NamedNode), Vec<Term>>>,
}

type Indexes<'a> = (HashMap<TermRef<'a>, Vec<(NamedNodeRef<'a>, TermRef<'a>)>>, HashMap<TermRef<'a>, Vec<(NamedNodeRef<'a>, TermRef<'a>)>>, HashMap<NamedNodeRef<'a>, Vec<(TermRef<'a>, TermRef<'a>)>>);

impl<'a> IndexedView<'a> {
    fn index(quads: &'a [Quad]) -> Indexes<'a> {
        let mut by_subject: HashMap<TermRef<'a>, Vec<(NamedNodeRef<'a>, TermRef<'a>)>> = HashMap::default();
        let mut by_object: HashMap<TermRef<'a>, Vec<(NamedNodeRef<'a>, TermRef<'a>)>> = HashMap::default();
        let mut by_predicate: HashMap<NamedNodeRef<'a>, Vec<(TermRef<'a>, TermRef<'a>)>> = HashMap::default();
        for q in quads {
            let s: TermRef<'a> = match &q.subject {
                oxigraph::model::NamedOrBlankNode::NamedNode(n) => n.as_ref().into(),
                oxigraph::model::NamedOrBlankNode::BlankNode(b) => b.as_ref().into(),
            };
            let (p, o) = (q.predicate.as_ref(), q.object.as_ref());
            by_subject.entry(s).or_default().push((p, o));
            by_object.entry(o).or_default().push((p, s));
            by_predicate.entry(p).or_default().push((s, o));
        }
        (by_subject, by_object, by_predicate)
    }

    /// Every quad of `store` (read by the caller into `quads`), for
    /// whole-store validation.
    pub fn of_store(store: &'a oxigraph::store::Store, quads: &'a [Quad]) -> Self {
        let (by_subject, by_object, by_predicate) = Self::index(quads);
        IndexedView {
            by_subject,
            by_object,
            by_predicate,
            base: None,
            sparql_store: Some(store),
            new: &[],
            sparql_context: Vec::new(),
            scratch: RefCell::new(None),
            in_base_as_subject: RefCell::new(HashMap::default()),
            in_base_as_object: RefCell::new(HashMap::default()),
            base_objects: RefCell::new(HashMap::default()),
        }
    }

    /// New quads over a committed base (load validation). SPARQL
    /// constraints see the new quads plus `sparql_context` (the ontology).
    pub fn layered(new: &'a [Quad], base: Base<'a>, sparql_context: Vec<Quad>) -> Self {
        let (by_subject, by_object, by_predicate) = Self::index(new);
        IndexedView {
            by_subject,
            by_object,
            by_predicate,
            base: Some(base),
            sparql_store: None,
            new,
            sparql_context,
            scratch: RefCell::new(None),
            in_base_as_subject: RefCell::new(HashMap::default()),
            in_base_as_object: RefCell::new(HashMap::default()),
            base_objects: RefCell::new(HashMap::default()),
        }
    }

    fn base_has(&self, t: &Term, as_subject: bool) -> Result<bool, StoreError> {
        let Some(base) = &self.base else { return Ok(false) };
        if matches!(t, Term::BlankNode(_)) && self.by_subject.contains_key(&t.as_ref()) {
            return Ok(false); // parser-minted, fresh
        }
        let cache = if as_subject { &self.in_base_as_subject } else { &self.in_base_as_object };
        if let Some(&b) = cache.borrow().get(t) {
            return Ok(b);
        }
        let mut found = false;
        let iter = if as_subject { subject_ref(t).map(|s| base.store.quads_for_pattern(Some(s), None, None, None)) } else { Some(base.store.quads_for_pattern(None, None, Some(t.as_ref()), None)) };
        if let Some(iter) = iter {
            for q in iter {
                if base.visible(&q.map_err(storage)?) {
                    found = true;
                    break;
                }
            }
        }
        cache.borrow_mut().insert(t.clone(), found);
        Ok(found)
    }
}

impl View for IndexedView<'_> {
    fn objects(&self, s: &Term, p: &NamedNode) -> Result<Vec<Term>, StoreError> {
        let mut out = Vec::new();
        if let Some(v) = self.by_subject.get(&s.as_ref()) {
            let p = p.as_ref();
            for (pp, o) in v {
                if *pp == p {
                    push_unique(&mut out, o.into_owned());
                }
            }
        }
        if self.base_has(s, true)? {
            // Cached: the same few base nodes (sensors, features, classes)
            // are asked about once per referring node, thousands of times.
            let key = (s.clone(), p.clone());
            if let Some(v) = self.base_objects.borrow().get(&key) {
                for o in v {
                    push_unique(&mut out, o.clone());
                }
                return Ok(out);
            }
            let base = self.base.as_ref().expect("base_has implies a base");
            let mut found = Vec::new();
            if let Some(sr) = subject_ref(s) {
                for q in base.store.quads_for_pattern(Some(sr), Some(p.as_ref()), None, None) {
                    let q = q.map_err(storage)?;
                    if base.visible(&q) {
                        push_unique(&mut found, q.object);
                    }
                }
            }
            for o in &found {
                push_unique(&mut out, o.clone());
            }
            self.base_objects.borrow_mut().insert(key, found);
        }
        Ok(out)
    }

    fn subjects(&self, p: &NamedNode, o: &Term) -> Result<Vec<Term>, StoreError> {
        let mut out = Vec::new();
        if let Some(v) = self.by_object.get(&o.as_ref()) {
            let p = p.as_ref();
            for (pp, s) in v {
                if *pp == p {
                    push_unique(&mut out, s.into_owned());
                }
            }
        }
        if self.base_has(o, false)? {
            let base = self.base.as_ref().expect("base_has implies a base");
            let or: TermRef<'_> = o.as_ref();
            for q in base.store.quads_for_pattern(None, Some(p.as_ref()), Some(or), None) {
                let q = q.map_err(storage)?;
                if base.visible(&q) {
                    push_unique(&mut out, q.subject.into());
                }
            }
        }
        Ok(out)
    }

    fn predicate_objects(&self, s: &Term) -> Result<Vec<(NamedNode, Term)>, StoreError> {
        let mut out: Vec<(NamedNode, Term)> = self.by_subject.get(&s.as_ref()).map_or_else(Vec::new, |v| v.iter().map(|(p, o)| (p.into_owned(), o.into_owned())).collect());
        if self.base_has(s, true)? {
            let base = self.base.as_ref().expect("base_has implies a base");
            if let Some(sr) = subject_ref(s) {
                for q in base.store.quads_for_pattern(Some(sr), None, None, None) {
                    let q = q.map_err(storage)?;
                    if base.visible(&q) {
                        out.push((q.predicate, q.object));
                    }
                }
            }
        }
        out.sort_by(|a, b| (a.0.as_str(), a.1.to_string()).cmp(&(b.0.as_str(), b.1.to_string())));
        out.dedup();
        Ok(out)
    }

    fn with_predicate(&self, p: &NamedNode) -> Result<Vec<(Term, Term)>, StoreError> {
        let mut out: Vec<(Term, Term)> = self.by_predicate.get(&p.as_ref()).map_or_else(Vec::new, |v| v.iter().map(|(s, o)| (s.into_owned(), o.into_owned())).collect());
        if let Some(base) = &self.base {
            for q in base.store.quads_for_pattern(None, Some(p.as_ref()), None, None) {
                let q = q.map_err(storage)?;
                if base.visible(&q) {
                    out.push((q.subject.into(), q.object));
                }
            }
        }
        Ok(out)
    }

    fn select_all(&self, query: &str) -> Result<QueryOutcome, StoreError> {
        if let Some(store) = self.sparql_store {
            return select_on(store, query);
        }
        if self.scratch.borrow().is_none() {
            let store = oxigraph::store::Store::new().map_err(storage)?;
            store.extend(self.sparql_context.iter().chain(self.new.iter()).cloned()).map_err(storage)?;
            *self.scratch.borrow_mut() = Some(store);
        }
        let guard = self.scratch.borrow();
        select_on(guard.as_ref().expect("built above"), query)
    }
}

/// The quads of one named graph of `store` (the ontology, for SPARQL constraints).
pub(crate) fn graph_quads(store: &oxigraph::store::Store, graph: &NamedNode) -> Result<Vec<Quad>, StoreError> {
    store.quads_for_pattern(None, None, None, Some(GraphNameRef::NamedNode(graph.as_ref()))).collect::<Result<Vec<_>, _>>().map_err(storage)
}
