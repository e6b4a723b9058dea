//! Validation results and their rendering for people and for `--json`.

use std::fmt::Write as _;

use oxigraph::model::Term;

/// SHACL severities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
pub enum Severity {
    Violation,
    Warning,
    Info,
}

/// One thing found wrong.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ValidationResult {
    /// The node that failed, in N-Triples syntax.
    pub focus: String,
    /// The path from the focus node to the failing values, in SPARQL syntax.
    pub path: Option<String>,
    /// The failing value, in N-Triples syntax.
    pub value: Option<String>,
    /// The SHACL component, e.g. `sh:MinCountConstraintComponent`.
    pub component: String,
    /// The shape (N-Triples syntax; blank shapes are named by their parent).
    pub shape: String,
    /// The shape's `sh:message`, or a generated description.
    pub message: String,
    /// What exactly was compared.
    pub detail: String,
    pub severity: Severity,
    /// The input file the focus node is described in, when validating a load.
    pub source: Option<String>,
}

/// Everything validation found.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ValidationReport {
    pub results: Vec<ValidationResult>,
    /// How many (shape, focus node) pairs were checked.
    pub checks: usize,
}

impl ValidationReport {
    /// True when no result has severity Violation.
    pub fn conforms(&self) -> bool {
        !self.results.iter().any(|r| r.severity == Severity::Violation)
    }

    /// Annotates results with the file whose triples describe their focus node.
    pub fn with_sources(mut self, sources: &[(String, Vec<Term>)]) -> Self {
        for r in &mut self.results {
            for (file, subjects) in sources {
                if subjects.iter().any(|s| s.to_string() == r.focus) {
                    r.source = Some(file.clone());
                    break;
                }
            }
        }
        self
    }

    /// A human-readable, multi-line account (at most 50 results listed).
    pub fn describe(&self) -> String {
        let violations = self.results.iter().filter(|r| r.severity == Severity::Violation).count();
        let mut s = format!("{} violation(s), {} other result(s) of the SHACL shapes", violations, self.results.len() - violations);
        for r in self.results.iter().take(50) {
            let _ = write!(s, "\n  {:?}: ", r.severity);
            if let Some(src) = &r.source {
                let _ = write!(s, "{src}: ");
            }
            let _ = write!(s, "focus node {}", r.focus);
            if let Some(p) = &r.path {
                let _ = write!(s, ", path {p}");
            }
            if let Some(v) = &r.value {
                let _ = write!(s, ", value {v}");
            }
            if r.message == r.detail {
                let _ = write!(s, ": {} ({})", r.message, r.component);
            } else {
                let _ = write!(s, ": {} ({}; {})", r.message, r.detail, r.component);
            }
        }
        if self.results.len() > 50 {
            let _ = write!(s, "\n  ... and {} more", self.results.len() - 50);
        }
        s
    }
}
