//! Table 4, Figure 8, Table 5, Table 6 and Figure 9 of the paper, on the
//! fixtures or on the real photographs, with several seeds per cell.

use crate::droplets::inputs::{self, fit_err};
use crate::droplets::plot::{self, ConvergencePanel, Curve, Tile};
use crate::droplets::study::{
    DropletProtocol, FitRecord, ImageSet, Method, RunSpec, raw_path, run_fits, scores,
};
use crate::runner::{RunOptions, RunStats};
use crate::stats::{signed_rank, summary, verdict};
use crate::{ExpError, Result};
use dgmn_degrade::Model;
use dgmn_optim::algorithms::AlgoSpec;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The paper's Table 4 (DISTS on its own OLED images X1–X9; context, not a
/// target): columns MISABO, SABO, SCA, SFO, baseline.
pub const PAPER_TABLE4: [(&str, [f64; 5]); 9] = [
    ("X1", [0.1665, 0.1681, 0.1669, 0.1686, 0.2806]),
    ("X2", [0.1658, 0.1668, 0.1664, 0.1669, 0.2703]),
    ("X3", [0.1895, 0.1901, 0.1905, 0.1908, 0.2734]),
    ("X4", [0.2049, 0.2056, 0.2060, 0.2071, 0.2714]),
    ("X5", [0.1777, 0.1782, 0.1784, 0.1812, 0.2831]),
    ("X6", [0.2195, 0.2200, 0.2211, 0.2198, 0.2780]),
    ("X7", [0.1559, 0.1563, 0.1566, 0.1570, 0.2854]),
    ("X8", [0.1781, 0.1792, 0.1785, 0.1790, 0.2758]),
    ("X9", [0.0992, 0.1004, 0.1016, 0.1008, 0.2851]),
];
/// The paper's Table 4 averages.
pub const PAPER_TABLE4_AVG: [f64; 5] = [0.1730, 0.1739, 0.1740, 0.1746, 0.2781];
/// The paper's Table 5: M1 manual, M1, M2, M3, M4 (average DISTS).
pub const PAPER_TABLE5: [f64; 5] = [0.2781, 0.1905, 0.1884, 0.1771, 0.1730];
/// The paper's Table 6: V1..V4 (average DISTS).
pub const PAPER_TABLE6: [f64; 4] = [0.1739, 0.1737, 0.1733, 0.1730];
/// The paper's improvement of MISABO-DGMN over the manual BDDF, percent.
pub const PAPER_IMPROVEMENT_PCT: f64 = 37.79;

/// What a droplet table run produced.
#[derive(Debug, Clone)]
pub struct TableOutput {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// The markdown text.
    pub markdown: String,
    /// The runner's statistics.
    pub stats: RunStats,
}

fn fmt_ms(v: &[f64]) -> String {
    match summary(v) {
        Some(s) if s.n > 1 => format!("{:.4} ± {:.4}", s.mean, s.std),
        Some(s) => format!("{:.4}", s.mean),
        None => "–".into(),
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn write(path: &Path, text: &str) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| ExpError::io(d, e))?;
    }
    dgmn_io::write_atomic(path, text.as_bytes()).map_err(|e| ExpError::Invalid {
        name: "output",
        reason: format!("{}: {e}", path.display()),
    })
}

fn header(title: &str, set: &ImageSet, proto: &DropletProtocol) -> String {
    format!(
        "# {title}\n\n{}\nProtocol: {} agents × {} iterations, {} runs per cell (seeds from base {}), metric `{}` (distance, lower is better), mode `{}`. Every run of a cell uses its own optimizer seed and a noise seed shared by all methods (common random numbers).\n\n",
        set.describe(),
        proto.agents,
        proto.iters,
        proto.seeds,
        proto.base_seed,
        proto.metric,
        proto.mode
    )
}

/// Table 4 (+ Figure 8 from the same runs): every image × every algorithm of
/// the protocol and the manual baseline.
///
/// # Errors
/// Run or I/O failures.
pub fn table4(
    set: &ImageSet,
    proto: &DropletProtocol,
    results: &Path,
    opts: RunOptions<'_>,
) -> Result<TableOutput> {
    let algos = proto.algo_specs()?;
    let mut methods: Vec<Method> = algos.iter().map(|&a| Method::Fit(a)).collect();
    methods.push(Method::Manual);
    let mut specs = Vec::new();
    for image in 0..set.images.len() {
        for &method in &methods {
            for run in 0..proto.seeds {
                specs.push(RunSpec {
                    image,
                    model: Model::Dgmn,
                    method,
                    metric: proto.metric.clone(),
                    run,
                });
            }
        }
    }
    // Manual baseline of the paper is BDDF (M1): record it too.
    for image in 0..set.images.len() {
        for run in 0..proto.seeds {
            specs.push(RunSpec {
                image,
                model: Model::M1,
                method: Method::Manual,
                metric: proto.metric.clone(),
                run,
            });
        }
    }
    let (records, stats) = run_fits(set, proto, specs, &raw_path(results, set), opts)?;
    let labels: Vec<String> = methods.iter().map(Method::label).collect();
    let reference = labels[0].clone();
    let mut md = header("Table 4 — fitted DGMN, every algorithm", set, proto);
    let _ = writeln!(
        md,
        "Cells: mean ± std over runs of the best score; `+`/`=`/`-`: {reference} significantly better / no difference / worse (two-sided Wilcoxon rank-sum, α = 0.05). `manual`: the hand-picked DGMN parameters (centre of every range); `manual M1`: the same for BDDF (M1), the paper's baseline.\n"
    );
    let mut cols = labels.clone();
    cols.push("manual M1".into());
    let _ = writeln!(md, "| Image | {} |", cols.join(" | "));
    let _ = writeln!(md, "|---|{}|", vec!["---"; cols.len()].join("|"));
    let mut csv = String::from("image,method,model,run,score,evaluations,wall_s\n");
    let mut avg: Vec<Vec<f64>> = vec![vec![]; cols.len()];
    let mut evals: Vec<Vec<f64>> = vec![vec![]; cols.len()];
    for case in &set.images {
        let refs: Vec<f64> = scores(&records, &case.name, Model::Dgmn, &reference)
            .map(|r| r.score)
            .collect();
        let mut cells = Vec::new();
        for (ci, col) in cols.iter().enumerate() {
            let (model, label) = if col == "manual M1" {
                (Model::M1, "manual")
            } else {
                (Model::Dgmn, col.as_str())
            };
            let rs: Vec<&FitRecord> = scores(&records, &case.name, model, label).collect();
            let v: Vec<f64> = rs.iter().map(|r| r.score).collect();
            for r in &rs {
                let _ = writeln!(
                    csv,
                    "{},{},{},{},{:.6},{},{:.3}",
                    case.name, r.method, r.model, r.run, r.score, r.evaluations, r.wall_s
                );
                evals[ci].push(r.evaluations as f64);
            }
            avg[ci].push(mean(&v));
            let mut cell = fmt_ms(&v);
            if ci > 0 && v.len() > 1 {
                if let Some((_, vd)) = verdict(&refs, &v, 0.05) {
                    cell.push_str(&format!(" {}", vd.symbol()));
                }
            }
            cells.push(cell);
        }
        let _ = writeln!(md, "| {} | {} |", case.name, cells.join(" | "));
    }
    let _ = writeln!(
        md,
        "| **Average** | {} |",
        avg.iter()
            .map(|v| format!("**{:.4}**", mean(v)))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(
        md,
        "| Evaluations per run | {} |",
        evals
            .iter()
            .map(|v| format!("{:.0}", mean(v)))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let m = mean(&avg[0]);
    let man_dgmn = mean(&avg[labels.len() - 1]);
    let man_m1 = mean(&avg[cols.len() - 1]);
    let _ = writeln!(
        md,
        "\nImprovement of {reference}-DGMN over the manual DGMN parameters: **{:.2} %**; over manual BDDF (M1): **{:.2} %** (the paper: {PAPER_IMPROVEMENT_PCT} % over its manual BDDF, DISTS on its own images).\n",
        100.0 * (man_dgmn - m) / man_dgmn,
        100.0 * (man_m1 - m) / man_m1
    );
    md.push_str(&paired_section(
        set,
        &records,
        &labels[..labels.len() - 1],
        proto.agents,
    ));
    let _ = writeln!(
        md,
        "Paper's Table 4 for context (DISTS with pretrained VGG weights on the authors' OLED images, one run per cell; not comparable in value):\n\n| Image | MISABO | SABO | SCA | SFO | Baseline |\n|---|---|---|---|---|---|"
    );
    for (n, v) in PAPER_TABLE4 {
        let _ = writeln!(md, "| {n} | {} |", v.map(|x| format!("{x:.4}")).join(" | "));
    }
    let _ = writeln!(
        md,
        "| Average | {} |",
        PAPER_TABLE4_AVG.map(|x| format!("{x:.4}")).join(" | ")
    );
    let dir = results.join("droplets");
    let md_path = dir.join(format!("table4_{}.md", set.label));
    let csv_path = dir.join(format!("table4_{}.csv", set.label));
    write(&md_path, &md)?;
    write(&csv_path, &csv)?;
    let fig = dir.join(format!("fig8_{}.svg", set.label));
    fig8(set, proto, &records, &algos, &fig)?;
    let fig_png = dir.join(format!("fig8_{}.png", set.label));
    fig8(set, proto, &records, &algos, &fig_png)?;
    Ok(TableOutput {
        files: vec![md_path, csv_path, fig, fig_png],
        markdown: md,
        stats,
    })
}

/// The reference's best-so-far after the last iteration at which it had
/// spent at most `evals` evaluations (its evaluations per iteration taken
/// as constant, true of the SABO family: `N` to initialise, then a fixed
/// number per iteration).
fn best_at_evals(r: &FitRecord, agents: usize, evals: u64) -> f64 {
    let iters = r.history.len();
    if iters == 0 {
        return r.score;
    }
    let per_iter = (r.evaluations.saturating_sub(agents as u64) as f64 / iters as f64).max(1.0);
    let k = ((evals.saturating_sub(agents as u64)) as f64 / per_iter).floor() as usize;
    r.history[k.clamp(1, iters) - 1]
}

/// Paired comparisons with the reference (the first label): runs of a cell
/// share their noise seed across methods, so (image, run) pairs are blocks.
/// Final score against final score, and each method's final score against
/// the reference's best-so-far at the same number of evaluations.
fn paired_section(
    set: &ImageSet,
    records: &[FitRecord],
    labels: &[String],
    agents: usize,
) -> String {
    let mut md = String::new();
    let reference = &labels[0];
    let _ = writeln!(
        md,
        "Paired comparisons with {reference} (runs of a cell share their noise seed across methods, so each (image, run) is a block; two-sided Wilcoxon signed-rank test, normal approximation, as `scipy.stats.wilcoxon(method=\"approx\")`). *Equal evaluations*: each method's final score against {reference}'s best-so-far after the iteration at which {reference} had spent no more evaluations than that method spent in all.\n\n| Method | evaluations per run | better than {reference} (final vs final) | p | better than {reference} at equal evaluations | p |\n|---|---|---|---|---|---|"
    );
    let find = |label: &str, image: &str, run: usize| {
        records.iter().find(|r| {
            r.method == label && r.model == Model::Dgmn && r.image == image && r.run == run
        })
    };
    for label in &labels[1..] {
        let (mut fin_ref, mut fin_other, mut eq_ref) = (vec![], vec![], vec![]);
        let mut ev = vec![];
        for case in &set.images {
            for r in records
                .iter()
                .filter(|r| &r.method == label && r.model == Model::Dgmn && r.image == case.name)
            {
                if let Some(rr) = find(reference, &case.name, r.run) {
                    fin_ref.push(rr.score);
                    fin_other.push(r.score);
                    eq_ref.push(best_at_evals(rr, agents, r.evaluations));
                    ev.push(r.evaluations as f64);
                }
            }
        }
        let cell = |a: &[f64], b: &[f64]| match signed_rank(b, a) {
            Some(t) => (
                format!("{}/{}", t.x_smaller, a.len()),
                format!("{:.2E}", t.p),
            ),
            None => (format!("0/{} (all tied)", a.len()), "1".into()),
        };
        let (c1, p1) = cell(&fin_ref, &fin_other);
        let (c2, p2) = cell(&eq_ref, &fin_other);
        let _ = writeln!(
            md,
            "| {label} | {:.0} | {c1} | {p1} | {c2} | {p2} |",
            mean(&ev)
        );
    }
    md.push('\n');
    md
}

/// Figure 8: mean best-so-far vs iteration per algorithm, one panel per image.
///
/// # Errors
/// Drawing failures.
pub fn fig8(
    set: &ImageSet,
    proto: &DropletProtocol,
    records: &[FitRecord],
    algos: &[AlgoSpec],
    path: &Path,
) -> Result<()> {
    let mut panels = Vec::new();
    for case in &set.images {
        let mut curves = Vec::new();
        for a in algos {
            let rs: Vec<&FitRecord> = scores(records, &case.name, Model::Dgmn, a.label()).collect();
            if rs.is_empty() {
                continue;
            }
            let n = rs.iter().map(|r| r.history.len()).min().unwrap_or(0);
            let points = (0..n)
                .map(|i| {
                    let m = rs.iter().map(|r| r.history[i]).sum::<f64>() / rs.len() as f64;
                    ((i + 1) as f64, m)
                })
                .collect();
            curves.push(Curve {
                label: a.label().into(),
                points,
            });
        }
        panels.push(ConvergencePanel {
            title: format!("{} ({} runs)", case.name, proto.seeds),
            curves,
        });
    }
    plot::convergence_figure(
        path,
        &panels,
        3,
        (520, 380),
        "iteration",
        &format!("mean best {}", proto.metric),
    )
}

/// Table 5: the model ablation M1–M4 fitted with MISABO.
///
/// # Errors
/// Run or I/O failures.
pub fn table5(
    set: &ImageSet,
    proto: &DropletProtocol,
    results: &Path,
    opts: RunOptions<'_>,
) -> Result<TableOutput> {
    let mut specs = Vec::new();
    for image in 0..set.images.len() {
        for run in 0..proto.seeds {
            for model in Model::ALL {
                specs.push(RunSpec {
                    image,
                    model,
                    method: Method::Fit(AlgoSpec::Misabo),
                    metric: proto.metric.clone(),
                    run,
                });
            }
            specs.push(RunSpec {
                image,
                model: Model::M1,
                method: Method::Manual,
                metric: proto.metric.clone(),
                run,
            });
        }
    }
    let (records, stats) = run_fits(set, proto, specs, &raw_path(results, set), opts)?;
    let mut md = header("Table 5 — degradation-model ablation (MISABO)", set, proto);
    let _ = writeln!(
        md,
        "M1 = BDDF (diffraction + Gaussian mixture + fixed noise), M2 = M1 + motion blur, M3 = M1 + intensity-dependent noise, M4 = DGMN. `=`/`+`/`-` against M4.\n\n| Image | M1 manual | M1 | M2 | M3 | M4 (DGMN) |\n|---|---|---|---|---|---|"
    );
    let cols: [(Model, &str); 5] = [
        (Model::M1, "manual"),
        (Model::M1, "MISABO"),
        (Model::M2, "MISABO"),
        (Model::M3, "MISABO"),
        (Model::Dgmn, "MISABO"),
    ];
    let mut avg = vec![vec![]; 5];
    for case in &set.images {
        let m4: Vec<f64> = scores(&records, &case.name, Model::Dgmn, "MISABO")
            .map(|r| r.score)
            .collect();
        let mut cells = vec![];
        for (ci, (model, label)) in cols.iter().enumerate() {
            let v: Vec<f64> = scores(&records, &case.name, *model, label)
                .map(|r| r.score)
                .collect();
            avg[ci].push(mean(&v));
            let mut c = fmt_ms(&v);
            if ci < 4 && v.len() > 1 {
                if let Some((_, vd)) = verdict(&m4, &v, 0.05) {
                    c.push_str(&format!(" {}", vd.symbol()));
                }
            }
            cells.push(c);
        }
        let _ = writeln!(md, "| {} | {} |", case.name, cells.join(" | "));
    }
    let means: Vec<f64> = avg.iter().map(|v| mean(v)).collect();
    let _ = writeln!(
        md,
        "| **Average** | {} |\n| Paper (DISTS, its images) | {} |",
        means
            .iter()
            .map(|x| format!("**{x:.4}**"))
            .collect::<Vec<_>>()
            .join(" | "),
        PAPER_TABLE5.map(|x| format!("{x:.4}")).join(" | ")
    );
    let _ = writeln!(
        md,
        "\nDGMN-MISABO vs manual BDDF: {:.2} % better; vs BDDF-MISABO: {:.2} % (paper: 37.79 % and 9.19 %).",
        100.0 * (means[0] - means[4]) / means[0],
        100.0 * (means[1] - means[4]) / means[1]
    );
    let p = results
        .join("droplets")
        .join(format!("table5_{}.md", set.label));
    write(&p, &md)?;
    Ok(TableOutput {
        files: vec![p],
        markdown: md,
        stats,
    })
}

/// Table 6: the optimizer ablation V1–V4 on DGMN.
///
/// # Errors
/// Run or I/O failures.
pub fn table6(
    set: &ImageSet,
    proto: &DropletProtocol,
    results: &Path,
    opts: RunOptions<'_>,
) -> Result<TableOutput> {
    let mut specs = Vec::new();
    for image in 0..set.images.len() {
        for run in 0..proto.seeds {
            for a in AlgoSpec::ABLATION {
                specs.push(RunSpec {
                    image,
                    model: Model::Dgmn,
                    method: Method::Fit(a),
                    metric: proto.metric.clone(),
                    run,
                });
            }
        }
    }
    let (records, stats) = run_fits(set, proto, specs, &raw_path(results, set), opts)?;
    let mut md = header("Table 6 — optimizer ablation on DGMN", set, proto);
    let _ = writeln!(
        md,
        "V1 = SABO, V2 = V1 + Sobol initialisation, V3 = V2 + LensOBL, V4 = V3 + DLH (MISABO). `=`/`+`/`-` against V4.\n\n| Image | V1 | V2 | V3 | V4 |\n|---|---|---|---|---|"
    );
    let mut avg = vec![vec![]; 4];
    let mut ev = vec![vec![]; 4];
    for case in &set.images {
        let v4: Vec<f64> = scores(&records, &case.name, Model::Dgmn, "MISABO")
            .map(|r| r.score)
            .collect();
        let mut cells = vec![];
        for (ci, a) in AlgoSpec::ABLATION.iter().enumerate() {
            let rs: Vec<&FitRecord> =
                scores(&records, &case.name, Model::Dgmn, a.label()).collect();
            let v: Vec<f64> = rs.iter().map(|r| r.score).collect();
            ev[ci].extend(rs.iter().map(|r| r.evaluations as f64));
            avg[ci].push(mean(&v));
            let mut c = fmt_ms(&v);
            if ci < 3 && v.len() > 1 {
                if let Some((_, vd)) = verdict(&v4, &v, 0.05) {
                    c.push_str(&format!(" {}", vd.symbol()));
                }
            }
            cells.push(c);
        }
        let _ = writeln!(md, "| {} | {} |", case.name, cells.join(" | "));
    }
    let _ = writeln!(
        md,
        "| **Average** | {} |\n| Evaluations per run | {} |\n| Paper (DISTS, its images) | {} |",
        avg.iter()
            .map(|v| format!("**{:.4}**", mean(v)))
            .collect::<Vec<_>>()
            .join(" | "),
        ev.iter()
            .map(|v| format!("{:.0}", mean(v)))
            .collect::<Vec<_>>()
            .join(" | "),
        PAPER_TABLE6.map(|x| format!("{x:.4}")).join(" | ")
    );
    let _ = writeln!(
        md,
        "\nNote: V3 and V4 spend more evaluations per iteration than V1 (LensOBL and DLH each evaluate a candidate per agent), so at equal iterations they also have a larger budget."
    );
    let p = results
        .join("droplets")
        .join(format!("table6_{}.md", set.label));
    write(&p, &md)?;
    Ok(TableOutput {
        files: vec![p],
        markdown: md,
        stats,
    })
}

/// Figure 9: ideal | BDDF manual | BDDF-MISABO | DGMN-MISABO | real for
/// some images, each synthetic tile rendered from the best run's parameters
/// with that run's noise seed, its score on it.
///
/// # Errors
/// Run, rendering or I/O failures.
pub fn fig9(
    set: &ImageSet,
    proto: &DropletProtocol,
    results: &Path,
    opts: RunOptions<'_>,
) -> Result<TableOutput> {
    let chosen: Vec<usize> = if proto.fig9_images.is_empty() {
        (0..set.images.len().min(3)).collect()
    } else {
        proto
            .fig9_images
            .iter()
            .filter_map(|n| set.images.iter().position(|c| &c.name == n))
            .collect()
    };
    let mut specs = Vec::new();
    for &image in &chosen {
        for run in 0..proto.seeds {
            specs.push(RunSpec {
                image,
                model: Model::M1,
                method: Method::Manual,
                metric: proto.metric.clone(),
                run,
            });
            for model in [Model::M1, Model::Dgmn] {
                specs.push(RunSpec {
                    image,
                    model,
                    method: Method::Fit(AlgoSpec::Misabo),
                    metric: proto.metric.clone(),
                    run,
                });
            }
        }
    }
    let (records, stats) = run_fits(set, proto, specs, &raw_path(results, set), opts)?;
    let mut synth = Vec::new();
    for &i in &chosen {
        let case = &set.images[i];
        let mut row = Vec::new();
        for (model, label) in [
            (Model::M1, "manual"),
            (Model::M1, "MISABO"),
            (Model::Dgmn, "MISABO"),
        ] {
            let best = scores(&records, &case.name, model, label)
                .min_by(|a, b| a.score.total_cmp(&b.score))
                .ok_or_else(|| ExpError::Invalid {
                    name: "fig9",
                    reason: format!("no {label} run of {model} on {}", case.name),
                })?;
            let method = if label == "manual" {
                Method::Manual
            } else {
                Method::Fit(AlgoSpec::Misabo)
            };
            let problem = inputs::prepare(
                &case.inputs,
                model,
                &set.planned_ranges(case, &method),
                &proto.metric,
                None,
                best.noise_seed,
                case.noise,
            )?;
            let img = problem.render(&best.params).map_err(fit_err)?;
            row.push((img, best.score));
        }
        synth.push(row);
    }
    let titles = ["BDDF manual", "BDDF-MISABO", "DGMN-MISABO"];
    let mut rows = Vec::new();
    for (k, &i) in chosen.iter().enumerate() {
        let case = &set.images[i];
        let mut row = vec![Tile {
            image: &case.inputs.ideal,
            title: if case.inputs.ideal_derived {
                "ideal (segmented)".into()
            } else {
                "ideal".into()
            },
            badge: None,
        }];
        for (j, (img, s)) in synth[k].iter().enumerate() {
            row.push(Tile {
                image: img,
                title: titles[j].into(),
                badge: Some(format!("{s:.4}")),
            });
        }
        row.push(Tile {
            image: &case.inputs.real,
            title: if set.is_fixture {
                "target (fixture)".into()
            } else {
                "real".into()
            },
            badge: None,
        });
        rows.push(row);
    }
    let labels: Vec<String> = chosen.iter().map(|&i| set.images[i].name.clone()).collect();
    let caption = format!(
        "scores: {} distance to the right-most image (lower is better), best of {} runs{}",
        proto.metric,
        proto.seeds,
        if set.citation.is_some() {
            "; real photos: DropletDynamics/InkJetDroplet (A. Hashemi), EUPL-1.2"
        } else {
            ""
        }
    );
    let rgb = plot::tile_grid(&rows, &labels, Some(&caption), 1)?;
    let p = results
        .join("droplets")
        .join(format!("fig9_{}.png", set.label));
    if let Some(d) = p.parent() {
        std::fs::create_dir_all(d).map_err(|e| ExpError::io(d, e))?;
    }
    dgmn_io::write_rgb_png(&p, rgb.width, rgb.height, &rgb.data).map_err(|e| {
        ExpError::Invalid {
            name: "output",
            reason: format!("{}: {e}", p.display()),
        }
    })?;
    Ok(TableOutput {
        files: vec![p],
        markdown: String::new(),
        stats,
    })
}
