//! Exit codes and terminal output of `dgmn`, the Unix way.
//!
//! | code | meaning |
//! |------|---------|
//! | 0    | done; also when the reader of stdout went away (`dgmn … \| head -1`): a closed pipe ends the command quietly, its files are written |
//! | 1    | error: bad input, a failed read or write (a full disk, a full stdout), … ; the message names the input |
//! | 2    | usage: the command line itself is wrong (unknown option, missing or malformed value) |
//! | 129  | interrupted by `SIGHUP` (the terminal closed); as 130 |
//! | 130  | interrupted (Ctrl-C, `SIGINT`); work finished before is kept, rerun to resume |
//! | 143  | interrupted by `SIGTERM` (a scheduler's time limit, `kill`); as 130 |
//!
//! Subcommands return `anyhow::Result<()>`; `main` maps the error to the
//! code with [`report`]:
//!
//! * return `Err(Interrupted::new("…").into())` (or `bail!(Interrupted::new(…))`)
//!   when a stop signal ([`crate::signals`]: Ctrl-C, `SIGTERM`, `SIGHUP`) stopped the work:
//!   it prints `dgmn: interrupted by SIGTERM: …` and exits 128 + the signal (130, 143, 129).
//!   The text should say what was kept and how to resume.
//! * return `Err(Usage(…).into())` (or [`usage`]) for an option value that
//!   clap could not check (e.g. a name that is not one of the choices): 2.
//! * write results with [`outln!`](crate::outln) (never `println!`, which
//!   panics on a closed or full stdout): its error is a [`StdoutError`];
//!   `EPIPE` then ends the command quietly with 0, anything else (`ENOSPC`
//!   on `> /dev/full`) is reported as an error, 1.
//! * write diagnostics with [`note!`](crate::note) (never `eprintln!`):
//!   stderr failures are ignored, as Unix tools do, since there is nowhere
//!   left to report them.
//!
//! A last-resort panic hook ([`install_panic_hook`]) applies the same rules
//! to a `println!`/`eprintln!` that fails in code not yet converted, so that
//! such a failure is never a "panicked" message and exit code 101.

use std::fmt;
use std::io::Write;

/// Exit code: done.
pub const SUCCESS: u8 = 0;
/// Exit code: an error (bad input, failed I/O).
pub const ERROR: u8 = 1;
/// Exit code: a malformed command line.
pub const USAGE: u8 = 2;
/// Exit code: interrupted by `SIGINT` (128 + 2, as shells report it); `SIGTERM` gives 143
/// and `SIGHUP` 129 ([`crate::signals::exit_code`]).
pub const INTERRUPTED: u8 = 130;

/// The work was interrupted (Ctrl-C, `SIGTERM`, `SIGHUP`): exit code 128 + the signal. The
/// message says what was kept and how to go on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Interrupted(pub String);

impl Interrupted {
    /// An interruption with this explanation.
    pub fn new(message: impl Into<String>) -> Self {
        Interrupted(message.into())
    }
}

impl fmt::Display for Interrupted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let by = crate::signals::received().unwrap_or(2);
        write!(f, "interrupted by {}: {}", crate::signals::name(by), self.0)
    }
}

impl std::error::Error for Interrupted {}

/// A malformed command line found after parsing: exit code 2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Usage(pub String);

impl fmt::Display for Usage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// `e` as a [`Usage`] error (exit code 2), keeping its message.
pub fn usage(e: impl fmt::Display) -> anyhow::Error {
    Usage(e.to_string()).into()
}

/// Standard output could not be written.
#[derive(Debug)]
pub struct StdoutError(pub std::io::Error);

impl fmt::Display for StdoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot write to standard output: {}", self.0)
    }
}

impl std::error::Error for StdoutError {}

/// Write one line to stdout (what [`outln!`](crate::outln) expands to).
///
/// # Errors
/// [`StdoutError`].
pub fn out_line(args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|_| out.write_all(b"\n"))
        .map_err(StdoutError)
}

/// Flush stdout at the end of a command.
///
/// # Errors
/// [`StdoutError`].
pub fn flush_stdout() -> Result<(), StdoutError> {
    std::io::stdout().lock().flush().map_err(StdoutError)
}

/// Write one line to stderr, ignoring failures (what [`note!`](crate::note)
/// expands to).
pub fn err_line(args: fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_fmt(args).and_then(|_| err.write_all(b"\n"));
}

/// `println!` that returns a [`StdoutError`] instead of panicking.
#[macro_export]
macro_rules! outln {
    ($($t:tt)*) => { $crate::exit::out_line(format_args!($($t)*)) };
}

/// `eprintln!` that ignores a failing stderr instead of panicking.
#[macro_export]
macro_rules! note {
    ($($t:tt)*) => { $crate::exit::err_line(format_args!($($t)*)) };
}

/// Whether a rerun of the same command may get past `e`: an interruption, or an
/// operating-system condition that can go away (a full disk or quota, an interrupted or
/// timed-out call, memory, a busy resource). Bad input (a corrupt image, a malformed
/// setting, a refused limit) fails on every rerun, so its message must not advise one;
/// commands add "rerun the same command to go on" only when this is true.
pub fn is_resumable(e: &anyhow::Error) -> bool {
    use std::io::ErrorKind as K;
    let transient = |io: &std::io::Error| {
        matches!(
            io.kind(),
            K::StorageFull
                | K::QuotaExceeded
                | K::Interrupted
                | K::TimedOut
                | K::OutOfMemory
                | K::ResourceBusy
                | K::WouldBlock
        )
    };
    e.chain().any(|c| {
        c.is::<Interrupted>()
            || c.downcast_ref::<std::io::Error>().is_some_and(transient)
            || matches!(
                c.downcast_ref::<dgmn_io::IoError>(),
                Some(dgmn_io::IoError::Io { source, .. }) if transient(source)
            )
            || c.downcast_ref::<dgmn_synth::WriteError>()
                .and_then(dgmn_synth::WriteError::os_error)
                .is_some_and(transient)
    })
}

/// The exit code of a failed command, after printing its message (none for
/// a closed stdout).
pub fn report(e: &anyhow::Error) -> u8 {
    if let Some(s) = e.chain().find_map(|c| c.downcast_ref::<StdoutError>()) {
        if s.0.kind() == std::io::ErrorKind::BrokenPipe {
            return SUCCESS;
        }
        err_line(format_args!("dgmn: {s}"));
        return ERROR;
    }
    // `EPIPE` from a plain `writeln!(stdout)`: only a pipe or socket whose
    // reader went away gives it, and files are never pipes here.
    if e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    }) {
        return SUCCESS;
    }
    if e.chain().any(|c| c.is::<Interrupted>()) {
        err_line(format_args!("dgmn: {e:#}"));
        return crate::signals::exit_code();
    }
    if e.chain().any(|c| c.is::<Usage>()) {
        err_line(format_args!(
            "dgmn: {e:#}\n(see `dgmn <command> --help` for the options)"
        ));
        return USAGE;
    }
    err_line(format_args!("dgmn: error: {e:#}"));
    ERROR
}

/// Route a failing `println!`/`eprintln!` (a panic whose message starts
/// with "failed printing to stdout/stderr") to the rules above instead of a
/// panic message and exit code 101; every other panic goes to the default
/// hook.
pub fn install_panic_hook() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if let Some(rest) = msg.strip_prefix("failed printing to stdout: ") {
            if rest.contains("Broken pipe") || rest.contains("os error 32") {
                std::process::exit(SUCCESS.into());
            }
            err_line(format_args!(
                "dgmn: cannot write to standard output: {rest}"
            ));
            std::process::exit(ERROR.into());
        }
        if msg.starts_with("failed printing to stderr") {
            std::process::exit(ERROR.into());
        }
        default(info);
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn codes_follow_the_error_kind_through_context() {
        let e = anyhow::Error::from(Interrupted::new("3 of 9 written")).context("synth");
        assert_eq!(report(&e), INTERRUPTED);
        assert_eq!(report(&usage("--model m9")), USAGE);
        let pipe = StdoutError(std::io::Error::from(std::io::ErrorKind::BrokenPipe));
        let e = Err::<(), _>(pipe).context("printing").unwrap_err();
        assert_eq!(report(&e), SUCCESS);
        let full = StdoutError(std::io::Error::from_raw_os_error(28));
        assert_eq!(report(&anyhow::Error::from(full)), ERROR);
        assert_eq!(report(&anyhow::anyhow!("bad")), ERROR);
    }

    #[test]
    fn only_transient_errors_are_resumable() {
        let full = dgmn_io::IoError::Io {
            path: "x.png".into(),
            source: std::io::Error::from_raw_os_error(28),
        };
        assert!(is_resumable(&anyhow::Error::from(full).context("writing")));
        assert!(is_resumable(&Interrupted::new("3 of 9").into()));
        let corrupt = dgmn_io::IoError::Corrupt {
            path: "x.png".into(),
            detail: "bad".into(),
        };
        assert!(!is_resumable(&anyhow::Error::from(corrupt)));
        let tar_full = dgmn_synth::WriteError::Partial {
            kept: "1 new tar shards were finished and are kept".into(),
            source: Box::new(
                dgmn_synth::WriteError::Os(std::io::Error::from_raw_os_error(28))
                    .context("writing shard-000001.tar"),
            ),
        };
        assert!(is_resumable(&anyhow::Error::from(tar_full)));
        assert!(!is_resumable(&anyhow::anyhow!("kd = 20 must be odd")));
    }
}
