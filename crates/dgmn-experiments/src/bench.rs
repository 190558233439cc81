//! Benchmark-function runs: one seeded run of one algorithm on one (centred
//! or shifted) function, its run key and its raw record.

use crate::error::{ExpError, Result};
use crate::seed::{run_seed, stream_seed};
use crate::store::Keyed;
use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Budget, EvalMode, NoObserver};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Version of the record format and of the run semantics; part of every run
/// key, so a change here never reuses old raw lines. 2: F5, F6 and F8 take
/// their `sin`/`cos` from `dgmn_optim::trig` (every algorithm's runs on them
/// changed); 3: F7's `cos` is `dgmn_optim::trig::cos` instead of libm's
/// (runs on F7 changed). The algorithm's own revision is in the key too
/// ([`AlgoSpec::run_key`]).
pub const RECORD_VERSION: u32 = 3;

/// Parse algorithm names (AlgoSpec names, any case).
///
/// # Errors
/// [`ExpError::UnknownName`] with the list of valid names.
pub fn parse_algos(names: &[String]) -> Result<Vec<AlgoSpec>> {
    names
        .iter()
        .map(|n| {
            n.parse::<AlgoSpec>().map_err(|e| ExpError::UnknownName {
                kind: "algorithm",
                name: n.clone(),
                reason: e.to_string(),
            })
        })
        .collect()
}

/// Parse benchmark function names (`F1`..`F8`, any case).
///
/// # Errors
/// [`ExpError::UnknownName`].
pub fn parse_fns(names: &[String]) -> Result<Vec<BenchFn>> {
    names
        .iter()
        .map(|n| {
            n.parse::<BenchFn>().map_err(|e| ExpError::UnknownName {
                kind: "function",
                name: n.clone(),
                reason: e.to_string(),
            })
        })
        .collect()
}

/// Everything that determines one benchmark run.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchTask {
    /// Study name (part of the key).
    pub study: String,
    /// Algorithm.
    pub algo: AlgoSpec,
    /// Function.
    pub func: BenchFn,
    /// Dimension.
    pub dim: usize,
    /// Population given to [`AlgoSpec::build`] (0 = the algorithm's default).
    pub pop: usize,
    /// Budget of the run.
    pub budget: Budget,
    /// Run index (0-based).
    pub run: usize,
    /// Base seed of the study.
    pub base_seed: u64,
    /// Shift half-width as a fraction of the range; `None` = centred.
    pub shift_fraction: Option<f64>,
    /// Whether to keep the convergence history in the record (for figures).
    pub keep_history: bool,
}

impl BenchTask {
    /// The optimizer's seed: [`run_seed`] of (base, algorithm, function, run).
    pub fn seed(&self) -> u64 {
        run_seed(
            self.base_seed,
            self.algo.cli_name(),
            &self.func.to_string(),
            self.run,
        )
    }

    /// Seed of the shift vector: the same for every algorithm in run `run`
    /// of a function, so all algorithms face the same shifted instance.
    pub fn shift_seed(&self) -> Option<u64> {
        self.shift_fraction
            .map(|_| stream_seed(self.base_seed, "shift", &self.func.to_string(), self.run))
    }

    /// The run key: every setting that affects the result.
    pub fn key(&self) -> String {
        let budget = match (self.budget.max_iters, self.budget.max_evals) {
            (usize::MAX, Some(e)) => format!("E{e}"),
            (t, None) => format!("T{t}"),
            (t, Some(e)) => format!("T{t}E{e}"),
        };
        let variant = match self.shift_fraction {
            None => "centred".to_string(),
            Some(f) => format!("shift{f}"),
        };
        format!(
            "v{RECORD_VERSION}|{}|{}|{}|D{}|N{}|{}|{}|faithful|seed{}|run{}|h{}",
            self.study,
            self.algo.run_key(),
            self.func,
            self.dim,
            self.pop,
            budget,
            variant,
            self.base_seed,
            self.run,
            u8::from(self.keep_history),
        )
    }

    /// The benchmark instance of this run.
    ///
    /// # Errors
    /// [`ExpError::Invalid`] for a bad dimension or shift fraction.
    pub fn benchmark(&self) -> Result<Benchmark> {
        let b = match (self.shift_fraction, self.shift_seed()) {
            (Some(f), Some(s)) => Benchmark::shifted_by(self.func, self.dim, s, f),
            _ => Benchmark::new(self.func, self.dim),
        };
        b.map_err(|e| ExpError::Invalid {
            name: "benchmark",
            reason: e.to_string(),
        })
    }

    /// Run it (sequential evaluation on the calling thread).
    ///
    /// # Errors
    /// Optimizer validation errors.
    pub fn run(&self) -> Result<BenchRecord> {
        let bench = self.benchmark()?;
        let bounds = bench.bounds();
        let opt = self.algo.build(self.pop, EvalMode::Faithful)?;
        let seed = self.seed();
        let t0 = Instant::now();
        let res = opt.run(&bench, &bounds, self.budget, seed, &mut NoObserver)?;
        let wall_s = t0.elapsed().as_secs_f64();
        let f_min = bench.f_min();
        let (history, history_evals) = if self.keep_history {
            (res.history, res.history_evals)
        } else {
            (Vec::new(), Vec::new())
        };
        Ok(BenchRecord {
            key: self.key(),
            algo: self.algo.cli_name().to_string(),
            function: self.func.to_string(),
            run: self.run,
            seed,
            shift_seed: self.shift_seed(),
            best_f: res.best_f,
            f_min,
            error: res.best_f - f_min,
            evaluations: res.evaluations,
            iterations: res.iterations,
            wall_s,
            history,
            history_evals,
        })
    }
}

/// The raw record of one finished benchmark run (one JSON line).
///
/// Non-finite values are written as the strings `"inf"`, `"-inf"`,
/// `"NaN"` (JSON has no such numbers); finite values round-trip exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchRecord {
    /// Run key ([`BenchTask::key`]).
    pub key: String,
    /// Algorithm (AlgoSpec name).
    pub algo: String,
    /// Function (`F1`..`F8`).
    pub function: String,
    /// Run index.
    pub run: usize,
    /// Optimizer seed.
    pub seed: u64,
    /// Seed of the shift vector (shifted runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift_seed: Option<u64>,
    /// Best objective value.
    #[serde(with = "jfloat")]
    pub best_f: f64,
    /// The function's minimum.
    #[serde(with = "jfloat")]
    pub f_min: f64,
    /// `best_f − f_min`.
    #[serde(with = "jfloat")]
    pub error: f64,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Iterations completed.
    pub iterations: usize,
    /// Wall time of the run, seconds (not deterministic; only for timing).
    pub wall_s: f64,
    /// Best-so-far objective value after each iteration (figures only).
    #[serde(default, skip_serializing_if = "Vec::is_empty", with = "jfloat_vec")]
    pub history: Vec<f64>,
    /// Evaluations spent at the end of each iteration.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub history_evals: Vec<u64>,
}

impl Keyed for BenchRecord {
    fn key(&self) -> &str {
        &self.key
    }
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum JFloat {
    Num(f64),
    Text(String),
}

impl From<f64> for JFloat {
    fn from(v: f64) -> Self {
        if v.is_finite() {
            JFloat::Num(v)
        } else if v.is_nan() {
            JFloat::Text("NaN".into())
        } else if v > 0.0 {
            JFloat::Text("inf".into())
        } else {
            JFloat::Text("-inf".into())
        }
    }
}

impl JFloat {
    fn get<E: serde::de::Error>(self) -> std::result::Result<f64, E> {
        match self {
            JFloat::Num(v) => Ok(v),
            JFloat::Text(s) => match s.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "NaN" => Ok(f64::NAN),
                _ => Err(E::custom(format!("invalid number `{s}`"))),
            },
        }
    }
}

mod jfloat {
    use super::JFloat;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        JFloat::from(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        JFloat::deserialize(d)?.get()
    }
}

mod jfloat_vec {
    use super::JFloat;
    use serde::ser::SerializeSeq;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(v.len()))?;
        for &x in v {
            seq.serialize_element(&JFloat::from(x))?;
        }
        seq.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<JFloat>::deserialize(d)?
            .into_iter()
            .map(JFloat::get)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task() -> BenchTask {
        BenchTask {
            study: "t".into(),
            algo: AlgoSpec::Sca,
            func: BenchFn::F1,
            dim: 5,
            pop: 10,
            budget: Budget::iterations(20),
            run: 3,
            base_seed: 9,
            shift_fraction: None,
            keep_history: true,
        }
    }

    #[test]
    fn keys_change_with_every_setting() {
        let t = task();
        let mut variants = vec![t.key()];
        let mut u = t.clone();
        u.budget = Budget::iterations(21);
        variants.push(u.key());
        let mut u = t.clone();
        u.budget = Budget::evaluations(200);
        variants.push(u.key());
        let mut u = t.clone();
        u.dim = 6;
        variants.push(u.key());
        let mut u = t.clone();
        u.pop = 11;
        variants.push(u.key());
        let mut u = t.clone();
        u.shift_fraction = Some(0.1);
        variants.push(u.key());
        let mut u = t.clone();
        u.base_seed = 10;
        variants.push(u.key());
        let mut u = t.clone();
        u.keep_history = false;
        variants.push(u.key());
        let set: std::collections::HashSet<_> = variants.iter().collect();
        assert_eq!(set.len(), variants.len(), "{variants:?}");
    }

    #[test]
    fn a_run_is_reproducible_alone_and_round_trips() {
        let t = task();
        let a = t.run().unwrap();
        let b = t.run().unwrap();
        assert_eq!(a.best_f, b.best_f);
        assert_eq!(a.history, b.history);
        assert_eq!(a.history.len(), 20);
        let line = serde_json::to_string(&a).unwrap();
        let back: BenchRecord = serde_json::from_str(&line).unwrap();
        assert_eq!(back, a);
    }

    /// Every finite double is read back bit for bit (serde_json's default
    /// parser is off by an ulp on some, e.g. 1895.9276917280115, which an SCA
    /// run's history held; the workspace enables `float_roundtrip`).
    #[test]
    fn finite_values_read_back_bit_for_bit() {
        let mut r = task().run().unwrap();
        let mut values = vec![1_895.927_691_728_011_5, 5e-324, f64::MAX, -0.0, 1e-300];
        let mut state = 1u64;
        while values.len() < 20_000 {
            state = dgmn_optim::algorithms::splitmix64(state);
            let v = f64::from_bits(state);
            if v.is_finite() {
                values.push(v);
            }
        }
        r.history = values.clone();
        let back: BenchRecord = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        for (a, b) in values.iter().zip(&back.history) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a:e} read back as {b:e}");
        }
    }

    #[test]
    fn non_finite_values_round_trip() {
        let mut r = task().run().unwrap();
        r.best_f = f64::INFINITY;
        r.history[0] = f64::INFINITY;
        let back: BenchRecord = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back.best_f, f64::INFINITY);
        assert_eq!(back.history[0], f64::INFINITY);
    }

    #[test]
    fn shifted_runs_share_the_shift_across_algorithms() {
        let mut a = task();
        a.shift_fraction = Some(0.1);
        let mut b = a.clone();
        b.algo = AlgoSpec::Sabo;
        assert_eq!(a.shift_seed(), b.shift_seed());
        assert_ne!(a.seed(), b.seed());
        assert_eq!(
            a.benchmark().unwrap().shift(),
            b.benchmark().unwrap().shift()
        );
    }

    #[test]
    fn bad_names_are_typed_errors() {
        assert!(matches!(
            parse_algos(&["pso".into()]),
            Err(ExpError::UnknownName {
                kind: "algorithm",
                ..
            })
        ));
        assert!(matches!(
            parse_fns(&["F9".into()]),
            Err(ExpError::UnknownName {
                kind: "function",
                ..
            })
        ));
    }
}
