//! Errors of the store layer, kept apart by who is at fault: the input
//! (does not parse, violates the shapes, names an unknown graph), the store
//! (RocksDB, a remote endpoint that failed on the wire) or the endpoint's
//! own refusal (HTTP error status with its message).

use std::path::PathBuf;

use crate::shacl::ValidationReport;

/// Anything that can go wrong talking to the store.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StoreError {
    /// The store directory does not exist and the command does not create it.
    #[error("no store at {path}: run `metrograph init --store {path}` first (or `metrograph inspect DIR`, which creates it)", path = .0.display())]
    MissingStore(PathBuf),
    /// The embedded database could not be opened or written.
    #[error("store {location}: {source}")]
    Storage {
        location: String,
        #[source]
        source: oxigraph::store::StorageError,
    },
    /// The store directory could not be created.
    #[error("store {path}: cannot create the directory: {source}", path = .path.display())]
    CreateStore {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An input file could not be read.
    #[error("{path}: cannot read: {source}", path = .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An input document does not parse.
    #[error("{source_name}: {message}")]
    Syntax { source_name: String, message: String },
    /// An input document is not something this store can load.
    #[error("{source_name}: {message}")]
    Unloadable { source_name: String, message: String },
    /// The data violate the SHACL shapes; nothing was written.
    #[error("{}", .0.describe())]
    ShapesViolated(Box<ValidationReport>),
    /// The shapes graph itself uses SHACL the engine does not implement, or is malformed.
    #[error("shapes: {0}")]
    Shapes(String),
    /// A graph that must exist does not.
    #[error("no graph <{0}> in the store (see `metrograph graphs`)")]
    UnknownGraph(String),
    /// A load would replace a graph that may not be replaced, or one that exists without --replace.
    #[error("graph <{graph}> already exists: {why}")]
    GraphExists { graph: String, why: String },
    /// A SPARQL query or update failed to parse or to evaluate.
    #[error("SPARQL: {0}")]
    Sparql(String),
    /// The remote endpoint could not be reached or the connection broke.
    #[error("endpoint {url}: connection failed: {message}")]
    Wire { url: String, message: String },
    /// The remote endpoint answered, but refused the request.
    #[error("endpoint {url} refused the request (HTTP {status}): {message}")]
    Refused { url: String, status: u16, message: String },
    /// Serialisation of an export failed.
    #[error("export: {0}")]
    Export(String),
}

impl StoreError {
    pub(crate) fn storage(location: &str, source: oxigraph::store::StorageError) -> Self {
        StoreError::Storage { location: location.to_owned(), source }
    }
}
