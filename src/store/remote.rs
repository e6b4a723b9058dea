//! A remote SPARQL 1.1 endpoint as a store backend (SPARQL 1.1 Protocol:
//! query and update over HTTP POST), for users who outgrow one machine.
//!
//! The only file that speaks HTTP. A connection that fails is a
//! [`StoreError::Wire`]; an endpoint that answers with an error status is a
//! [`StoreError::Refused`] carrying the endpoint's own message.

use std::io::Read;
use std::time::Duration;

use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::Triple;
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsParser, ReaderQueryResultsParserOutput};

use super::{QueryOutcome, StoreError};

/// Where a remote store answers queries and updates.
#[derive(Debug, Clone)]
pub struct RemoteEndpoint {
    pub query_url: String,
    pub update_url: String,
    agent: ureq::Agent,
}

/// The largest response body we accept, so a broken or hostile endpoint
/// cannot make us allocate without bound.
const MAX_RESPONSE_BYTES: u64 = 1 << 30;

impl RemoteEndpoint {
    /// An endpoint with Oxigraph's layout: `BASE/query` and `BASE/update`,
    /// unless `update_url` is given.
    pub fn new(base_or_query_url: &str, update_url: Option<&str>) -> Self {
        let base = base_or_query_url.trim_end_matches('/');
        let (query_url, default_update) = if let Some(stem) = base.strip_suffix("/query") {
            (base.to_owned(), format!("{stem}/update"))
        } else if base.ends_with("/sparql") {
            (base.to_owned(), base.to_owned())
        } else {
            (format!("{base}/query"), format!("{base}/update"))
        };
        let config = ureq::Agent::config_builder().timeout_global(Some(Duration::from_secs(300))).http_status_as_error(false).build();
        RemoteEndpoint { query_url, update_url: update_url.map_or(default_update, str::to_owned), agent: config.into() }
    }

    fn post(&self, url: &str, content_type: &str, accept: &str, body: &str) -> Result<Vec<u8>, StoreError> {
        let wire = |e: ureq::Error| StoreError::Wire { url: url.to_owned(), message: e.to_string() };
        let mut response = self.agent.post(url).header("Content-Type", content_type).header("Accept", accept).send(body).map_err(wire)?;
        let status = response.status().as_u16();
        let mut bytes = Vec::new();
        response.body_mut().as_reader().take(MAX_RESPONSE_BYTES).read_to_end(&mut bytes).map_err(|e| StoreError::Wire { url: url.to_owned(), message: e.to_string() })?;
        if !(200..300).contains(&status) {
            let message = String::from_utf8_lossy(&bytes).trim().chars().take(2000).collect();
            return Err(StoreError::Refused { url: url.to_owned(), status, message });
        }
        Ok(bytes)
    }

    /// Runs a query. `graph_result` says whether it is CONSTRUCT/DESCRIBE.
    pub fn query(&self, query: &str, graph_result: bool) -> Result<QueryOutcome, StoreError> {
        if graph_result {
            let bytes = self.post(&self.query_url, "application/sparql-query", "application/n-triples", query)?;
            let mut triples = Vec::new();
            for q in RdfParser::from_format(RdfFormat::NTriples).for_slice(&bytes) {
                let q = q.map_err(|e| StoreError::Sparql(format!("endpoint sent bad N-Triples: {e}")))?;
                triples.push(Triple::from(q));
            }
            return Ok(QueryOutcome::Graph(triples));
        }
        let bytes = self.post(&self.query_url, "application/sparql-query", "application/sparql-results+json", query)?;
        let parsed = QueryResultsParser::from_format(QueryResultsFormat::Json).for_reader(bytes.as_slice()).map_err(|e| StoreError::Sparql(format!("endpoint sent bad SPARQL results: {e}")))?;
        match parsed {
            ReaderQueryResultsParserOutput::Boolean(b) => Ok(QueryOutcome::Boolean(b)),
            ReaderQueryResultsParserOutput::Solutions(solutions) => {
                let variables = solutions.variables().to_vec();
                let mut rows = Vec::new();
                for s in solutions {
                    let s = s.map_err(|e| StoreError::Sparql(format!("endpoint sent bad SPARQL results: {e}")))?;
                    rows.push(variables.iter().map(|v| s.get(v).cloned()).collect());
                }
                Ok(QueryOutcome::Solutions { variables, rows })
            }
        }
    }

    /// Runs an update request; the endpoint applies it atomically.
    pub fn update(&self, update: &str) -> Result<(), StoreError> {
        self.post(&self.update_url, "application/sparql-update", "*/*", update).map(|_| ())
    }
}
