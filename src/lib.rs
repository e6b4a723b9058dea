//! metrograph: the knowledge and planning system around a multisensor
//! coordinate measuring machine.
//!
//! Layers, bottom up (see `docs/architecture.md`):
//! - [`vocab`], [`ontology_files`]: the ontology's IRIs and bundled Turtle.
//! - [`store`]: the only module that talks to Oxigraph or a SPARQL endpoint.
//! - [`shacl`]: SHACL validation over the store.
//! - [`query`]: the SPARQL query library and parameter binding.
//! - [`product`]: product models from CAD exports, synthetic models.
//! - [`planning`]: measurement-strategy planning (A2): selection, plans, validation, DMIS.
//! - [`cli`]: commands; `main.rs` only calls [`cli::main`].

pub mod cli;
pub mod crosscheck_sophia;
pub mod error;
pub mod geom;
pub mod ontology_files;
pub mod planning;
pub mod product;
pub mod query;
pub mod shacl;
pub mod store;
pub mod util;
pub mod vocab;

pub use error::Error;
