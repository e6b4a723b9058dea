//! Mesh file formats: PLY (ASCII, binary little and big endian), STL
//! (ASCII and binary), OFF and OBJ, and XYZ point clouds. Each mesh reader returns positions and
//! triangles for `mesh::build_mesh`; errors say what is wrong, the caller
//! names the file.

pub mod off_obj;
pub mod ply;
pub mod stl;
pub mod xyz;
