//! Generating a list of samples in parallel, with a stop flag and honest
//! counts.
//!
//! [`run_samples`] renders the samples of `indices` on the current rayon
//! pool (one [`Generator`] per worker) and hands each finished pair to a
//! `sink` (the command line writes the files there). A sample is counted in
//! [`RunReport::written`] only once its sink returned `Ok`, so the count
//! after an interruption (the `stop` flag, e.g. set by Ctrl-C) or an error
//! (a full disk) is the number of samples actually finished, never the
//! number planned. Samples already being rendered when `stop` is raised are
//! finished and counted; no new one is started.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use ndarray::Array2;
use rayon::prelude::*;

use crate::SynthError;
use crate::generate::Generator;
use crate::plan::{Planner, SamplePlan};

/// How a run of samples ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunReport {
    /// Samples whose sink returned `Ok`.
    pub written: u64,
    /// Whether the run stopped early because `stop` was raised.
    pub stopped: bool,
}

/// A run that failed, with the number of samples finished before.
#[derive(Debug)]
pub struct RunFailure<E> {
    /// Samples whose sink returned `Ok` before the failure.
    pub written: u64,
    /// The first error.
    pub error: E,
}

enum Halt<E> {
    Stopped,
    Failed(E),
}

/// Render and sink every sample of `indices` (see the module docs).
/// `init` makes one sink state per worker (e.g. encoding buffers).
///
/// # Errors
/// The first error of a generator or a sink, with the count of samples
/// finished before it.
pub fn run_samples<S, E, I, F>(
    planner: &Planner,
    indices: &[u64],
    stop: &AtomicBool,
    init: I,
    sink: F,
) -> Result<RunReport, RunFailure<E>>
where
    E: From<SynthError> + Send,
    I: Fn() -> S + Sync + Send,
    F: Fn(&mut S, &SamplePlan, &Array2<f32>, &Array2<f32>) -> Result<(), E> + Sync + Send,
{
    let written = AtomicU64::new(0);
    let result = indices.par_iter().try_for_each_init(
        || (Generator::new(planner).map_err(|e| e.to_string()), init()),
        |(generator, state), &i| -> Result<(), Halt<E>> {
            if stop.load(Ordering::SeqCst) {
                return Err(Halt::Stopped);
            }
            let generator = generator
                .as_mut()
                .map_err(|e| Halt::Failed(E::from(SynthError::Generate(e.clone()))))?;
            let plan = planner.plan(i).map_err(|e| Halt::Failed(e.into()))?;
            let (sharp, degraded) = generator
                .generate(&plan)
                .map_err(|e| Halt::Failed(e.into()))?;
            sink(state, &plan, sharp, degraded).map_err(Halt::Failed)?;
            written.fetch_add(1, Ordering::SeqCst);
            Ok(())
        },
    );
    let written = written.load(Ordering::SeqCst);
    match result {
        Ok(()) => Ok(RunReport {
            written,
            stopped: false,
        }),
        Err(Halt::Stopped) => Ok(RunReport {
            written,
            stopped: true,
        }),
        Err(Halt::Failed(error)) => Err(RunFailure { written, error }),
    }
}
