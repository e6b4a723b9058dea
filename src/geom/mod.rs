//! The geometry kernel: meshes, normals, curvature. It knows nothing about
//! RDF, the store, Modbus or reports; it gets arrays and returns arrays.

pub mod coordinate_range;
pub mod curvature;
pub mod dihedral_angles;
pub mod distance_segment_triangle;
pub mod fit;
pub mod grid_nearest_k;
pub mod io;
pub mod kdtree;
pub mod mesh;
pub mod morton_order;
pub mod normals;
pub mod point_cloud;
pub mod recognition;
pub mod registration;
pub mod sample_surface_points;
pub mod sample_visible_points;
pub mod segmentation;
pub(crate) mod small_lsq;
pub mod smallest_eigenvector_symmetric3;
pub mod triangle_bvh;
pub mod triangulate_scan;
pub mod vec3;
pub mod voronoi_area;
