//! A second, independent Turtle parser (sophia) as a cross-check of
//! Oxigraph's: the ontology and every loaded file must give isomorphic
//! graphs under both. The only module that uses sophia.

use sophia::api::graph::Graph as _;
use sophia::api::parser::TripleParser as _;
use sophia::api::source::TripleSource as _;
use sophia::inmem::graph::LightGraph;

/// The result of parsing one Turtle document with both parsers.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Crosscheck {
    pub oxigraph_triples: usize,
    pub sophia_triples: usize,
    pub isomorphic: bool,
}

/// Parses `text` with sophia and with Oxigraph and compares the graphs up to
/// blank-node renaming.
pub fn crosscheck_turtle(text: &str) -> Result<Crosscheck, String> {
    let ours = crate::store::parse_bytes("crosscheck", text.as_bytes(), oxigraph::io::RdfFormat::Turtle).map_err(|e| e.to_string())?;
    let mut ox_nt = String::new();
    for q in &ours.quads {
        ox_nt.push_str(&format!("{} {} {} .\n", q.subject, q.predicate, q.object));
    }
    let theirs: LightGraph = sophia::turtle::parser::turtle::TurtleParser::default().parse_str(text).collect_triples().map_err(|e| format!("sophia: {e}"))?;
    let ox_graph: LightGraph = sophia::turtle::parser::nt::parse_str(&ox_nt).collect_triples().map_err(|e| format!("sophia reading Oxigraph's N-Triples: {e}"))?;
    let isomorphic = sophia::isomorphism::isomorphic_graphs(&theirs, &ox_graph).map_err(|e| format!("{e:?}"))?;
    Ok(Crosscheck { oxigraph_triples: ours.quads.len(), sophia_triples: theirs.triples().count(), isomorphic })
}
