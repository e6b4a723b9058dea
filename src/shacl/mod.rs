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
//! nothing of files, the CLI or geometry.

mod engine;
mod report;
mod view;

pub use report::{Severity, ValidationReport, ValidationResult};

use std::collections::HashSet;

use oxigraph::model::Term;

use crate::store::StoreError;

/// Validates every focus node of every shape found in `store` (restricted to
/// `focus` when given: how a load checks only what it adds).
pub fn validate_store(
    store: &oxigraph::store::Store,
    focus: Option<&HashSet<Term>>,
) -> Result<ValidationReport, StoreError> {
    engine::validate(&view::StoreView(store), focus)
}

/// The same, over the pending state of an open transaction.
pub fn validate_transaction(
    tx: &oxigraph::store::Transaction<'_>,
    focus: Option<&HashSet<Term>>,
) -> Result<ValidationReport, StoreError> {
    engine::validate(&view::TxView(tx), focus)
}
