//! The recovery study: on the fixtures with hidden parameters, how well
//! does each metric (and each algorithm) let the optimizer recover the
//! truth — judged on what the images can tell apart, not only on raw
//! parameters.
//!
//! Per fit it records (a) the fitted score beside the **floor**: the score
//! of the true parameters rendered with another noise seed (no honest fit
//! beats it by much); (b) the distance between the true and fitted
//! **composite PSFs** (L1 of the centred kernels, 0…2) and the RMSE between
//! the **noise-free renders** of truth and fit (gray levels of 255); (c) the
//! per-parameter errors in the normalised box and the error of the Airy
//! radius in pixels, `0.61 λ/(NA·k_s)`, the identifiable combination of NA
//! and k_s; and where the fitted point lands in the box (mean coordinate,
//! share of coordinates within 5 of a face). A separate profile measures
//! the score along `NA·k_s = const` through the truth (the degeneracy).

use crate::droplets::fixtures::{HiddenParams, read_hidden};
use crate::droplets::inputs::{self, fit_err};
use crate::droplets::study::{DropletProtocol, ImageSet, parse_algo};
use crate::runner::{Job, RunOptions, RunStats, run_study};
use crate::seed::{run_seed, stream_seed};
use crate::stats::summary;
use crate::store::Keyed;
use crate::{ExpError, Result};
use dgmn_degrade::{DgmnParams, Model, ParamSpace};
use dgmn_fit::FitProblem;
use dgmn_optics::Kernel;
use dgmn_optim::NoObserver;
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Wavelength used for the Airy radius (the renderer's default).
const LAMBDA_UM: f64 = dgmn_optics::DEFAULT_WAVELENGTH_UM;

/// One recovery run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RecoveryRecord {
    /// Run key.
    pub key: String,
    /// Fixture name.
    pub fixture: String,
    /// Region of the truth in the box.
    pub region: String,
    /// Metric.
    pub metric: String,
    /// Algorithm label.
    pub algo: String,
    /// Run index.
    pub run: usize,
    /// Fitted score.
    pub score: f64,
    /// The truth rendered with another noise seed, scored.
    pub floor: f64,
    /// The truth rendered with the fit's own noise seed, scored.
    pub truth_same_noise: f64,
    /// L1 distance of the composite PSFs (0 = identical, 2 = disjoint).
    pub psf_l1: f64,
    /// RMSE of the noise-free renders, gray levels (0–255).
    pub render_rmse: f64,
    /// Fitted point (normalised).
    pub x_fit: Vec<f64>,
    /// True point (normalised).
    pub x_true: Vec<f64>,
    /// Airy radius (px) of the truth.
    pub airy_true_px: f64,
    /// Airy radius (px) of the fit.
    pub airy_fit_px: f64,
    /// Evaluations.
    pub evaluations: u64,
    /// Wall time, s.
    pub wall_s: f64,
}

impl Keyed for RecoveryRecord {
    fn key(&self) -> &str {
        &self.key
    }
}

#[derive(Debug, Clone)]
struct RecSpec {
    image: usize,
    metric: String,
    algo: dgmn_optim::algorithms::AlgoSpec,
    run: usize,
}

/// L1 distance between two kernels, centred on a common grid.
pub fn psf_l1(a: &Kernel, b: &Kernel) -> f64 {
    let (a, b) = (a.array(), b.array());
    let n = a.nrows().max(b.nrows()).max(a.ncols()).max(b.ncols());
    let place = |k: &Array2<f64>| {
        let mut g = Array2::<f64>::zeros((n, n));
        let (oy, ox) = ((n - k.nrows()) / 2, (n - k.ncols()) / 2);
        for ((i, j), &v) in k.indexed_iter() {
            g[[i + oy, j + ox]] = v;
        }
        g
    };
    let (ga, gb) = (place(a), place(b));
    ga.iter().zip(gb.iter()).map(|(x, y)| (x - y).abs()).sum()
}

fn rmse255(a: &Array2<f32>, b: &Array2<f32>) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b.iter())
        .map(|(x, y)| ((x - y) as f64).powi(2))
        .sum();
    255.0 * (s / a.len() as f64).sqrt()
}

fn inv(e: impl std::fmt::Display) -> ExpError {
    ExpError::Invalid {
        name: "recovery",
        reason: e.to_string(),
    }
}

/// What the recovery study produced.
#[derive(Debug, Clone)]
pub struct RecoveryOutput {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Markdown report.
    pub markdown: String,
    /// The metric that recovered best (lowest median noise-free render RMSE).
    pub best_metric: String,
    /// The algorithm that recovered best with that metric.
    pub best_algo: String,
    /// Runner statistics.
    pub stats: RunStats,
}

/// Run the recovery study on the fixtures of `set` (which must have
/// `hidden_params.toml`).
///
/// # Errors
/// Not a fixture set, run or I/O failures.
pub fn recovery(
    set: &ImageSet,
    proto: &DropletProtocol,
    results: &Path,
    opts: RunOptions<'_>,
) -> Result<RecoveryOutput> {
    if !set.is_fixture {
        return Err(ExpError::Invalid {
            name: "recovery",
            reason: format!(
                "{} has no hidden_params.toml: the recovery study needs the synthetic fixtures",
                set.dir.display()
            ),
        });
    }
    let hidden: HiddenParams = read_hidden(&set.dir.join("hidden_params.toml"))?;
    let truth_of = |name: &str| hidden.fixture.iter().find(|f| f.name == name);
    let mode = proto.eval_mode()?;
    let mut jobs = Vec::new();
    for (image, case) in set.images.iter().enumerate() {
        if truth_of(&case.name).is_none() {
            continue;
        }
        for metric in &proto.recovery_metrics {
            for a in &proto.recovery_algos {
                let algo = parse_algo(a)?;
                for run in 0..proto.recovery_seeds {
                    // The render revision as in `study::run_key`.
                    let key = format!(
                        "g{}|recovery|{}|{}|{}|{}x{}|{}|b{}|r{}",
                        dgmn_degrade::RENDER_REVISION,
                        case.name,
                        metric,
                        algo.run_key(),
                        proto.agents,
                        proto.iters,
                        proto.mode,
                        proto.base_seed,
                        run
                    );
                    jobs.push(Job {
                        key,
                        spec: RecSpec {
                            image,
                            metric: metric.clone(),
                            algo,
                            run,
                        },
                    });
                }
            }
        }
    }
    let raw = results.join("droplets").join("recovery_raw.jsonl");
    let ranges = set
        .images
        .first()
        .map_or_else(dgmn_degrade::ParamRanges::table3, |c| c.ranges);
    let space = ParamSpace::new(Model::Dgmn, ranges).map_err(inv)?;
    let (records, stats) = run_study(&raw, &jobs, opts, |job| {
        let s = &job.spec;
        let case = &set.images[s.image];
        let t = truth_of(&case.name).ok_or_else(|| inv("fixture without truth"))?;
        let ns = stream_seed(proto.base_seed, "noise", &case.name, s.run);
        let problem: FitProblem = inputs::prepare(
            &case.inputs,
            Model::Dgmn,
            &case.ranges,
            &s.metric,
            None,
            ns,
            case.noise,
        )?;
        let seed = run_seed(
            proto.base_seed,
            s.algo.cli_name(),
            &format!("recovery|{}|{}", case.name, s.metric),
            s.run,
        );
        let r = dgmn_fit::fit(
            &problem,
            s.algo,
            proto.agents,
            proto.iters,
            seed,
            mode,
            &mut NoObserver,
        )
        .map_err(fit_err)?;
        let truth: DgmnParams = t.params;
        let floor_img = problem
            .render_seeded(&truth, Some(ns ^ 0x00F1_00F1_00F1_00F1))
            .map_err(fit_err)?;
        let floor = problem.distance(&floor_img).map_err(fit_err)?;
        let truth_same_noise = problem.score(&truth).map_err(fit_err)?;
        let psf_t = problem.psf(&truth).map_err(fit_err)?;
        let psf_f = problem.psf(&r.params).map_err(fit_err)?;
        let clean_t = problem.render_seeded(&truth, None).map_err(fit_err)?;
        let clean_f = problem.render_seeded(&r.params, None).map_err(fit_err)?;
        Ok(RecoveryRecord {
            key: job.key.clone(),
            fixture: case.name.clone(),
            region: t.region.clone(),
            metric: s.metric.clone(),
            algo: s.algo.label().into(),
            run: s.run,
            score: r.score,
            floor,
            truth_same_noise,
            psf_l1: psf_l1(&psf_t, &psf_f),
            render_rmse: rmse255(&clean_t, &clean_f),
            x_fit: r.x.clone(),
            x_true: space.encode(&truth),
            airy_true_px: truth.airy_radius_px(LAMBDA_UM),
            airy_fit_px: r.params.airy_radius_px(LAMBDA_UM),
            evaluations: r.evaluations,
            wall_s: r.wall_s,
        })
    })?;
    report(set, proto, &hidden, &records, results, stats)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Score along `NA·k_s = const` through the truth of one fixture, against
/// moving NA alone (k_s fixed): `(na, score on the curve, score with k_s fixed)`.
///
/// # Errors
/// Rendering failures.
pub fn degeneracy_profile(
    problem: &FitProblem,
    truth: &DgmnParams,
    na_range: [f64; 2],
    ks_range: [f64; 2],
    steps: usize,
) -> Result<Vec<(f64, Option<f64>, f64)>> {
    let c = truth.na * truth.ks;
    let mut out = Vec::new();
    for i in 0..steps {
        let na = na_range[0] + (na_range[1] - na_range[0]) * i as f64 / (steps - 1).max(1) as f64;
        let ks = c / na;
        let on_curve = if ks >= ks_range[0] && ks <= ks_range[1] {
            let p = DgmnParams { na, ks, ..*truth };
            Some(problem.score(&p).map_err(fit_err)?)
        } else {
            None
        };
        let p = DgmnParams { na, ..*truth };
        let off = problem.score(&p).map_err(fit_err)?;
        out.push((na, on_curve, off));
    }
    Ok(out)
}

fn report(
    set: &ImageSet,
    proto: &DropletProtocol,
    hidden: &HiddenParams,
    records: &[RecoveryRecord],
    results: &Path,
    stats: RunStats,
) -> Result<RecoveryOutput> {
    let names = ["na", "kd", "ks", "gk", "gs", "kv", "theta"];
    let mut md = String::from("# Recovery of hidden DGMN parameters\n\n");
    let _ = writeln!(
        md,
        "{}\nProtocol: {} agents × {} iterations, {} runs per cell, mode `{}`. The truths lie near the lower corner (X1–X3), the middle (X4–X6) and the upper corner (X7–X9) of the box; the fixtures add uneven backlight, sensor gain/offset and (X2, X4, X6, X8) a faint second droplet, which DGMN does not model.\n",
        set.describe(),
        proto.agents,
        proto.iters,
        proto.recovery_seeds,
        proto.mode
    );
    let _ = writeln!(
        md,
        "Columns: `score/floor` = fitted score ÷ score of the truth re-rendered with another noise seed (< 1: the fit matches the image better than the truth itself does — overfitting noise and unmodelled effects); `PSF L1` = L1 distance of composite PSFs (0…2); `render RMSE` = RMSE of the noise-free renders of truth and fit (gray levels /255); `|Δx|` = mean absolute error in the normalised box (0–100) over the 7 coordinates; `Airy err` = relative error of the Airy radius 0.61λ/(NA·k_s) in px; `mean x` = mean fitted coordinate; `faces` = share of fitted coordinates within 5 of a face of the box. Medians over fixtures and runs.\n"
    );
    let mut groups: BTreeMap<(String, String), Vec<&RecoveryRecord>> = BTreeMap::new();
    for r in records {
        groups
            .entry((r.metric.clone(), r.algo.clone()))
            .or_default()
            .push(r);
    }
    let _ = writeln!(
        md,
        "| metric | algorithm | runs | score/floor | PSF L1 | render RMSE | |Δx| | Airy err | mean x | faces |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut by_metric: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut best: Option<(f64, String, String)> = None;
    let mut csv = String::from(
        "fixture,region,metric,algo,run,score,floor,truth_same_noise,psf_l1,render_rmse,airy_true_px,airy_fit_px,evaluations",
    );
    for n in names {
        let _ = write!(csv, ",x_true_{n},x_fit_{n}");
    }
    csv.push('\n');
    for r in records {
        let _ = write!(
            csv,
            "{},{},{},{},{},{:.6},{:.6},{:.6},{:.5},{:.4},{:.4},{:.4},{}",
            r.fixture,
            r.region,
            r.metric,
            r.algo,
            r.run,
            r.score,
            r.floor,
            r.truth_same_noise,
            r.psf_l1,
            r.render_rmse,
            r.airy_true_px,
            r.airy_fit_px,
            r.evaluations
        );
        for i in 0..r.x_true.len() {
            let _ = write!(csv, ",{:.3},{:.3}", r.x_true[i], r.x_fit[i]);
        }
        csv.push('\n');
    }
    for ((metric, algo), rs) in &groups {
        let mut ratio: Vec<f64> = rs.iter().map(|r| r.score / r.floor.max(1e-12)).collect();
        let mut psf: Vec<f64> = rs.iter().map(|r| r.psf_l1).collect();
        let mut rm: Vec<f64> = rs.iter().map(|r| r.render_rmse).collect();
        let mut dx: Vec<f64> = rs
            .iter()
            .map(|r| {
                r.x_fit
                    .iter()
                    .zip(&r.x_true)
                    .map(|(a, b)| (a - b).abs())
                    .sum::<f64>()
                    / r.x_true.len() as f64
            })
            .collect();
        let mut airy: Vec<f64> = rs
            .iter()
            .map(|r| (r.airy_fit_px - r.airy_true_px).abs() / r.airy_true_px)
            .collect();
        let mut mx: Vec<f64> = rs
            .iter()
            .map(|r| r.x_fit.iter().sum::<f64>() / r.x_fit.len() as f64)
            .collect();
        let faces: f64 = rs
            .iter()
            .map(|r| {
                r.x_fit
                    .iter()
                    .filter(|&&v| !(5.0..=95.0).contains(&v))
                    .count() as f64
            })
            .sum::<f64>()
            / rs.iter()
                .map(|r| r.x_fit.len() as f64)
                .sum::<f64>()
                .max(1.0);
        let rmed = median(&mut rm.clone());
        by_metric
            .entry(metric.clone())
            .or_default()
            .extend(rm.iter());
        let _ = writeln!(
            md,
            "| {metric} | {algo} | {} | {:.3} | {:.3} | {:.2} | {:.1} | {:.2} | {:.1} | {:.0} % |",
            rs.len(),
            median(&mut ratio),
            median(&mut psf),
            median(&mut rm),
            median(&mut dx),
            median(&mut airy),
            median(&mut mx),
            100.0 * faces
        );
        if best.as_ref().is_none_or(|b| rmed < b.0) {
            best = Some((rmed, metric.clone(), algo.clone()));
        }
    }
    let _ = writeln!(
        md,
        "\n## Per metric (all algorithms)\n\n| metric | median render RMSE | mean | std |\n|---|---|---|---|"
    );
    let mut best_metric = (f64::INFINITY, String::new());
    for (m, v) in &by_metric {
        let s = summary(v);
        let med = median(&mut v.clone());
        if med < best_metric.0 {
            best_metric = (med, m.clone());
        }
        let _ = writeln!(
            md,
            "| {m} | {med:.2} | {:.2} | {:.2} |",
            s.map_or(f64::NAN, |s| s.mean),
            s.map_or(f64::NAN, |s| s.std)
        );
    }
    let best_algo = best
        .as_ref()
        .filter(|b| b.1 == best_metric.1)
        .map(|b| b.2.clone())
        .unwrap_or_else(|| {
            groups
                .iter()
                .filter(|((m, _), _)| *m == best_metric.1)
                .map(|((_, a), rs)| {
                    (
                        median(&mut rs.iter().map(|r| r.render_rmse).collect::<Vec<_>>()),
                        a.clone(),
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|x| x.1)
                .unwrap_or_default()
        });
    // per region, per algorithm: where do fits land?
    let _ = writeln!(
        md,
        "\n## Where the fits land, by region of the truth (metric `{}`)\n\n| algorithm | region | mean true x | mean fitted x | render RMSE | faces |\n|---|---|---|---|---|---|",
        best_metric.1
    );
    let mut reg: BTreeMap<(String, String), Vec<&RecoveryRecord>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.metric == best_metric.1) {
        reg.entry((r.algo.clone(), r.region.clone()))
            .or_default()
            .push(r);
    }
    for ((algo, region), rs) in &reg {
        let mt = rs
            .iter()
            .map(|r| r.x_true.iter().sum::<f64>() / r.x_true.len() as f64)
            .sum::<f64>()
            / rs.len() as f64;
        let mf = rs
            .iter()
            .map(|r| r.x_fit.iter().sum::<f64>() / r.x_fit.len() as f64)
            .sum::<f64>()
            / rs.len() as f64;
        let faces = rs
            .iter()
            .map(|r| {
                r.x_fit
                    .iter()
                    .filter(|&&v| !(5.0..=95.0).contains(&v))
                    .count()
            })
            .sum::<usize>() as f64
            / (rs.len() * 7) as f64;
        let _ = writeln!(
            md,
            "| {algo} | {region} | {mt:.1} | {mf:.1} | {:.2} | {:.0} % |",
            median(&mut rs.iter().map(|r| r.render_rmse).collect::<Vec<_>>()),
            100.0 * faces
        );
    }
    // per-parameter errors
    let _ = writeln!(
        md,
        "\n## Per-parameter mean absolute error (normalised units, metric `{}`)\n\n| algorithm | {} | Airy radius (rel.) |\n|---|{}---|",
        best_metric.1,
        names.join(" | "),
        "---|".repeat(names.len())
    );
    let mut per_algo: BTreeMap<String, Vec<&RecoveryRecord>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.metric == best_metric.1) {
        per_algo.entry(r.algo.clone()).or_default().push(r);
    }
    for (algo, rs) in &per_algo {
        let errs: Vec<String> = (0..names.len())
            .map(|i| {
                let e = rs
                    .iter()
                    .map(|r| (r.x_fit[i] - r.x_true[i]).abs())
                    .sum::<f64>()
                    / rs.len() as f64;
                format!("{e:.1}")
            })
            .collect();
        let airy = rs
            .iter()
            .map(|r| (r.airy_fit_px - r.airy_true_px).abs() / r.airy_true_px)
            .sum::<f64>()
            / rs.len() as f64;
        let _ = writeln!(md, "| {algo} | {} | {airy:.2} |", errs.join(" | "));
    }
    // degeneracy profile on one middle fixture
    if let Some(case) = set.images.iter().find(|c| {
        hidden
            .fixture
            .iter()
            .any(|f| f.name == c.name && f.region == "middle")
    }) && let Some(t) = hidden.fixture.iter().find(|f| f.name == case.name)
    {
        let ns = stream_seed(proto.base_seed, "noise", &case.name, 0);
        let problem = inputs::prepare(
            &case.inputs,
            Model::Dgmn,
            &case.ranges,
            &best_metric.1,
            None,
            ns,
            case.noise,
        )?;
        let prof = degeneracy_profile(&problem, &t.params, case.ranges.na, case.ranges.ks, 9)?;
        let _ = writeln!(
            md,
            "\n## Degeneracy: score along NA·k_s = const through the truth of {} (metric `{}`)\n\nIn pixel units the Airy pattern depends on NA and k_s only through NA·k_s; on the curve the score should stay flat (up to the sampling of the kernel), while moving NA alone changes it.\n\n| NA | k_s on curve | score on curve | score, k_s fixed |\n|---|---|---|---|",
            case.name, best_metric.1
        );
        let c = t.params.na * t.params.ks;
        for (na, on, off) in prof {
            let _ = writeln!(
                md,
                "| {na:.4} | {:.3} | {} | {off:.5} |",
                c / na,
                on.map_or("(k_s out of range)".into(), |v| format!("{v:.5}"))
            );
        }
    }
    let _ = writeln!(
        md,
        "\n## Verdict\n\nBest recovery (lowest median noise-free render RMSE over all fixtures and algorithms): metric **{}**; with it the best algorithm is **{}**.",
        best_metric.1, best_algo
    );
    // Is the best algorithm's lead significant? Pair the runs by (fixture, run).
    let _ = writeln!(
        md,
        "\nPaired check (render RMSE of each algorithm against {best_algo}'s, metric `{}`, pairs = same fixture and run index, two-sided Wilcoxon signed-rank):\n\n| algorithm | pairs | lower RMSE than {best_algo} | p |\n|---|---|---|---|",
        best_metric.1
    );
    let rmse_of = |algo: &str| -> BTreeMap<(String, usize), f64> {
        records
            .iter()
            .filter(|r| r.metric == best_metric.1 && r.algo == algo)
            .map(|r| ((r.fixture.clone(), r.run), r.render_rmse))
            .collect()
    };
    let reference = rmse_of(&best_algo);
    let algos: std::collections::BTreeSet<&str> = records
        .iter()
        .filter(|r| r.metric == best_metric.1 && r.algo != best_algo)
        .map(|r| r.algo.as_str())
        .collect();
    for algo in algos {
        let other = rmse_of(algo);
        let (x, y): (Vec<f64>, Vec<f64>) = other
            .iter()
            .filter_map(|(k, &v)| reference.get(k).map(|&r| (v, r)))
            .unzip();
        match crate::stats::signed_rank(&x, &y) {
            Some(t) => {
                let _ = writeln!(
                    md,
                    "| {algo} | {} | {} | {:.2E} |",
                    x.len(),
                    t.x_smaller,
                    t.p
                );
            }
            None => {
                let _ = writeln!(md, "| {algo} | {} | – | – |", x.len());
            }
        }
    }
    let dir = results.join("droplets");
    let md_path = dir.join("recovery.md");
    let csv_path = dir.join("recovery.csv");
    std::fs::create_dir_all(&dir).map_err(|e| ExpError::io(&dir, e))?;
    dgmn_io::write_atomic(&md_path, md.as_bytes()).map_err(inv)?;
    dgmn_io::write_atomic(&csv_path, csv.as_bytes()).map_err(inv)?;
    Ok(RecoveryOutput {
        files: vec![md_path, csv_path],
        markdown: md,
        best_metric: best_metric.1,
        best_algo,
        stats,
    })
}
