//! Writing query results: an aligned table for people, and the W3C SPARQL
//! 1.1 result formats (CSV, TSV, JSON) for programs. Graph results are
//! written as N-Triples (table: Turtle).

use oxigraph::io::{RdfFormat, RdfSerializer};
use oxigraph::model::Term;
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsSerializer};
use oxigraph::sparql::QuerySolution;

use crate::store::QueryOutcome;
use crate::vocab;

/// The `--format` of `metrograph query`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    Table,
    Csv,
    Tsv,
    Json,
}

/// Abbreviates an IRI with the known prefixes (for tables only).
fn short(term: &Term) -> String {
    match term {
        Term::NamedNode(n) => {
            for (p, ns) in vocab::PREFIXES {
                if let Some(local) = n.as_str().strip_prefix(ns) {
                    if !local.is_empty() && local.chars().all(|c| c.is_alphanumeric() || "-_.".contains(c)) {
                        return format!("{p}:{local}");
                    }
                }
            }
            format!("<{}>", n.as_str())
        }
        Term::Literal(l) => l.value().to_owned(),
        other => other.to_string(),
    }
}

/// Serialises a query outcome.
pub fn format_outcome(outcome: &QueryOutcome, format: OutputFormat) -> Result<Vec<u8>, String> {
    match outcome {
        QueryOutcome::Graph(triples) => {
            let rdf = if format == OutputFormat::Table { RdfFormat::Turtle } else { RdfFormat::NTriples };
            let mut ser = RdfSerializer::from_format(rdf);
            if rdf == RdfFormat::Turtle {
                for (p, ns) in vocab::PREFIXES {
                    ser = ser.with_prefix(*p, *ns).map_err(|e| e.to_string())?;
                }
            }
            let mut w = ser.for_writer(Vec::new());
            for t in triples {
                w.serialize_triple(t).map_err(|e| e.to_string())?;
            }
            w.finish().map_err(|e| e.to_string())
        }
        QueryOutcome::Boolean(b) => match format {
            OutputFormat::Table => Ok(format!("{b}\n").into_bytes()),
            other => {
                let f = results_format(other);
                QueryResultsSerializer::from_format(f).serialize_boolean_to_writer(Vec::new(), *b).map_err(|e| e.to_string())
            }
        },
        QueryOutcome::Solutions { variables, rows } => match format {
            OutputFormat::Table => Ok(table(variables, rows).into_bytes()),
            other => {
                let f = results_format(other);
                let mut w = QueryResultsSerializer::from_format(f).serialize_solutions_to_writer(Vec::new(), variables.clone()).map_err(|e| e.to_string())?;
                for row in rows {
                    let solution = QuerySolution::from((variables.clone(), row.clone()));
                    w.serialize(&solution).map_err(|e| e.to_string())?;
                }
                w.finish().map_err(|e| e.to_string())
            }
        },
    }
}

fn results_format(f: OutputFormat) -> QueryResultsFormat {
    match f {
        OutputFormat::Csv => QueryResultsFormat::Csv,
        OutputFormat::Tsv => QueryResultsFormat::Tsv,
        _ => QueryResultsFormat::Json,
    }
}

fn table(variables: &[oxigraph::sparql::Variable], rows: &[Vec<Option<Term>>]) -> String {
    let header: Vec<String> = variables.iter().map(|v| v.as_str().to_owned()).collect();
    let cells: Vec<Vec<String>> = rows.iter().map(|r| r.iter().map(|c| c.as_ref().map(short).unwrap_or_default()).collect()).collect();
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in &cells {
        for (i, c) in r.iter().enumerate() {
            widths[i] = widths[i].max(c.chars().count());
        }
    }
    let line = |r: &[String]| {
        let mut s = String::new();
        for (i, c) in r.iter().enumerate() {
            if i > 0 {
                s.push_str("  ");
            }
            s.push_str(c);
            if i + 1 < r.len() {
                s.push_str(&" ".repeat(widths[i] - c.chars().count()));
            }
        }
        s.push('\n');
        s
    };
    let mut out = line(&header);
    out.push_str(&line(&widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>()));
    for r in &cells {
        out.push_str(&line(r));
    }
    out.push_str(&format!("({} row{})\n", rows.len(), if rows.len() == 1 { "" } else { "s" }));
    out
}
