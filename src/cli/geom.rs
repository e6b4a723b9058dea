//! `metrograph geom …`: reading meshes, running the kernel, writing results.

use std::path::Path;
use std::time::Instant;

use super::args::{CoarseMethod, FineMethod, LengthUnit, ModelOptions, RegisterMethod};
use crate::analysis::run_graph::parameters_from_json;
use crate::analysis::{GeometryRun, ParamValue, RegisteredTransform, RunResult, SegmentedRegion};
use crate::error::{exit, Error};
use crate::geom::curvature::{estimate_with, shape_index, Method, Params};
use crate::geom::io::ply::{read_ply, write_ply, VertexProperty};
use crate::geom::mesh::{build_mesh, BuildOptions, Mesh, RepairReport};

use super::args::CurvatureMethod;

/// Reads and validates a mesh file, by extension.
pub fn read_mesh(path: &Path) -> Result<(Mesh, RepairReport), Error> {
    let (positions, faces, options) = read_mesh_arrays(path)?;
    build_mesh(positions, faces, options).map_err(|e| Error::Input(format!("{}: {e}", path.display())))
}

/// A mesh file's positions and faces before validation, with the build
/// options its format needs.
fn read_mesh_arrays(path: &Path) -> Result<(Vec<[f64; 3]>, Vec<[u64; 3]>, BuildOptions), Error> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let bytes = super::read_input(path)?;
    let named = |e: crate::geom::io::ply::PlyError| Error::Input(format!("{}: {e}", path.display()));
    let text = || std::str::from_utf8(&bytes).map_err(|_| Error::Input(format!("{}: not UTF-8 text", path.display())));
    let mut options = BuildOptions::default();
    let (positions, faces) = match ext.as_str() {
        "ply" => read_ply(&bytes).map_err(named)?,
        "stl" => {
            // A bucket of facets: weld corners closer than 1e-7 of the bounding-box diagonal.
            options.weld_relative = Some(1e-7);
            crate::geom::io::stl::read_stl(&bytes).map_err(named)?
        }
        "off" => crate::geom::io::off_obj::read_off(text()?).map_err(named)?,
        "obj" => crate::geom::io::off_obj::read_obj(text()?).map_err(named)?,
        "xyz" | "txt" => (crate::geom::io::xyz::read_xyz(text()?).map_err(named)?, Vec::new()),
        other => return Err(Error::Input(format!("{}: unknown mesh format `.{other}` (ply, stl, off, obj; xyz for a scan)", path.display()))),
    };
    Ok((positions, faces, options))
}

/// A mesh, or a single-view scan (a point cloud: PLY without faces, XYZ)
/// triangulated along its estimated view direction; the note says which.
fn read_mesh_or_scan(path: &Path) -> Result<(Mesh, RepairReport, Option<serde_json::Value>), Error> {
    let (positions, faces, options) = read_mesh_arrays(path)?;
    if !faces.is_empty() {
        let (m, r) = build_mesh(positions, faces, options).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
        return Ok((m, r, None));
    }
    let scan = crate::geom::triangulate_scan::triangulate_scan(&positions, 4.0).map_err(|e| Error::Input(format!("{}: cannot triangulate the scan: {e}", path.display())))?;
    let note = serde_json::json!({ "triangulated_scan": { "view": scan.view, "spacing": scan.spacing, "overlaps": scan.overlaps, "dropped_triangles": scan.dropped, "max_edge_spacings": 4.0 } });
    let faces = scan.faces.iter().map(|f| f.map(u64::from)).collect();
    let (m, r) = build_mesh(positions, faces, options).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    Ok((m, r, Some(note)))
}

/// What a `geom` run read and wrote, by content hash, and which software
/// did it (name, version, and `build`: the git commit it was built from, or
/// "unknown"): the run's provenance record in its JSON output (`run`).
fn run_record(command: &str, inputs: &[&Path], outputs: &[&Path]) -> serde_json::Value {
    // Inputs by the bytes the run read; outputs as written.
    let files = |paths: &[&Path], sha: &dyn Fn(&Path) -> Option<String>| -> Vec<serde_json::Value> { paths.iter().map(|p| serde_json::json!({ "file": p.display().to_string(), "sha256": sha(p) })).collect() };
    let input_sha = |p: &Path| super::input_digest(p).ok();
    let output_sha = |p: &Path| super::output_digest(p).ok();
    serde_json::json!({
        "software": "metrograph", "version": env!("CARGO_PKG_VERSION"), "build": env!("METROGRAPH_BUILD"), "command": command,
        "inputs": files(inputs, &input_sha), "outputs": files(outputs, &output_sha),
    })
}

fn stats(values: impl Iterator<Item = f64>) -> serde_json::Value {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return serde_json::Value::Null;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    serde_json::json!({ "count": v.len(), "mean": mean, "std": sd, "min": v[0], "median": v[v.len() / 2], "max": v[v.len() - 1] })
}

pub fn curvature(input: &Path, method: CurvatureMethod, out: Option<&Path>, rings: Option<u32>, plane: Option<f64>, recording: Recording<'_>, json: bool) -> Result<u8, Error> {
    let started = crate::util::now_rfc3339();
    super::refuse_output_over_input(out, &[input])?;
    let method = match method {
        CurvatureMethod::ImplicitQuadric => Method::ImplicitQuadric,
        CurvatureMethod::Quadric => Method::Quadric,
        CurvatureMethod::Zhao => Method::Zhao,
        CurvatureMethod::Csm => Method::Csm,
        CurvatureMethod::Meyer => Method::Meyer,
    };
    let mut params = Params::default();
    if let Some(k) = rings {
        if !method.uses_rings() {
            return Err(Error::Usage(format!("--rings applies to quadric and implicit-quadric, not {}", method.name())));
        }
        params.rings = k as usize;
    }
    let progress = super::progress::Progress::start(format!("reading {}", input.display()));
    let (mesh, repairs) = read_mesh(input)?;
    progress.phase(format!("{}: {} on {} vertices", input.display(), method.name(), mesh.n_vertices()));
    let t0 = Instant::now();
    let c = estimate_with(&mesh, method, params);
    let seconds = t0.elapsed().as_secs_f64();
    let plane = plane.unwrap_or_else(|| shape_index::default_plane_curvedness(mesh.bbox_diagonal()));
    let rings = mesh.rings_to_boundary();
    let interior = |v: usize| rings[v] >= 2;
    let n = mesh.n_vertices();
    if let Some(path) = out {
        progress.phase(format!("writing {}", path.display()));
        let si: Vec<f64> = (0..n).map(|v| shape_index::shape_index(c.k1[v], c.k2[v])).collect();
        let cv: Vec<f64> = (0..n).map(|v| shape_index::curvedness(c.k1[v], c.k2[v])).collect();
        let st: Vec<i32> = (0..n).map(|v| shape_index::surface_type(c.k1[v], c.k2[v], plane)).collect();
        let (nx, ny, nz): (Vec<f64>, Vec<f64>, Vec<f64>) = (c.normals.iter().map(|p| p[0]).collect(), c.normals.iter().map(|p| p[1]).collect(), c.normals.iter().map(|p| p[2]).collect());
        let file = std::fs::File::create(path).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
        let mut w = std::io::BufWriter::new(file);
        write_ply(
            &mut w,
            mesh.positions(),
            mesh.faces(),
            &[
                VertexProperty::Float("nx", &nx),
                VertexProperty::Float("ny", &ny),
                VertexProperty::Float("nz", &nz),
                VertexProperty::Float("k1", &c.k1),
                VertexProperty::Float("k2", &c.k2),
                VertexProperty::Float("shape_index", &si),
                VertexProperty::Float("curvedness", &cv),
                VertexProperty::Int("surface_type", &st),
            ],
        )
        .map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
    }
    progress.finish();
    let k1 = stats((0..n).filter(|&v| interior(v)).map(|v| c.k1[v]));
    let k2 = stats((0..n).filter(|&v| interior(v)).map(|v| c.k2[v]));
    let outputs: Vec<&Path> = out.into_iter().collect();
    let mut summary = serde_json::json!({
        "run": run_record("geom curvature", &[input], &outputs),
        "input": input.display().to_string(), "vertices": n, "faces": mesh.n_faces(), "method": method.name(),
        "params": if method.uses_rings() { serde_json::json!({ "rings": params.rings }) } else { serde_json::json!({}) }, "seconds": seconds, "plane_curvedness": plane, "repairs": repairs, "k1": k1, "k2": k2,
    });
    if let Some(rec) = recording {
        let mut parameters = vec![("method".to_owned(), ParamValue::Text(method.name().to_owned())), ("plane_curvedness".to_owned(), ParamValue::Number(plane))];
        parameters_from_json("", &summary["params"], &mut parameters);
        let algorithm = match method {
            Method::ImplicitQuadric => "algorithm-curvature-implicit-quadric",
            Method::Quadric => "algorithm-curvature-quadric",
            Method::Zhao => "algorithm-curvature-zhao",
            Method::Csm => "algorithm-curvature-csm",
            Method::Meyer => "algorithm-curvature-meyer",
        };
        let label = format!("geom curvature {} ({})", input.display(), method.name());
        let recorded = record_run(rec, "geom curvature", label, algorithm, started, &[input], &outputs, parameters, RunResult::DifferentialProperties { vertices: n })?;
        summary["recorded"] = serde_json::to_value(&recorded).unwrap_or_default();
    }
    if json {
        super::print_json(&summary)?;
    } else {
        println!("{}: {} vertices, {} faces; {} in {:.3} s", input.display(), n, mesh.n_faces(), method.name(), seconds);
        println!("interior k1: {k1}\ninterior k2: {k2}");
        print_recorded(&summary);
    }
    Ok(exit::OK)
}

/// The points of a cloud or mesh file.
fn read_points(path: &Path) -> Result<crate::geom::point_cloud::PointCloud, Error> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let points = match ext.as_str() {
        "xyz" | "txt" => {
            let bytes = super::read_input(path)?;
            let text = std::str::from_utf8(&bytes).map_err(|_| Error::Input(format!("{}: not UTF-8 text", path.display())))?;
            crate::geom::io::xyz::read_xyz(text).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?
        }
        "ply" => {
            let bytes = super::read_input(path)?;
            read_ply(&bytes).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?.0
        }
        _ => read_mesh(path)?.0.positions().to_vec(),
    };
    crate::geom::point_cloud::PointCloud::new(points).map_err(|e| Error::Input(format!("{}: {e}", path.display())))
}

/// Share of the scene that must lie on a mesh model for its pose to go
/// without a warning (see `register`).
const MESH_MODEL_OVERLAP: f64 = 0.95;

/// Onto a mesh model (its area-uniform samples), a fit looser than this
/// many sample spacings is reported (under `POOR_FIT`, which the library
/// reports). A point on the surface lies about 1.1 spacings (rms) from the
/// nearest sample of an area-uniform sampling; measured: the pump-cover
/// scans and their halves and quarters onto its CAD mesh 1.17–1.19, the
/// whole probe 1.20, random subsets of 6–100 probe points 1.0–1.4 at their
/// true pose; a 20-point subset 179.98° off, its truth lost by the search,
/// 2.74, with no other note.
const MESH_LOOSE_FIT: f64 = 2.0;

/// Onto a point-cloud model, a pose whose rmse is above this many model
/// spacings is retried with the partial-scene starts (`--partial-scene
/// auto`). A converged fit sits at 0.5–0.6 spacings (the pump cover's and
/// the bunny's scans onto each other, the probe onto the CAD mesh's
/// vertices: rmse 0.575 at a spacing of 1.04); half of the pump cover's CAD vertices,
/// laid on all of them 179.3° off, at 1.82 (rmse 1.90, where the truth
/// gives 0), under the 3 spacings that are reported as a poor fit.
const CLOUD_RETRY_FIT: f64 = 1.5;

/// Onto a point-cloud model, a scene whose spread (`spread_ratio`) is below
/// this and of which less than `MESH_MODEL_OVERLAP` lay on the model is
/// retried with the partial-scene starts. Between the pump cover's halves
/// onto other views (0.37–0.70) and neighbouring Stanford scans (0.76 and
/// up), whose principal poses serve.
const PART_OF_CLOUD: f64 = 0.73;

/// Largest `--model-samples`: the samples are allocated up front (24 bytes
/// each, and about as much again for the tree and shape cells).
const MAX_MODEL_SAMPLES: usize = 20_000_000;

/// Fixed, so that a run is reproducible from its record.
const MODEL_SAMPLE_SEED: u64 = 0x005e_ed4d_0de1;

/// What [`model_points`] makes of a model file.
struct ModelPoints {
    cloud: crate::geom::point_cloud::PointCloud,
    /// What the points are, for the run record.
    record: serde_json::Value,
    /// A mesh: the whole surface of a part.
    is_mesh: bool,
    /// The samples' outward normals, for a closed mesh sampled on its surface.
    facing: crate::geom::registration::Facing,
}

/// A registration model: a cloud's points, or a mesh's vertices, or, when
/// the mesh has fewer than `samples` vertices, that many area-uniform points
/// of its surface (with their triangles' outward normals when the mesh is
/// closed, so that its inside is known).
///
/// `positions`, `faces` and `options` are the file's arrays as
/// [`read_mesh_arrays`] reads them (`path` names the file in messages).
fn model_points(path: &Path, positions: Vec<[f64; 3]>, faces: Vec<[u64; 3]>, options: BuildOptions, samples: usize) -> Result<ModelPoints, Error> {
    use crate::geom::point_cloud::PointCloud;
    use crate::geom::registration::Facing;
    let named = |e: crate::geom::point_cloud::CloudError| Error::Input(format!("{}: {e}", path.display()));
    // A PLY without faces, or an XYZ, is a cloud; the mesh formats must be meshes.
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if faces.is_empty() && matches!(ext.as_str(), "ply" | "xyz" | "txt") {
        let cloud = PointCloud::new(positions).map_err(named)?;
        return Ok(ModelPoints { cloud, record: serde_json::json!({ "points": "as read" }), is_mesh: false, facing: Facing::Unknown });
    }
    let (mesh, _) = build_mesh(positions, faces, options).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    if samples == 0 || mesh.n_vertices() >= samples {
        let cloud = PointCloud::new(mesh.positions().to_vec()).map_err(named)?;
        let record = serde_json::json!({ "points": "mesh vertices", "count": mesh.n_vertices() });
        return Ok(ModelPoints { cloud, record, is_mesh: true, facing: Facing::Unknown });
    }
    let faces: Vec<[u64; 3]> = mesh.faces().iter().map(|f| f.map(u64::from)).collect();
    let (points, normals) = crate::geom::sample_surface_points::sample_surface_points_with_normals(mesh.positions(), &faces, samples, MODEL_SAMPLE_SEED);
    // The builder winds the faces consistently; a closed mesh's signed
    // volume says whether that winding is outward.
    let volume = mesh.signed_volume();
    let closed = mesh.is_closed() && volume != 0.0 && volume.is_finite();
    let facing = if closed { Facing::Outward(if volume > 0.0 { normals } else { normals.into_iter().map(|n| n.map(|c| -c)).collect() }) } else { Facing::Unknown };
    let cloud = PointCloud::new(points).map_err(|e| Error::Input(format!("{}: surface samples: {e}", path.display())))?;
    let record = serde_json::json!({ "points": "area-uniform surface samples", "count": samples, "seed": MODEL_SAMPLE_SEED, "mesh_vertices": mesh.n_vertices(), "closed": closed });
    Ok(ModelPoints { cloud, record, is_mesh: true, facing })
}

/// Surface samples that say which nominal surface a point of the model
/// lies on (`geom register --nominal`): dense enough that a point within a
/// few tenths of a mm of an edge finds both faces among its nearest.
const NOMINAL_SAMPLES: usize = 200_000;

/// `--nominal`: the model PLY's `face_id` per triangle and FACES.json's
/// surfaces, keyed by their ids (the caller has checked the model is a
/// PLY). Returns the surfaces and their record.
/// `positions`, `faces` and `labels` are the model PLY's, as
/// `read_ply_with_face_label` reads them with `face_id`.
fn nominal_surfaces(model: &Path, positions: &[[f64; 3]], faces: &[[u64; 3]], labels: Option<Vec<i64>>, faces_json: &Path) -> Result<(crate::geom::registration::refine_onto_nominal::NominalSurfaces, serde_json::Value), Error> {
    use crate::geom::registration::refine_onto_nominal::NominalSurfaces;
    let labels = labels.ok_or_else(|| Error::Input(format!("{}: the faces carry no `face_id` property: --nominal needs to know which nominal surface each triangle lies on", model.display())))?;
    let nominals = read_nominals(faces_json)?;
    let surfaces = nominals
        .iter()
        .map(|n| n.id.parse::<i64>().map(|k| (k, n.primitive)).map_err(|_| Error::Input(format!("{}: surface `{}`: its id must be an integer, the `face_id` of its triangles in {}", faces_json.display(), n.id, model.display()))))
        .collect::<Result<Vec<_>, _>>()?;
    let (ns, without) = NominalSurfaces::from_labelled_mesh(positions, faces, &labels, &surfaces, NOMINAL_SAMPLES, MODEL_SAMPLE_SEED).map_err(|e| Error::Input(format!("{} with {}: {e}", model.display(), faces_json.display())))?;
    let record = serde_json::json!({ "file": faces_json.display().to_string(), "surfaces": surfaces.len(), "samples": ns.len(), "samples_without_surface": without, "seed": MODEL_SAMPLE_SEED });
    Ok((ns, record))
}

/// Validated registration options from the command line.
fn register_options(m: &RegisterMethod) -> Result<crate::geom::registration::Options, Error> {
    use crate::geom::registration::{coarse_overlap::OverlapParams, icp::Fine, Coarse, Options};
    if !(m.lambda > 0.0 && m.lambda <= 1.0) {
        return Err(Error::Usage(format!("--lambda must be in (0, 1], not {}", m.lambda)));
    }
    if !(m.imls_width > 0.0 && m.imls_width.is_finite()) {
        return Err(Error::Usage(format!("--imls-width must be a positive number of point spacings, not {}", m.imls_width)));
    }
    if !(m.feature_threshold > 0.0 && m.feature_threshold.is_finite()) {
        return Err(Error::Usage(format!("--feature-threshold must be a positive number, not {}", m.feature_threshold)));
    }
    // (The reverse run averages two point-to-plane fixed points; with IMLS
    // it measured no better, session 21, and the other fine steps were
    // never measured with it. It used to be ignored there, silently.)
    if m.symmetric && !matches!(m.fine, FineMethod::PointToPlane) {
        return Err(Error::Usage("--symmetric averages two point-to-plane runs: it needs `--fine point-to-plane` (the default)".into()));
    }
    let start_rmse = match m.max_distance {
        None => 0.0,
        Some(d) if !(d > 0.0 && d.is_finite()) => return Err(Error::Usage(format!("--max-distance must be a positive length, not {d}"))),
        Some(_) if !matches!(m.coarse, CoarseMethod::None) => return Err(Error::Usage("--max-distance bounds the first fine iteration after `--coarse none`; a coarse step sets that bound itself".into())),
        // The first reach is 3 × the start rmse, like any later iteration's.
        Some(d) => d / 3.0,
    };
    Ok(Options {
        coarse: match m.coarse {
            CoarseMethod::Search => Coarse::Search,
            CoarseMethod::Pca => Coarse::Pca,
            CoarseMethod::Overlap => Coarse::Overlap,
            CoarseMethod::None => Coarse::None,
        },
        fine: match m.fine {
            FineMethod::PointToPlane => Fine::PointToPlane,
            FineMethod::Icp => Fine::PointToPoint,
            FineMethod::Cfr => Fine::Cfr { lambda: m.lambda },
            FineMethod::Imls => Fine::Imls { width: m.imls_width },
        },
        overlap: OverlapParams { threshold: m.feature_threshold, ..OverlapParams::default() },
        symmetric: m.symmetric,
        partial_scene: m.partial_scene == super::args::PartialScene::On,
        icp: crate::geom::registration::icp::IcpParams { start_rmse, ..Default::default() },
        ..Options::default()
    })
}

/// A registration model read once, for one scene or many (`geom register`,
/// `geom register-views --model`); [`Model::prepare`] makes its tree and
/// lazily computed local shapes, shared by every scene registered onto it.
struct Model<'a> {
    path: &'a Path,
    /// What the points are, for the run record.
    points: serde_json::Value,
    /// A mesh: the whole surface of a part.
    is_mesh: bool,
    cloud: crate::geom::point_cloud::PointCloud,
    facing: crate::geom::registration::Facing,
    /// `--nominal`: the file, its surfaces and their record.
    nominal: Option<(&'a Path, crate::geom::registration::refine_onto_nominal::NominalSurfaces, serde_json::Value)>,
}

impl Model<'_> {
    /// Its tree and shape cells (timed as part of a registration, as
    /// `seconds` always was).
    fn prepare(&self) -> Result<crate::geom::registration::Prepared, Error> {
        crate::geom::registration::Prepared::new(&self.cloud, "model").and_then(|p| p.with_facing(self.facing.clone())).map_err(|e| Error::Input(format!("{}: {e}", self.path.display())))
    }
}

/// The model options' usage errors, before anything is read.
fn check_model_options(model: &Path, onto: &ModelOptions) -> Result<(), Error> {
    let ply = model.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("ply"));
    if onto.nominal.is_some() && !ply {
        return Err(Error::Usage(format!("--nominal needs the model as a PLY mesh whose faces carry a `face_id`; {} is not a PLY file", model.display())));
    }
    if onto.model_samples > MAX_MODEL_SAMPLES {
        return Err(Error::Usage(format!("--model-samples must be at most {MAX_MODEL_SAMPLES}, not {}", onto.model_samples)));
    }
    Ok(())
}

/// Reads the model and its nominal surfaces, refusing bad nominal input
/// before any registration runs.
fn read_model<'a>(model: &'a Path, onto: &'a ModelOptions) -> Result<Model<'a>, Error> {
    use super::args::TowardSensor;
    use crate::geom::registration::Facing;
    // The file is read once: with `--nominal` (a PLY, checked before) its
    // faces' `face_id` too, and its arrays kept for the nominal surfaces.
    let (points, labelled) = match onto.nominal.as_deref() {
        None => {
            let (positions, faces, options) = read_mesh_arrays(model)?;
            (model_points(model, positions, faces, options, onto.model_samples)?, None)
        }
        Some(_) => {
            let bytes = super::read_input(model)?;
            let ((positions, faces), labels) = crate::geom::io::ply::read_ply_with_face_label(&bytes, Some("face_id")).map_err(|e| Error::Input(format!("{}: {e}", model.display())))?;
            (model_points(model, positions.clone(), faces.clone(), BuildOptions::default(), onto.model_samples)?, Some((positions, faces, labels)))
        }
    };
    let ModelPoints { cloud, record, is_mesh, facing } = points;
    if matches!(onto.toward_sensor, TowardSensor::Given(_)) && facing == Facing::Unknown {
        return Err(Error::Usage(format!("--toward-sensor needs a closed mesh model sampled on its surface (--model-samples above its vertex count); {} is not one", model.display())));
    }
    let nominal = match (onto.nominal.as_deref(), labelled) {
        (Some(faces_json), Some((positions, faces, labels))) => {
            let (surfaces, record) = nominal_surfaces(model, &positions, &faces, labels, faces_json)?;
            Some((faces_json, surfaces, record))
        }
        _ => None,
    };
    Ok(Model { path: model, points: record, is_mesh, cloud, facing, nominal })
}

/// One scene registered onto a model.
struct Placed {
    r: crate::geom::registration::Registration,
    /// The sensor's side used (scene frame), if any.
    side: Option<[f64; 3]>,
    /// `--nominal`'s record, or null.
    nominal: serde_json::Value,
    /// The retry with partial-scene starts (`--partial-scene auto`), or null.
    partial: serde_json::Value,
}

/// Registers `s` (read from `scene`, prepared as `sp`) onto `model`: the
/// sensor's side as `toward_sensor` says, then the fit onto the nominal
/// surfaces if the model has them, then the warning when too little of the
/// scene lies on a mesh model.
fn place_onto_model(
    scene: &Path,
    s: &crate::geom::point_cloud::PointCloud,
    sp: crate::geom::registration::Prepared,
    model: &Model,
    mp: &crate::geom::registration::Prepared,
    toward_sensor: super::args::TowardSensor,
    partial: super::args::PartialScene,
    options: &crate::geom::registration::Options,
    progress: &super::progress::Progress,
) -> Result<Placed, Error> {
    use super::args::{PartialScene, TowardSensor};
    use crate::geom::registration::{better_registration, register_either_side_remembering, register_prepared_remembering, rival_pose, spread_ratio, CoarseMemo, Facing, Options, Prepared, POOR_FIT, SPARSE_SCENE};
    let (spread, centroid) = (spread_ratio(&sp, mp), sp.centroid);
    let units = units_hint(spread.sqrt());
    // A failure of a scene with fewer residual degrees of freedom than the
    // pose has is worth that word too: 6 probe points registered from
    // their true pose (`--coarse none`) took a first step of 3.7° and 2 mm,
    // fitting their sampling offsets exactly, and ended off the model.
    let few = (s.len() < crate::geom::registration::FEW_POINTS).then(|| format!("only {} scene points, {} beyond the pose's 6 degrees of freedom: the fine step fits their offsets exactly and may leave the model", s.len(), s.len().saturating_sub(6)));
    let hints: String = [units.as_deref(), few.as_deref()].into_iter().flatten().map(|h| format!("; {h}")).collect();
    let failed = |e: crate::geom::registration::RegistrationError| Error::Input(format!("{} onto {}: {e}{hints}", scene.display(), model.path.display()));
    // The retry below computes the first run's starts and twins again, to
    // the bit: it takes them from the memo instead.
    let memo = CoarseMemo::default();
    let place = |sp: Prepared, options: &Options| -> Result<(crate::geom::registration::Registration, Option<[f64; 3]>), Error> {
        Ok(match toward_sensor {
            TowardSensor::Given(d) => {
                let d = crate::geom::vec3::normalize(d);
                let sp = sp.with_facing(Facing::Toward(d)).map_err(failed)?;
                (register_prepared_remembering(&sp, mp, options, &memo).map_err(failed)?, Some(d))
            }
            TowardSensor::Auto => register_either_side_remembering(sp, mp, options, &memo).map_err(failed)?,
            TowardSensor::Off => (register_prepared_remembering(&sp, mp, options, &memo).map_err(failed)?, None),
        })
    };
    let (mut r, mut side) = place(sp, options)?;
    // A measurement of the part lies on its mesh entirely (below): a pose
    // that leaves part of a dense scene off it, or fits poorly, may have
    // come from starts that a partial scene cannot give (its centroid and
    // axes are not the part's). Onto a point cloud (another scan, or a
    // whole part's merged scans) partial overlap is normal, so only a loose
    // fit says so there (`CLOUD_RETRY_FIT`). Then the coarse step runs
    // again with the partial-scene starts, and the better pose is kept
    // (`better_registration`: a poor fit loses, then the larger overlap,
    // then the smaller rmse); the record says what happened. A scene that
    // spreads over clearly less than a point-cloud model (`PART_OF_CLOUD`)
    // and lies on it only in part is retried too: its principal frame is
    // not the model's, so the principal poses may miss it (half of
    // pump-cover view 3 onto view 2 ended 89.9° off at a good rmse, with
    // no note). Onto a cloud, two poses that both fit are then reported
    // (`rival_pose`): a pose that lays less of the scene on the model is
    // not ruled out there, since the model's scan need not have seen the rest.
    let off_mesh = model.is_mesh && r.overlap < MESH_MODEL_OVERLAP;
    let retry_fit = if model.is_mesh { POOR_FIT } else { CLOUD_RETRY_FIT };
    let poor = r.rmse > retry_fit * mp.spacing.max(1e-300);
    let part_of_cloud = !model.is_mesh && r.overlap < MESH_MODEL_OVERLAP && spread < PART_OF_CLOUD;
    let mut partial_record = serde_json::Value::Null;
    // (Without a coarse step there are no starts to add.)
    let coarse = options.coarse != crate::geom::registration::Coarse::None;
    if partial == PartialScene::Auto && !options.partial_scene && coarse && s.len() >= SPARSE_SCENE && (off_mesh || poor || part_of_cloud) {
        progress.phase(format!("registering {} again with partial-scene starts", scene.display()));
        let why = if off_mesh {
            format!("only {:.0} % of the scene lay on the model mesh", 100.0 * r.overlap)
        } else if poor {
            let what = if model.is_mesh { "poor" } else { "loose" };
            format!("{what} fit: rmse {:.4} is {:.1} × the model's point spacing", r.rmse, r.rmse / mp.spacing.max(1e-300))
        } else {
            format!("the scene spreads over {:.0} % of the model cloud's extent and {:.0} % of it lay on the model", 100.0 * spread, 100.0 * r.overlap)
        };
        let sp = Prepared::new(s, "scene").map_err(|e| Error::Input(format!("{}: {e}", scene.display())))?;
        let (again, again_side) = place(sp, &Options { partial_scene: true, ..*options })?;
        let better = better_registration(&again, &r, mp.spacing);
        let (kept, other) = if better { (&again, &r) } else { (&r, &again) };
        let rival = if model.is_mesh { None } else { rival_pose(kept, other, centroid, mp.size, mp.spacing) };
        partial_record = serde_json::json!({
            "why": why,
            "first": { "overlap": r.overlap, "rmse": r.rmse },
            "retry": { "overlap": again.overlap, "rmse": again.rmse },
            "kept": if better { "retry" } else { "first" },
        });
        if better {
            (r, side) = (again, again_side);
        }
        if let Some(note) = rival {
            crate::geom::registration::add_note(&mut r.ambiguity, note);
        }
    }
    let nominal = match &model.nominal {
        None => serde_json::Value::Null,
        Some((file, surfaces, record)) => {
            use crate::geom::registration::refine_onto_nominal::{refine_onto_nominal, NominalParams};
            progress.phase(format!("fitting {} onto the nominal surfaces of {}", scene.display(), file.display()));
            let fit = refine_onto_nominal(s.positions(), surfaces, r.transform, &NominalParams::default()).map_err(|e| Error::Input(format!("{} onto the nominal surfaces of {}: {e}", scene.display(), file.display())))?;
            // How far the nominal fit moved the registration's pose, at the
            // scene's centroid.
            use crate::geom::vec3::{norm, sub};
            let c = crate::geom::fit::centroid(s.positions());
            let shift = norm(sub(fit.transform.apply(c), r.transform.apply(c)));
            let turn = fit.transform.after(&r.transform.inverse()).angle_deg();
            // (`role_swap` describes the registration's two runs, not the fit.)
            let before = serde_json::json!({ "rmse": r.rmse, "pairs": r.pairs, "iterations": r.iterations, "role_swap": r.role_swap.as_ref().map(role_swap_record) });
            r.role_swap = None;
            if let Some(note) = crate::geom::registration::undetermined_note(&fit.undetermined, surfaces.size()) {
                crate::geom::registration::add_note(&mut r.ambiguity, format!("nominal fit: {note}"));
            }
            // The pose is the nominal fit's, and so are its free motions.
            r.undetermined = fit.undetermined.clone();
            r.transform = fit.transform;
            r.rmse = fit.rmse;
            r.pairs = fit.pairs;
            r.uncertainty = fit.covariance;
            let mut record = record.clone();
            if let Some(o) = record.as_object_mut() {
                o.insert("surfaces_paired".into(), fit.surfaces.into());
                o.insert("iterations".into(), fit.iterations.into());
                o.insert("change".into(), serde_json::json!({ "rotation_deg": turn, "translation": shift }));
                o.insert("before".into(), before);
                o.insert("params".into(), serde_json::to_value(NominalParams::default()).unwrap_or_default());
            }
            record
        }
    };
    // A mesh model is the whole surface, so a scan of it lies on it entirely
    // at the right pose (measured 100 % within 3 × rmse for the pump-cover
    // views and probe onto its CAD mesh when right, 71 % and 85 % for two
    // views that landed wrong). Say so rather than return a confident pose.
    // Onto a point cloud, a fit looser than `CLOUD_RETRY_FIT` but under the
    // poor-fit level (which the library reports) is still worth a word:
    // half of Stanford bun090 onto bun045 ended 39.2° off at 1.66 spacings
    // after the retry, where the truth fits at 0.74 over more of the half.
    // (With a nominal fit, `r.rmse` is the signed distance to the surfaces.)
    let spacings = r.rmse / mp.spacing.max(1e-300);
    // Onto a mesh, a point on the surface sits farther from the nearest
    // sample (`MESH_LOOSE_FIT`).
    let (loose, spacing_of, converged) = match model.is_mesh {
        true => (MESH_LOOSE_FIT, "the spacing of the mesh's samples", "points on the part's surface sit at 1.0–1.4"),
        false => (CLOUD_RETRY_FIT, "the model's point spacing", "converged fits sit at 0.5–0.6"),
    };
    if model.nominal.is_none() && spacings > loose && spacings <= POOR_FIT {
        let note = format!("loose fit: rmse {:.4} is {spacings:.1} × {spacing_of}, where {converged}; the pose may be wrong", r.rmse);
        crate::geom::registration::add_note(&mut r.ambiguity, note);
    }
    if model.is_mesh && r.overlap < MESH_MODEL_OVERLAP {
        let note = format!("only {:.0} % of the scene lies on the model mesh (within 3 × rmse); a measurement of this part should lie on it entirely, so the pose is probably wrong", 100.0 * r.overlap);
        crate::geom::registration::add_note(&mut r.ambiguity, note);
    }
    // A fit that failed so may be a unit mismatch (a scan in metres onto
    // a CAD mesh in millimetres registered with rmse and overlap alike
    // meaningless; in inches it "fitted" inside the model at 2 spacings).
    let misfit = r.rmse > CLOUD_RETRY_FIT * mp.spacing.max(1e-300) || (model.is_mesh && r.overlap < MESH_MODEL_OVERLAP);
    if let Some(h) = units.filter(|_| misfit) {
        crate::geom::registration::add_note(&mut r.ambiguity, h);
    }
    Ok(Placed { r, side, nominal, partial: partial_record })
}

/// Scene extent over model extent (the square root of `spread_ratio`)
/// beyond which a failed or poor registration is worth a word about units:
/// a scene larger than twice the model, or smaller than a twentieth of it
/// (a partial view of the part is rarely so small; m against mm gives
/// 0.001, in against mm 0.039).
const UNITS_LARGER: f64 = 2.0;
const UNITS_SMALLER: f64 = 0.05;

/// The hint of a unit mismatch, when the extent ratio `extent` (scene over
/// model, from the principal spreads) is outside
/// [`UNITS_SMALLER`, `UNITS_LARGER`].
fn units_hint(extent: f64) -> Option<String> {
    if !extent.is_finite() || (UNITS_SMALLER..=UNITS_LARGER).contains(&extent) {
        return None;
    }
    Some(format!("the scene's extent is {extent:.3e} × the model's: if the two files are in different units (m and mm give 1e-3, in and mm 3.9e-2), rescale one"))
}

/// `--toward-sensor` as the run record shows it.
fn toward_sensor_record(toward_sensor: super::args::TowardSensor, side: Option<[f64; 3]>) -> serde_json::Value {
    use super::args::TowardSensor;
    serde_json::json!({
        "mode": match toward_sensor { TowardSensor::Auto => "auto", TowardSensor::Off => "none", TowardSensor::Given(_) => "given" },
        "direction": side,
    })
}

/// What an uncertainty rests on: the nominal fit's pairs or the fine step's.
fn uncertainty_basis(nominal: bool) -> &'static str {
    if nominal {
        "least squares on the final signed distances to the nominal surfaces, independent residuals assumed; bias excluded"
    } else {
        POINT_TO_PLANE_BASIS
    }
}

pub fn register(scene: &Path, model: &Path, onto: &ModelOptions, method: &RegisterMethod, out: Option<&Path>, recording: Recording<'_>, json: bool) -> Result<u8, Error> {
    use crate::geom::registration::Prepared;
    let started = crate::util::now_rfc3339();
    let options = register_options(method)?;
    check_model_options(model, onto)?;
    // The inputs, for the output check here and the run record at the end.
    let mut inputs = vec![scene, model];
    inputs.extend(onto.nominal.as_deref());
    super::refuse_output_over_input(out, &inputs)?;
    let progress = super::progress::Progress::start(format!("reading {} and {}", scene.display(), model.display()));
    let s = read_points(scene)?;
    let m = read_model(model, onto)?;
    progress.phase(format!("registering {} onto {} points", s.len(), m.cloud.len()));
    let t0 = Instant::now();
    // Both trees at once (kiddo builds each on one thread).
    let (mp, sp) = rayon::join(|| m.prepare(), || Prepared::new(&s, "scene").map_err(|e| Error::Input(format!("{}: {e}", scene.display()))));
    let (mp, sp) = (mp?, sp?);
    let Placed { r, side, nominal, partial } = place_onto_model(scene, &s, sp, &m, &mp, onto.toward_sensor, method.partial_scene, &options, &progress)?;
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(path) = out {
        progress.phase(format!("writing {}", path.display()));
        let moved: Vec<[f64; 3]> = s.positions().iter().map(|p| r.transform.apply(*p)).collect();
        let file = std::fs::File::create(path).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
        let mut w = std::io::BufWriter::new(file);
        write_ply(&mut w, &moved, &[], &[]).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
    }
    progress.finish();
    let outputs: Vec<&Path> = out.into_iter().collect();
    let mut summary = serde_json::json!({
        "run": run_record("geom register", &inputs, &outputs),
        "scene": scene.display().to_string(), "model": model.display().to_string(), "model_points": m.points,
        "matrix": r.transform.matrix(), "iterations": r.iterations, "rmse": r.rmse, "overlap": r.overlap,
        "pairs": r.pairs, "seconds": seconds, "ambiguity": r.ambiguity, "undetermined": r.undetermined, "options": options, "toward_sensor": toward_sensor_record(onto.toward_sensor, side),
        "coarse_overlap": r.coarse_overlap.map(|(xi0, xi1)| serde_json::json!({"xi0": xi0, "xi1": xi1})),
        "uncertainty": r.uncertainty.as_ref().map(|u| uncertainty_record(u, uncertainty_basis(m.nominal.is_some()))),
        "role_swap": r.role_swap.as_ref().map(role_swap_record),
        "nominal": nominal,
        "partial_scene": partial,
    });
    if let Some(rec) = recording {
        let transform = RegisteredTransform {
            input: 0,
            source_frame: scene.display().to_string(),
            target_frame: model.display().to_string(),
            matrix: r.transform.matrix(),
            rmse: r.rmse,
            overlap: r.overlap,
            pairs: r.pairs,
            ambiguity: r.ambiguity.clone(),
            uncertainty: r.uncertainty.as_ref().map(pose_uncertainty),
        };
        let label = format!("geom register {} onto {}", scene.display(), model.display());
        let algorithm = registration_algorithm(method.fine, onto.nominal.is_some());
        let recorded = record_run(rec, "geom register", label, algorithm, started, &inputs, &outputs, registration_parameters(&summary), RunResult::Registered(vec![transform]))?;
        summary["recorded"] = serde_json::to_value(&recorded).unwrap_or_default();
    }
    if json {
        super::print_json(&summary)?;
    } else {
        let m4 = r.transform.matrix();
        for row in m4 {
            println!("{:>14.9} {:>14.9} {:>14.9} {:>14.6}", row[0], row[1], row[2], row[3]);
        }
        println!("rmse {:.6}, overlap {:.3}, {} pairs, {} iterations, {:.3} s", r.rmse, r.overlap, r.pairs, r.iterations, seconds);
        if let Some(u) = &r.uncertainty {
            let ((rs, _), (ts, _)) = (u.rotation_std_deg(), u.translation_std());
            let note = if m.nominal.is_some() { "" } else { "; a lower bound for translation on partial scans" };
            println!("uncertainty (1σ, from the residuals{note}): rotation {rs:.5}°, translation {ts:.5}");
        }
        if let Some(w) = &r.role_swap {
            println!("the forward and reverse runs (--symmetric) lie {:.5}° and {:.5} either side of the pose: a sign of the bias the uncertainty excludes, not a bound", w.rotation_deg, w.translation);
        }
        if let Some(p) = summary["partial_scene"].as_object() {
            let text = |k: &str| p.get(k).and_then(|v| v.as_str()).unwrap_or("").to_string();
            println!("partial scene: {}; the coarse step ran again with partial-scene starts and the {} pose was kept", text("why"), if text("kept") == "retry" { "second" } else { "first" });
        }
        if let Some(a) = &r.ambiguity {
            println!("ambiguity: {a}");
        }
        print_recorded(&summary);
    }
    Ok(exit::OK)
}

/// The store a run is recorded in, and the coordinates' unit (`--record`).
pub type Recording<'a> = Option<&'a (crate::store::Store, LengthUnit)>;

/// The `mg:Algorithm` a registration followed: its fine step, or the fit
/// onto the nominal surfaces that decided the pose.
fn registration_algorithm(fine: FineMethod, nominal: bool) -> &'static str {
    if nominal {
        return "algorithm-nominal-surface-registration";
    }
    match fine {
        FineMethod::PointToPlane => "algorithm-point-to-plane-registration",
        FineMethod::Icp => "algorithm-besl-mckay-registration",
        FineMethod::Cfr => "algorithm-cfr-registration",
        FineMethod::Imls => "algorithm-imls-registration",
    }
}

/// A registration's recorded parameters: its options as `--json` prints
/// them, and how the scene met the model.
fn registration_parameters(summary: &serde_json::Value) -> Vec<(String, ParamValue)> {
    let mut out = Vec::new();
    parameters_from_json("", &summary["options"], &mut out);
    parameters_from_json("toward_sensor", &summary["toward_sensor"]["mode"], &mut out);
    out
}

/// Records a finished run: its inputs and outputs hashed and resolved
/// against the store, then its graph loaded (all or nothing). A run asked
/// to be recorded is one transaction with its output files: when the
/// record fails, the files it wrote are removed again, so no result exists
/// that the store cannot trace.
#[allow(clippy::too_many_arguments)]
fn record_run(
    rec: &(crate::store::Store, LengthUnit),
    command: &str,
    label: String,
    algorithm: &'static str,
    started: String,
    inputs: &[&Path],
    outputs: &[&Path],
    parameters: Vec<(String, ParamValue)>,
    result: RunResult,
) -> Result<crate::analysis::Recorded, Error> {
    let (store, unit) = (&rec.0, rec.1);
    let recorded = (|| -> Result<crate::analysis::Recorded, Error> {
        let mut files = Vec::with_capacity(inputs.len());
        for p in inputs {
            files.push(crate::analysis::resolve_file(store, &p.display().to_string(), &super::input_digest(p)?)?);
        }
        let output = match outputs.first() {
            Some(p) => Some((p.display().to_string(), super::output_digest(p)?)),
            None => None,
        };
        let run = GeometryRun {
            iri: GeometryRun::new_iri(command, &started, &files),
            label,
            algorithm,
            started,
            ended: crate::util::now_rfc3339(),
            parameters,
            inputs: files,
            unit: unit.qudt(),
            result,
            output,
            software_build: crate::graph_emitter::software_build(),
        };
        Ok(crate::analysis::record(store, &run)?)
    })();
    if recorded.is_err() {
        for p in outputs {
            if std::fs::remove_file(p).is_ok() {
                eprintln!("metrograph: the run was not recorded, so its output {} was removed", p.display());
            }
        }
    }
    recorded
}

/// A pose covariance as the run graph records it.
fn pose_uncertainty(u: &crate::geom::registration::pose_covariance::PoseCovariance) -> crate::analysis::PoseUncertainty {
    crate::analysis::PoseUncertainty { rotation_deg: u.rotation_std_deg().0, translation: u.translation_std().0, residual_sigma: u.sigma }
}

/// The text output's line for a recorded run.
fn print_recorded(summary: &serde_json::Value) {
    let r = &summary["recorded"];
    if let (Some(run), Some(graph)) = (r["run"].as_str(), r["graph"].as_str()) {
        let known = r["inputs"].as_array().map(|a| a.iter().filter(|f| f["known"] == true).count()).unwrap_or(0);
        println!("recorded <{run}> in graph <{graph}>, {} triples; {known} input(s) known to the store", r["triples"]);
        println!("result <{}>", r["result"].as_str().unwrap_or(""));
    }
}

/// What a sample-based registration's uncertainty rests on.
const POINT_TO_PLANE_BASIS: &str = "least squares on the final point-to-plane pairs, independent residuals assumed; bias excluded; on partial scans the translation's real scatter measured 1.6-3.4 times this (docs/registration.md)";

/// A pose's standard uncertainty as `--json` prints it (docs/registration-log.md,
/// *The pose's uncertainty*).
fn uncertainty_record(u: &crate::geom::registration::pose_covariance::PoseCovariance, basis: &str) -> serde_json::Value {
    let ((rs, axis), (ts, dir)) = (u.rotation_std_deg(), u.translation_std());
    serde_json::json!({
        "rotation_std_deg": rs, "rotation_axis": axis,
        "translation_std": ts, "translation_direction": dir, "at": u.about,
        "residual_sigma": u.sigma, "pairs": u.pairs,
        "covariance": u.covariance,
        "basis": basis,
    })
}

/// `--symmetric`'s two runs as `--json` prints them (`RoleSwap`).
fn role_swap_record(w: &crate::geom::registration::RoleSwap) -> serde_json::Value {
    serde_json::json!({
        "forward_matrix": w.forward.matrix(), "reverse_matrix": w.reverse.matrix(),
        "rotation_deg": w.rotation_deg, "translation": w.translation, "direction": w.direction, "at": w.at,
        "basis": ROLE_SWAP_BASIS,
    })
}

const ROLE_SWAP_BASIS: &str = "half the difference between the forward run (scene onto model) and the inverse of the reverse run (model onto scene), whose mean is the pose; the fine step's bias on partial views changes when the roles swap, so this shows some of what the least-squares uncertainty excludes; a sign, not a bound: over 40 re-noised trials of the pump-cover view pairs it exceeded the pose's translation error in 40 of 40 on two pairs and in 8 of 40 on the third (docs/registration.md, The translation bias)";

/// `geom register-views`: all views into the first one's frame.
#[allow(clippy::too_many_arguments)]
pub fn register_views(views: &[std::path::PathBuf], model: Option<&Path>, onto: &ModelOptions, method: &RegisterMethod, rounds: usize, out: Option<&Path>, recording: Recording<'_>, json: bool) -> Result<u8, Error> {
    use crate::geom::registration::multi_view::register_views as run;
    let started = crate::util::now_rfc3339();
    let options = register_options(method)?;
    match model {
        Some(m) => check_model_options(m, onto)?,
        None => {
            if onto.model_samples != super::args::DEFAULT_MODEL_SAMPLES || onto.toward_sensor != super::args::TowardSensor::Auto || onto.nominal.is_some() {
                return Err(Error::Usage("--model-samples, --toward-sensor and --nominal say how views meet a model: they need --model".into()));
            }
        }
    }
    // The inputs, for the output check here and the run record at the end.
    let mut inputs: Vec<&Path> = views.iter().map(|v| v.as_path()).collect();
    inputs.extend(model);
    inputs.extend(onto.nominal.as_deref());
    super::refuse_output_over_input(out, &inputs)?;
    let progress = super::progress::Progress::start(format!("reading {} views", views.len()));
    let clouds = views.iter().map(|v| read_points(v)).collect::<Result<Vec<_>, _>>()?;
    let read = match model {
        Some(model) => {
            progress.phase(format!("reading {}", model.display()));
            Some(read_model(model, onto)?)
        }
        None => None,
    };
    let t0 = Instant::now();
    // Each view's pose into the common frame, its fit, and its record's
    // model-only parts.
    struct ViewPose {
        transform: crate::geom::registration::rigid::Rigid,
        sequential: Option<crate::geom::registration::rigid::Rigid>,
        rmse: f64,
        pairs: usize,
        overlap: f64,
        ambiguity: Option<String>,
        undetermined: Vec<crate::geom::registration::Undetermined>,
        uncertainty: Option<crate::geom::registration::pose_covariance::PoseCovariance>,
        role_swap: Option<crate::geom::registration::RoleSwap>,
        extra: serde_json::Value,
    }
    let (poses, rounds_run, last_change, settled, stalled, model_record) = match &read {
        None => {
            let n = views.len();
            progress.phase(format!("registering {n} views: {} pairs, then the placement and up to {rounds} refinement rounds", n * (n - 1) / 2));
            let r = run(&clouds, &options, rounds).map_err(|e| {
                let name = views.get(e.index).map(|p| p.display().to_string()).unwrap_or_else(|| "views".into());
                Error::Input(format!("{name}: {}", e.source))
            })?;
            let poses: Vec<ViewPose> = r
                .views
                .iter()
                .zip(&r.sequential)
                .map(|(v, seq)| ViewPose {
                    transform: v.transform,
                    sequential: Some(*seq),
                    rmse: v.rmse,
                    pairs: v.pairs,
                    overlap: v.overlap,
                    ambiguity: v.ambiguity.clone(),
                    undetermined: v.undetermined.clone(),
                    uncertainty: v.uncertainty,
                    role_swap: v.role_swap,
                    extra: serde_json::json!({}),
                })
                .collect();
            (poses, r.rounds, Some(r.last_change), r.settled, Some(r.stalled), serde_json::Value::Null)
        }
        Some(m) => {
            let model = m.path;
            let mp = m.prepare()?;
            let mut poses = Vec::with_capacity(clouds.len());
            for (path, s) in views.iter().zip(&clouds) {
                progress.phase(format!("registering {} onto {}", path.display(), model.display()));
                let sp = crate::geom::registration::Prepared::new(s, "scene").map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
                let Placed { r, side, nominal, partial } = place_onto_model(path, s, sp, m, &mp, onto.toward_sensor, method.partial_scene, &options, &progress)?;
                let extra = serde_json::json!({ "iterations": r.iterations, "toward_sensor": toward_sensor_record(onto.toward_sensor, side), "nominal": nominal, "partial_scene": partial });
                poses.push(ViewPose { transform: r.transform, sequential: None, rmse: r.rmse, pairs: r.pairs, overlap: r.overlap, ambiguity: r.ambiguity, undetermined: r.undetermined, uncertainty: r.uncertainty, role_swap: r.role_swap, extra });
            }
            let record = serde_json::json!({ "file": model.display().to_string(), "points": m.points });
            (poses, 0, None, None, None, record)
        }
    };
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(path) = out {
        progress.phase(format!("writing {}", path.display()));
        let mut merged = Vec::new();
        let mut view_id = Vec::new();
        for (k, (c, v)) in clouds.iter().zip(&poses).enumerate() {
            merged.extend(c.positions().iter().map(|p| v.transform.apply(*p)));
            view_id.extend(std::iter::repeat_n(k as i32, c.len()));
        }
        let file = std::fs::File::create(path).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
        let mut w = std::io::BufWriter::new(file);
        let props = [VertexProperty::Int("view", &view_id)];
        write_ply(&mut w, &merged, &[], &props).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
    }
    progress.finish();
    let basis = uncertainty_basis(onto.nominal.is_some());
    let per: Vec<serde_json::Value> = views
        .iter()
        .zip(&poses)
        .map(|(path, v)| {
            let mut record = serde_json::json!({
                "file": path.display().to_string(), "matrix": v.transform.matrix(), "sequential_matrix": v.sequential.map(|q| q.matrix()),
                "rmse": v.rmse, "pairs": v.pairs, "overlap": v.overlap, "ambiguity": v.ambiguity, "undetermined": v.undetermined,
                "uncertainty": v.uncertainty.as_ref().map(|u| uncertainty_record(u, basis)),
                "role_swap": v.role_swap.as_ref().map(role_swap_record),
            });
            if let (Some(o), Some(extra)) = (record.as_object_mut(), v.extra.as_object()) {
                o.extend(extra.clone());
            }
            record
        })
        .collect();
    let outputs: Vec<&Path> = out.into_iter().collect();
    let frame = if model.is_some() { "model" } else { "first view" };
    let mut summary = serde_json::json!({
        "run": run_record("geom register-views", &inputs, &outputs),
        "frame": frame, "model": model_record,
        "views": per, "rounds": rounds_run, "last_change_deg": last_change.map(|c| c.0), "last_change_length": last_change.map(|c| c.1), "settled": settled, "stalled": stalled,
        "seconds": seconds, "options": options,
    });
    if let Some(rec) = recording {
        let target = model.unwrap_or(views[0].as_path()).display().to_string();
        let transforms = views
            .iter()
            .zip(&poses)
            .enumerate()
            .map(|(k, (path, v))| RegisteredTransform {
                input: k,
                source_frame: path.display().to_string(),
                target_frame: target.clone(),
                matrix: v.transform.matrix(),
                rmse: v.rmse,
                overlap: v.overlap,
                pairs: v.pairs,
                ambiguity: v.ambiguity.clone(),
                uncertainty: v.uncertainty.as_ref().map(pose_uncertainty),
            })
            .collect();
        let label = match model {
            Some(m) => format!("geom register-views: {} views onto {}", views.len(), m.display()),
            None => format!("geom register-views: {} views into the frame of {}", views.len(), views[0].display()),
        };
        let algorithm = if model.is_some() { registration_algorithm(method.fine, onto.nominal.is_some()) } else { "algorithm-multi-view-registration" };
        let mut parameters = registration_parameters(&summary);
        if model.is_none() {
            parameters.push(("rounds".into(), ParamValue::Integer(rounds as i64)));
        }
        let recorded = record_run(rec, "geom register-views", label, algorithm, started, &inputs, &outputs, parameters, RunResult::Registered(transforms))?;
        summary["recorded"] = serde_json::to_value(&recorded).unwrap_or_default();
    }
    if json {
        super::print_json(&summary)?;
    } else {
        println!("frame: {}", model.map(|m| format!("the model's, {}", m.display())).unwrap_or_else(|| format!("the first view's, {}", views[0].display())));
        for (path, v) in views.iter().zip(&poses) {
            println!("{}: rmse {:.6}, overlap {:.3}, {} pairs", path.display(), v.rmse, v.overlap, v.pairs);
            for row in v.transform.matrix() {
                println!("  {:>14.9} {:>14.9} {:>14.9} {:>14.6}", row[0], row[1], row[2], row[3]);
            }
            if let Some(a) = &v.ambiguity {
                println!("  ambiguity: {a}");
            }
        }
        match last_change {
            Some(c) => {
                // Said when the rounds ran out while a view still moved: the
                // refinement had not reached its fixed point.
                // Or when they stopped because the residual no longer fell.
                let unsettled = match (settled, stalled) {
                    (Some(false), Some(true)) => {
                        format!(" (stopped: the last round did not lower the views' mean squared residual by more than {:.0e} of it; a round that raised it is undone)", crate::geom::registration::multi_view::STALLED_RELATIVE)
                    }
                    (Some(false), _) => format!(" (not settled: a view still moved {:.0e}° or {:.0e} spacings or more)", crate::geom::registration::multi_view::SETTLED_DEG, crate::geom::registration::multi_view::SETTLED_SPACINGS),
                    _ => String::new(),
                };
                println!("{rounds_run} refinement rounds, last change {:.2e}° / {:.2e}{unsettled}, {seconds:.3} s", c.0, c.1)
            }
            None => println!("each view registered onto the model, {seconds:.3} s"),
        }
        print_recorded(&summary);
    }
    Ok(exit::OK)
}

/// `geom segment` options, validated from the command line.
pub struct SegmentOptions {
    pub regions: Option<usize>,
    pub threshold: Option<f64>,
    pub fit_tolerance: Option<f64>,
    pub fit_guard: bool,
    pub refine: bool,
    pub crease_angle: f64,
    pub edge_delta: Option<f64>,
}

fn v3(v: &serde_json::Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    if a.len() != 3 {
        return None;
    }
    let out = [a[0].as_f64()?, a[1].as_f64()?, a[2].as_f64()?];
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// Reads nominal features: a JSON list, or an object with `features` or
/// `faces` (the CAD ground truth's faces.json reads as is).
pub fn read_nominals(path: &Path) -> Result<Vec<crate::geom::recognition::Nominal>, Error> {
    use crate::geom::fit::Primitive;
    use crate::geom::vec3::normalize;
    let bad = |m: String| Error::Input(format!("{}: {m}", path.display()));
    let bytes = super::read_input(path)?;
    let doc: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| bad(format!("not JSON: {e}")))?;
    let list = doc.as_array().or_else(|| doc.get("features").and_then(|v| v.as_array())).or_else(|| doc.get("faces").and_then(|v| v.as_array()));
    let list = list.ok_or_else(|| bad("expected a list of features, or an object with `features` or `faces`".into()))?;
    let mut out = Vec::new();
    for (i, f) in list.iter().enumerate() {
        let id = match f.get("id") {
            Some(serde_json::Value::String(s)) => s.clone(),
            Some(serde_json::Value::Number(n)) => n.to_string(),
            _ => return Err(bad(format!("feature {i} has no `id`"))),
        };
        let ty = f.get("type").or_else(|| f.get("kind")).and_then(|v| v.as_str()).ok_or_else(|| bad(format!("feature `{id}` has no `type`")))?;
        let p3 = |k: &str| f.get(k).and_then(v3).ok_or_else(|| bad(format!("feature `{id}` ({ty}): `{k}` is missing or not three finite numbers")));
        let num = |k: &[&str]| k.iter().find_map(|k| f.get(*k).and_then(|v| v.as_f64())).filter(|x| x.is_finite() && *x > 0.0).ok_or_else(|| bad(format!("feature `{id}` ({ty}): `{}` is missing or not a positive number", k[0])));
        // A direction of zero length names no plane or axis (its distance
        // would be 0 or NaN everywhere).
        let dir = |k: &str| {
            p3(k).and_then(|d| match normalize(d) {
                [0.0, 0.0, 0.0] => Err(bad(format!("feature `{id}` ({ty}): `{k}` has zero length; a direction is needed"))),
                u => Ok(u),
            })
        };
        let primitive = match ty {
            "plane" => Primitive::Plane { point: p3("point")?, normal: dir("normal")? },
            "sphere" => Primitive::Sphere { center: p3("center")?, radius: num(&["radius"])? },
            "cylinder" => Primitive::Cylinder { axis_point: p3("axis_point")?, axis_direction: dir("axis_direction")?, radius: num(&["radius"])? },
            "cone" => {
                let half_angle_deg = num(&["half_angle_deg", "semi_angle_deg"])?;
                if half_angle_deg >= 90.0 {
                    return Err(bad(format!("feature `{id}` (cone): `half_angle_deg` is {half_angle_deg}; a cone's is below 90")));
                }
                Primitive::Cone { apex: p3("apex")?, axis_direction: dir("axis_direction")?, half_angle_deg }
            }
            "torus" => Primitive::Torus { center: p3("center")?, axis_direction: dir("axis_direction")?, major_radius: num(&["major_radius"])?, minor_radius: num(&["minor_radius"])? },
            other => return Err(bad(format!("feature `{id}` has unknown type `{other}` (plane, sphere, cylinder, cone, torus)"))),
        };
        out.push(crate::geom::recognition::Nominal { id, primitive });
    }
    Ok(out)
}

fn primitive_parameters(p: &crate::geom::fit::Primitive) -> serde_json::Value {
    let mut v = serde_json::to_value(p).unwrap_or(serde_json::Value::Null);
    if let Some(o) = v.as_object_mut() {
        o.remove("primitive");
    }
    v
}

pub fn segment(input: &Path, out: Option<&Path>, nominal: Option<&Path>, o: &SegmentOptions, recording: Recording<'_>, json: bool) -> Result<u8, Error> {
    let started = crate::util::now_rfc3339();
    use crate::geom::recognition::{default_tolerance, match_nominals, merge_test, recognise, refine_boundaries, MatchTolerance};
    const BOUNDARY_ROUNDS: usize = 5;
    use crate::geom::segmentation::{segment_with, Params as SegParams, Stop};
    if let Some(t) = o.threshold {
        if !(t.is_finite() && t >= 0.0) {
            return Err(Error::Usage(format!("--threshold must be a number ≥ 0, not {t}")));
        }
    }
    if o.regions == Some(0) {
        return Err(Error::Usage("--regions must be at least 1".into()));
    }
    // The inputs, for the output check here and the run record at the end.
    let mut inputs = vec![input];
    inputs.extend(nominal);
    super::refuse_output_over_input(out, &inputs)?;
    if !(o.crease_angle.is_finite() && (0.0..180.0).contains(&o.crease_angle) && o.edge_delta.is_none_or(|d| d.is_finite() && d >= 0.0)) {
        return Err(Error::Usage("--crease-angle must be in [0, 180) degrees and --edge-delta ≥ 0".into()));
    }
    let nominals = nominal.map(read_nominals).transpose()?;
    let progress = super::progress::Progress::start(format!("reading {}", input.display()));
    let (mesh, repairs, scan) = read_mesh_or_scan(input)?;
    if let Some(t) = o.fit_tolerance.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(Error::Usage(format!("--fit-tolerance must be a positive length, not {t}")));
    }
    progress.phase(format!("{}: curvature on {} vertices", input.display(), mesh.n_vertices()));
    let curv = estimate_with(&mesh, Method::ImplicitQuadric, Params::default());
    let tolerance = o.fit_tolerance.unwrap_or_else(|| default_tolerance(&mesh, &curv));
    progress.phase(format!("{}: segmenting", input.display()));
    let t0 = Instant::now();
    let mut params = SegParams { edge_delta: o.edge_delta, crease_angle: (o.crease_angle > 0.0).then(|| o.crease_angle.to_radians()), ..SegParams::default() };
    params.stop = match (o.regions, o.threshold) {
        (Some(n), _) => Stop::Regions(n),
        (None, Some(t)) => Stop::Threshold(t),
        (None, None) => Stop::Threshold(if o.fit_guard { 0.0 } else { 0.5 }),
    };
    let guard = merge_test(&mesh, &curv, tolerance);
    let mut seg = segment_with(&mesh, &curv, &params, if o.fit_guard { Some(&guard) } else { None }).map_err(|e| Error::Input(format!("{}: {e}", input.display())))?;
    drop(guard);
    progress.phase(format!("{}: fitting {} regions", input.display(), seg.regions.len()));
    let mut fits = recognise(&mesh, &curv, &seg, tolerance);
    let boundary_moves = if o.refine { refine_boundaries(&mesh, &curv, &mut seg, &mut fits, tolerance, BOUNDARY_ROUNDS) } else { 0 };
    let match_tol = MatchTolerance::for_mesh(&mesh);
    let matches = nominals.as_ref().map(|n| match_nominals(&fits, n, &match_tol));
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(path) = out {
        progress.phase(format!("writing {}", path.display()));
        let face_region: Vec<i32> = seg.face_region.iter().map(|&r| r as i32).collect();
        let face_type: Vec<i32> = seg.face_region.iter().map(|&r| seg.regions[r as usize].surface_type.unwrap_or(0)).collect();
        let file = std::fs::File::create(path).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
        let mut w = std::io::BufWriter::new(file);
        crate::geom::io::ply::write_ply_with_faces(&mut w, mesh.positions(), mesh.faces(), &[VertexProperty::Int("surface_type", &seg.vertex_type)], &[("region", &face_region), ("surface_type", &face_type)])
            .and_then(|_| std::io::Write::flush(&mut w))
            .map_err(|e| Error::Output(format!("{}: {e}", path.display())))?;
    }
    progress.finish();
    let regions: Vec<serde_json::Value> = seg
        .regions
        .iter()
        .zip(&fits)
        .enumerate()
        .map(|(k, (r, f))| {
            let m = matches.as_ref().and_then(|m| m[k]).map(|i| nominals.as_ref().unwrap()[i].id.clone());
            serde_json::json!({
                "id": r.id, "surface_type": r.surface_type, "area": r.area, "faces": r.faces,
                "primitive": f.primitive_name(),
                "parameters": f.fit.as_ref().map(|x| primitive_parameters(&x.primitive)),
                "rms": f.fit.as_ref().map(|x| x.rms), "form_deviation": f.fit.as_ref().map(|x| x.form_deviation),
                "fit_points": f.fit.as_ref().map(|x| x.points),
                "matches": m, "note": f.note,
            })
        })
        .collect();
    let unmatched: Option<Vec<String>> = matches.as_ref().map(|m| {
        let hit: std::collections::BTreeSet<usize> = m.iter().flatten().copied().collect();
        nominals.as_ref().unwrap().iter().enumerate().filter(|(i, _)| !hit.contains(i)).map(|(_, n)| n.id.clone()).collect()
    });
    let outputs: Vec<&Path> = out.into_iter().collect();
    let algorithm_record = serde_json::json!({ "curvature": "implicit-quadric", "segmentation": params, "fit_tolerance": tolerance, "fit_guard": o.fit_guard, "boundary_refinement_rounds": if o.refine { BOUNDARY_ROUNDS } else { 0 }, "boundary_moves": boundary_moves, "match_tolerance": match_tol });
    let recorded = match recording {
        Some(rec) => {
            let mut parameters = Vec::new();
            parameters_from_json("", &algorithm_record, &mut parameters);
            let found = seg
                .regions
                .iter()
                .zip(&fits)
                .enumerate()
                .map(|(k, (r, f))| SegmentedRegion {
                    id: r.id as usize,
                    surface_type: r.surface_type,
                    primitive: f.primitive_name().to_owned(),
                    faces: r.faces,
                    area: r.area,
                    rms: f.fit.as_ref().map(|x| x.rms),
                    form_deviation: f.fit.as_ref().map(|x| x.form_deviation),
                    matches: matches.as_ref().and_then(|m| m[k]).and_then(|i| nominals.as_ref().map(|n| n[i].id.clone())),
                })
                .collect();
            let label = format!("geom segment {}", input.display());
            let recorded = record_run(rec, "geom segment", label, "algorithm-shape-index-segmentation", started, &inputs, &outputs, parameters, RunResult::Segmentation(found))?;
            Some(serde_json::to_value(&recorded).unwrap_or_default())
        }
        None => None,
    };
    if json {
        let mut summary = serde_json::json!({
            "run": run_record("geom segment", &inputs, &outputs),
            "input": input.display().to_string(), "vertices": mesh.n_vertices(), "faces": mesh.n_faces(), "seconds": seconds,
            "algorithm": algorithm_record,
            "repairs": repairs, "scan": scan, "report": seg.report, "regions": regions, "unmatched_nominals": unmatched,
        });
        if let Some(r) = recorded {
            summary["recorded"] = r;
        }
        super::print_json(&summary)?;
    } else {
        println!("{}: {} vertices, {} faces; {} regions in {:.3} s", input.display(), mesh.n_vertices(), mesh.n_faces(), seg.regions.len(), seconds);
        println!("{:>4} {:>5} {:>10} {:>7} {:<9} {:>10} {:>10}  matches", "id", "type", "area", "faces", "primitive", "rms", "form");
        for r in &regions {
            let t = r["surface_type"].as_i64().map_or("-".to_string(), |t| t.to_string());
            let num = |k: &str| r[k].as_f64().map_or("-".to_string(), |x| format!("{x:.3e}"));
            println!("{:>4} {:>5} {:>10.2} {:>7} {:<9} {:>10} {:>10}  {}", r["id"], t, r["area"].as_f64().unwrap_or(0.0), r["faces"], r["primitive"].as_str().unwrap_or(""), num("rms"), num("form_deviation"), r["matches"].as_str().unwrap_or("-"));
        }
        if let Some(u) = &unmatched {
            println!("unmatched nominal features: {}", if u.is_empty() { "none".to_string() } else { u.join(", ") });
        }
        if let Some(r) = recorded {
            print_recorded(&serde_json::json!({ "recorded": r }));
        }
    }
    Ok(exit::OK)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A nominal's coordinates read back as the doubles that were written
    /// (Rust's shortest round-trip form), bit for bit: serde_json's default
    /// float parser may miss by an ulp, and `float_roundtrip` (Cargo.toml)
    /// is what makes it exact. 3,000 coordinates over 24 decades.
    #[test]
    fn read_nominals_keeps_every_bit_of_a_coordinate() {
        let mut rng = crate::geom::mesh::generate::SplitMix(7);
        let points: Vec<[f64; 3]> = (0..1000).map(|_| [0; 3].map(|_| rng.symmetric() * 10f64.powi((24.0 * (0.5 + 0.5 * rng.symmetric())) as i32 - 12))).collect();
        let text: Vec<String> = points.iter().enumerate().map(|(i, p)| format!(r#"{{"id": {i}, "type": "plane", "point": [{}, {}, {}], "normal": [0, 0, 1]}}"#, p[0], p[1], p[2])).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nominals.json");
        std::fs::write(&path, format!("[{}]", text.join(",\n"))).unwrap();
        let read = read_nominals(&path).unwrap();
        assert_eq!(read.len(), points.len());
        for (n, p) in read.iter().zip(&points) {
            match n.primitive {
                crate::geom::fit::Primitive::Plane { point, .. } => assert_eq!(point.map(f64::to_bits), p.map(f64::to_bits), "{} read as {point:?}, written {p:?}", n.id),
                ref other => panic!("{other:?}"),
            }
        }
    }

    /// A run that cannot be recorded leaves no output behind: here the
    /// store lacks the catalogue, so the run's algorithm is no
    /// `mg:Algorithm` and the shapes refuse its graph.
    #[test]
    fn an_unrecorded_run_removes_its_output() {
        let rec = (crate::store::Store::memory().unwrap(), LengthUnit::Mm);
        let store = &rec.0;
        store.init().unwrap();
        store.update(&format!("DROP GRAPH <{}>", crate::vocab::GRAPH_CATALOGUE)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let (input, out) = (dir.path().join("in.xyz"), dir.path().join("out.ply"));
        std::fs::write(&input, "0 0 0\n").unwrap();
        std::fs::write(&out, "ply\n").unwrap();
        let err = record_run(&rec, "geom curvature", "test".into(), "algorithm-curvature-zhao", crate::util::now_rfc3339(), &[input.as_path()], &[out.as_path()], Vec::new(), RunResult::DifferentialProperties { vertices: 1 }).unwrap_err();
        assert!(err.to_string().contains("mg:Algorithm"), "{err}");
        assert!(!out.exists(), "the output of an unrecorded run is still there");
        assert!(input.exists());
    }
}
