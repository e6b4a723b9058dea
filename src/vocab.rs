//! IRIs of the vocabularies metrograph speaks, in one place.
//!
//! Everything that names an ontology term in Rust goes through these
//! constants, so renaming a term is a one-line change here plus the Turtle.

/// The metrograph namespace, `mg:`.
pub const MG: &str = "https://w3id.org/metrograph#";
/// The ontology's own IRI (the header of `ontology/core.ttl`).
pub const ONTOLOGY: &str = "https://w3id.org/metrograph";
/// Prefix of the named graphs metrograph itself maintains.
pub const GRAPH_BASE: &str = "https://w3id.org/metrograph/graph/";
/// Named graph holding the ontology modules and the SHACL shapes.
pub const GRAPH_ONTOLOGY: &str = "https://w3id.org/metrograph/graph/ontology";
/// Named graph holding the built-in equipment catalogue and decision rules.
pub const GRAPH_CATALOGUE: &str = "https://w3id.org/metrograph/graph/catalogue";
/// Named graph describing every other named graph (kind, source file, hash).
pub const GRAPH_REGISTRY: &str = "https://w3id.org/metrograph/graph/registry";

pub const RDF_TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
pub const RDF_FIRST: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#first";
pub const RDF_REST: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#rest";
pub const RDF_NIL: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#nil";
pub const RDFS_SUBCLASS_OF: &str = "http://www.w3.org/2000/01/rdf-schema#subClassOf";
pub const RDFS_LABEL: &str = "http://www.w3.org/2000/01/rdf-schema#label";
pub const XSD: &str = "http://www.w3.org/2001/XMLSchema#";
pub const SH: &str = "http://www.w3.org/ns/shacl#";
pub const PROV: &str = "http://www.w3.org/ns/prov#";
pub const DCTERMS: &str = "http://purl.org/dc/terms/";
pub const QUDT: &str = "http://qudt.org/schema/qudt/";
pub const UNIT: &str = "http://qudt.org/vocab/unit/";
pub const SOSA: &str = "http://www.w3.org/ns/sosa/";

/// `mg:` + local name.
pub fn mg(local: &str) -> String {
    format!("{MG}{local}")
}

/// The classes whose instances are the root of one model graph, with the
/// graph kind (an `mg:GraphKind` local name) they give the graph.
pub const MODEL_ROOTS: &[(&str, &str)] = &[("Workpiece", "ProductGraph"), ("MeasurementPlan", "PlanGraph"), ("Execution", "ExecutionGraph"), ("AnalysisRun", "AnalysisGraph")];

/// The prefixes the CLI and query library know by default, for prefixed
/// names in `--param` values and for Turtle output.
pub const PREFIXES: &[(&str, &str)] = &[
    ("mg", MG),
    ("rdf", "http://www.w3.org/1999/02/22-rdf-syntax-ns#"),
    ("rdfs", "http://www.w3.org/2000/01/rdf-schema#"),
    ("owl", "http://www.w3.org/2002/07/owl#"),
    ("xsd", XSD),
    ("skos", "http://www.w3.org/2004/02/skos/core#"),
    ("sh", SH),
    ("prov", PROV),
    ("dcterms", DCTERMS),
    ("sosa", SOSA),
    ("ssn", "http://www.w3.org/ns/ssn/"),
    ("qudt", QUDT),
    ("unit", UNIT),
];
