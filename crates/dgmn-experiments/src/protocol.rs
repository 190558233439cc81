//! Study settings: read from a TOML file (`configs/*.toml`), overridden from
//! the command line, validated before any run.

use crate::error::{ExpError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Read a TOML protocol file into `T`.
///
/// # Errors
/// [`ExpError::Io`] when the file cannot be read, [`ExpError::Config`] when
/// it does not parse (unknown keys are rejected).
pub fn load_toml<T: for<'de> Deserialize<'de>>(path: impl AsRef<Path>) -> Result<T> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
    parse_toml(&text).map_err(|message| ExpError::Config {
        path: path.to_path_buf(),
        message,
    })
}

/// Parse TOML text into `T` (the parser's message on failure).
///
/// # Errors
/// The parser's message.
pub fn parse_toml<T: for<'de> Deserialize<'de>>(text: &str) -> std::result::Result<T, String> {
    toml::from_str(text).map_err(|e| e.to_string())
}

fn default_shift_fraction() -> f64 {
    0.1
}

fn default_reference() -> String {
    "misabo".into()
}

/// The benchmark study of the paper's Section 4.1 (Table 2, Figure 5) and
/// its variants (`configs/table2.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table2Protocol {
    /// Independent runs per algorithm and function (paper: 50).
    pub runs: usize,
    /// Population size (paper: 50).
    pub pop: usize,
    /// Iterations per run (paper: 500).
    pub iters: usize,
    /// Dimension (the paper does not state it; 30 is our assumption).
    pub dim: usize,
    /// Base seed of the per-run seeds.
    pub seed: u64,
    /// Algorithms (AlgoSpec names), in column order.
    pub algos: Vec<String>,
    /// Benchmark functions (`F1`..`F8`), in row order.
    pub fns: Vec<String>,
    /// Give every algorithm the same evaluation budget instead of the same
    /// iterations.
    #[serde(default)]
    pub equal_evals: bool,
    /// The equal evaluation budget; `None`: what SABO spends in `iters`
    /// iterations with population `pop` (measured by one SABO run).
    #[serde(default)]
    pub max_evals: Option<u64>,
    /// Run on the shifted variants of the functions.
    #[serde(default)]
    pub shifted: bool,
    /// Half-width of the random shift as a fraction of each coordinate's
    /// range (the shifted variants; Kudela's ±10 %).
    #[serde(default = "default_shift_fraction")]
    pub shift_fraction: f64,
    /// The algorithm the others are tested against (Wilcoxon, +/=/-).
    #[serde(default = "default_reference")]
    pub reference: String,
    /// Population per algorithm where it differs from `pop` (keys: AlgoSpec
    /// names; 0 = the algorithm's own default, e.g. CMA-ES λ = 4 + ⌊3 ln D⌋).
    #[serde(default)]
    pub pop_by_algo: BTreeMap<String, usize>,
}

impl Table2Protocol {
    /// The paper's protocol: 50 runs, population 50, 500 iterations,
    /// D = 30, MISABO, SABO, SCA, SFO on F1–F8 (the same as
    /// `configs/table2.toml`).
    pub fn paper() -> Self {
        Self {
            runs: 50,
            pop: 50,
            iters: 500,
            dim: 30,
            seed: 20250,
            algos: ["misabo", "sabo", "sca", "sfo"].map(String::from).to_vec(),
            fns: (1..=8).map(|i| format!("F{i}")).collect(),
            equal_evals: false,
            max_evals: None,
            shifted: false,
            shift_fraction: default_shift_fraction(),
            reference: default_reference(),
            pop_by_algo: peer_defaults(),
        }
    }

    /// The quick protocol of the tests: 3 runs, 30 iterations, D = 10.
    pub fn quick(mut self) -> Self {
        self.runs = 3;
        self.iters = 30;
        self.dim = 10;
        self
    }

    /// The study's name, used for the raw file and the output names:
    /// `table2`, `table2-equal-evals`, `table2-shifted`,
    /// `table2-shifted-equal-evals`.
    pub fn study(&self) -> String {
        let mut s = String::from("table2");
        if self.shifted {
            s.push_str("-shifted");
        }
        if self.equal_evals {
            s.push_str("-equal-evals");
        }
        s
    }

    /// Check ranges.
    ///
    /// # Errors
    /// [`ExpError::Invalid`] naming the setting.
    pub fn validate(&self) -> Result<()> {
        common_checks(self.runs, self.pop, self.dim, &self.algos, &self.fns)?;
        if self.iters == 0 {
            return Err(invalid("iters", "must be at least 1"));
        }
        if self.max_evals == Some(0) {
            return Err(invalid("max_evals", "must be at least 1"));
        }
        check_shift(self.shift_fraction)
    }
}

/// The centre-bias audit (`configs/bias.toml`): every algorithm on centred
/// and shifted functions at one fixed evaluation budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BiasProtocol {
    /// Runs per algorithm, function and variant (Kudela: 20).
    pub runs: usize,
    /// Population size (CMA-ES λ and L-SHADE's initial NP: 0 = their own
    /// default).
    pub pop: usize,
    /// Dimension (30).
    pub dim: usize,
    /// Evaluation budget of every run (50,000).
    pub max_evals: u64,
    /// Base seed.
    pub seed: u64,
    /// Algorithms.
    pub algos: Vec<String>,
    /// Functions.
    pub fns: Vec<String>,
    /// Half-width of the shift as a fraction of each coordinate's range.
    #[serde(default = "default_shift_fraction")]
    pub shift_fraction: f64,
    /// Errors below this are counted as this value in geometric means.
    pub error_floor: f64,
    /// A second floor, COCO's target precision (1e-8): the audit is also
    /// reported with errors below it counted as it, so that two solved
    /// results (say 1e-20 centred and 1e-15 shifted) are not read as bias.
    #[serde(default = "default_target_floor")]
    pub target_floor: f64,
    /// Ratio (shifted / centred geometric mean error) above which an
    /// algorithm is flagged centre-biased on a function.
    pub threshold: f64,
    /// Population per algorithm where it differs from `pop` (keys: AlgoSpec
    /// names; 0 = the algorithm's own default).
    #[serde(default)]
    pub pop_by_algo: BTreeMap<String, usize>,
}

impl BiasProtocol {
    /// Kudela's protocol with our algorithms (as `configs/bias.toml`).
    pub fn kudela() -> Self {
        Self {
            runs: 20,
            pop: 50,
            dim: 30,
            max_evals: 50_000,
            seed: 20251,
            algos: ["misabo", "sabo", "sca", "sfo", "cmaes", "lshade"]
                .map(String::from)
                .to_vec(),
            fns: (1..=8).map(|i| format!("F{i}")).collect(),
            shift_fraction: default_shift_fraction(),
            error_floor: 1e-300,
            target_floor: default_target_floor(),
            threshold: 10.0,
            pop_by_algo: peer_defaults(),
        }
    }

    /// The quick protocol of the tests: 3 runs, D = 10, 3,000 evaluations.
    pub fn quick(mut self) -> Self {
        self.runs = 3;
        self.dim = 10;
        self.max_evals = 3_000;
        self
    }

    /// Check ranges.
    ///
    /// # Errors
    /// [`ExpError::Invalid`] naming the setting.
    pub fn validate(&self) -> Result<()> {
        common_checks(self.runs, self.pop.max(1), self.dim, &self.algos, &self.fns)?;
        if self.max_evals == 0 {
            return Err(invalid("max_evals", "must be at least 1"));
        }
        if !(self.error_floor > 0.0 && self.error_floor.is_finite()) {
            return Err(invalid("error_floor", "must be a positive finite number"));
        }
        if !(self.target_floor > 0.0 && self.target_floor.is_finite()) {
            return Err(invalid("target_floor", "must be a positive finite number"));
        }
        if !(self.threshold > 1.0 && self.threshold.is_finite()) {
            return Err(invalid("threshold", "must be a finite number above 1"));
        }
        check_shift(self.shift_fraction)
    }
}

/// COCO's final target precision, `1e-8`.
fn default_target_floor() -> f64 {
    1e-8
}

/// CMA-ES and L-SHADE at their authors' default population sizes.
fn peer_defaults() -> BTreeMap<String, usize> {
    [("cmaes".to_string(), 0), ("lshade".to_string(), 0)].into()
}

/// The population for `algo` (its AlgoSpec name, any case): the entry of
/// `pop_by_algo` if there is one, `pop` otherwise.
pub fn pop_for(pop: usize, pop_by_algo: &BTreeMap<String, usize>, algo: &str) -> usize {
    pop_by_algo
        .iter()
        .find(|(k, _)| k.eq_ignore_ascii_case(algo))
        .map_or(pop, |(_, &v)| v)
}

fn invalid(name: &'static str, reason: &str) -> ExpError {
    ExpError::Invalid {
        name,
        reason: reason.into(),
    }
}

fn common_checks(
    runs: usize,
    pop: usize,
    dim: usize,
    algos: &[String],
    fns: &[String],
) -> Result<()> {
    if runs == 0 {
        return Err(invalid("runs", "must be at least 1"));
    }
    if pop == 0 {
        return Err(invalid("pop", "must be at least 1"));
    }
    if dim == 0 {
        return Err(invalid("dim", "must be at least 1"));
    }
    if algos.is_empty() {
        return Err(invalid("algos", "at least one algorithm is needed"));
    }
    if fns.is_empty() {
        return Err(invalid("fns", "at least one function is needed"));
    }
    for (name, list) in [("algos", algos), ("fns", fns)] {
        let mut seen = std::collections::HashSet::new();
        for a in list {
            if !seen.insert(a.to_ascii_lowercase()) {
                return Err(ExpError::Invalid {
                    name,
                    reason: format!("`{a}` is listed twice"),
                });
            }
        }
    }
    Ok(())
}

fn check_shift(f: f64) -> Result<()> {
    if !(f > 0.0 && f < 0.5) {
        return Err(invalid(
            "shift_fraction",
            "must be in (0, 0.5) (half-width of the shift as a fraction of the range)",
        ));
    }
    Ok(())
}

/// Command-line overrides of a protocol (every field optional).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// `--runs`.
    pub runs: Option<usize>,
    /// `--pop`.
    pub pop: Option<usize>,
    /// `--iters`.
    pub iters: Option<usize>,
    /// `--dim`.
    pub dim: Option<usize>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--algos a,b,c`.
    pub algos: Option<Vec<String>>,
    /// `--fns F1,F2`.
    pub fns: Option<Vec<String>>,
    /// `--max-evals`.
    pub max_evals: Option<u64>,
    /// `--equal-evals`.
    pub equal_evals: bool,
    /// `--shifted`.
    pub shifted: bool,
    /// `--quick` (applied first; explicit overrides win).
    pub quick: bool,
}

impl Overrides {
    /// Apply to a Table 2 protocol.
    pub fn apply_table2(&self, mut p: Table2Protocol) -> Table2Protocol {
        if self.quick {
            p = p.quick();
        }
        set(&mut p.runs, self.runs);
        set(&mut p.pop, self.pop);
        set(&mut p.iters, self.iters);
        set(&mut p.dim, self.dim);
        set(&mut p.seed, self.seed);
        set(&mut p.algos, self.algos.clone());
        set(&mut p.fns, self.fns.clone());
        if self.max_evals.is_some() {
            p.max_evals = self.max_evals;
            p.equal_evals = true;
        }
        p.equal_evals |= self.equal_evals;
        p.shifted |= self.shifted;
        p
    }

    /// Apply to a bias protocol (`iters`, `equal_evals`, `shifted` do not
    /// apply and are ignored).
    pub fn apply_bias(&self, mut p: BiasProtocol) -> BiasProtocol {
        if self.quick {
            p = p.quick();
        }
        set(&mut p.runs, self.runs);
        set(&mut p.pop, self.pop);
        set(&mut p.dim, self.dim);
        set(&mut p.seed, self.seed);
        set(&mut p.algos, self.algos.clone());
        set(&mut p.fns, self.fns.clone());
        set(&mut p.max_evals, self.max_evals);
        p
    }
}

fn set<T>(dst: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *dst = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_files_match_the_built_in_protocols() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");
        let t: Table2Protocol = load_toml(format!("{root}/table2.toml")).unwrap();
        assert_eq!(t, Table2Protocol::paper());
        let b: BiasProtocol = load_toml(format!("{root}/bias.toml")).unwrap();
        assert_eq!(b, BiasProtocol::kudela());
    }

    #[test]
    fn unknown_keys_and_bad_values_are_rejected() {
        assert!(parse_toml::<Table2Protocol>("runs = 1\nbogus = 2").is_err());
        let mut p = Table2Protocol::paper();
        p.runs = 0;
        assert!(matches!(
            p.validate(),
            Err(ExpError::Invalid { name: "runs", .. })
        ));
        let mut p = Table2Protocol::paper();
        p.algos.push("MISABO".into());
        assert!(matches!(
            p.validate(),
            Err(ExpError::Invalid { name: "algos", .. })
        ));
    }

    #[test]
    fn overrides_apply() {
        let o = Overrides {
            iters: Some(7),
            quick: true,
            shifted: true,
            ..Default::default()
        };
        let p = o.apply_table2(Table2Protocol::paper());
        assert_eq!((p.runs, p.iters, p.dim, p.shifted), (3, 7, 10, true));
        assert_eq!(p.study(), "table2-shifted");
        let o = Overrides {
            max_evals: Some(1000),
            ..Default::default()
        };
        let p = o.apply_table2(Table2Protocol::paper());
        assert!(p.equal_evals);
        assert_eq!(p.study(), "table2-equal-evals");
    }
}
