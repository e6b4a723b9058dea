//! The crate's error type: one variant per layer, each mapped to a
//! documented exit code.

use crate::query::QueryError;
use crate::store::StoreError;

/// Exit codes of the `metrograph` binary (also in README.md).
pub mod exit {
    /// Success.
    pub const OK: u8 = 0;
    /// The command ran, and the data do not conform (`validate`, `inspect`).
    pub const NONCONFORMING: u8 = 1;
    /// The command line is wrong (clap's own code).
    pub const USAGE: u8 = 2;
    /// An input is wrong: a file that does not parse or violates the shapes,
    /// an unknown query parameter, graph or IRI. Nothing was written.
    pub const BAD_INPUT: u8 = 3;
    /// The store is unavailable: missing directory, database error, a remote
    /// endpoint that failed on the wire or refused the request.
    pub const STORE: u8 = 4;
    /// Writing the output failed.
    pub const OUTPUT: u8 = 5;
    /// A plan was refused: it collides, or is not in the status the command needs.
    pub const REFUSED: u8 = 6;
}

/// Anything a metrograph command can fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Query(#[from] QueryError),
    /// An input file or argument that is wrong, with what and why.
    #[error("{0}")]
    Input(String),
    /// Writing output failed.
    #[error("{0}")]
    Output(String),
    /// Arguments that parse but do not go together.
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Plan(#[from] crate::planning::PlanError),
}

impl Error {
    fn exit_code_of_store(e: &StoreError) -> u8 {
        match e {
            StoreError::MissingStore(_) | StoreError::CreateStore { .. } | StoreError::Storage { .. } | StoreError::Wire { .. } | StoreError::Refused { .. } => exit::STORE,
            _ => exit::BAD_INPUT,
        }
    }

    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Store(e) => Error::exit_code_of_store(e),
            Error::Query(_) | Error::Input(_) => exit::BAD_INPUT,
            Error::Output(_) => exit::OUTPUT,
            Error::Usage(_) => exit::USAGE,
            Error::Plan(p) => match p {
                crate::planning::PlanError::Store(e) => Error::exit_code_of_store(e),
                crate::planning::PlanError::Refused(_) => exit::REFUSED,
                _ => exit::BAD_INPUT,
            },
        }
    }
}
