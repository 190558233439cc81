//! Runs the missing runs of a study in parallel and records each one as it
//! finishes.
//!
//! Parallelism is over runs (rayon); each run evaluates its population
//! sequentially on its thread. Every run is seeded from its own key
//! ([`crate::seed`]), results are written as whole lines under a mutex
//! ([`crate::store::RawStore`]), and the reports are built from the file
//! afterwards in a fixed order, so the outputs do not depend on the number
//! of threads or on the order in which runs finished.

use crate::error::{ExpError, Result};
use crate::store::{Keyed, RawStore};
use rayon::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// One run to do: its key and whatever describes it.
#[derive(Debug, Clone)]
pub struct Job<S> {
    /// Run key (every result-affecting setting).
    pub key: String,
    /// The run's description.
    pub spec: S,
}

/// Progress callback: `(runs done, runs in the study)`, called once before
/// the first run (with the runs already recorded) and after every run.
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// Observers of a study run (progress display, interruption). The library
/// prints nothing itself.
#[derive(Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Called with `(done, total)`.
    pub progress: Option<Progress<'a>>,
    /// When set to `true` (e.g. by a Ctrl-C handler), no new run starts;
    /// the runs in flight finish and are recorded.
    pub cancel: Option<&'a AtomicBool>,
}

/// What a study run did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RunStats {
    /// Runs in the study.
    pub total: usize,
    /// Runs found already recorded.
    pub reused: usize,
    /// Runs executed now.
    pub executed: usize,
    /// Whether a half-written last line of the raw file was cut off (and
    /// its run redone).
    pub repaired_tail: bool,
    /// Wall time of this invocation's runs, seconds.
    pub wall_s: f64,
}

/// Run every job whose key is not in the raw file at `raw_path`, appending
/// each record as it finishes, then return the records of all `jobs` in the
/// order of `jobs`.
///
/// # Errors
/// Store errors, the first error of a run, or [`ExpError::Interrupted`] if
/// `cancel` stopped the study before every run was recorded.
pub fn run_study<S, R, F>(
    raw_path: &Path,
    jobs: &[Job<S>],
    opts: RunOptions<'_>,
    run_one: F,
) -> Result<(Vec<R>, RunStats)>
where
    S: Sync,
    R: Keyed + Serialize + DeserializeOwned + Send + Sync,
    F: Fn(&Job<S>) -> Result<R> + Sync,
{
    let store = RawStore::<R>::open(raw_path)?;
    let total = jobs.len();
    let pending: Vec<&Job<S>> = jobs.iter().filter(|j| !store.contains(&j.key)).collect();
    let reused = total - pending.len();
    let done = AtomicUsize::new(reused);
    if let Some(p) = opts.progress {
        p(reused, total);
    }
    let start = Instant::now();
    pending.par_iter().try_for_each(|job| -> Result<()> {
        if opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Ok(());
        }
        let rec = run_one(job)?;
        if rec.key() != job.key {
            return Err(ExpError::Invalid {
                name: "run key",
                reason: format!(
                    "record key `{}` differs from job key `{}`",
                    rec.key(),
                    job.key
                ),
            });
        }
        store.append(&rec)?;
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(p) = opts.progress {
            p(d, total);
        }
        Ok(())
    })?;
    let wall_s = start.elapsed().as_secs_f64();
    let repaired_tail = store.open_report().repaired_tail;
    drop(store);

    // The file is the truth: read everything back.
    let mut all: HashMap<String, R> = RawStore::<R>::open(raw_path)?.take_records();
    let mut out = Vec::with_capacity(total);
    let mut missing = 0;
    for job in jobs {
        match all.remove(&job.key) {
            Some(r) => out.push(r),
            None => missing += 1,
        }
    }
    if missing > 0 {
        return Err(ExpError::Interrupted {
            done: total - missing,
            total,
        });
    }
    let stats = RunStats {
        total,
        reused,
        executed: pending.len(),
        repaired_tail,
        wall_s,
    };
    Ok((out, stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Rec {
        key: String,
        v: u64,
    }
    impl Keyed for Rec {
        fn key(&self) -> &str {
            &self.key
        }
    }

    fn jobs(n: usize) -> Vec<Job<u64>> {
        (0..n as u64)
            .map(|i| Job {
                key: format!("k{i}"),
                spec: i,
            })
            .collect()
    }

    #[test]
    fn runs_missing_only_and_returns_in_job_order() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("raw/t.jsonl");
        let f = |j: &Job<u64>| -> Result<Rec> {
            Ok(Rec {
                key: j.key.clone(),
                v: crate::seed::splitmix64(j.spec),
            })
        };
        let (a, s1) = run_study(&p, &jobs(20), RunOptions::default(), f).unwrap();
        assert_eq!((s1.executed, s1.reused), (20, 0));
        let (b, s2) = run_study(&p, &jobs(30), RunOptions::default(), f).unwrap();
        assert_eq!((s2.executed, s2.reused), (10, 20));
        assert_eq!(&b[..20], &a[..]);
        for (i, r) in b.iter().enumerate() {
            assert_eq!(r.key, format!("k{i}"));
        }
    }

    #[test]
    fn cancel_stops_and_reports_interrupted() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.jsonl");
        let cancel = AtomicBool::new(true);
        let opts = RunOptions {
            progress: None,
            cancel: Some(&cancel),
        };
        let r = run_study(&p, &jobs(5), opts, |j: &Job<u64>| {
            Ok(Rec {
                key: j.key.clone(),
                v: 0,
            })
        });
        assert!(matches!(
            r,
            Err(ExpError::Interrupted { done: 0, total: 5 })
        ));
    }

    #[test]
    fn run_errors_propagate() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.jsonl");
        let r = run_study(
            &p,
            &jobs(3),
            RunOptions::default(),
            |_j: &Job<u64>| -> Result<Rec> {
                Err(ExpError::Invalid {
                    name: "x",
                    reason: "boom".into(),
                })
            },
        );
        assert!(matches!(r, Err(ExpError::Invalid { name: "x", .. })));
    }
}
