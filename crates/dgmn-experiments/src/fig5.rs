//! Figure 5: mean best-so-far error against iteration (or evaluations, for
//! an equal-evaluations study), one panel per function, log-scale value
//! axis. Exact zeros (and anything smaller) are drawn at the smallest
//! positive normal double, 2.2E-308, and the figure says so.

use crate::bench::BenchRecord;
use crate::error::{ExpError, Result};
use crate::format::sci;
use crate::plot::{PALETTE, decade_ticks, log10_floored, pow10_label, register_font};
use crate::report::write_atomic;
use crate::table2::{Table2Results, Table2Study};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Values below this are drawn at it (the smallest positive normal f64).
pub const ZERO_CLAMP: f64 = f64::MIN_POSITIVE;

/// The x-axis of a convergence curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum XAxis {
    /// Iteration number (1-based).
    Iteration,
    /// Objective evaluations spent.
    Evaluations,
}

/// Mean best-so-far error of a cell's runs along `axis`: points `(x, mean)`.
///
/// * Iterations: at iteration `i` the mean over runs of their best-so-far
///   error after `i` iterations (a run that ended earlier contributes its
///   final value).
/// * Evaluations: on a grid of `points` evenly spaced evaluation counts up
///   to the largest count reached, the mean over runs of the best-so-far
///   error after the last iteration that ended at or before that count
///   (grid points before every run has finished one iteration are left out).
pub fn mean_curve(runs: &[BenchRecord], axis: XAxis, points: usize) -> Vec<(f64, f64)> {
    if runs.is_empty() || runs.iter().any(|r| r.history.is_empty()) {
        return Vec::new();
    }
    let err = |r: &BenchRecord, i: usize| r.history[i] - r.f_min;
    match axis {
        XAxis::Iteration => {
            let len = runs.iter().map(|r| r.history.len()).max().unwrap_or(0);
            (0..len)
                .map(|i| {
                    let m = runs
                        .iter()
                        .map(|r| err(r, i.min(r.history.len() - 1)))
                        .sum::<f64>()
                        / runs.len() as f64;
                    ((i + 1) as f64, m)
                })
                .collect()
        }
        XAxis::Evaluations => {
            let first = runs.iter().map(|r| r.history_evals[0]).max().unwrap_or(0) as f64;
            let last = runs
                .iter()
                .filter_map(|r| r.history_evals.last().copied())
                .max()
                .unwrap_or(0) as f64;
            let n = points.max(2);
            (0..n)
                .filter_map(|k| {
                    let x = last * (k + 1) as f64 / n as f64;
                    if x < first {
                        return None;
                    }
                    let mut s = 0.0;
                    for r in runs {
                        // Last iteration that ended at or before x.
                        let j = r.history_evals.partition_point(|&e| (e as f64) <= x);
                        s += err(r, j.max(1) - 1);
                    }
                    Some((x, s / runs.len() as f64))
                })
                .collect()
        }
    }
}

/// Draw Figure 5 of a study as SVG and PNG under `out`
/// (`fig5<variant>.svg|png`). Returns the paths.
///
/// # Errors
/// Plotting or I/O errors.
pub fn write_fig5(study: &Table2Study, res: &Table2Results, out: &Path) -> Result<Vec<PathBuf>> {
    register_font();
    let stem = format!("fig5{}", study.variant_suffix());
    let svg_path = out.join(format!("{stem}.svg"));
    let png_path = out.join(format!("{stem}.png"));
    let (w, h) = figure_size(study.fns.len());
    let plot_err = |path: &Path, e: String| ExpError::Plot {
        path: path.to_path_buf(),
        message: e,
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw(&root, study, res).map_err(|e| plot_err(&svg_path, e))?;
        root.present()
            .map_err(|e| plot_err(&svg_path, e.to_string()))?;
    }
    write_atomic(&svg_path, svg.as_bytes())?;
    // The bitmap backend picks the format from the extension: draw to a
    // temporary `.png` next to the target, then rename.
    let tmp_png = out.join(format!("{stem}.tmp.png"));
    {
        let root = BitMapBackend::new(&tmp_png, (w, h)).into_drawing_area();
        draw(&root, study, res).map_err(|e| plot_err(&png_path, e))?;
        root.present()
            .map_err(|e| plot_err(&png_path, e.to_string()))?;
    }
    std::fs::rename(&tmp_png, &png_path).map_err(|e| ExpError::io(&png_path, e))?;
    Ok(vec![svg_path, png_path])
}

fn figure_size(panels: usize) -> (u32, u32) {
    let cols = panels.clamp(1, 4) as u32;
    let rows = panels.div_ceil(4).max(1) as u32;
    (cols * 420 + 20, rows * 330 + 120)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    study: &Table2Study,
    res: &Table2Results,
) -> std::result::Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let p = &study.protocol;
    let axis = if p.equal_evals {
        XAxis::Evaluations
    } else {
        XAxis::Iteration
    };
    let (head, body) = root.split_vertically(100);
    // Title, caption and the shared legend.
    let title = format!(
        "Convergence on the benchmark functions{} (D = {}, {} runs, population {})",
        if p.shifted { " — shifted optima" } else { "" },
        p.dim,
        p.runs,
        p.pop
    );
    head.draw(&Text::new(title, (12, 8), ("sans-serif", 22).into_font()))
        .map_err(e)?;
    let caption = format!(
        "Mean over runs of the best-so-far error f − f_min, log scale. Exact zeros are drawn at {} (the smallest positive normal double), labelled 0. {}",
        sci(ZERO_CLAMP),
        match study.budget.max_evals {
            Some(ev) if p.equal_evals => format!("Equal budget: {ev} evaluations per run."),
            _ => format!("{} iterations per run.", p.iters),
        }
    );
    head.draw(&Text::new(
        caption,
        (12, 38),
        ("sans-serif", 14).into_font(),
    ))
    .map_err(e)?;
    let mut x = 12i32;
    for (i, a) in study.algos.iter().enumerate() {
        let c = color(i);
        head.draw(&PathElement::new(
            vec![(x, 78), (x + 30, 78)],
            c.stroke_width(3),
        ))
        .map_err(e)?;
        head.draw(&Text::new(
            a.label().to_string(),
            (x + 36, 70),
            ("sans-serif", 16).into_font(),
        ))
        .map_err(e)?;
        x += 60 + 10 * a.label().len() as i32;
    }
    let cols = study.fns.len().clamp(1, 4);
    let rows = study.fns.len().div_ceil(4).max(1);
    let panels = body.split_evenly((rows, cols));
    for (panel, &f) in panels.iter().zip(&study.fns) {
        let curves: Vec<Vec<(f64, f64)>> = study
            .algos
            .iter()
            .map(|&a| {
                mean_curve(res.cell(f, a), axis, 200)
                    .into_iter()
                    .map(|(x, y)| (x, log10_floored(y, ZERO_CLAMP)))
                    .collect()
            })
            .collect();
        let ys = curves.iter().flatten().map(|&(_, y)| y);
        let (mut lo, mut hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| {
            (l.min(y), h.max(y))
        });
        if !lo.is_finite() || !hi.is_finite() {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.05).max(0.5);
        let (lo, hi) = (lo - pad, hi + pad);
        let xmax = curves.iter().flatten().map(|&(x, _)| x).fold(1.0, f64::max);
        // Decade ticks, plus a "0" tick at the clamp level when a curve
        // reaches exact zero (decade ticks too close to it are dropped).
        let zero = ZERO_CLAMP.log10();
        let has_zero = curves.iter().flatten().any(|&(_, y)| y <= zero);
        let mut ticks: Vec<(f64, String)> = decade_ticks(lo, hi, 7)
            .into_iter()
            .filter(|&t| !has_zero || (t - zero).abs() > 0.06 * (hi - lo))
            .map(|t| (t, pow10_label(t)))
            .collect();
        if has_zero {
            ticks.push((zero, "0".into()));
        }
        let mut chart = ChartBuilder::on(panel)
            .caption(f.to_string(), ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..xmax, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_labels(5)
            .x_label_formatter(&|v| {
                if *v >= 10_000.0 {
                    format!("{:.0}k", v / 1000.0)
                } else {
                    format!("{v:.0}")
                }
            })
            .disable_y_mesh()
            .y_labels(0)
            .max_light_lines(0)
            .bold_line_style(RGBColor(225, 225, 225))
            .x_desc(match axis {
                XAxis::Iteration => "iteration",
                XAxis::Evaluations => "evaluations",
            })
            .y_desc("mean best error")
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        // Decade grid lines and `1E±k` labels (drawn by hand: plotters'
        // own labels would fall between powers of ten).
        let base = panel.get_base_pixel();
        for (t, label) in &ticks {
            let t = *t;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(0.0, t), (xmax, t)],
                    RGBColor(225, 225, 225).stroke_width(1),
                )))
                .map_err(e)?;
            let (px, py) = chart.backend_coord(&(0.0, t));
            panel
                .draw(&Text::new(
                    label.clone(),
                    (px - base.0 - 5, py - base.1),
                    ("sans-serif", 12)
                        .into_font()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Right, VPos::Center)),
                ))
                .map_err(e)?;
        }
        for (i, c) in curves.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(c.iter().copied(), color(i).stroke_width(2)))
                .map_err(e)?;
        }
    }
    Ok(())
}

fn color(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}
