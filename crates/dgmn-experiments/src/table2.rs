//! The benchmark study of the paper's Section 4.1: Table 2, Figure 5 and
//! the timing, from one set of recorded runs.
//!
//! Outputs under `<out>` (names carry the study variant: `table2`,
//! `table2-equal-evals`, `table2-shifted`, `table2-shifted-equal-evals`):
//! `<study>.md`, `<study>.csv`, `fig5[-variant].svg|png`,
//! `timing[-variant].json`, and the raw runs in `raw/<study>.jsonl`.
//!
//! **Equal-evaluations budget.** With `equal_evals` and no explicit
//! `max_evals`, every algorithm gets the number of evaluations SABO spends
//! in the protocol's iterations (measured by one SABO run: for population
//! 50 and 500 iterations, 50 + 500·50 = 25,050), i.e. the paper's baseline
//! cost; MISABO then runs about a third of its iterations.

use crate::bench::{BenchRecord, BenchTask, parse_algos, parse_fns};
use crate::error::{ExpError, Result};
use crate::format::sci;
use crate::protocol::{Table2Protocol, pop_for};
use crate::report::{Grid, PaperTable, write_atomic};
use crate::runner::{Job, RunOptions, RunStats, run_study};
use crate::stats::{VerdictCounts, friedman, summary, verdict};
use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Budget, EvalMode, NoObserver};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Significance level of the +/=/- verdicts.
pub const ALPHA: f64 = 0.05;

/// A validated Table 2 study: parsed names and the resolved budget.
#[derive(Debug, Clone)]
pub struct Table2Study {
    /// The protocol it came from.
    pub protocol: Table2Protocol,
    /// Algorithms, in column order.
    pub algos: Vec<AlgoSpec>,
    /// Functions, in row order.
    pub fns: Vec<BenchFn>,
    /// The reference of the statistical tests (if it is among `algos`).
    pub reference: Option<AlgoSpec>,
    /// The budget of every run.
    pub budget: Budget,
}

impl Table2Study {
    /// Validate the protocol, parse the names and resolve the budget (for
    /// `equal_evals` without `max_evals`, one SABO run measures what SABO
    /// spends in `iters` iterations).
    ///
    /// # Errors
    /// [`ExpError::Invalid`], [`ExpError::UnknownName`], optimizer errors.
    pub fn new(protocol: Table2Protocol) -> Result<Self> {
        protocol.validate()?;
        let algos = parse_algos(&protocol.algos)?;
        let fns = parse_fns(&protocol.fns)?;
        let reference_spec = parse_algos(std::slice::from_ref(&protocol.reference))?[0];
        let reference = algos.contains(&reference_spec).then_some(reference_spec);
        let budget = if protocol.equal_evals {
            let e = match protocol.max_evals {
                Some(e) => e,
                None => sabo_evaluations(protocol.pop, protocol.iters, protocol.dim)?,
            };
            Budget::evaluations(e)
        } else {
            Budget::iterations(protocol.iters)
        };
        Ok(Self {
            protocol,
            algos,
            fns,
            reference,
            budget,
        })
    }

    /// The study's name ([`Table2Protocol::study`]).
    pub fn study(&self) -> String {
        self.protocol.study()
    }

    /// Suffix of the figure and timing files (`""`, `"-shifted"`, …).
    pub fn variant_suffix(&self) -> String {
        self.study().trim_start_matches("table2").to_string()
    }

    /// Raw-results file under `out`.
    pub fn raw_path(&self, out: &Path) -> PathBuf {
        out.join("raw").join(format!("{}.jsonl", self.study()))
    }

    /// Every run of the study, function-major.
    pub fn jobs(&self) -> Vec<Job<BenchTask>> {
        let p = &self.protocol;
        let mut jobs = Vec::new();
        for &func in &self.fns {
            for &algo in &self.algos {
                for run in 0..p.runs {
                    let task = BenchTask {
                        study: "table2".into(),
                        algo,
                        func,
                        dim: p.dim,
                        pop: pop_for(p.pop, &p.pop_by_algo, algo.cli_name()),
                        budget: self.budget,
                        run,
                        base_seed: p.seed,
                        shift_fraction: p.shifted.then_some(p.shift_fraction),
                        keep_history: true,
                    };
                    jobs.push(Job {
                        key: task.key(),
                        spec: task,
                    });
                }
            }
        }
        jobs
    }

    /// Run what is missing from `<out>/raw/<study>.jsonl` and return all
    /// the study's records.
    ///
    /// # Errors
    /// As [`run_study`].
    pub fn run(&self, out: &Path, opts: RunOptions<'_>) -> Result<(Table2Results, RunStats)> {
        let jobs = self.jobs();
        let (records, stats) = run_study(&self.raw_path(out), &jobs, opts, |j| j.spec.run())?;
        Ok((Table2Results::new(self, records), stats))
    }

    /// A sentence describing the budget, for the table and the figure.
    pub fn budget_text(&self) -> String {
        match self.budget.max_evals {
            Some(e) if self.protocol.equal_evals => format!(
                "equal evaluation budget: {e} objective evaluations for every algorithm{}",
                if self.protocol.max_evals.is_none() {
                    format!(
                        " (what SABO spends in {} iterations with population {})",
                        self.protocol.iters, self.protocol.pop
                    )
                } else {
                    String::new()
                }
            ),
            _ => format!(
                "{} iterations for every algorithm (as in the paper); the evaluations each spent differ (`evals` rows)",
                self.protocol.iters
            ),
        }
    }
}

/// Evaluations SABO spends in `iters` iterations with population `pop`
/// (one run on F1 of dimension `dim`; the count does not depend on the
/// function).
///
/// # Errors
/// Optimizer errors.
pub fn sabo_evaluations(pop: usize, iters: usize, dim: usize) -> Result<u64> {
    let bench = Benchmark::new(BenchFn::F1, dim).map_err(|e| ExpError::Invalid {
        name: "dim",
        reason: e.to_string(),
    })?;
    let opt = AlgoSpec::Sabo.build(pop, EvalMode::Faithful)?;
    let r = opt.run(
        &bench,
        &bench.bounds(),
        Budget::iterations(iters),
        0,
        &mut NoObserver,
    )?;
    Ok(r.evaluations)
}

/// The records of a study, grouped by cell.
#[derive(Debug, Clone)]
pub struct Table2Results {
    /// Records by (function, algorithm), runs in order.
    pub cells: BTreeMap<(BenchFn, AlgoSpec), Vec<BenchRecord>>,
}

impl Table2Results {
    fn new(study: &Table2Study, records: Vec<BenchRecord>) -> Self {
        let mut cells: BTreeMap<(BenchFn, AlgoSpec), Vec<BenchRecord>> = BTreeMap::new();
        for job in study.jobs() {
            cells.entry((job.spec.func, job.spec.algo)).or_default();
        }
        // `records` come in job order, which is run order within a cell.
        for (job, r) in study.jobs().iter().zip(records) {
            if let Some(v) = cells.get_mut(&(job.spec.func, job.spec.algo)) {
                v.push(r);
            }
        }
        Self { cells }
    }

    /// The runs of one cell.
    pub fn cell(&self, f: BenchFn, a: AlgoSpec) -> &[BenchRecord] {
        self.cells.get(&(f, a)).map_or(&[], Vec::as_slice)
    }

    /// Final errors of one cell.
    pub fn errors(&self, f: BenchFn, a: AlgoSpec) -> Vec<f64> {
        self.cell(f, a).iter().map(|r| r.error).collect()
    }
}

/// The rendered table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table2Output {
    /// Markdown document.
    pub markdown: String,
    /// CSV of the same grid.
    pub csv: String,
}

/// Render Table 2 (deterministic: no wall times).
pub fn render_table2(
    study: &Table2Study,
    res: &Table2Results,
    paper: Option<&PaperTable>,
) -> Table2Output {
    let p = &study.protocol;
    let paper_col = |a: AlgoSpec| {
        paper
            .filter(|t| t.has_algo(a.label()))
            .filter(|_| !p.shifted)
    };
    let mut header = vec!["Function".to_string(), "Metric".to_string()];
    for &a in &study.algos {
        header.push(a.label().to_string());
        if paper_col(a).is_some() {
            header.push(format!("{} (paper)", a.label()));
        }
    }
    let mut rows = Vec::new();
    let mut counts: BTreeMap<AlgoSpec, VerdictCounts> = BTreeMap::new();
    let mut means: Vec<Vec<f64>> = Vec::new();
    let mut paper_means: Vec<Vec<f64>> = Vec::new();
    for &f in &study.fns {
        let fname = f.to_string();
        let sums: Vec<_> = study
            .algos
            .iter()
            .map(|&a| summary(&res.errors(f, a)))
            .collect();
        means.push(
            sums.iter()
                .map(|s| s.map_or(f64::NAN, |s| s.mean))
                .collect(),
        );
        paper_means.push(
            study
                .algos
                .iter()
                .filter_map(|&a| paper_col(a).and_then(|t| t.get(&fname, "mean", a.label())))
                .collect(),
        );
        for (mi, metric) in ["mean", "std", "best", "worst"].into_iter().enumerate() {
            let mut row = vec![
                if mi == 0 {
                    fname.clone()
                } else {
                    String::new()
                },
                metric.into(),
            ];
            for (&a, s) in study.algos.iter().zip(&sums) {
                row.push(s.map_or("—".into(), |s| sci([s.mean, s.std, s.best, s.worst][mi])));
                if let Some(t) = paper_col(a) {
                    row.push(t.get(&fname, metric, a.label()).map_or("—".into(), sci));
                }
            }
            rows.push(row);
        }
        let mut row = vec![String::new(), "evals".into()];
        for &a in &study.algos {
            let ev: Vec<u64> = res.cell(f, a).iter().map(|r| r.evaluations).collect();
            let (lo, hi) = (
                ev.iter().copied().min().unwrap_or(0),
                ev.iter().copied().max().unwrap_or(0),
            );
            row.push(if lo == hi {
                lo.to_string()
            } else {
                format!("{lo}–{hi}")
            });
            if paper_col(a).is_some() {
                row.push("—".into());
            }
        }
        rows.push(row);
        if let Some(r) = study.reference {
            let refe = res.errors(f, r);
            let mut row = vec![String::new(), format!("p vs {}", r.label())];
            for &a in &study.algos {
                if a == r {
                    row.push("—".into());
                } else {
                    match verdict(&refe, &res.errors(f, a), ALPHA) {
                        Some((rs, v)) => {
                            counts.entry(a).or_default().add(v);
                            row.push(format!("{} ({})", sci(rs.p), v.symbol()));
                        }
                        None => row.push("—".into()),
                    }
                }
                if paper_col(a).is_some() {
                    row.push("—".into());
                }
            }
            rows.push(row);
        }
    }
    if let Some(r) = study.reference {
        let mut row = vec![format!("+/=/− vs {}", r.label()), String::new()];
        for &a in &study.algos {
            row.push(if a == r {
                "—".into()
            } else {
                counts.get(&a).copied().unwrap_or_default().to_string()
            });
            if paper_col(a).is_some() {
                row.push("—".into());
            }
        }
        rows.push(row);
    }
    let fr = friedman(&means);
    let paper_algos: Vec<AlgoSpec> = study
        .algos
        .iter()
        .copied()
        .filter(|&a| paper_col(a).is_some())
        .collect();
    let pfr = if paper_algos.len() >= 2 && paper_means.iter().all(|r| r.len() == paper_algos.len())
    {
        friedman(&paper_means)
    } else {
        None
    };
    let mut row = vec!["Friedman mean rank".to_string(), String::new()];
    for (i, &a) in study.algos.iter().enumerate() {
        row.push(
            fr.as_ref()
                .map_or("—".into(), |f| format!("{:.3}", f.mean_ranks[i])),
        );
        if paper_col(a).is_some() {
            let j = paper_algos.iter().position(|&b| b == a);
            row.push(match (&pfr, j) {
                (Some(f), Some(j)) => format!("{:.3}", f.mean_ranks[j]),
                _ => "—".into(),
            });
        }
    }
    rows.push(row);
    let grid = Grid { header, rows };

    let mut md = String::new();
    md.push_str(&format!(
        "# Table 2{}: optimisation results on the benchmark functions\n\n",
        match (p.shifted, p.equal_evals) {
            (false, false) => String::new(),
            (true, false) => " (shifted functions)".into(),
            (false, true) => " (equal evaluation budget)".into(),
            (true, true) => " (shifted functions, equal evaluation budget)".into(),
        }
    ));
    md.push_str(&format!(
        "Protocol: {} independent runs per algorithm and function, population {}, D = {} \
         (our assumption: the paper does not state the dimension), {} functions, base seed {}.\n\n",
        p.runs,
        p.pop,
        p.dim,
        if p.shifted {
            format!(
                "shifted (optimum moved uniformly within ±{}% of the range per coordinate, the same shift for every algorithm in a run)",
                p.shift_fraction * 100.0
            )
        } else {
            "centred (Table 1)".into()
        },
        p.seed
    ));
    md.push_str(&format!("Budget: {}.\n\n", study.budget_text()));
    let overridden: Vec<String> = study
        .algos
        .iter()
        .filter(|a| pop_for(p.pop, &p.pop_by_algo, a.cli_name()) != p.pop)
        .map(|a| {
            let n = pop_for(p.pop, &p.pop_by_algo, a.cli_name());
            if n == 0 {
                format!("{} uses its default population", a.label())
            } else {
                format!("{} uses population {n}", a.label())
            }
        })
        .collect();
    if !overridden.is_empty() {
        md.push_str(&format!("Populations: {}.\n\n", overridden.join("; ")));
    }
    md.push_str(
        "Values: error f(x_best) − f_min of each run's best point; `std` is the sample standard \
         deviation (n − 1, computed without underflow); `evals`: objective evaluations spent per run.\n",
    );
    if paper.is_some() && !p.shifted {
        md.push_str(
            "\"(paper)\" columns: the published Table 2, transcribed in `fixtures/paper/table2.csv`.\n",
        );
    }
    if let Some(r) = study.reference {
        md.push_str(&format!(
            "`p vs {0}`: two-sided Wilcoxon rank-sum p-value over the runs (Mann–Whitney U, normal \
             approximation with tie and continuity corrections, as `scipy.stats.mannwhitneyu(method=\"asymptotic\")`); \
             `+` / `=` / `−`: {0} significantly better / no significant difference / significantly worse at α = {ALPHA}.\n",
            r.label()
        ));
    }
    md.push_str(
        "Friedman mean rank: algorithms ranked on each function by mean error (ties share the average rank; 1 = best), averaged over the functions",
    );
    match &fr {
        Some(f) if f.statistic.is_finite() => md.push_str(&format!(
            "; Friedman χ² = {:.3}, df = {}, p = {}",
            f.statistic,
            f.df,
            sci(f.p)
        )),
        _ => md.push_str("; the Friedman test is undefined (every function tied)"),
    }
    if let Some(f) = &pfr
        && f.statistic.is_finite()
    {
        md.push_str(&format!(
            " (from the paper's means: χ² = {:.3}, p = {})",
            f.statistic,
            sci(f.p)
        ));
    }
    md.push_str(".\n\n");
    md.push_str(&grid.markdown());
    Table2Output {
        markdown: md,
        csv: grid.csv(),
    }
}

/// Per-algorithm timing of a study (`timing*.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Study name.
    pub study: String,
    /// Rayon threads of this invocation.
    pub threads: usize,
    /// Wall time of this invocation's runs, seconds.
    pub elapsed_s: f64,
    /// Runs executed in this invocation (the rest were recorded before).
    pub runs_executed: usize,
    /// Per algorithm, from the per-run wall times of all recorded runs.
    pub per_algorithm: Vec<AlgoTiming>,
    /// Note on how to read the numbers.
    pub note: String,
}

/// One algorithm's timing.
#[derive(Debug, Clone, Serialize)]
pub struct AlgoTiming {
    /// Algorithm label.
    pub algorithm: String,
    /// Runs.
    pub runs: usize,
    /// Sum of the runs' wall times, seconds (each run is on one thread).
    pub wall_s: f64,
    /// Objective evaluations of all runs.
    pub evaluations: u64,
    /// `evaluations / wall_s`.
    pub evals_per_s: f64,
}

/// Collect the timing of a study.
pub fn timing(study: &Table2Study, res: &Table2Results, stats: &RunStats) -> Timing {
    let per_algorithm = study
        .algos
        .iter()
        .map(|&a| {
            let recs: Vec<&BenchRecord> = study
                .fns
                .iter()
                .flat_map(|&f| res.cell(f, a).iter())
                .collect();
            let wall_s: f64 = recs.iter().map(|r| r.wall_s).sum();
            let evaluations: u64 = recs.iter().map(|r| r.evaluations).sum();
            AlgoTiming {
                algorithm: a.label().into(),
                runs: recs.len(),
                wall_s,
                evaluations,
                evals_per_s: if wall_s > 0.0 {
                    evaluations as f64 / wall_s
                } else {
                    0.0
                },
            }
        })
        .collect();
    Timing {
        study: study.study(),
        threads: rayon::current_num_threads(),
        elapsed_s: stats.wall_s,
        runs_executed: stats.executed,
        per_algorithm,
        note:
            "wall_s sums the wall time of each run (runs execute in parallel, one per thread, so \
               the sum exceeds the elapsed time); runs recorded by earlier invocations keep the \
               times measured then"
                .into(),
    }
}

/// Paths written by [`write_outputs`].
#[derive(Debug, Clone)]
pub struct Table2Paths {
    /// `<study>.md`.
    pub markdown: PathBuf,
    /// `<study>.csv`.
    pub csv: PathBuf,
    /// `timing<variant>.json`.
    pub timing: PathBuf,
    /// `fig5<variant>.svg` and `.png`.
    pub figures: Vec<PathBuf>,
}

/// Write the table, the timing and the figure of a study under `out`.
///
/// # Errors
/// I/O and plotting errors.
pub fn write_outputs(
    study: &Table2Study,
    res: &Table2Results,
    stats: &RunStats,
    paper: Option<&PaperTable>,
    out: &Path,
) -> Result<Table2Paths> {
    let t = render_table2(study, res, paper);
    let name = study.study();
    let markdown = out.join(format!("{name}.md"));
    let csv = out.join(format!("{name}.csv"));
    write_atomic(&markdown, t.markdown.as_bytes())?;
    write_atomic(&csv, t.csv.as_bytes())?;
    let timing_path = out.join(format!("timing{}.json", study.variant_suffix()));
    write_atomic(
        &timing_path,
        serde_json::to_string_pretty(&timing(study, res, stats))?.as_bytes(),
    )?;
    let figures = crate::fig5::write_fig5(study, res, out)?;
    Ok(Table2Paths {
        markdown,
        csv,
        timing: timing_path,
        figures,
    })
}
