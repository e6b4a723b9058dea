//! SHACL validation: a SHACL Core and SHACL-SPARQL engine that reads its
//! shapes from the store and checks the store (or an open transaction, so
//! a load is validated before it commits).
//!
//! Supported: targets (class with `rdfs:subClassOf*`, node, subjects-of,
//! objects-of, implicit class targets); paths (predicate, inverse, sequence,
//! alternative, zero-or-more, one-or-more, zero-or-one); the components
//! `class datatype nodeKind minCount maxCount minInclusive maxInclusive
//! minExclusive maxExclusive minLength maxLength pattern flags in hasValue
//! node property and or not xone sparql`. A shape that uses any other `sh:`
//! term is refused with an error naming it: a constraint is never skipped
//! silently. CI checks the same data with pySHACL.
//!
//! The engine depends on the store layer only through [`View`]; it knows
//! nothing of files, the CLI or geometry. Data are read into hash indexes
//! first: validating is then memory lookups, not database seeks.

mod engine;
mod report;
mod view;

pub use report::{Severity, ValidationReport, ValidationResult};

use std::collections::HashSet;

use oxigraph::model::{NamedNode, Quad, Term};

use crate::store::StoreError;

/// Validates every focus node of every shape found in `store` (restricted
/// to `focus` when given). The store is read once into memory.
pub fn validate_store(store: &oxigraph::store::Store, focus: Option<&HashSet<Term>>) -> Result<ValidationReport, StoreError> {
    let quads = store.iter().collect::<Result<Vec<_>, _>>().map_err(|e| StoreError::storage("validation", e))?;
    engine::validate(&view::IndexedView::of_store(store, &quads), focus)
}

/// Validates `focus` (the subjects of `new`) in the store as it would be
/// after adding `new` to `base` with the graphs `hidden` removed. Nothing
/// is written. SPARQL-based constraints see `new` plus `sparql_context`.
pub fn validate_load(new: &[Quad], base: &oxigraph::store::Store, hidden: HashSet<NamedNode>, sparql_context: Vec<Quad>, focus: &HashSet<Term>) -> Result<ValidationReport, StoreError> {
    let view = view::IndexedView::layered(new, view::Base { store: base, hidden }, sparql_context);
    engine::validate(&view, Some(focus))
}

/// The quads of one graph, for [`validate_load`]'s SPARQL context.
pub fn graph_quads(store: &oxigraph::store::Store, graph: &NamedNode) -> Result<Vec<Quad>, StoreError> {
    view::graph_quads(store, graph)
}
