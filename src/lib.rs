//! metrograph: the knowledge and planning system around a multisensor
//! coordinate measuring machine.
//!
//! Layers, bottom up (see `docs/architecture.md`):
//! - [`vocab`], [`ontology_files`]: the ontology's IRIs and bundled Turtle;
//!   [`turtle_text`]: Turtle's lexical forms (strings, doubles, slugs).
//! - [`store`]: the only module that talks to Oxigraph or a SPARQL endpoint.
//! - [`shacl`]: SHACL validation over the store.
//! - [`query`]: the SPARQL query library and parameter binding.
//! - [`product`]: product models from CAD exports, synthetic models.
//! - [`planning`]: measurement-strategy planning (A2): selection, plans, validation, DMIS.
//! - [`analysis`]: geometry runs recorded as analysis graphs (result-analysis model).
//! - [`graph_emitter`]: building a model graph's triples and content hash.
//! - [`cli`]: commands; `main.rs` only calls [`cli::main`].

// Two of clippy's style lints are off on purpose. `!(x > 0.0)` is how
// the input checks refuse a NaN along with the out-of-range values
// (`x <= 0.0` would let it through); and the geometry indexes several
// arrays of one length (points, normals, labels) in one loop, which reads
// plainer with the index than with zipped iterators.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod analysis;
pub mod cli;
pub mod crosscheck_sophia;
pub mod error;
pub mod geom;
pub mod graph_emitter;
pub mod ontology_files;
pub mod planning;
pub mod product;
pub mod query;
pub mod shacl;
pub mod store;
pub mod turtle_text;
pub mod util;
pub mod vocab;

pub use error::Error;
