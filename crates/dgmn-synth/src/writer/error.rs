//! The errors of the dataset writer.
//!
//! Every message names the file, directory or setting at fault. Errors of the layers below
//! (`dgmn-io`, the planner) are kept as they are (`transparent`), and an error with context
//! ([`WriteError::Context`], [`WriteError::Io`]) keeps its cause as its `source`, so a caller
//! that prints the chain (`anyhow`'s `{:#}`) shows `context: cause`.

use std::error::Error as _;

use super::Stopped;
use crate::SynthError;

/// An error of [`write`](super::write) or [`merge`](super::merge).
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// A planner or generator error (bad settings, a sample that cannot be made).
    #[error(transparent)]
    Synth(#[from] SynthError),
    /// A file the writer read or wrote through `dgmn-io`.
    #[error(transparent)]
    File(#[from] dgmn_io::IoError),
    /// An operating-system error, with what was being done.
    #[error("{context}")]
    Io {
        /// What was being done (naming the file or directory).
        context: String,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// A TOML file of the dataset (`layout.toml`) that does not parse.
    #[error("{context}")]
    Toml {
        /// Which file.
        context: String,
        /// The parser's error.
        #[source]
        source: toml::de::Error,
    },
    /// `layout.toml` could not be written as TOML.
    #[error(transparent)]
    TomlWrite(#[from] toml::ser::Error),
    /// A bare operating-system error (writing a tar shard).
    #[error(transparent)]
    Os(#[from] std::io::Error),
    /// The worker threads could not be started.
    #[error("starting the worker threads")]
    Threads(#[source] rayon::ThreadPoolBuildError),
    /// `--index I` outside `0..count`.
    #[error("--index {index} is outside the dataset (--count {count} gives indices 0..{count})")]
    IndexOutside {
        /// The index asked for.
        index: u64,
        /// The dataset's sample count.
        count: u64,
    },
    /// The dataset directory refuses this writer: another writer holds it, it holds another
    /// layout, files were lost, parts cannot be merged, …; the message says which and what
    /// to do.
    #[error("{0}")]
    Refused(String),
    /// An error with what was being done when it happened.
    #[error("{context}")]
    Context {
        /// What was being done.
        context: String,
        /// The error.
        #[source]
        source: Box<WriteError>,
    },
    /// The run was stopped by its `stop` flag; what it finished is kept, and the message says
    /// how many and how to resume.
    #[error("{0}")]
    Stopped(Stopped),
    /// A run that failed after finishing some samples or tar shards, which are kept; the
    /// message says how many.
    #[error("{kept}")]
    Partial {
        /// What the run finished and kept.
        kept: String,
        /// The error that ended it.
        #[source]
        source: Box<WriteError>,
    },
}

impl WriteError {
    /// `self` with `context` (what was being done).
    pub fn context(self, context: impl Into<String>) -> WriteError {
        WriteError::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }

    /// The operating-system error at the bottom of this one, if any (a full disk, …): callers
    /// tell by its kind whether a rerun can get past it.
    pub fn os_error(&self) -> Option<&std::io::Error> {
        match self {
            WriteError::Os(e) | WriteError::Io { source: e, .. } => Some(e),
            WriteError::File(dgmn_io::IoError::Io { source, .. }) => Some(source),
            WriteError::Context { source, .. } | WriteError::Partial { source, .. } => {
                source.os_error()
            }
            _ => None,
        }
    }

    /// The message with every cause, `a: b: c` (as `anyhow`'s `{:#}`).
    pub fn chain_message(&self) -> String {
        let mut s = self.to_string();
        let mut cause = self.source();
        while let Some(c) = cause {
            s.push_str(": ");
            s.push_str(&c.to_string());
            cause = c.source();
        }
        s
    }
}

/// `Result` of the writer.
pub type Result<T, E = WriteError> = std::result::Result<T, E>;

/// `.with_context(...)` for the writer's results.
pub(crate) trait Context<T> {
    /// The error with what was being done.
    fn ctx<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T>;
}

impl<T> Context<T> for std::result::Result<T, std::io::Error> {
    fn ctx<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|source| WriteError::Io {
            context: f().into(),
            source,
        })
    }
}

impl<T> Context<T> for std::result::Result<T, WriteError> {
    fn ctx<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| e.context(f()))
    }
}

impl<T> Context<T> for std::result::Result<T, dgmn_io::IoError> {
    fn ctx<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| WriteError::from(e).context(f()))
    }
}

/// A refusal with this message.
pub(crate) fn refused(msg: impl Into<String>) -> WriteError {
    WriteError::Refused(msg.into())
}
