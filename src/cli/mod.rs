//! The command-line front end: parses arguments, opens the store, calls the
//! library, prints results on stdout and diagnostics on stderr, and maps
//! errors to the documented exit codes. No domain logic lives here.

mod args;
mod geom;
mod inspect;
mod plan;
mod progress;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser as _;
use oxigraph::model::NamedNode;

pub use args::{Cli, Command, ProductCommand};

use crate::error::{exit, Error};
use crate::query::{self, OutputFormat};
use crate::store::{self, ExportFormat, LoadOptions, RemoteEndpoint, Store};

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { exit::USAGE } else { exit::OK });
        }
    };
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("metrograph: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Runs one command; returns the exit code for a command that ran.
pub fn run(cli: Cli) -> Result<u8, Error> {
    forget_digests();
    let json = cli.json;
    match cli.command {
        Command::Init => {
            let store = open_store(&cli.store, true)?;
            let graphs = store.init()?;
            if json {
                print_json(&serde_json::json!({ "store": store.location(), "graphs": graphs }))?;
            } else {
                for g in &graphs {
                    let what = if g.unchanged { "unchanged" } else { "loaded" };
                    println!("{what} <{}>: {} triples from {}", g.graph, g.triples, g.source);
                }
                println!("store ready at {}", store.location());
            }
            Ok(exit::OK)
        }
        Command::Load { files, graph, replace } => {
            let store = open_store(&cli.store, false)?;
            require_initialised(&store)?;
            let graph = graph.map(|g| query::parse_iri(&g).map_err(|m| Error::Input(format!("--graph: {m}")))).transpose()?;
            let docs = files.iter().map(|f| store::parse_file(f)).collect::<Result<Vec<_>, _>>()?;
            let report = store.load(&docs, &LoadOptions { graph, replace, skip_unchanged: false })?;
            if json {
                print_json(&serde_json::to_value(&report).map_err(|e| Error::Output(e.to_string()))?)?;
            } else {
                for g in &report.graphs {
                    let verb = if g.replaced { "replaced" } else { "loaded" };
                    println!("{verb} <{}> ({}): {} triples from {}", g.graph, g.kind, g.triples, g.source);
                }
            }
            Ok(exit::OK)
        }
        Command::Query { query, sparql, params, format } => {
            let store = open_store(&cli.store, false)?;
            let (name, text) = match (query, sparql) {
                (_, Some(text)) => ("--sparql".to_owned(), text),
                (Some(q), None) => resolve_query(&q)?,
                (None, None) => return Err(Error::Input("give a query file, a library query name or --sparql".into())),
            };
            let doc = if name == "--sparql" { query::QueryDoc { title: "ad-hoc".into(), ..Default::default() } } else { query::parse_doc(&name, &text)? };
            let params = query::split_params(&name, &params)?;
            let bound = query::bind(&name, &text, &doc, &params)?;
            let outcome = store.query_bound(bound)?;
            let format = if json {
                OutputFormat::Json
            } else {
                match format {
                    args::QueryFormat::Table => OutputFormat::Table,
                    args::QueryFormat::Csv => OutputFormat::Csv,
                    args::QueryFormat::Tsv => OutputFormat::Tsv,
                    args::QueryFormat::Json => OutputFormat::Json,
                }
            };
            let bytes = query::format_outcome(&outcome, format).map_err(Error::Output)?;
            write_stdout(&bytes)?;
            Ok(exit::OK)
        }
        Command::Queries => {
            let mut list = Vec::new();
            for q in query::library() {
                let doc = q.doc()?;
                if !json {
                    println!("{}\n  {}\n  {}", q.name, doc.title, q.path());
                    for p in &doc.params {
                        println!("  --param {}=<{:?}>{} {}", p.name, p.kind, if p.optional { " (optional)" } else { "" }, p.description);
                    }
                }
                list.push(serde_json::json!({ "name": q.name, "file": q.path(), "doc": doc }));
            }
            if json {
                print_json(&serde_json::Value::Array(list))?;
            }
            Ok(exit::OK)
        }
        Command::Validate => {
            let store = open_store(&cli.store, false)?;
            let report = store.validate()?;
            if json {
                print_json(&serde_json::json!({ "conforms": report.conforms(), "checks": report.checks, "results": report.results }))?;
            } else if report.conforms() && report.results.is_empty() {
                println!("conforms: {} checks of {} against the SHACL shapes", report.checks, store.location());
            } else {
                println!("{}", report.describe());
            }
            Ok(if report.conforms() { exit::OK } else { exit::NONCONFORMING })
        }
        Command::Export { graph, format, out } => {
            let store = open_store(&cli.store, false)?;
            let g = query::parse_iri(&graph).map_err(|m| Error::Input(format!("graph: {m}")))?;
            let format = match format {
                args::ExportFormatArg::Turtle => ExportFormat::Turtle,
                args::ExportFormatArg::Trig => ExportFormat::TriG,
                args::ExportFormatArg::Nquads => ExportFormat::NQuads,
                args::ExportFormatArg::Jsonld => ExportFormat::JsonLd,
            };
            let bytes = store.export_graph(g.as_ref(), format)?;
            match out {
                Some(path) => std::fs::write(&path, bytes).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?,
                None => write_stdout(&bytes)?,
            }
            Ok(exit::OK)
        }
        Command::Graphs => {
            let store = open_store(&cli.store, false)?;
            let graphs = store.graphs()?;
            if json {
                print_json(&serde_json::to_value(&graphs).map_err(|e| Error::Output(e.to_string()))?)?;
            } else {
                for g in &graphs {
                    println!("<{}>  {}  {} triples  {}", g.graph, g.kind.as_deref().unwrap_or("?"), g.triples, g.source.as_deref().unwrap_or("-"));
                }
            }
            Ok(exit::OK)
        }
        Command::Drop { graph } => {
            let store = open_store(&cli.store, false)?;
            let g = query::parse_iri(&graph).map_err(|m| Error::Input(format!("graph: {m}")))?;
            store.drop_graph(g.as_ref())?;
            if !json {
                println!("dropped <{}>", g.as_str());
            }
            Ok(exit::OK)
        }
        Command::Inspect { dir, approved_by } => {
            if approved_by.as_deref().is_some_and(|n| n.trim().is_empty()) {
                return Err(Error::Usage("--approved-by needs a name".into()));
            }
            let store_dir = cli.store.store.clone().unwrap_or_else(Store::default_dir);
            let store = if cli.store.endpoint.is_some() { open_store(&cli.store, false)? } else { Store::open(&store_dir, true)? };
            inspect::inspect(&store, &dir, approved_by.as_deref(), json)
        }
        Command::Product(ProductCommand::Import { features, faces, overlay, cad, out }) => {
            let mut inputs = vec![features.as_path(), faces.as_path(), overlay.as_path()];
            inputs.extend(cad.as_deref());
            refuse_output_over_input(out.as_deref(), &inputs)?;
            let text = import_product(&features, &faces, &overlay, cad.as_deref())?;
            match out {
                Some(path) => std::fs::write(&path, text).map_err(|e| Error::Output(format!("{}: {e}", path.display())))?,
                None => write_stdout(text.as_bytes())?,
            }
            Ok(exit::OK)
        }
        Command::Geom(args::GeomCommand::Register { scene, model, onto, method, out, record }) => {
            let rec = recording_store(&cli.store, record)?;
            geom::register(&scene, &model, &onto, &method, out.as_deref(), rec.as_ref(), json)
        }
        Command::Geom(args::GeomCommand::RegisterViews { views, model, onto, method, rounds, out, record }) => {
            let rec = recording_store(&cli.store, record)?;
            geom::register_views(&views, model.as_deref(), &onto, &method, rounds, out.as_deref(), rec.as_ref(), json)
        }
        Command::Geom(args::GeomCommand::Segment { input, out, regions, threshold, nominal, fit_tolerance, no_fit_guard, no_refine, crease_angle, edge_delta, record }) => {
            let options = geom::SegmentOptions { regions, threshold, fit_tolerance, fit_guard: !no_fit_guard, refine: !no_refine, crease_angle, edge_delta };
            let rec = recording_store(&cli.store, record)?;
            geom::segment(&input, out.as_deref(), nominal.as_deref(), &options, rec.as_ref(), json)
        }
        Command::Geom(args::GeomCommand::Curvature { input, method, out, rings, plane_curvedness, record }) => {
            let rec = recording_store(&cli.store, record)?;
            geom::curvature(&input, method, out.as_deref(), rings, plane_curvedness, rec.as_ref(), json)
        }
        Command::Plan(pc) => {
            let store = open_store(&cli.store, false)?;
            match pc {
                args::PlanCommand::Create { workpiece, rules, mesh } => plan::create(&store, workpiece.as_deref(), rules.as_deref(), mesh.as_deref(), json),
                args::PlanCommand::Show { plan } => plan::show(&store, &plan, json),
                args::PlanCommand::Validate { plan, mesh, clearance } => plan::validate(&store, &plan, &mesh, clearance, json),
                args::PlanCommand::Approve { plan, by } => plan::approve(&store, &plan, &by, json),
                args::PlanCommand::ExportDmis { plan, out } => plan::export_dmis(&store, &plan, &out, json),
            }
        }
        Command::Product(ProductCommand::Synthetic { features, iri }) => {
            NamedNode::new(&iri).map_err(|e| Error::Input(format!("--iri: {e}")))?;
            write_stdout(crate::product::synthetic_product_turtle(&iri, features).as_bytes())?;
            Ok(exit::OK)
        }
    }
}

fn open_store(args: &args::StoreArgs, create: bool) -> Result<Store, Error> {
    if let Some(url) = &args.endpoint {
        return Ok(Store::remote(RemoteEndpoint::new(url, args.update_endpoint.as_deref())));
    }
    let dir = args.store.clone().unwrap_or_else(Store::default_dir);
    Ok(Store::open(&dir, create)?)
}

/// The store a `geom … --record` run goes into, with the coordinates'
/// unit, opened (and checked to hold the ontology) before the run, so a
/// missing store fails at once.
fn recording_store(args: &args::StoreArgs, record: args::RecordArgs) -> Result<Option<(Store, args::LengthUnit)>, Error> {
    if !record.record {
        return Ok(None);
    }
    let store = open_store(args, false)?;
    require_initialised(&store)?;
    Ok(Some((store, record.unit)))
}

fn require_initialised(store: &Store) -> Result<(), Error> {
    let ontology = NamedNode::new_unchecked(crate::vocab::GRAPH_ONTOLOGY);
    if !store.contains_graph(ontology.as_ref())? {
        return Err(Error::Input(format!("{} holds no ontology: run `metrograph init` first", store.location())));
    }
    Ok(())
}

/// A `.rq` path, or the name of a library query.
fn resolve_query(q: &str) -> Result<(String, String), Error> {
    let path = Path::new(q);
    if q.ends_with(".rq") || path.exists() {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Input(format!("{q}: cannot read: {e}")))?;
        return Ok((q.to_owned(), text));
    }
    match query::library().iter().find(|l| l.name == q) {
        Some(l) => Ok((l.path(), l.text.to_owned())),
        None => Err(Error::Input(format!("`{q}` is neither a .rq file nor a library query (see `metrograph queries`)"))),
    }
}

/// Refuses an output file that is one of the inputs (the same path, or a
/// hard link to it): writing it would overwrite acquired data, and the run
/// record, which hashes its inputs after the run, would name the output's
/// hash as the input's. Before, `geom register --scene S --out S`
/// replaced the raw scan with the moved one and exited 0.
pub(super) fn refuse_output_over_input(out: Option<&Path>, inputs: &[&Path]) -> Result<(), Error> {
    let Some(out) = out else { return Ok(()) };
    let Ok(out_meta) = std::fs::metadata(out) else { return Ok(()) };
    let out_path = std::fs::canonicalize(out).ok();
    for input in inputs {
        let Ok(in_meta) = std::fs::metadata(input) else { continue };
        if same_file(&out_meta, &in_meta) || (out_path.is_some() && std::fs::canonicalize(input).ok() == out_path) {
            return Err(Error::Usage(format!("the output {} is the input {}: writing it would overwrite the data read; choose another file", out.display(), input.display())));
        }
    }
    Ok(())
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    false
}

/// The SHA-256 of every input file this process has read, by the path it
/// was given, so a run records the hash of the bytes it used rather than of
/// the file as it is when the record is written.
static INPUT_DIGESTS: std::sync::Mutex<std::collections::BTreeMap<PathBuf, String>> = std::sync::Mutex::new(std::collections::BTreeMap::new());

/// The bytes of an input file, or a bad-input error naming it. A file
/// read twice in one run must read the same both times.
pub(super) fn read_input(path: &Path) -> Result<Vec<u8>, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::Input(format!("{}: cannot read: {e}", path.display())))?;
    let sha = store::sha256_hex(&bytes);
    // A poisoned lock only means another thread panicked mid-insert; the map is still whole.
    let mut seen = INPUT_DIGESTS.lock().unwrap_or_else(|p| p.into_inner());
    match seen.get(path) {
        Some(first) if *first != sha => return Err(Error::Input(format!("{}: changed while metrograph was reading it (SHA-256 {first} at the first read, {sha} now)", path.display()))),
        Some(_) => {}
        None => {
            seen.insert(path.to_owned(), sha);
        }
    }
    Ok(bytes)
}

/// Each output file's SHA-256 as read back after the command wrote it: its
/// JSON `run` record and its `--record` graph pin the same hash from one
/// read.
static OUTPUT_DIGESTS: std::sync::Mutex<std::collections::BTreeMap<PathBuf, String>> = std::sync::Mutex::new(std::collections::BTreeMap::new());

/// Starts a command afresh: what an earlier command in this process read
/// or wrote is not this one's (the library can run several commands).
fn forget_digests() {
    INPUT_DIGESTS.lock().unwrap_or_else(|p| p.into_inner()).clear();
    OUTPUT_DIGESTS.lock().unwrap_or_else(|p| p.into_inner()).clear();
}

/// The SHA-256 of a file this command wrote, read back once: call it only
/// once the file is complete.
pub(super) fn output_digest(path: &Path) -> Result<String, Error> {
    if let Some(sha) = OUTPUT_DIGESTS.lock().unwrap_or_else(|p| p.into_inner()).get(path) {
        return Ok(sha.clone());
    }
    let bytes = std::fs::read(path).map_err(|e| Error::Output(format!("{}: cannot read back: {e}", path.display())))?;
    let sha = store::sha256_hex(&bytes);
    OUTPUT_DIGESTS.lock().unwrap_or_else(|p| p.into_inner()).insert(path.to_owned(), sha.clone());
    Ok(sha)
}

/// The SHA-256 of an input as this run read it (read now if it was not).
pub(super) fn input_digest(path: &Path) -> Result<String, Error> {
    if let Some(sha) = INPUT_DIGESTS.lock().unwrap_or_else(|p| p.into_inner()).get(path) {
        return Ok(sha.clone());
    }
    read_input(path).map(|b| store::sha256_hex(&b))
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, Error> {
    let bytes = read_input(path)?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Input(format!("{}: {e}", path.display())))
}

/// `metrograph product import`, as a function for tests.
pub fn import_product(features: &Path, faces: &Path, overlay: &Path, cad: Option<&Path>) -> Result<String, Error> {
    forget_digests();
    let feature_list: crate::product::FeatureList = read_json(features)?;
    let face_list: crate::product::FaceList = read_json(faces)?;
    let overlay_data: crate::product::Overlay = read_json(overlay)?;
    let cad_ref = match cad {
        Some(p) => {
            let bytes = read_input(p)?;
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            Some(crate::product::CadReference { file_name: file_name(p), sha256: store::sha256_hex(&bytes), format: if ext == "step" || ext == "stp" { "model/step".into() } else { format!("application/{ext}") } })
        }
        None => None,
    };
    crate::product::product_model_turtle(&feature_list, &face_list, &overlay_data, cad_ref.as_ref(), &file_name(features)).map_err(|m| Error::Input(format!("{}: {m}", features.display())))
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string())
}

fn write_stdout(bytes: &[u8]) -> Result<(), Error> {
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        // A closed pipe (`| head`) is not an error of ours.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Error::Output(format!("stdout: {e}"))),
    }
}

fn print_json(v: &serde_json::Value) -> Result<(), Error> {
    let mut s = serde_json::to_string_pretty(v).map_err(|e| Error::Output(e.to_string()))?;
    s.push('\n');
    write_stdout(s.as_bytes())
}

/// Files of a model directory that `inspect` loads, sorted.
pub fn model_files(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::Input(format!("{}: cannot read directory: {e}", dir.display())))?;
    let mut files = Vec::new();
    for e in entries {
        let p = e.map_err(|e| Error::Input(format!("{}: {e}", dir.display())))?.path();
        if matches!(p.extension().and_then(|x| x.to_str()), Some("ttl" | "trig")) {
            files.push(p);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(Error::Input(format!("{}: no .ttl or .trig model files", dir.display())));
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run records the hash of the bytes it read: a file that changes
    /// between two reads of one run is refused, and the digest stays the
    /// first read's.
    #[test]
    fn an_input_that_changes_between_reads_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scan.xyz");
        std::fs::write(&path, "0 0 0\n").unwrap();
        let first = store::sha256_hex(&read_input(&path).unwrap());
        assert_eq!(input_digest(&path).unwrap(), first);
        std::fs::write(&path, "1 0 0\n").unwrap();
        let err = read_input(&path).unwrap_err().to_string();
        assert!(err.contains("scan.xyz") && err.contains("changed while"), "{err}");
        assert_eq!(input_digest(&path).unwrap(), first);
    }
}
