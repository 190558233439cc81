//! Typed errors of the experiment runners.

use std::path::PathBuf;

/// Everything that can go wrong while running or reporting an experiment.
#[derive(Debug, thiserror::Error)]
pub enum ExpError {
    /// A file could not be read, written or created.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A protocol file is not valid TOML for the expected structure.
    #[error("invalid protocol file {path}: {message}")]
    Config {
        /// The protocol file.
        path: PathBuf,
        /// What the parser reported.
        message: String,
    },
    /// A protocol setting is out of range or inconsistent.
    #[error("invalid protocol setting `{name}`: {reason}")]
    Invalid {
        /// The setting.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// An algorithm or benchmark name is unknown.
    #[error("unknown {kind} `{name}`: {reason}")]
    UnknownName {
        /// "algorithm" or "function".
        kind: &'static str,
        /// The name given.
        name: String,
        /// The parser's message (lists the valid names where it can).
        reason: String,
    },
    /// A raw-results file has a corrupt line that is not the last one
    /// (a half-written last line is repaired silently instead).
    #[error("corrupt raw-results file {path}, line {line}: {message}")]
    CorruptStore {
        /// The raw-results file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What the JSON parser reported.
        message: String,
    },
    /// A fixture file (the paper's table) could not be parsed.
    #[error("invalid fixture {path}: {message}")]
    Fixture {
        /// The fixture file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The optimizer library rejected a run.
    #[error("optimizer error: {0}")]
    Optim(#[from] dgmn_optim::OptError),
    /// Drawing a figure failed.
    #[error("plotting error for {path}: {message}")]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// Serialising a result failed.
    #[error("serialisation error: {0}")]
    Json(#[from] serde_json::Error),
    /// The run was interrupted (Ctrl-C) before every run finished; what
    /// finished is recorded and a rerun resumes.
    #[error("interrupted after {done} of {total} runs; rerun the same command to resume")]
    Interrupted {
        /// Runs finished (recorded before or during this invocation).
        done: usize,
        /// Runs in the study.
        total: usize,
    },
}

impl ExpError {
    /// An [`ExpError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, ExpError>;
