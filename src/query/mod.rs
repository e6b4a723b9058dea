//! The SPARQL query library of `queries/` and parameter binding.
//!
//! Each library query is a `.rq` file whose header comment documents it:
//!
//! ```text
//! # Features and their tolerances for a workpiece.       <- title (first line)
//! #
//! # Free text saying what it answers.                    <- description
//! #
//! # param: workpiece iri The workpiece whose ...          <- NAME KIND [optional] TEXT
//! # example: --param workpiece=https://...               <- the call used in tests and `inspect`
//! ```
//!
//! Parameters are bound as RDF terms in the parsed algebra, never spliced
//! into the query text, so a value cannot change the query's shape: the
//! term replaces the variable in every triple and path pattern (so an
//! OPTIONAL about a bound feature stays cheap), and a `VALUES` block joined
//! beneath the modifiers keeps it bound for projections and expressions.
//! Kinds: `iri`, `string`, `decimal`, `integer`, `boolean`.

mod format;
mod library;
pub mod rows;
mod substitute;

pub use format::{format_outcome, OutputFormat};
pub use library::{library, LibraryQuery};

use oxigraph::model::{Literal, NamedNode, Term};
use spargebra::algebra::GraphPattern;
use spargebra::term::GroundTerm;

use crate::vocab;

/// The kind of value a parameter takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ParamKind {
    Iri,
    String,
    Decimal,
    Integer,
    Boolean,
}

/// A declared parameter of a query.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ParamDecl {
    pub name: String,
    pub kind: ParamKind,
    pub optional: bool,
    pub description: String,
}

/// A query's documentation, parsed from its header comment.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct QueryDoc {
    pub title: String,
    pub description: String,
    pub params: Vec<ParamDecl>,
    /// `(name, value)` pairs of the documented example call.
    pub example: Vec<(String, String)>,
}

/// Errors of query preparation: always the user's input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum QueryError {
    #[error("{query}: unknown parameter `{name}`; it declares {declared}")]
    UnknownParam { query: String, name: String, declared: String },
    #[error("{query}: parameter `{name}` is required ({description})")]
    MissingParam { query: String, name: String, description: String },
    #[error("{query}: parameter `{name}`: {message}")]
    BadValue { query: String, name: String, message: String },
    #[error("{query}: parameter given as `{arg}`; write NAME=VALUE")]
    BadArgument { query: String, arg: String },
    #[error("{query}: header: {message}")]
    BadHeader { query: String, message: String },
    #[error("{query}: does not parse: {message}")]
    Syntax { query: String, message: String },
    #[error("`{query}` is not a library query (see `metrograph queries`)")]
    NotInLibrary { query: String },
}

/// Parses the header comment of a query text.
pub fn parse_doc(name: &str, text: &str) -> Result<QueryDoc, QueryError> {
    let mut doc = QueryDoc::default();
    let mut description: Vec<String> = Vec::new();
    for line in text.lines() {
        let Some(comment) = line.trim_start().strip_prefix('#') else {
            if line.trim().is_empty() {
                continue;
            }
            break;
        };
        let comment = comment.strip_prefix(' ').unwrap_or(comment);
        if let Some(rest) = comment.strip_prefix("param:") {
            let mut words = rest.split_whitespace();
            let (Some(pname), Some(kind)) = (words.next(), words.next()) else {
                return Err(QueryError::BadHeader { query: name.into(), message: format!("`param:{rest}` needs NAME KIND TEXT") });
            };
            let kind = match kind {
                "iri" => ParamKind::Iri,
                "string" => ParamKind::String,
                "decimal" => ParamKind::Decimal,
                "integer" => ParamKind::Integer,
                "boolean" => ParamKind::Boolean,
                other => return Err(QueryError::BadHeader { query: name.into(), message: format!("parameter kind `{other}` is not iri|string|decimal|integer|boolean") }),
            };
            let mut rest_words: Vec<&str> = words.collect();
            let optional = rest_words.first() == Some(&"optional");
            if optional {
                rest_words.remove(0);
            }
            doc.params.push(ParamDecl { name: pname.to_owned(), kind, optional, description: rest_words.join(" ") });
        } else if let Some(rest) = comment.strip_prefix("example:") {
            let words: Vec<&str> = rest.split_whitespace().collect();
            let mut i = 0;
            while i < words.len() {
                if words[i] == "--param" && i + 1 < words.len() {
                    let (k, v) = words[i + 1].split_once('=').ok_or_else(|| QueryError::BadHeader { query: name.into(), message: format!("example parameter `{}` needs NAME=VALUE", words[i + 1]) })?;
                    doc.example.push((k.to_owned(), v.to_owned()));
                    i += 2;
                } else {
                    i += 1;
                }
            }
        } else if doc.title.is_empty() {
            doc.title = comment.trim().to_owned();
        } else if doc.params.is_empty() && doc.example.is_empty() {
            description.push(comment.trim().to_owned());
        }
    }
    doc.description = description.join(" ").trim().to_owned();
    if doc.title.is_empty() {
        return Err(QueryError::BadHeader { query: name.into(), message: "the first comment line must say what the query answers".into() });
    }
    Ok(doc)
}

/// Expands a prefixed name with the known prefixes, or checks an IRI.
pub fn parse_iri(value: &str) -> Result<NamedNode, String> {
    let v = value.trim();
    let v = v.strip_prefix('<').and_then(|x| x.strip_suffix('>')).unwrap_or(v);
    if let Some((prefix, local)) = v.split_once(':') {
        if let Some((_, ns)) = vocab::PREFIXES.iter().find(|(p, _)| *p == prefix) {
            if !local.starts_with("//") {
                return NamedNode::new(format!("{ns}{local}")).map_err(|e| e.to_string());
            }
        }
    }
    NamedNode::new(v).map_err(|e| format!("`{v}` is not an absolute IRI or known prefixed name ({e})"))
}

fn parse_value(kind: ParamKind, value: &str) -> Result<Term, String> {
    let xsd = |t: &str| NamedNode::new_unchecked(format!("{}{t}", vocab::XSD));
    Ok(match kind {
        ParamKind::Iri => parse_iri(value)?.into(),
        ParamKind::String => Literal::new_simple_literal(value).into(),
        ParamKind::Decimal => {
            let x: f64 = value.parse().map_err(|_| format!("`{value}` is not a number"))?;
            if !x.is_finite() {
                return Err(format!("`{value}` is not a finite number"));
            }
            Literal::new_typed_literal(value, xsd("decimal")).into()
        }
        ParamKind::Integer => {
            let x: i64 = value.parse().map_err(|_| format!("`{value}` is not an integer"))?;
            Literal::from(x).into()
        }
        ParamKind::Boolean => match value {
            "true" => Literal::from(true).into(),
            "false" => Literal::from(false).into(),
            _ => return Err(format!("`{value}` is not true or false")),
        },
    })
}

/// Splits `NAME=VALUE` arguments.
pub fn split_params(query: &str, args: &[String]) -> Result<Vec<(String, String)>, QueryError> {
    args.iter().map(|a| a.split_once('=').map(|(k, v)| (k.trim().to_owned(), v.to_owned())).ok_or_else(|| QueryError::BadArgument { query: query.into(), arg: a.clone() })).collect()
}

/// A library query with its parameters bound: the parameters' terms are
/// substituted into every triple and path pattern (so an OPTIONAL about a
/// bound feature is evaluated for that feature only), and a `VALUES` block
/// joined beneath the query's modifiers keeps them bound for projections and
/// expressions. Both backends run this one algebra.
#[derive(Debug, Clone)]
pub struct BoundQuery {
    pub algebra: spargebra::Query,
}

/// The library query `name` with `params` bound (messages name its file).
pub fn bind_library(name: &str, params: &[(String, String)]) -> Result<BoundQuery, QueryError> {
    let q = library().iter().find(|q| q.name == name).ok_or_else(|| QueryError::NotInLibrary { query: name.to_owned() })?;
    let doc = q.doc()?;
    bind(&q.path(), q.text, &doc, params)
}

/// Checks `params` against the query's declarations and binds them.
/// Undeclared names and missing required parameters are errors.
pub fn bind(name: &str, text: &str, doc: &QueryDoc, params: &[(String, String)]) -> Result<BoundQuery, QueryError> {
    let mut bound: Vec<(spargebra::term::Variable, GroundTerm)> = Vec::new();
    for (k, v) in params {
        let Some(decl) = doc.params.iter().find(|d| &d.name == k) else {
            let declared = if doc.params.is_empty() { "no parameters".to_owned() } else { doc.params.iter().map(|d| format!("`{}`", d.name)).collect::<Vec<_>>().join(", ") };
            return Err(QueryError::UnknownParam { query: name.into(), name: k.clone(), declared });
        };
        let term = parse_value(decl.kind, v).map_err(|m| QueryError::BadValue { query: name.into(), name: k.clone(), message: m })?;
        let ground = match term {
            Term::NamedNode(n) => GroundTerm::NamedNode(n),
            Term::Literal(l) => GroundTerm::Literal(l),
            _ => unreachable!("parse_value makes IRIs and literals only"),
        };
        if bound.iter().any(|(var, _)| var.as_str() == k) {
            return Err(QueryError::BadValue { query: name.into(), name: k.clone(), message: "given twice".into() });
        }
        bound.push((spargebra::term::Variable::new_unchecked(k.clone()), ground));
    }
    for d in &doc.params {
        if !d.optional && !bound.iter().any(|(v, _)| v.as_str() == d.name) {
            return Err(QueryError::MissingParam { query: name.into(), name: d.name.clone(), description: d.description.clone() });
        }
    }
    let parsed = spargebra::SparqlParser::new().parse_query(text).map_err(|e| QueryError::Syntax { query: name.into(), message: e.to_string() })?;
    if bound.is_empty() {
        return Ok(BoundQuery { algebra: parsed });
    }
    let subst = bound.clone();
    let variables: Vec<_> = bound.iter().map(|(v, _)| v.clone()).collect();
    let row: Vec<Option<GroundTerm>> = bound.into_iter().map(|(_, t)| Some(t)).collect();
    let values = GraphPattern::Values { variables, bindings: vec![row] };
    let f = |p: GraphPattern| inject(substitute::pattern(p, &subst), values.clone());
    let rebuilt = match parsed {
        spargebra::Query::Select { dataset, pattern, base_iri } => spargebra::Query::Select { dataset, pattern: f(pattern), base_iri },
        spargebra::Query::Construct { template, dataset, pattern, base_iri } => spargebra::Query::Construct { template, dataset, pattern: f(pattern), base_iri },
        spargebra::Query::Describe { dataset, pattern, base_iri } => spargebra::Query::Describe { dataset, pattern: f(pattern), base_iri },
        spargebra::Query::Ask { dataset, pattern, base_iri } => spargebra::Query::Ask { dataset, pattern: f(pattern), base_iri },
    };
    Ok(BoundQuery { algebra: rebuilt })
}

/// Joins `values` beneath the solution modifiers, projection, grouping and
/// top-level filters, so the bindings are in scope of the WHERE clause.
fn inject(pattern: GraphPattern, values: GraphPattern) -> GraphPattern {
    let b = |p: GraphPattern| Box::new(inject(p, values.clone()));
    match pattern {
        GraphPattern::Project { inner, variables } => GraphPattern::Project { inner: b(*inner), variables },
        GraphPattern::Distinct { inner } => GraphPattern::Distinct { inner: b(*inner) },
        GraphPattern::Reduced { inner } => GraphPattern::Reduced { inner: b(*inner) },
        GraphPattern::Slice { inner, start, length } => GraphPattern::Slice { inner: b(*inner), start, length },
        GraphPattern::OrderBy { inner, expression } => GraphPattern::OrderBy { inner: b(*inner), expression },
        GraphPattern::Group { inner, variables, aggregates } => GraphPattern::Group { inner: b(*inner), variables, aggregates },
        GraphPattern::Filter { expr, inner } => GraphPattern::Filter { expr, inner: b(*inner) },
        GraphPattern::Extend { inner, variable, expression } => GraphPattern::Extend { inner: b(*inner), variable, expression },
        other => GraphPattern::Join { left: Box::new(values), right: Box::new(other) },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q: &str = "# Things of a type.\n# param: kind iri The class.\n# param: n integer optional Limit.\nSELECT ?s WHERE { ?s a ?kind } ORDER BY ?s";

    #[test]
    fn bind_puts_values_under_the_projection() {
        let doc = parse_doc("t", Q).unwrap();
        let text = bind("t", Q, &doc, &[("kind".into(), "mg:Workpiece".into())]).unwrap().algebra.to_string();
        assert!(text.contains("WHERE { VALUES ( ?kind ) { ( <https://w3id.org/metrograph#Workpiece> )"), "{text}");
        assert!(text.contains("?s <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/metrograph#Workpiece>"), "{text}");
    }

    #[test]
    fn bind_refuses_unknown_and_missing_parameters() {
        let doc = parse_doc("t", Q).unwrap();
        let unknown = bind("t", Q, &doc, &[("kind".into(), "mg:X".into()), ("colour".into(), "red".into())]);
        assert!(matches!(unknown, Err(QueryError::UnknownParam { .. })));
        assert!(matches!(bind("t", Q, &doc, &[]), Err(QueryError::MissingParam { .. })));
    }

    #[test]
    fn bind_cannot_be_escaped_by_a_string_value() {
        let q = "# Labelled.\n# param: label string The label.\nSELECT ?s WHERE { ?s <http://www.w3.org/2000/01/rdf-schema#label> ?label }";
        let doc = parse_doc("t", q).unwrap();
        let evil = "x\" } ; DROP ALL ; SELECT * { \"";
        let bound = bind("t", q, &doc, &[("label".into(), evil.into())]).unwrap();
        // The value stays one literal, also after a trip through text: the
        // query is still one SELECT whose only VALUES row holds exactly the string.
        let text = crate::store::sparql_text::to_sparql_text(&bound.algebra);
        let Ok(spargebra::Query::Select { pattern, .. }) = spargebra::SparqlParser::new().parse_query(&text) else {
            panic!("bound query is no longer a SELECT: {text}");
        };
        fn find(p: &GraphPattern) -> Option<&Vec<Vec<Option<GroundTerm>>>> {
            match p {
                GraphPattern::Values { bindings, .. } => Some(bindings),
                GraphPattern::Project { inner, .. } => find(inner),
                GraphPattern::Join { left, right } => find(left).or_else(|| find(right)),
                _ => None,
            }
        }
        let rows = find(&pattern).expect("VALUES block");
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0][0], Some(GroundTerm::Literal(Literal::new_simple_literal(evil))));
    }
}
