//! The command line as the user typed it (clap derive). Validation into
//! typed values happens in the command functions.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// metrograph: ontology, RDF store and SPARQL for multisensor coordinate metrology.
///
/// Exit codes: 0 success; 1 the data do not conform to the shapes; 2 usage
/// error; 3 bad input (a file that does not parse or violates the shapes, an
/// unknown parameter, graph or IRI; nothing was written); 4 store unavailable
/// (missing directory, database error, remote endpoint unreachable or
/// refusing); 5 output could not be written; 6 a plan was refused (a
/// collision, or not in the status the command needs).
#[derive(Debug, Parser)]
#[command(name = "metrograph", version, about, long_about)]
pub struct Cli {
    #[command(flatten)]
    pub store: StoreArgs,
    /// Print machine-readable JSON on stdout instead of text.
    #[arg(long, global = true)]
    pub json: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Args)]
pub struct StoreArgs {
    /// Directory of the embedded store (RocksDB).
    #[arg(long, global = true, value_name = "DIR", env = "METROGRAPH_STORE")]
    pub store: Option<PathBuf>,
    /// Use a remote SPARQL 1.1 endpoint instead of the embedded store
    /// (Oxigraph layout: BASE/query and BASE/update). It must query the union
    /// of its graphs by default (`oxigraph serve --union-default-graph`).
    #[arg(long, global = true, value_name = "URL", env = "METROGRAPH_ENDPOINT", conflicts_with = "store")]
    pub endpoint: Option<String>,
    /// Update URL of the remote endpoint, when not BASE/update.
    #[arg(long, global = true, value_name = "URL", requires = "endpoint")]
    pub update_endpoint: Option<String>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Create the store (if needed) and load the ontology, shapes and catalogue.
    Init,
    /// Load RDF files as one transaction: all parse and conform, or nothing is written.
    ///
    /// Each Turtle file goes to the graph of the model root it describes
    /// (`<root>/graph` for its mg:Workpiece, mg:MeasurementPlan, mg:Execution
    /// or mg:AnalysisRun), or to --graph. TriG and N-Quads keep their graphs.
    Load {
        /// Files to load (.ttl, .trig, .nt, .nq, .rdf, .jsonld).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Load every file's default-graph triples into this graph.
        #[arg(long, value_name = "IRI")]
        graph: Option<String>,
        /// Replace graphs that exist already (never execution graphs).
        #[arg(long)]
        replace: bool,
    },
    /// Run a SPARQL query: a library query by file or name, or a query text.
    Query {
        /// A .rq file, or the name of a library query (see `metrograph queries`).
        #[arg(value_name = "FILE.rq|NAME", required_unless_present = "sparql", conflicts_with = "sparql")]
        query: Option<String>,
        /// The query text itself.
        #[arg(long, value_name = "TEXT")]
        sparql: Option<String>,
        /// Bind a declared parameter, as an RDF term (repeatable).
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
        /// Output format (json = W3C SPARQL 1.1 results JSON).
        #[arg(long, value_enum, default_value_t = QueryFormat::Table)]
        format: QueryFormat,
    },
    /// List the query library with parameters and example calls.
    Queries,
    /// Validate the whole store against its SHACL shapes.
    Validate,
    /// Serialise one named graph.
    Export {
        /// The graph IRI (see `metrograph graphs`).
        graph: String,
        #[arg(long, value_enum, default_value_t = ExportFormatArg::Turtle)]
        format: ExportFormatArg,
        /// Write to this file instead of stdout.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// List the named graphs with their kind, source file and hash.
    Graphs,
    /// Delete one named graph whole (never an execution graph).
    Drop { graph: String },
    /// The main job on a part's directory: build the store from the ontology
    /// and the directory's models and validate it; plan each workpiece,
    /// validate the plan against the mesh in DIR/cad/*.ply, approve it and
    /// write its DMIS program beside the store (WORKPIECE.dmi); answer the
    /// query library. An approved plan whose inputs are unchanged is kept.
    Inspect {
        /// A directory holding the part's product model (*.ttl, *.trig) and, in cad/, one PLY mesh with face_id.
        dir: PathBuf,
        /// Who approves a collision-free plan (recorded as the PROV agent);
        /// by default the approval is recorded as automatic, by metrograph inspect.
        #[arg(long, value_name = "NAME")]
        approved_by: Option<String>,
    },
    /// Product models.
    #[command(subcommand)]
    Product(ProductCommand),
    /// Geometry processing on mesh files.
    #[command(subcommand)]
    Geom(GeomCommand),
    /// Measurement plans (thesis activity A2): create, show, validate, approve, export as DMIS.
    #[command(subcommand)]
    Plan(PlanCommand),
}

#[derive(Debug, Subcommand)]
pub enum PlanCommand {
    /// Select sensors by the store's rules and plan every toleranced
    /// characteristic; writes the plan (status draft) as its own graph.
    Create {
        /// The mg:Workpiece IRI; may be left out when the store holds exactly one.
        workpiece: Option<String>,
        /// The mg:RuleSet to plan with (default: the store's default rule set).
        #[arg(long, value_name = "RULESET")]
        rules: Option<String>,
        /// The workpiece mesh (PLY with a per-face `face_id`): touch points,
        /// laser coverage and collision checks use it.
        #[arg(long, value_name = "MESH.ply")]
        mesh: Option<PathBuf>,
    },
    /// Print a plan's steps, decisions and gaps.
    Show { plan: String },
    /// Collision-check every probe touch and move against the mesh; a clean plan becomes validated.
    Validate {
        plan: String,
        /// The workpiece mesh (PLY with `face_id`).
        #[arg(long, value_name = "MESH.ply")]
        mesh: PathBuf,
        /// Clearance between stylus and part, mm (default: the probe's mg:probeClearance).
        #[arg(long, value_name = "MM")]
        clearance: Option<f64>,
    },
    /// Approve a validated plan.
    Approve {
        plan: String,
        /// Who approves (recorded with PROV).
        #[arg(long, value_name = "NAME")]
        by: String,
    },
    /// Write an approved plan as a DMIS (ISO 22093) program.
    ExportDmis {
        plan: String,
        #[arg(long, value_name = "FILE.dmi")]
        out: PathBuf,
    },
}

#[derive(Debug, Subcommand)]
pub enum GeomCommand {
    /// Rigid registration of a scene point set onto a model.
    Register {
        /// Scene: a point cloud (.ply, .xyz) or mesh (.ply, .stl, .off, .obj; its vertices).
        #[arg(long)]
        scene: PathBuf,
        /// Model, as the scene (for a mesh, see `--model-samples`).
        #[arg(long)]
        model: PathBuf,
        #[command(flatten)]
        onto: ModelOptions,
        #[command(flatten)]
        method: RegisterMethod,
        /// Write the scene moved into the model frame (PLY, points only).
        #[arg(long, value_name = "MOVED.ply")]
        out: Option<PathBuf>,
        #[command(flatten)]
        record: RecordArgs,
    },
    /// Several views into the frame of the first: every pair registered,
    /// the views placed through the pairs that fit, then a global
    /// refinement of every view against all the others; or, with
    /// `--model`, every view onto the model, into its frame.
    RegisterViews {
        /// Two or more point clouds or meshes; the first fixes the frame,
        /// unless `--model` is given.
        #[arg(required = true, num_args = 2..)]
        views: Vec<PathBuf>,
        /// Register every view onto this model instead (each on its own, as
        /// `geom register` does), so all land in the model's frame: the
        /// part's CAD frame for a CAD mesh. `--rounds` does not apply.
        #[arg(long)]
        model: Option<PathBuf>,
        #[command(flatten)]
        onto: ModelOptions,
        #[command(flatten)]
        method: RegisterMethod,
        /// Global refinement rounds after the placement, at most (0 = none): they
        /// stop early once no view moves (`settled`) or a round no longer lowers
        /// the views' residual (`stalled`; a round that raises it is undone).
        #[arg(long, default_value_t = 2)]
        rounds: usize,
        /// Write all views, merged in the first view's frame (PLY with a per-point int `view`).
        #[arg(long, value_name = "MERGED.ply")]
        out: Option<PathBuf>,
        #[command(flatten)]
        record: RecordArgs,
    },
    /// Shape-index segmentation (thesis ch. 5), primitive fitting and recognition,
    /// and matching to nominal features.
    Segment {
        /// A triangle mesh (.ply, .stl, .off, .obj), or a single-view scan (.ply without
        /// faces, .xyz), triangulated along its estimated view direction.
        input: PathBuf,
        /// Write the mesh with per-face int `region` and `surface_type` and per-vertex int `surface_type`.
        #[arg(long, value_name = "OUT.ply")]
        out: Option<PathBuf>,
        /// Merge until this many regions remain.
        #[arg(long, value_name = "N", conflicts_with = "threshold")]
        regions: Option<usize>,
        /// Merge while the region distance D_ij (eq. 5-12) is at least D
        /// (default 0: every pair whose union fits one primitive; 0.5 with --no-fit-guard).
        #[arg(long, value_name = "D")]
        threshold: Option<f64>,
        /// Nominal features (JSON: a list, or an object with `features` or `faces`; each
        /// with `id`, `type` and the parameters named as in the output).
        #[arg(long, value_name = "FEATURES.json")]
        nominal: Option<PathBuf>,
        /// Fit tolerance (rms, input units; default the larger of 5 % of the median edge
        /// length and 3 × the estimated vertex noise).
        #[arg(long, value_name = "T")]
        fit_tolerance: Option<f64>,
        /// Merge on D_ij alone, as the thesis (no check that a union fits one primitive).
        #[arg(long)]
        no_fit_guard: bool,
        /// Leave region boundaries as the segmentation drew them (no moving of
        /// triangles to the neighbour whose fitted primitive they lie on).
        #[arg(long)]
        no_refine: bool,
        /// Crease angle in degrees (0: curvedness edges only, as the thesis).
        #[arg(long, value_name = "DEG", default_value_t = 20.0)]
        crease_angle: f64,
        /// Also flag high-curvature vertices by eq. 5-5/5-6 with this δ, on curvedness
        /// normalised to [0, 1] (the thesis; off by default, see docs/segmentation.md).
        #[arg(long, value_name = "DELTA")]
        edge_delta: Option<f64>,
        #[command(flatten)]
        record: RecordArgs,
    },
    /// Principal curvatures, shape index, curvedness and surface type per vertex.
    Curvature {
        /// A triangle mesh (.ply, .stl, .off, .obj).
        input: PathBuf,
        /// Estimator: implicit-quadric (default, the most accurate measured), quadric, zhao, csm or meyer.
        #[arg(long, value_enum, default_value_t = CurvatureMethod::ImplicitQuadric)]
        method: CurvatureMethod,
        /// Write the mesh with per-vertex nx ny nz k1 k2 shape_index curvedness surface_type.
        #[arg(long, value_name = "OUT.ply")]
        out: Option<PathBuf>,
        /// Fitting neighbourhood in rings, for quadric and implicit-quadric (default 2;
        /// 4 to 6 average scanner noise at the cost of resolution).
        #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..=8))]
        rings: Option<u32>,
        /// Curvedness below which a vertex is a plane (default: 1 / (10 × bounding-box diagonal)).
        #[arg(long, value_name = "C")]
        plane_curvedness: Option<f64>,
        #[command(flatten)]
        record: RecordArgs,
    },
}

/// `--model-samples` when not given.
pub const DEFAULT_MODEL_SAMPLES: usize = 200_000;

/// How a scene meets a model (`register`, and `register-views --model`).
#[derive(Debug, Clone, clap::Args)]
pub struct ModelOptions {
    /// When the model is a mesh: register onto this many area-uniform
    /// samples of its surface instead of its vertices (a CAD mesh's vertices
    /// are sparse on its planes); a mesh with at least as many vertices is
    /// used as it is. 0: always its vertices; at most 20,000,000.
    #[arg(long, default_value_t = DEFAULT_MODEL_SAMPLES, value_name = "N")]
    pub model_samples: usize,
    /// Where the scene's sensor was, for a single-view scan onto a closed
    /// mesh model sampled on its surface: pairs whose surfaces face
    /// opposite ways are refused, so no pose can lay the scan on the model
    /// from inside the material. X,Y,Z: the direction from the part to the
    /// sensor (scene frame; any length). auto: when the scene looks like
    /// one view, both sides of its view axis are tried and the one putting
    /// more of the scan on the model is kept (twice the time). none: off.
    #[arg(long, value_name = "auto|none|X,Y,Z", default_value = "auto", value_parser = parse_toward_sensor, allow_hyphen_values = true)]
    pub toward_sensor: TowardSensor,
    /// The model's nominal surfaces (JSON: a list, or `faces`/`features`,
    /// of planes, spheres, cylinders, cones and tori, each with an `id`;
    /// as `geom segment --nominal`), the model being a PLY mesh whose
    /// faces carry a `face_id` naming them. After the registration, the
    /// scene is fitted onto these exact surfaces (best fit to nominal):
    /// each point's signed distance to the surface it lies on.
    #[arg(long, value_name = "FACES.json")]
    pub nominal: Option<PathBuf>,
}

/// Whether and how a geometry run goes into the store.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct RecordArgs {
    /// Record the run in the store (`--store` or `--endpoint`; it must hold
    /// the ontology: `metrograph init`) as an analysis graph of its own: the
    /// run with its algorithm, software build, parameters and inputs, and
    /// what it generated (a registered shape with each transform, residual,
    /// overlap and pair count; differential properties; a segmentation with
    /// its regions). An input the store knows by its SHA-256 (a raw data set
    /// of an execution, an earlier run's output) is named as that entity, so
    /// the result's lineage reaches its sensor and calibration. One load:
    /// all or nothing.
    #[arg(long)]
    pub record: bool,
    /// The coordinates' length unit, for the recorded transforms, residuals and areas.
    #[arg(long, value_enum, default_value_t = LengthUnit::Mm, requires = "record")]
    pub unit: LengthUnit,
}

/// A length unit of the input coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LengthUnit {
    /// Millimetre.
    Mm,
    /// Micrometre.
    Um,
    /// Metre.
    M,
}

impl LengthUnit {
    /// The QUDT unit's local name.
    pub fn qudt(self) -> &'static str {
        match self {
            LengthUnit::Mm => "MilliM",
            LengthUnit::Um => "MicroM",
            LengthUnit::M => "M",
        }
    }
}

/// How a registration runs (shared by `register` and `register-views`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct RegisterMethod {
    /// Coarse step: overlap (default: principal poses refined on surface-type/curvedness
    /// matches, thesis eq. 4-9, then their half-turn twins), pca (principal poses refined
    /// by point-to-point ICP), search (pca plus a grid of 240 rotations; slower), or none.
    #[arg(long, value_enum, default_value_t = CoarseMethod::Overlap)]
    pub coarse: CoarseMethod,
    /// Fine step: point-to-plane, icp (point-to-point), cfr (thesis' curvature-aided) or
    /// imls (point-to-plane onto the model's implicit moving-least-squares surface).
    #[arg(long, value_enum, default_value_t = FineMethod::PointToPlane)]
    pub fine: FineMethod,
    /// IMLS's Gaussian width, in model point spacings.
    #[arg(long, default_value_t = 0.6, value_name = "W")]
    pub imls_width: f64,
    /// CFR's λ (weight of the Euclidean distance, 0–1).
    #[arg(long, default_value_t = 0.8)]
    pub lambda: f64,
    /// Overlapping alignment's feature threshold th_dF, relative to the larger curvedness.
    #[arg(long, default_value_t = 0.3, value_name = "TH")]
    pub feature_threshold: f64,
    /// Point-to-plane: also register the model onto the scene and average the two
    /// (cancels part of the fine step's bias on partial views; both runs and half
    /// their difference are in --json's role_swap; see docs/registration.md).
    #[arg(long)]
    pub symmetric: bool,
    /// With `--coarse none` (data already roughly aligned): the first fine
    /// iteration pairs only points within this distance, in input units
    /// (later ones within 3 × the rmse, as always). Default: unbounded, every
    /// scene point pairs with its nearest model point however far.
    #[arg(long, value_name = "D")]
    pub max_distance: Option<f64>,
    /// The scene may cover only part of the model (half a workpiece scanned):
    /// the coarse step also tries poses that align neither centroids nor
    /// principal axes (about 1.5 s more on the pump cover). auto: only as a
    /// retry, when a pose fits poorly or leaves part of the scene off a mesh
    /// model, or the scene is clearly smaller than a point-cloud model and
    /// lies on it only in part, keeping the better of the two (and naming
    /// the other when, onto a cloud, it fits as well); on: always; off: never
    #[arg(long, value_enum, default_value_t = PartialScene::Auto)]
    pub partial_scene: PartialScene,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PartialScene {
    Auto,
    On,
    Off,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum CoarseMethod {
    Search,
    Pca,
    Overlap,
    None,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum FineMethod {
    PointToPlane,
    Icp,
    Cfr,
    Imls,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum CurvatureMethod {
    ImplicitQuadric,
    Quadric,
    Zhao,
    Csm,
    Meyer,
}

#[derive(Debug, Subcommand)]
pub enum ProductCommand {
    /// Derive a product model (Turtle) from a CAD export's feature and face lists.
    Import {
        /// `<part>.features.json`: features, datums, tolerances.
        #[arg(long, value_name = "FILE")]
        features: PathBuf,
        /// `<part>.faces.json`: B-rep faces, adjacency, edges.
        #[arg(long, value_name = "FILE")]
        faces: PathBuf,
        /// `part.json`: workpiece IRI, administrative data, material, surface conditions.
        #[arg(long, value_name = "FILE")]
        overlay: PathBuf,
        /// The CAD file, to pin by SHA-256.
        #[arg(long, value_name = "FILE")]
        cad: Option<PathBuf>,
        /// Write here instead of stdout.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Write a synthetic product model with N features (for benchmarks).
    Synthetic {
        #[arg(long, default_value_t = 1000)]
        features: usize,
        #[arg(long, default_value = "https://w3id.org/metrograph/example/synthetic")]
        iri: String,
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum QueryFormat {
    Table,
    Csv,
    Tsv,
    Json,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ExportFormatArg {
    Turtle,
    Trig,
    Nquads,
    Jsonld,
}

/// `--toward-sensor`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TowardSensor {
    Auto,
    Off,
    Given([f64; 3]),
}

fn parse_toward_sensor(text: &str) -> Result<TowardSensor, String> {
    match text {
        "auto" => Ok(TowardSensor::Auto),
        "none" => Ok(TowardSensor::Off),
        _ => parse_direction(text).map(TowardSensor::Given),
    }
}

/// A direction given as `X,Y,Z`: three finite numbers, not all zero.
fn parse_direction(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, z] = parts.as_slice() else { return Err(format!("expected auto, none or X,Y,Z (three numbers), got {text:?}")) };
    let num = |t: &str| t.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("{t:?} is not a finite number"));
    let d = [num(x)?, num(y)?, num(z)?];
    if d == [0.0; 3] {
        return Err("the direction is the zero vector".into());
    }
    Ok(d)
}
