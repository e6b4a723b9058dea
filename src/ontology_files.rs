//! The ontology, shapes and built-in catalogue, compiled into the binary.
//!
//! `metrograph init` loads these so that an installed binary needs no files
//! beside it; `ontology/` in the repository is the single source.

/// One Turtle document shipped with metrograph.
#[derive(Debug, Clone, Copy)]
pub struct BundledFile {
    /// Path relative to the repository root, for messages.
    pub path: &'static str,
    /// The Turtle text.
    pub text: &'static str,
}

/// Ontology modules and shapes: loaded into [`crate::vocab::GRAPH_ONTOLOGY`].
pub const ONTOLOGY: &[BundledFile] = &[
    BundledFile { path: "ontology/core.ttl", text: include_str!("../ontology/core.ttl") },
    BundledFile { path: "ontology/product.ttl", text: include_str!("../ontology/product.ttl") },
    BundledFile { path: "ontology/planning.ttl", text: include_str!("../ontology/planning.ttl") },
    BundledFile { path: "ontology/execution.ttl", text: include_str!("../ontology/execution.ttl") },
    BundledFile { path: "ontology/analysis.ttl", text: include_str!("../ontology/analysis.ttl") },
    BundledFile { path: "ontology/shapes.ttl", text: include_str!("../ontology/shapes.ttl") },
];

/// Equipment catalogue and default rules: loaded into [`crate::vocab::GRAPH_CATALOGUE`].
pub const CATALOGUE: &[BundledFile] = &[
    BundledFile { path: "ontology/catalogue/lurpa.ttl", text: include_str!("../ontology/catalogue/lurpa.ttl") },
    BundledFile { path: "ontology/catalogue/rules.ttl", text: include_str!("../ontology/catalogue/rules.ttl") },
    BundledFile { path: "ontology/catalogue/selection.ttl", text: include_str!("../ontology/catalogue/selection.ttl") },
    BundledFile { path: "ontology/catalogue/algorithms.ttl", text: include_str!("../ontology/catalogue/algorithms.ttl") },
];
