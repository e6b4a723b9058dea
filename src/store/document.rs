//! Parsing input files into quads before anything touches the store.
//!
//! A document is read whole (its size is the file's, never a count claimed
//! inside it), parsed completely, and hashed; only a document that parsed
//! without error goes on to validation and loading.

use std::path::Path;

use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::Quad;
use sha2::{Digest, Sha256};

use super::StoreError;

/// A parsed RDF document: its quads (triples are in the default graph) and
/// where they came from.
#[derive(Debug, Clone)]
pub struct RdfDocument {
    /// File path or other name, for messages and the graph registry.
    pub source: String,
    pub format: RdfFormat,
    pub quads: Vec<Quad>,
    /// SHA-256 of the bytes, lowercase hex.
    pub sha256: String,
}

/// The RDF format a file name implies, if any.
pub fn format_for_path(path: &Path) -> Option<RdfFormat> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    RdfFormat::from_extension(&ext)
}

/// Hex SHA-256 of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    let mut s = String::with_capacity(64);
    for b in digest {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// Reads and parses one file, choosing the format from its extension.
pub fn parse_file(path: &Path) -> Result<RdfDocument, StoreError> {
    let source = path.display().to_string();
    let format = format_for_path(path).ok_or_else(|| StoreError::Unloadable { source_name: source.clone(), message: "unknown RDF format: use .ttl, .trig, .nt, .nq, .rdf or .jsonld".into() })?;
    let bytes = std::fs::read(path).map_err(|e| StoreError::Io { path: path.to_owned(), source: e })?;
    parse_bytes(&source, &bytes, format)
}

/// Parses a document held in memory. The base IRI is left unset so that a
/// relative IRI in the input is an error rather than a silent file: IRI.
pub fn parse_bytes(source: &str, bytes: &[u8], format: RdfFormat) -> Result<RdfDocument, StoreError> {
    let mut quads = Vec::new();
    for q in RdfParser::from_format(format).for_slice(bytes) {
        match q {
            Ok(q) => quads.push(q),
            Err(e) => {
                return Err(StoreError::Syntax { source_name: source.to_owned(), message: e.to_string() });
            }
        }
    }
    Ok(RdfDocument { source: source.to_owned(), format, quads, sha256: sha256_hex(bytes) })
}
