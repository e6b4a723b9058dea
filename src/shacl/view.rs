//! Read access to RDF data for the engine: the union of all graphs of a
//! store or of an open transaction.

use oxigraph::model::{NamedNode, NamedOrBlankNode, NamedOrBlankNodeRef, Term, TermRef};
use oxigraph::sparql::{SparqlEvaluator, Variable};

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
    /// Runs a SELECT with `$this` bound to `this`.
    fn select_this(&self, query: &str, this: &Term) -> Result<QueryOutcome, StoreError>;
}

fn subject_ref(t: &Term) -> Option<NamedOrBlankNodeRef<'_>> {
    match t {
        Term::NamedNode(n) => Some(n.as_ref().into()),
        Term::BlankNode(b) => Some(b.as_ref().into()),
        _ => None,
    }
}

fn dedup(mut v: Vec<Term>) -> Vec<Term> {
    v.sort_by(|a, b| a.to_string().cmp(&b.to_string()));
    v.dedup();
    v
}

fn storage(e: oxigraph::store::StorageError) -> StoreError {
    StoreError::storage("validation", e)
}

fn subject_term(s: NamedOrBlankNode) -> Term {
    s.into()
}

macro_rules! impl_view {
    ($ty:ty, $bind:ident) => {
        impl View for $ty {
            fn objects(&self, s: &Term, p: &NamedNode) -> Result<Vec<Term>, StoreError> {
                let Some(s) = subject_ref(s) else { return Ok(Vec::new()) };
                let mut out = Vec::new();
                for q in self.0.quads_for_pattern(Some(s), Some(p.as_ref()), None, None) {
                    out.push(q.map_err(storage)?.object);
                }
                Ok(dedup(out))
            }
            fn subjects(&self, p: &NamedNode, o: &Term) -> Result<Vec<Term>, StoreError> {
                let o: TermRef<'_> = o.as_ref();
                let mut out = Vec::new();
                for q in self.0.quads_for_pattern(None, Some(p.as_ref()), Some(o), None) {
                    out.push(subject_term(q.map_err(storage)?.subject));
                }
                Ok(dedup(out))
            }
            fn predicate_objects(&self, s: &Term) -> Result<Vec<(NamedNode, Term)>, StoreError> {
                let Some(s) = subject_ref(s) else { return Ok(Vec::new()) };
                let mut out = Vec::new();
                for q in self.0.quads_for_pattern(Some(s), None, None, None) {
                    let q = q.map_err(storage)?;
                    out.push((q.predicate, q.object));
                }
                out.sort_by(|a, b| (a.0.as_str(), a.1.to_string()).cmp(&(b.0.as_str(), b.1.to_string())));
                out.dedup();
                Ok(out)
            }
            fn with_predicate(&self, p: &NamedNode) -> Result<Vec<(Term, Term)>, StoreError> {
                let mut out = Vec::new();
                for q in self.0.quads_for_pattern(None, Some(p.as_ref()), None, None) {
                    let q = q.map_err(storage)?;
                    out.push((subject_term(q.subject), q.object));
                }
                Ok(out)
            }
            fn select_this(&self, query: &str, this: &Term) -> Result<QueryOutcome, StoreError> {
                let mut prepared = SparqlEvaluator::new()
                    .parse_query(query)
                    .map_err(|e| StoreError::Shapes(format!("SPARQL constraint does not parse: {e}")))?
                    .substitute_variable(Variable::new_unchecked("this"), this.clone());
                prepared.dataset_mut().set_default_graph_as_union();
                let results = prepared.$bind(self.0).execute().map_err(|e| StoreError::Sparql(e.to_string()))?;
                collect_results(results)
            }
        }
    };
}

pub(crate) struct StoreView<'a>(pub &'a oxigraph::store::Store);
pub(crate) struct TxView<'a, 'b>(pub &'a oxigraph::store::Transaction<'b>);

impl_view!(StoreView<'_>, on_store);
impl_view!(TxView<'_, '_>, on_transaction);
