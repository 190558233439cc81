//! The centre-bias audit (Kudela 2022): every algorithm on F1–F8 with the
//! optimum at its usual place ("centred") and shifted uniformly within
//! ±`shift_fraction` of each coordinate's range, at one fixed evaluation
//! budget. Per function and algorithm: geometric means of the final errors
//! `f − f_min` (floored at `error_floor`, 1e-300 by default, so that exact
//! zeros have a logarithm) in both variants and their ratio
//! shifted / centred; a ratio above `threshold` (10) flags the algorithm as
//! centre-biased on that function. The same is reported a second time
//! with errors floored at `target_floor` (COCO's 1e-8 target precision):
//! at the 1e-300 floor two solved results (1e-20 centred, 1e-15 shifted)
//! give a ratio of 1e5 and a flag, at 1e-8 both count as solved.
//!
//! The shift of run `r` of a function is the same for every algorithm
//! ([`crate::seed::stream_seed`]). Outputs: `<out>/bias.md`,
//! `<out>/bias.csv`, raw runs in `<out>/raw/bias.jsonl`.

use crate::bench::{BenchRecord, BenchTask, parse_algos, parse_fns};
use crate::error::Result;
use crate::format::sci;
use crate::protocol::{BiasProtocol, pop_for};
use crate::report::{Grid, write_atomic};
use crate::runner::{Job, RunOptions, RunStats, run_study};
use crate::stats::geometric_mean_floored;
use dgmn_benchfns::BenchFn;
use dgmn_optim::Budget;
use dgmn_optim::algorithms::AlgoSpec;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A validated bias study.
#[derive(Debug, Clone)]
pub struct BiasStudy {
    /// The protocol.
    pub protocol: BiasProtocol,
    /// Algorithms.
    pub algos: Vec<AlgoSpec>,
    /// Functions.
    pub fns: Vec<BenchFn>,
}

/// One row of the audit.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasRow {
    /// Function.
    pub func: BenchFn,
    /// Algorithm.
    pub algo: AlgoSpec,
    /// Geometric mean error, centred.
    pub gm_centred: f64,
    /// Geometric mean error, shifted.
    pub gm_shifted: f64,
    /// `gm_shifted / gm_centred`.
    pub ratio: f64,
    /// `ratio > threshold`.
    pub biased: bool,
    /// `ratio` with errors floored at the protocol's `target_floor` (1e-8).
    pub ratio_target: f64,
    /// `ratio_target > threshold`.
    pub biased_target: bool,
    /// Median evaluations spent per run (both variants).
    pub evals: u64,
}

impl BiasStudy {
    /// Validate and parse.
    ///
    /// # Errors
    /// [`crate::ExpError::Invalid`], [`crate::ExpError::UnknownName`].
    pub fn new(protocol: BiasProtocol) -> Result<Self> {
        protocol.validate()?;
        let algos = parse_algos(&protocol.algos)?;
        let fns = parse_fns(&protocol.fns)?;
        Ok(Self {
            protocol,
            algos,
            fns,
        })
    }

    /// Raw-results file under `out`.
    pub fn raw_path(&self, out: &Path) -> PathBuf {
        out.join("raw").join("bias.jsonl")
    }

    /// Every run: function × algorithm × {centred, shifted} × run.
    pub fn jobs(&self) -> Vec<Job<BenchTask>> {
        let p = &self.protocol;
        let mut jobs = Vec::new();
        for &func in &self.fns {
            for &algo in &self.algos {
                for shift in [None, Some(p.shift_fraction)] {
                    for run in 0..p.runs {
                        let task = BenchTask {
                            study: "bias".into(),
                            algo,
                            func,
                            dim: p.dim,
                            pop: pop_for(p.pop, &p.pop_by_algo, algo.cli_name()),
                            budget: Budget::evaluations(p.max_evals),
                            run,
                            base_seed: p.seed,
                            shift_fraction: shift,
                            keep_history: false,
                        };
                        jobs.push(Job {
                            key: task.key(),
                            spec: task,
                        });
                    }
                }
            }
        }
        jobs
    }

    /// Run what is missing and compute the rows.
    ///
    /// # Errors
    /// As [`run_study`].
    pub fn run(&self, out: &Path, opts: RunOptions<'_>) -> Result<(Vec<BiasRow>, RunStats)> {
        let jobs = self.jobs();
        let (records, stats) = run_study(&self.raw_path(out), &jobs, opts, |j| j.spec.run())?;
        Ok((self.rows(&jobs, &records), stats))
    }

    /// The audit rows from the records of [`BiasStudy::jobs`] (same order).
    pub fn rows(&self, jobs: &[Job<BenchTask>], records: &[BenchRecord]) -> Vec<BiasRow> {
        let mut cells: BTreeMap<(BenchFn, AlgoSpec, bool), Vec<&BenchRecord>> = BTreeMap::new();
        for (j, r) in jobs.iter().zip(records) {
            cells
                .entry((j.spec.func, j.spec.algo, j.spec.shift_fraction.is_some()))
                .or_default()
                .push(r);
        }
        let p = &self.protocol;
        let mut rows = Vec::new();
        for &func in &self.fns {
            for &algo in &self.algos {
                let get = |shifted: bool, floor: f64| -> (f64, Vec<u64>) {
                    let recs = cells
                        .get(&(func, algo, shifted))
                        .map_or(&[][..], Vec::as_slice);
                    let errs: Vec<f64> = recs.iter().map(|r| r.error).collect();
                    (
                        geometric_mean_floored(&errs, floor).unwrap_or(f64::NAN),
                        recs.iter().map(|r| r.evaluations).collect(),
                    )
                };
                let (gm_centred, mut ev) = get(false, p.error_floor);
                let (gm_shifted, ev2) = get(true, p.error_floor);
                ev.extend(ev2);
                ev.sort_unstable();
                let ratio = gm_shifted / gm_centred;
                let ratio_target = get(true, p.target_floor).0 / get(false, p.target_floor).0;
                rows.push(BiasRow {
                    func,
                    algo,
                    gm_centred,
                    gm_shifted,
                    ratio,
                    biased: ratio > p.threshold,
                    ratio_target,
                    biased_target: ratio_target > p.threshold,
                    evals: ev.get(ev.len() / 2).copied().unwrap_or(0),
                });
            }
        }
        rows
    }
}

/// Render `bias.md` and `bias.csv` (deterministic).
pub fn render_bias(study: &BiasStudy, rows: &[BiasRow]) -> (String, String) {
    let p = &study.protocol;
    let at = format!("at {}", sci(p.target_floor));
    let header: Vec<String> = vec![
        "Function".into(),
        "Algorithm".into(),
        "GM error centred".into(),
        "GM error shifted".into(),
        "ratio shifted/centred".into(),
        "centre-biased".into(),
        format!("ratio {at}"),
        format!("centre-biased {at}"),
        "evals/run".into(),
    ];
    let grid_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.func.to_string(),
                r.algo.label().to_string(),
                sci(r.gm_centred),
                sci(r.gm_shifted),
                sci(r.ratio),
                if r.biased { "yes".into() } else { "no".into() },
                sci(r.ratio_target),
                if r.biased_target {
                    "yes".into()
                } else {
                    "no".into()
                },
                r.evals.to_string(),
            ]
        })
        .collect();
    let grid = Grid {
        header,
        rows: grid_rows,
    };
    let mut summary = Grid {
        header: vec![
            "Algorithm".into(),
            "functions flagged".into(),
            "flagged on".into(),
            "median ratio".into(),
            format!("functions flagged {at}"),
            format!("flagged on {at}"),
        ],
        rows: Vec::new(),
    };
    for &a in &study.algos {
        let mine: Vec<&BiasRow> = rows.iter().filter(|r| r.algo == a).collect();
        let flagged: Vec<String> = mine
            .iter()
            .filter(|r| r.biased)
            .map(|r| r.func.to_string())
            .collect();
        let flagged_target: Vec<String> = mine
            .iter()
            .filter(|r| r.biased_target)
            .map(|r| r.func.to_string())
            .collect();
        let mut ratios: Vec<f64> = mine.iter().map(|r| r.ratio).collect();
        ratios.sort_by(f64::total_cmp);
        let med = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
        summary.rows.push(vec![
            a.label().into(),
            format!("{} of {}", flagged.len(), mine.len()),
            if flagged.is_empty() {
                "—".into()
            } else {
                flagged.join(", ")
            },
            sci(med),
            format!("{} of {}", flagged_target.len(), mine.len()),
            if flagged_target.is_empty() {
                "—".into()
            } else {
                flagged_target.join(", ")
            },
        ]);
    }
    let mut md = String::new();
    md.push_str("# Centre-bias audit\n\n");
    md.push_str(&format!(
        "Protocol (after Kudela, Nature Machine Intelligence 4:1238, 2022): {} runs per algorithm, \
         function and variant, D = {}, a fixed budget of {} objective evaluations per run, \
         population {} (CMA-ES and L-SHADE: see the protocol's `pop_by_algo`; 0 = their defaults), \
         base seed {}. \"Centred\": the functions of Table 1 (optimum at the centre of the box; F8 at −1). \
         \"Shifted\": the optimum moved uniformly within ±{}% of the range per coordinate \
         (seeded; the same shift for every algorithm in a run).\n\n",
        p.runs,
        p.dim,
        p.max_evals,
        p.pop,
        p.seed,
        p.shift_fraction * 100.0
    ));
    md.push_str(&format!(
        "GM error: geometric mean over the runs of the final error f − f_min, each floored at {} \
         (so exact zeros have a logarithm; a GM of {} means every run reached the floor). \
         An algorithm is flagged centre-biased on a function where GM(shifted) / GM(centred) > {}. \
         The columns \"{at}\" repeat the test with every error floored at {} (COCO's target \
         precision): there a run below it counts as solved, so that two solved results (1e-20 \
         centred, 1e-15 shifted) are not read as bias.\n\n",
        sci(p.error_floor),
        sci(p.error_floor),
        p.threshold,
        sci(p.target_floor),
    ));
    md.push_str("## Summary\n\n");
    md.push_str(&summary.markdown());
    md.push_str("\n## Per function\n\n");
    md.push_str(&grid.markdown());
    (md, grid.csv())
}

/// Write `bias.md` and `bias.csv` under `out`; returns their paths.
///
/// # Errors
/// I/O errors.
pub fn write_bias(study: &BiasStudy, rows: &[BiasRow], out: &Path) -> Result<(PathBuf, PathBuf)> {
    let (md, csv) = render_bias(study, rows);
    let mdp = out.join("bias.md");
    let csvp = out.join("bias.csv");
    write_atomic(&mdp, md.as_bytes())?;
    write_atomic(&csvp, csv.as_bytes())?;
    Ok((mdp, csvp))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::BiasProtocol;

    /// Two solved results, 1e-20 centred and 1e-15 shifted: a flag at the
    /// 1e-300 floor, none at COCO's 1e-8.
    #[test]
    fn solved_results_are_not_bias_at_the_target_floor() {
        let mut p = BiasProtocol::kudela().quick();
        p.runs = 1;
        p.algos = vec!["sabo".into()];
        p.fns = vec!["F1".into()];
        let study = BiasStudy::new(p).unwrap();
        let jobs = study.jobs();
        assert_eq!(jobs.len(), 2);
        let records: Vec<BenchRecord> = jobs
            .iter()
            .map(|j| BenchRecord {
                key: j.key.clone(),
                algo: "sabo".into(),
                function: "F1".into(),
                run: 0,
                seed: 0,
                shift_seed: None,
                best_f: 0.0,
                f_min: 0.0,
                error: if j.spec.shift_fraction.is_some() {
                    1e-15
                } else {
                    1e-20
                },
                evaluations: 10,
                iterations: 1,
                wall_s: 0.0,
                history: vec![],
                history_evals: vec![],
            })
            .collect();
        let rows = study.rows(&jobs, &records);
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert!((r.ratio / 1e5 - 1.0).abs() < 1e-9 && r.biased, "{r:?}");
        assert!(
            (r.ratio_target - 1.0).abs() < 1e-12 && !r.biased_target,
            "{r:?}"
        );
    }
}
