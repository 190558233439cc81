//! `SIGINT`, `SIGTERM` and `SIGHUP` as one stop request of the long commands (`dgmn synth`,
//! `dgmn fit`, `dgmn camera`).
//!
//! Ctrl-C (`SIGINT`), a scheduler's time limit (Slurm sends `SIGTERM`) and a closed terminal
//! (`SIGHUP`) all ask a command to stop taking work, finish or remove its temporaries and say
//! what it did; it then exits `128 + signal` (130, 143, 129: [`exit_code`]). A second signal
//! of those three ends the process at once with the same code (temporaries a rerun removes).
//!
//! [`stop_flag`] installs the handlers on its first call (once per process) and returns the
//! flag they set; [`received`] tells which signal arrived first.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// The signals that ask a command to stop, with their names.
#[cfg(unix)]
const STOP_SIGNALS: [(i32, &str); 3] = [
    (signal_hook::consts::SIGINT, "SIGINT"),
    (signal_hook::consts::SIGTERM, "SIGTERM"),
    (signal_hook::consts::SIGHUP, "SIGHUP"),
];

/// `SIGINT`'s number (the code 130 = 128 + 2 when no other signal is known).
const SIGINT: usize = 2;

struct Handlers {
    stop: Arc<AtomicBool>,
    first: Arc<AtomicUsize>,
}

static HANDLERS: OnceLock<Handlers> = OnceLock::new();

fn handlers() -> &'static Handlers {
    HANDLERS.get_or_init(|| {
        let stop = Arc::new(AtomicBool::new(false));
        let first = Arc::new(AtomicUsize::new(0));
        #[cfg(unix)]
        for (sig, _) in STOP_SIGNALS {
            // The order matters: a second signal finds `stop` already set and ends the
            // process; the first records its number, then sets `stop`.
            let code = 128 + sig as u32;
            let _ =
                signal_hook::flag::register_conditional_shutdown(sig, code as i32, stop.clone());
            let _ = signal_hook::flag::register_usize(sig, first.clone(), sig as usize);
            let _ = signal_hook::flag::register(sig, stop.clone());
        }
        Handlers { stop, first }
    })
}

/// The stop flag of the process, set by the first `SIGINT`, `SIGTERM` or `SIGHUP`. The
/// handlers are installed on the first call; every call returns the same flag.
pub fn stop_flag() -> Arc<AtomicBool> {
    handlers().stop.clone()
}

/// The number of the signal that asked the process to stop, if one did.
///
/// Only the first signal counts: `register_usize` stores every delivery, but the process ends
/// on the second one, so the stored number is the first's while the command still runs.
pub fn received() -> Option<usize> {
    let h = HANDLERS.get()?;
    match h.first.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The name of signal `sig` (`"SIGTERM"`), or `"signal N"`.
pub fn name(sig: usize) -> String {
    #[cfg(unix)]
    if let Some((_, n)) = STOP_SIGNALS.iter().find(|(s, _)| *s as usize == sig) {
        return (*n).to_string();
    }
    format!("signal {sig}")
}

/// The exit code of an interrupted command: `128 + signal` (130 for Ctrl-C, 143 for
/// `SIGTERM`, 129 for `SIGHUP`; 130 when no signal is recorded).
pub fn exit_code() -> u8 {
    let sig = received().unwrap_or(SIGINT);
    u8::try_from(128 + sig).unwrap_or(130)
}
