//! Triangle meshes: connectivity (corner table) built only through a
//! validating builder, and analytic test surfaces.

mod adjacency;
mod builder;
mod corner_table;
pub mod generate;
mod k_ring;

pub use adjacency::VertexAdjacency;
pub use builder::{build_mesh, BuildOptions, MeshError, RepairReport};
pub use corner_table::{next, prev, CornerFan, Mesh, NONE};
pub use k_ring::{k_ring, KRingScratch};
