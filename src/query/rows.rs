//! SELECT answers as rows keyed by variable name, and the readers of their
//! terms: how planning and the analysis record read the library's answers.

use std::collections::HashMap;

use oxigraph::model::Term;

use crate::store::QueryOutcome;

/// One solution: variable name → term (unbound variables absent).
pub type Row = HashMap<String, Term>;

/// The solutions of a SELECT as rows; None for an ASK or a graph result.
pub fn solution_rows(outcome: QueryOutcome) -> Option<Vec<Row>> {
    let QueryOutcome::Solutions { variables, rows } = outcome else {
        return None;
    };
    Some(rows.into_iter().map(|r| variables.iter().zip(r).filter_map(|(v, t)| t.map(|t| (v.as_str().to_owned(), t))).collect()).collect())
}

pub fn iri(r: &Row, k: &str) -> Option<String> {
    match r.get(k) {
        Some(Term::NamedNode(n)) => Some(n.as_str().to_owned()),
        _ => None,
    }
}
pub fn text(r: &Row, k: &str) -> Option<String> {
    match r.get(k) {
        Some(Term::Literal(l)) => Some(l.value().to_owned()),
        Some(Term::NamedNode(n)) => Some(n.as_str().to_owned()),
        _ => None,
    }
}
pub fn num(r: &Row, k: &str) -> Option<f64> {
    match r.get(k) {
        Some(Term::Literal(l)) => l.value().parse::<f64>().ok().filter(|x| x.is_finite()),
        _ => None,
    }
}
pub fn boolean(r: &Row, k: &str) -> Option<bool> {
    match r.get(k) {
        Some(Term::Literal(l)) => match l.value() {
            "true" | "1" => Some(true),
            "false" | "0" => Some(false),
            _ => None,
        },
        _ => None,
    }
}
