//! Mesh file formats. So far: PLY (ASCII, binary little and big endian).
//! STL, OFF and OBJ are still to come (issue 3).

pub mod ply;
