//! Triangle meshes: connectivity (corner table) built only through a
//! validating builder, and analytic test surfaces.

mod builder;
mod corner_table;
pub mod generate;

pub use builder::{build_mesh, BuildOptions, MeshError, RepairReport};
pub use corner_table::{next, prev, CornerFan, Mesh, NONE};
