//! The hostile-user fault run of issue 12, kept as tests: per command, a
//! corpus of bad inputs the test makes (broken, truncated, damaged and
//! mislabelled images, decompression bombs, bad TOML, huge, tiny and
//! non-finite values, closed and full stdout/stderr, kill -9 and Ctrl-C
//! then resume, a full disk where a tiny tmpfs can be mounted). Every case
//! must exit below 100 (no panic, no abort), never print "panicked", and
//! name the bad input in its message; closed pipes end quietly with 0.
//!
//! Exit codes checked: 0 done, 1 error, 2 usage, 130 interrupted (143 and 129 for
//! `SIGTERM`/`SIGHUP` in `tests/writers.rs`).

mod common;
mod compare;
mod compare_dataset;
mod degrade;
mod fit;
mod ideal;
mod kernel;
mod metric;
mod optimize;
mod synth;
