//! Product models: deriving them from CAD feature/face lists, and
//! generating synthetic ones. Produces Turtle text; knows nothing of the
//! store (the caller loads what it makes).

mod import_cad_json;
mod synthetic_product;

pub use import_cad_json::{product_model_turtle, CadReference, FaceList, FeatureList, Overlay};
pub use synthetic_product::synthetic_product_turtle;
