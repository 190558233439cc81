//! End-to-end checks of the quick protocols: files written, table complete,
//! resume after a truncated raw file, determinism across thread counts,
//! stale runs never reused.

use dgmn_experiments::bias::{BiasStudy, write_bias};
use dgmn_experiments::protocol::{BiasProtocol, Table2Protocol};
use dgmn_experiments::report::PaperTable;
use dgmn_experiments::runner::{RunOptions, RunStats};
use dgmn_experiments::table2::{Table2Study, render_table2, sabo_evaluations, write_outputs};
use std::path::Path;

fn paper() -> PaperTable {
    PaperTable::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/paper/table2.csv"
    )))
    .unwrap()
}

fn quick() -> Table2Protocol {
    Table2Protocol::paper().quick()
}

/// Run the study in `out` and return (markdown, csv, stats).
fn table(p: Table2Protocol, out: &Path) -> (String, String, RunStats) {
    let study = Table2Study::new(p).unwrap();
    let (res, stats) = study.run(out, RunOptions::default()).unwrap();
    let t = render_table2(&study, &res, Some(&paper()));
    (t.markdown, t.csv, stats)
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn quick_table2_writes_every_file_and_a_complete_table() {
    let dir = tempfile::tempdir().unwrap();
    let study = Table2Study::new(quick()).unwrap();
    let (res, stats) = study.run(dir.path(), RunOptions::default()).unwrap();
    assert_eq!(stats.total, 4 * 8 * 3);
    assert_eq!(stats.executed, stats.total);
    let paths = write_outputs(&study, &res, &stats, Some(&paper()), dir.path()).unwrap();
    for p in [&paths.markdown, &paths.csv, &paths.timing]
        .into_iter()
        .chain(&paths.figures)
    {
        let len = std::fs::metadata(p).unwrap().len();
        assert!(len > 500, "{} is only {len} bytes", p.display());
    }
    let png = std::fs::read(dir.path().join("fig5.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(dir.path().join("fig5.svg")).unwrap();
    assert!(svg.contains("F8") && svg.contains("MISABO") && svg.contains("2.23E-308"));

    let csv = std::fs::read_to_string(&paths.csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "Function,Metric,MISABO,MISABO (paper),SABO,SABO (paper),SCA,SCA (paper),SFO,SFO (paper)"
    );
    // 8 functions x (mean, std, best, worst, evals, p) + the +/=/- row and
    // the Friedman row.
    assert_eq!(lines.len(), 1 + 8 * 6 + 2);
    for l in &lines[1..] {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), 10, "{l}");
        if ["mean", "std", "best", "worst"].contains(&cells[1]) {
            for c in &cells[2..] {
                assert!(c.contains('E'), "not a number in the paper's format: {l}");
            }
        }
    }
    assert!(lines[1].starts_with("F1,mean,"));
    assert!(
        lines[1].ends_with(",1.39E-18"),
        "paper value beside ours: {}",
        lines[1]
    );
    let md = std::fs::read_to_string(&paths.markdown).unwrap();
    assert!(md.contains("Friedman χ²"));
    assert!(md.contains("| +/=/− vs MISABO |"));
    let timing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&paths.timing).unwrap()).unwrap();
    assert_eq!(timing["per_algorithm"].as_array().unwrap().len(), 4);
}

#[test]
fn resume_after_a_truncated_raw_file_gives_the_same_table() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let (md_a, csv_a, _) = table(quick(), a.path());

    let (_, _, first) = table(quick(), b.path());
    assert_eq!(first.executed, first.total);
    // Cut the last line in half, as a kill during the write would.
    let raw = b.path().join("raw/table2.jsonl");
    let text = std::fs::read_to_string(&raw).unwrap();
    let body = text.trim_end_matches('\n');
    let last_start = body.rfind('\n').map_or(0, |i| i + 1);
    let cut = last_start + (body.len() - last_start) / 2;
    std::fs::write(&raw, &text[..cut]).unwrap();

    let (md_b, csv_b, resumed) = table(quick(), b.path());
    assert!(resumed.repaired_tail);
    assert_eq!(resumed.executed, 1, "only the cut run is redone");
    assert_eq!(md_a, md_b);
    assert_eq!(csv_a, csv_b);
    // A third invocation reuses everything.
    let (md_c, _, again) = table(quick(), b.path());
    assert_eq!(again.executed, 0);
    assert_eq!(md_c, md_a);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let mut p = quick();
    p.fns = vec!["F1".into(), "F6".into(), "F8".into()];
    let pa = p.clone();
    let (md1, _, _) = in_pool(1, || table(pa, a.path()));
    let (md3, _, _) = in_pool(3, || table(p, b.path()));
    assert_eq!(md1, md3);
}

#[test]
fn changing_a_setting_never_reuses_stale_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = quick();
    p.fns = vec!["F1".into()];
    let (_, _, s1) = table(p.clone(), dir.path());
    assert_eq!(s1.executed, 12);
    p.iters = 20;
    let (md, _, s2) = table(p.clone(), dir.path());
    assert_eq!((s2.executed, s2.reused), (12, 0));
    assert!(md.contains("20 iterations"));
    p.iters = 30;
    let (_, _, s3) = table(p, dir.path());
    assert_eq!((s3.executed, s3.reused), (0, 12));
}

#[test]
fn equal_evals_gives_every_algorithm_sabos_budget() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = quick();
    p.equal_evals = true;
    p.fns = vec!["F1".into(), "F5".into()];
    // SABO: initial population + one evaluation per agent per iteration.
    assert_eq!(sabo_evaluations(50, 30, 10).unwrap(), 50 * 31);
    let study = Table2Study::new(p).unwrap();
    assert_eq!(study.budget.max_evals, Some(1550));
    let (res, stats) = study.run(dir.path(), RunOptions::default()).unwrap();
    for recs in res.cells.values() {
        for r in recs {
            assert!(r.evaluations <= 1550, "{} spent {}", r.algo, r.evaluations);
            assert!(
                r.evaluations > 1400,
                "{} spent only {}",
                r.algo,
                r.evaluations
            );
        }
    }
    let paths = write_outputs(&study, &res, &stats, None, dir.path()).unwrap();
    assert!(paths.markdown.ends_with("table2-equal-evals.md"));
    let md = std::fs::read_to_string(&paths.markdown).unwrap();
    assert!(md.contains("equal evaluation budget: 1550"));
    let svg = std::fs::read_to_string(dir.path().join("fig5-equal-evals.svg")).unwrap();
    assert!(svg.contains("evaluations"));
}

#[test]
fn shifted_study_and_extra_algorithms() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = quick();
    p.shifted = true;
    p.fns = vec!["F1".into(), "F8".into()];
    p.algos.push("cmaes".into());
    p.algos.push("lshade".into());
    let study = Table2Study::new(p).unwrap();
    let (res, stats) = study.run(dir.path(), RunOptions::default()).unwrap();
    let paths = write_outputs(&study, &res, &stats, Some(&paper()), dir.path()).unwrap();
    let md = std::fs::read_to_string(&paths.markdown).unwrap();
    assert!(md.contains("| CMA-ES |") || md.contains("| CMA-ES | L-SHADE |"));
    assert!(md.contains("shifted (optimum moved"));
    // Published values are for the centred functions only.
    assert!(!md.contains("(paper)"));
    assert!(dir.path().join("fig5-shifted.png").exists());
}

#[test]
fn quick_bias_audit_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = BiasProtocol::kudela().quick();
    p.fns = vec!["F1".into(), "F5".into(), "F8".into()];
    let study = BiasStudy::new(p).unwrap();
    let (rows, stats) = study.run(dir.path(), RunOptions::default()).unwrap();
    assert_eq!(stats.total, 3 * study.algos.len() * 2 * 3);
    assert_eq!(rows.len(), 3 * study.algos.len());
    for r in &rows {
        assert!(r.gm_centred > 0.0 && r.gm_shifted > 0.0, "{r:?}");
        assert_eq!(r.biased, r.ratio > 10.0);
        assert_eq!(r.biased_target, r.ratio_target > 10.0);
        assert!(r.ratio_target > 0.0 && r.ratio_target.is_finite(), "{r:?}");
        assert!(r.evals <= 3000);
    }
    let (md, csv) = write_bias(&study, &rows, dir.path()).unwrap();
    let md1 = std::fs::read_to_string(&md).unwrap();
    assert!(md1.contains("centre-biased at 1.00E-08"), "{md1}");
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap().lines().count(),
        1 + rows.len()
    );
    // Truncate and resume: same report.
    let raw = study.raw_path(dir.path());
    let text = std::fs::read_to_string(&raw).unwrap();
    std::fs::write(&raw, &text[..text.len() - 40]).unwrap();
    let (rows2, s2) = study.run(dir.path(), RunOptions::default()).unwrap();
    assert!(s2.repaired_tail && s2.executed == 1);
    write_bias(&study, &rows2, dir.path()).unwrap();
    assert_eq!(std::fs::read_to_string(&md).unwrap(), md1);
}
