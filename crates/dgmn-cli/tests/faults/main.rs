//! The hostile-user fault run of issue 12, kept as tests: per command, a
//! corpus of bad inputs the test makes (broken, truncated, damaged and
//! mislabelled images, decompression bombs, bad TOML, huge, tiny and
//! non-finite values, closed and full stdout/stderr, kill -9 and Ctrl-C
//! then resume, a full disk where a tiny tmpfs can be mounted). Every case
//! must exit below 100 (no panic, no abort), never print "panicked", and
//! name the bad input in its message; closed pipes end quietly with 0.
//!
//! Exit codes checked exactly, per case, against the README's table: 0 done, 1 error (bad
//! input), 2 usage, 130 interrupted (143 and 129 for `SIGTERM`/`SIGHUP` in
//! `tests/writers.rs`). Cases the machine cannot run (no /dev/full, no unprivileged tmpfs)
//! are ignored tests with their reason (`build.rs`).

mod common;
mod compare;
mod compare_dataset;
mod degrade;
mod fit;
mod ideal;
mod kernel;
mod limits;
mod metric;
mod optimize;
mod synth;

/// The full-stdout and full-stderr cases of every command run only where `/dev/full`
/// exists; this test stands for them, ignored with the reason elsewhere (`build.rs`).
#[test]
#[cfg_attr(
    dgmn_no_dev_full,
    ignore = "no /dev/full on this machine: the full-stdout and full-stderr cases are not run"
)]
fn full_device_cases_run() {
    assert!(common::have_dev_full());
}
