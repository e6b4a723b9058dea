//! Building a model graph's triples directly, with the content hash of
//! their N-Triples lines: what the plan graph and the analysis graph of a
//! geometry run share.
//!
//! Knows RDF terms (oxigraph's model) and our vocabulary's IRIs; knows
//! nothing of what a plan or a run is, nor how the store commits.
//!
//! The triples are built rather than written as Turtle and parsed back (at
//! 1,000 features the parse alone took 0.3 s). Blank nodes are labelled
//! from a prefix the caller derives from the graph's root IRI plus a
//! counter, so the same graph gives the same hash and its blank nodes
//! cannot meet another graph's.

use std::io::Write;

use oxigraph::model::{BlankNode, Literal, NamedNode, NamedOrBlankNode, Term, Triple};
use sha2::{Digest, Sha256};

use crate::store::RdfDocument;
use crate::vocab;

pub const XSD_DOUBLE: &str = "http://www.w3.org/2001/XMLSchema#double";
pub const XSD_DECIMAL: &str = "http://www.w3.org/2001/XMLSchema#decimal";
pub const XSD_INTEGER: &str = "http://www.w3.org/2001/XMLSchema#integer";
pub const XSD_BOOLEAN: &str = "http://www.w3.org/2001/XMLSchema#boolean";
pub const XSD_DATETIME: &str = "http://www.w3.org/2001/XMLSchema#dateTime";

pub fn nn(iri: impl Into<String>) -> NamedNode {
    NamedNode::new_unchecked(iri)
}
pub fn mg(local: &str) -> NamedNode {
    nn(vocab::mg(local))
}
pub fn prov(local: &str) -> NamedNode {
    nn(format!("{}{local}", vocab::PROV))
}
pub fn typed(lexical: impl Into<String>, datatype: &str) -> Term {
    Literal::new_typed_literal(lexical, nn(datatype)).into()
}
pub fn double(v: f64) -> Term {
    typed(crate::turtle_text::num(v), XSD_DOUBLE)
}
/// A decimal rounded to 1e-6, for values read by people (head angles).
pub fn decimal(v: f64) -> Term {
    let r = (v * 1e6).round() / 1e6;
    let s = format!("{r}");
    typed(if s.contains('.') { s } else { format!("{s}.0") }, XSD_DECIMAL)
}
pub fn integer(v: usize) -> Term {
    typed(v.to_string(), XSD_INTEGER)
}
pub fn boolean(v: bool) -> Term {
    typed(if v { "true" } else { "false" }, XSD_BOOLEAN)
}
pub fn string(v: &str) -> Term {
    Literal::new_simple_literal(v).into()
}

/// Collects triples and the hash of their N-Triples lines.
pub struct Emitter {
    triples: Vec<Triple>,
    hash: Sha256,
    bnode_prefix: String,
    bnodes: usize,
    rdf_type: NamedNode,
}

impl Emitter {
    /// An emitter whose blank nodes are labelled `{kind}{16 hex of the root's hash}n{k}`.
    pub fn new(kind: &str, root: &str) -> Self {
        let prefix: String = crate::store::sha256_hex(root.as_bytes()).chars().take(16).collect();
        Emitter { triples: Vec::new(), hash: Sha256::new(), bnode_prefix: format!("{kind}{prefix}"), bnodes: 0, rdf_type: nn(vocab::RDF_TYPE) }
    }
    pub fn t(&mut self, s: impl Into<NamedOrBlankNode>, p: NamedNode, o: impl Into<Term>) {
        let t = Triple::new(s, p, o);
        // Hashing writes straight into the digest (no line is allocated);
        // a digest cannot fail to take bytes.
        let _ = writeln!(self.hash, "{t} .");
        self.triples.push(t);
    }
    pub fn a(&mut self, s: impl Into<NamedOrBlankNode>, class: NamedNode) {
        let p = self.rdf_type.clone();
        self.t(s, p, class);
    }
    pub fn bnode(&mut self) -> BlankNode {
        self.bnodes += 1;
        BlankNode::new_unchecked(format!("{}n{}", self.bnode_prefix, self.bnodes))
    }
    /// A typed x/y/z node (`mg:CartesianPoint`, `mg:Direction`).
    pub fn xyz(&mut self, p: [f64; 3], class: &str) -> BlankNode {
        let b = self.bnode();
        self.a(b.clone(), mg(class));
        for (k, v) in ["x", "y", "z"].iter().zip(p) {
            self.t(b.clone(), mg(k), double(v));
        }
        b
    }
    /// A QUDT quantity value; `unit` is a local name of the QUDT unit vocabulary.
    pub fn qv(&mut self, v: f64, unit: &str) -> BlankNode {
        let b = self.bnode();
        self.a(b.clone(), nn(format!("{}QuantityValue", vocab::QUDT)));
        self.t(b.clone(), nn(format!("{}numericValue", vocab::QUDT)), double(v));
        self.t(b.clone(), nn(format!("{}unit", vocab::QUDT)), nn(format!("{}{unit}", vocab::UNIT)));
        b
    }
    /// The metrograph software node of this build, typed and labelled. The
    /// crate version alone stayed 0.1.0 while the algorithms changed, so
    /// the node names the build too: one node per build, so two builds'
    /// graphs in one store never give one node two builds.
    pub fn software(&mut self, build: Option<&str>) -> NamedNode {
        let version = env!("CARGO_PKG_VERSION");
        let sw = match build {
            Some(b) => nn(format!("https://w3id.org/metrograph/software/metrograph-{version}+{b}")),
            None => nn(format!("https://w3id.org/metrograph/software/metrograph-{version}")),
        };
        self.a(sw.clone(), mg("Software"));
        self.t(sw.clone(), nn(vocab::RDFS_LABEL), string("metrograph"));
        self.t(sw.clone(), mg("softwareVersion"), string(version));
        if let Some(b) = build {
            self.t(sw.clone(), mg("softwareBuild"), string(b));
        }
        sw
    }
    /// The triples as a document ready for `Store::load` (in the default
    /// graph; the load puts them in the graph their model root names).
    pub fn into_document(self, source: String) -> RdfDocument {
        let sha256 = self.hash.finalize().iter().map(|b| format!("{b:02x}")).collect();
        let quads = self.triples.into_iter().map(|t| t.in_graph(oxigraph::model::GraphName::DefaultGraph)).collect();
        RdfDocument { source, format: oxigraph::io::RdfFormat::NTriples, quads, sha256 }
    }
}

/// The build this binary was made from (the git commit `build.rs`
/// recorded), None when it is not known.
pub fn software_build() -> Option<String> {
    Some(env!("METROGRAPH_BUILD").to_owned()).filter(|b| b != "unknown")
}
