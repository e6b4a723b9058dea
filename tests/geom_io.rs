//! Mesh files as a user meets them: a round trip through PLY, the
//! `geom curvature` command, and every kind of bad input answered with a
//! clear error (never a panic, never an allocation sized by a header).

use metrograph::geom::io::ply::{read_ply, write_ply, VertexProperty};
use metrograph::geom::mesh::generate::sphere;
use metrograph::geom::mesh::{build_mesh, BuildOptions, MeshError};

fn check_err(bytes: &[u8], expected: &str) {
    match read_ply(bytes) {
        Ok(m) => panic!("accepted: {} vertices", m.0.len()),
        Err(e) => assert!(e.0.contains(expected), "`{expected}` not in: {}", e.0),
    }
}

const HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

#[test]
fn ascii_and_binary_round_trip() {
    let ok = format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    let (p, f) = read_ply(ok.as_bytes()).unwrap();
    assert_eq!((p.len(), f.len(), f[0]), (3, 1, [0, 1, 2]));
    let (mesh, _) = sphere(1.0, 2, 0.0, 1);
    let k: Vec<f64> = (0..mesh.n_vertices()).map(|i| i as f64).collect();
    let t: Vec<i32> = (0..mesh.n_vertices() as i32).collect();
    let mut buf = Vec::new();
    write_ply(&mut buf, mesh.positions(), mesh.faces(), &[VertexProperty::Float("k1", &k), VertexProperty::Int("surface_type", &t)]).unwrap();
    let (p, f) = read_ply(&buf).unwrap();
    assert_eq!(p.len(), mesh.n_vertices());
    assert_eq!(f.len(), mesh.n_faces());
    assert_eq!(p[7], mesh.positions()[7]);
    // Big endian: the same mesh, bytes swapped by hand for one triangle.
    let mut be = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            be.extend_from_slice(&c.to_be_bytes());
        }
    }
    be.push(3);
    for i in [0i32, 1, 2] {
        be.extend_from_slice(&i.to_be_bytes());
    }
    let (p, f) = read_ply(&be).unwrap();
    assert_eq!((p[1], f[0]), ([1.0, 0.0, 0.0], [0, 1, 2]));
}

#[test]
fn bad_ply_input_is_refused_by_name() {
    check_err(b"", "no end_header");
    check_err(b"solid x\nend_header\n", "not a PLY file");
    check_err(HEAD.replace("ascii", "binary_sideways").as_bytes(), "unknown format");
    // A header that lies: ten billion vertices in a few bytes.
    check_err(HEAD.replace("element vertex 3", "element vertex 10000000000").as_bytes(), "claims 10000000000 records");
    check_err(format!("{HEAD}0 0 0\n1 0 0\n").as_bytes(), "truncated");
    check_err(format!("{HEAD}0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n").as_bytes(), "`x` is not a number");
    check_err(format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n").as_bytes(), "not a vertex index");
    check_err(format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n2 0 1\n").as_bytes(), "face 0 has 2 vertices");
    // A face past the vertices: refused by the reader itself, so a caller
    // that keeps only the points (a registration scene) is not handed it.
    check_err(format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n").as_bytes(), "refers to vertex 7, but the file has 3 vertices");
    let bin = HEAD.replace("ascii", "binary_little_endian");
    check_err(format!("{bin}abc").as_bytes(), "claims 3 records");
    // Among the declarations an unknown line may be a misspelt one.
    check_err(format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").replace("element face", "elemnt face").as_bytes(), "header line 7: unknown header keyword `elemnt`");
}

/// The Stanford repository's original range scans have lines reading `bye`
/// among their `obj_info` lines (happyStandRight_0.ply and _48.ply; the
/// quirk is reproduced here, not their data): metadata, read past.
#[test]
fn stray_header_lines_before_the_elements_are_metadata() {
    let quirk = format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").replace("format ascii 1.0\n", "format ascii 1.0\nobj_info num_cols 512\nbye\nbye\nobj_info num_rows 400\n");
    let (p, f) = read_ply(quirk.as_bytes()).unwrap();
    assert_eq!((p.len(), p[2], f), (3, [0.0, 1.0, 0.0], vec![[0, 1, 2]]));
}

#[test]
fn bad_geometry_is_refused_or_repaired_with_counts() {
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [f64::NAN, 0.0, 0.0]];
    assert!(matches!(build_mesh(p.clone(), vec![[0, 1, 2]], BuildOptions::default()), Err(MeshError::NonFinite { vertex: 3, .. })));
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    assert!(matches!(build_mesh(p.clone(), vec![[0, 1, 7]], BuildOptions::default()), Err(MeshError::IndexOutOfRange { face: 0, index: 7, .. })));
    assert!(matches!(build_mesh(p.clone(), vec![[0, 0, 1]], BuildOptions::default()), Err(MeshError::NoFaces(_))));
    // A sphere scaled by 1e200 kept a third of its faces as "degenerate"
    // and had no curvature; scaled by 1e-200 it lost every face. Both are
    // refused for their coordinates, the sphere at a 1e12 offset is not.
    let (unit, _) = sphere(1.0, 2, 0.0, 1);
    let faces: Vec<[u64; 3]> = unit.faces().iter().map(|f| f.map(u64::from)).collect();
    for (scale, offset, expected) in [(1e200, 0.0, Some("beyond ±1e30")), (1e-200, 0.0, Some("span only 2e-200")), (1.0, 1e12, None)] {
        let p: Vec<[f64; 3]> = unit.positions().iter().map(|q| [scale * q[0] + offset, scale * q[1], scale * q[2]]).collect();
        match (build_mesh(p, faces.clone(), BuildOptions::default()), expected) {
            (Err(MeshError::Range(e)), Some(text)) => assert!(e.to_string().contains(text), "scale {scale:e}: {e}"),
            (Ok((m, r)), None) => assert_eq!((m.n_faces(), r.degenerate_faces), (unit.n_faces(), 0)),
            (other, _) => panic!("scale {scale:e}, offset {offset:e}: {:?}", other.map(|m| m.1)),
        }
    }
    // Duplicates, a degenerate face and a flipped face are repaired and counted.
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0]];
    let (mesh, r) = build_mesh(p, vec![[0, 1, 2], [1, 2, 0], [1, 2, 3], [0, 3, 4]], BuildOptions::default()).unwrap();
    assert_eq!((r.duplicate_faces, r.degenerate_faces, r.flipped_faces), (1, 1, 1), "{r:?}");
    assert_eq!(mesh.n_faces(), 2);
    // STL-style bucket of facets: welding merges the shared corners.
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let (mesh, r) = build_mesh(p, vec![[0, 1, 2], [3, 4, 5]], BuildOptions { weld_relative: Some(1e-9) }).unwrap();
    assert_eq!((r.welded_vertices, mesh.n_vertices()), (2, 4));
    // A non-manifold edge (three faces) is left open and counted.
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
    let (_, r) = build_mesh(p, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]], BuildOptions::default()).unwrap();
    assert_eq!(r.non_manifold_edges, 1, "{r:?}");
}

#[test]
fn geom_curvature_command_writes_the_documented_ply_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, _) = sphere(10.0, 3, 0.0, 1);
    let input = dir.path().join("sphere.ply");
    let mut buf = Vec::new();
    write_ply(&mut buf, mesh.positions(), mesh.faces(), &[]).unwrap();
    std::fs::write(&input, buf).unwrap();
    let out = dir.path().join("out.ply");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["--json", "geom", "curvature"]).arg(&input).arg("--out").arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["method"], "implicit-quadric");
    assert_eq!(v["params"]["rings"], 2);
    assert_eq!(v["vertices"], mesh.n_vertices());
    // A level-3 icosphere is coarse (edge ≈ R/7); the default estimator is
    // exact on spheres all the same, up to its iteration (measured 1e-7 relative).
    assert!((v["k1"]["median"].as_f64().unwrap() - 0.1).abs() < 1e-7, "{v}");
    assert!((v["k2"]["min"].as_f64().unwrap() - 0.1).abs() < 1e-7, "{v}");
    let written = std::fs::read(&out).unwrap();
    let header = String::from_utf8_lossy(&written[..600]);
    for p in ["property float nx", "property float k1", "property float k2", "property float shape_index", "property float curvedness", "property int surface_type"] {
        assert!(header.contains(p), "{p} missing:\n{header}");
    }
    let bad = dir.path().join("bad.ply");
    std::fs::write(&bad, HEAD.replace("element vertex 3", "element vertex 99999999999")).unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "curvature"]).arg(&bad).output().unwrap();
    assert_eq!(run.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&run.stderr).contains("bad.ply: element `vertex` claims"), "{}", String::from_utf8_lossy(&run.stderr));
}

fn write_binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

#[test]
fn stl_off_obj_read_the_same_tetrahedron() {
    use metrograph::geom::io::{off_obj, stl};
    let v = [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let f = [[0usize, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let tris: Vec<[[f32; 3]; 3]> = f.iter().map(|t| [v[t[0]], v[t[1]], v[t[2]]]).collect();
    let (p, fc) = stl::read_stl(&write_binary_stl(&tris)).unwrap();
    let (mesh, r) = build_mesh(p, fc, BuildOptions { weld_relative: Some(1e-7) }).unwrap();
    assert_eq!((mesh.n_vertices(), mesh.n_faces(), r.welded_vertices), (4, 4, 8));
    let ascii =
        "solid t\n".to_owned() + &tris.iter().map(|t| format!("facet normal 0 0 0\nouter loop\n{}endloop\nendfacet\n", t.iter().map(|p| format!("vertex {} {} {}\n", p[0], p[1], p[2])).collect::<String>())).collect::<String>() + "endsolid t\n";
    let (p, fc) = stl::read_stl(ascii.as_bytes()).unwrap();
    assert_eq!((p.len(), fc.len()), (12, 4));
    let off = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
    let (p, fc) = off_obj::read_off(off).unwrap();
    assert_eq!((p.len(), fc.len(), fc[3]), (4, 4, [1, 2, 3]));
    let obj = "# tet\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1/1 2/2 4/4\nf -4 -1 -2\nf 2 3 4\n";
    let (p, fc) = off_obj::read_obj(obj).unwrap();
    assert_eq!((p.len(), fc.len(), fc[2]), (4, 4, [0, 3, 2]));
}

#[test]
fn bad_stl_off_obj_are_refused_by_name() {
    use metrograph::geom::io::{off_obj, stl};
    let mut lying = write_binary_stl(&[[[0.0; 3]; 3]]);
    lying[80..84].copy_from_slice(&4_000_000_000u32.to_le_bytes());
    assert!(stl::read_stl(&lying).unwrap_err().0.contains("claims 4000000000 facets"));
    assert!(stl::read_stl(&[0u8; 10]).unwrap_err().0.contains("84-byte header"));
    assert!(stl::read_stl(b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 q\nendloop\n").unwrap_err().0.contains("`q` is not a number"));
    assert!(off_obj::read_off("OFF\n99999999999 1 0\n0 0 0\n").unwrap_err().0.contains("header claims 99999999999 vertices"));
    assert!(off_obj::read_off("PLY\n").unwrap_err().0.contains("not an OFF file"));
    assert!(off_obj::read_off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n").unwrap_err().0.contains("face lists 2 of 3"));
    assert!(off_obj::read_obj("v 0 0 0\nf 1 2 3\n").unwrap_err().0.contains("vertex 2 does not exist"));
    assert!(off_obj::read_obj("v 0 0 zero\n").unwrap_err().0.contains("`zero` is not a number"));
}

#[test]
fn xyz_point_clouds_read_and_bad_lines_are_named() {
    use metrograph::geom::io::xyz::read_xyz;
    let p = read_xyz("# scan\n1 2 3\n4,5,6 0 0 1\n\n7 8 9 # last\n").unwrap();
    assert_eq!(p, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]);
    for (text, expected) in [("", "no points"), ("1 2\n", "line 1: 2 of 3"), ("1 2 x\n", "`x` is not a number"), ("0 0 0\n1 nan 2\n", "line 2: coordinate `nan` is not finite"), ("1 2 inf\n", "not finite")] {
        let e = read_xyz(text).unwrap_err();
        assert!(e.0.contains(expected), "`{expected}` not in {}", e.0);
    }
}

/// A closed sphere mesh encloses ~4/3 π r³ with outward winding (and the
/// negative of it wound the other way); a plane patch is not closed.
#[test]
fn signed_volume_of_a_sphere_mesh() {
    let (mesh, _) = sphere(2.0, 4, 0.0, 1);
    assert!(mesh.is_closed());
    let v = mesh.signed_volume();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
    assert!(v > 0.97 * exact && v < exact, "{v} against {exact}");
    let flipped: Vec<[u64; 3]> = mesh.faces().iter().map(|f| [f[0] as u64, f[2] as u64, f[1] as u64]).collect();
    let (inward, _) = build_mesh(mesh.positions().to_vec(), flipped, BuildOptions::default()).unwrap();
    assert!((inward.signed_volume() + v).abs() < 1e-9 * v);
    let (plane, _) = metrograph::geom::mesh::generate::plane(1.0, 8, 0.0, 1);
    assert!(!plane.is_closed());
}

/// Every reader and the mesh builder, on thousands of seeded mutations of
/// small valid files of each format (bytes flipped, dropped, duplicated,
/// truncated, and numbers swapped for hostile ones: huge counts, negative
/// and out-of-range indices, NaN, overflow): each reader, the mesh builder
/// and the point cloud `geom register` makes of the vertices answer Ok or
/// Err and never panic or abort on an allocation a header sized. A cheap,
/// always-run cousin of the cargo-fuzz targets in `fuzz/`, which CI does
/// not build.
#[test]
fn mutated_files_never_panic_a_reader() {
    use metrograph::geom::io::{off_obj, stl, xyz};
    use metrograph::geom::mesh::generate::SplitMix;
    let v = [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let f = [[0usize, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let tris: Vec<[[f32; 3]; 3]> = f.iter().map(|t| [v[t[0]], v[t[1]], v[t[2]]]).collect();
    let mut binary_ply = Vec::new();
    let pos: Vec<[f64; 3]> = v.iter().map(|p| p.map(f64::from)).collect();
    let faces: Vec<[u32; 3]> = f.iter().map(|t| t.map(|i| i as u32)).collect();
    let (quality, ids) = ([1.0, 2.0, 3.0, 4.0], [5, 6, 7, 8]);
    let props = [VertexProperty::Float("quality", &quality), VertexProperty::Int("label", &ids)];
    metrograph::geom::io::ply::write_ply_with_faces(&mut binary_ply, &pos, &faces, &props, &[("face_id", &[0, 1, 2, 3])]).unwrap();
    let ascii_stl =
        "solid t\n".to_owned() + &tris.iter().map(|t| format!("facet normal 0 0 0\nouter loop\n{}endloop\nendfacet\n", t.iter().map(|p| format!("vertex {} {} {}\n", p[0], p[1], p[2])).collect::<String>())).collect::<String>() + "endsolid t\n";
    let seeds: [(&str, Vec<u8>); 7] = [
        ("ascii ply", format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").into_bytes()),
        ("binary ply", binary_ply),
        ("binary stl", write_binary_stl(&tris)),
        ("ascii stl", ascii_stl.into_bytes()),
        ("off", b"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n".to_vec()),
        ("obj", b"# tet\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1/1 2/2 4/4\nf -4 -1 -2\nf 2 3 4\n".to_vec()),
        ("xyz", b"# scan\n1 2 3\n4,5,6 0 0 1\n\n7 8 9 # last\n".to_vec()),
    ];
    const MUTANTS: usize = 20_000;
    const HOSTILE: [&str; 12] = ["4294967295", "99999999999999999999", "-1", "-2147483648", "0", "nan", "inf", "1e400", "-0", "255", "65536", "3.5"];
    // The point clouds made of what was read, for the registration below.
    let mut clouds = Vec::new();
    // Whether the reader accepted the bytes (the builder may still refuse).
    let mut read = |name: &str, bytes: &[u8]| -> bool {
        let mut points_only = false;
        let mesh = match name {
            "ascii ply" | "binary ply" => {
                let _ = metrograph::geom::io::ply::read_ply_with_face_label(bytes, Some("face_id"));
                read_ply(bytes).ok()
            }
            "binary stl" | "ascii stl" => stl::read_stl(bytes).ok(),
            "off" => std::str::from_utf8(bytes).ok().and_then(|t| off_obj::read_off(t).ok()),
            "obj" => std::str::from_utf8(bytes).ok().and_then(|t| off_obj::read_obj(t).ok()),
            _ => {
                if let Some(Ok(p)) = std::str::from_utf8(bytes).ok().map(xyz::read_xyz) {
                    if let Ok(c) = metrograph::geom::point_cloud::PointCloud::new(p) {
                        clouds.push(c);
                    }
                    points_only = true;
                }
                None
            }
        };
        let accepted = mesh.is_some() || points_only;
        if let Some((p, f)) = mesh {
            // As `geom register` takes a file: its vertices as a point cloud.
            if let Ok(c) = metrograph::geom::point_cloud::PointCloud::new(p.clone()) {
                clouds.push(c);
            }
            let _ = build_mesh(p, f, BuildOptions { weld_relative: Some(1e-7) });
        }
        accepted
    };
    let mut rng = SplitMix(4);
    let mut below = |n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
    for (name, seed) in &seeds {
        assert!(read(name, seed), "{name}: the unmutated seed is refused");
        let mut accepted = 0;
        for _ in 0..MUTANTS {
            let mut b = seed.clone();
            for _ in 0..1 + below(4) {
                let at = below(b.len());
                match below(6) {
                    0 => b[at] ^= 1 << below(8),
                    1 => drop(b.remove(at.min(b.len() - 1))),
                    2 => {
                        let end = (at + 1 + below(16)).min(b.len());
                        let chunk = b[at..end].to_vec();
                        b.splice(at..at, chunk);
                    }
                    3 => b.truncate(at),
                    // A number (a run of digits, sign and point) swapped for a hostile one.
                    _ => {
                        let is_num = |c: u8| c.is_ascii_digit() || c == b'-' || c == b'.';
                        let (mut s, mut e) = (at, at);
                        while s > 0 && is_num(b[s - 1]) {
                            s -= 1;
                        }
                        while e < b.len() && is_num(b[e]) {
                            e += 1;
                        }
                        b.splice(s..e, HOSTILE[below(HOSTILE.len())].bytes());
                    }
                }
                if b.is_empty() {
                    break;
                }
            }
            accepted += read(name, &b) as usize;
        }
        // Both answers were reached: the mutants get past the header, and
        // the refusals are not all of them.
        eprintln!("{name}: {accepted} of {MUTANTS} mutants read");
        assert!(accepted > 0 && accepted < MUTANTS, "{name}: {accepted} of {MUTANTS} read");
    }
    // What was read, registered onto a 300-point sphere cap (coarse + fine,
    // the defaults): a pose or a refusal (too few points, collinear,
    // coplanar, no overlap), never a panic. Distinct clouds only.
    use metrograph::geom::registration::{register, Options};
    let cap: Vec<[f64; 3]> = (0..300)
        .map(|k| {
            let (a, z) = (k as f64 * 2.399_963, 1.0 - k as f64 / 600.0);
            let r = (1.0 - z * z).sqrt();
            [r * a.cos(), r * a.sin(), z]
        })
        .collect();
    let model = metrograph::geom::point_cloud::PointCloud::new(cap).unwrap();
    clouds.sort_by(|a, b| a.positions().partial_cmp(b.positions()).unwrap_or(std::cmp::Ordering::Equal));
    clouds.dedup_by(|a, b| a.positions() == b.positions());
    let (mut posed, mut refused) = (0, 0);
    for c in clouds.iter().take(1500) {
        match register(c, &model, &Options::default()) {
            Ok(_) => posed += 1,
            Err(_) => refused += 1,
        }
    }
    eprintln!("registered onto the cap: {posed} posed, {refused} refused");
    assert!(posed + refused > 100, "{posed} + {refused}");
}
