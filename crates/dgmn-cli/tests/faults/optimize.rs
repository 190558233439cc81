//! `dgmn optimize`.

use crate::common::*;
use std::ffi::OsStr;

#[test]
fn optimize_fault_corpus() {
    for (args, needle, code) in [
        (vec!["--fn", "F9"], "F9", Some(2)),
        (vec!["--fn", "F1", "--algo", "pso"], "pso", Some(2)),
        (vec!["--fn", "F1", "--mode", "fast"], "fast", Some(2)),
        (vec!["--fn", "F1", "--iters", "0"], "iters", Some(2)),
        (vec!["--fn", "F1", "--dim", "0"], "dim", None),
        (vec!["--fn", "F1", "--pop", "0"], "pop", None),
        (vec!["--fn", "F1", "--pop", "1"], "pop", None),
        (
            vec!["--fn", "F1", "--dim", "18446744073709551615"],
            "dim",
            None,
        ),
        (
            vec!["--fn", "F1", "--pop", "18446744073709551615"],
            "pop",
            None,
        ),
        (
            vec!["--fn", "F1", "--iters", "18446744073709551615"],
            "iters",
            None,
        ),
        (vec!["--fn", "F1", "--dim=-3"], "dim", Some(2)),
        (
            vec!["--fn", "F1", "--shifted", "--shift-fraction", "nan"],
            "shift",
            None,
        ),
        (
            vec!["--fn", "F1", "--shifted", "--shift-fraction", "5"],
            "shift",
            None,
        ),
    ] {
        let mut all = vec!["optimize"];
        all.extend(args);
        let r = run(&all);
        fault_code(&r, needle, code);
    }
    let args: Vec<&OsStr> = [
        "optimize", "--fn", "F1", "--algo", "sabo", "--dim", "5", "--pop", "8", "--iters", "5",
    ]
    .iter()
    .map(OsStr::new)
    .collect();
    output_faults(&args);
}
