//! `cargo xtask <task>`: reproduces the paper's tables and figures.
//!
//! This file only dispatches; each task lives in its own module and the
//! experiment logic in `dgmn-experiments`. To add a task: write
//! `src/<task>.rs` with `pub struct Args` (clap) and `pub fn run(Args)`,
//! then add one `mod` line and one variant + match arm below.

use clap::{Parser, Subcommand};

mod bias;
mod common;
mod fig5;
mod table2;

/// Reproduce the paper's experiments.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Table 2 and Figure 5 (benchmark functions, Section 4.1), with
    /// Wilcoxon and Friedman statistics and timing.
    Table2(table2::Args),
    /// Redraw Figure 5 from the recorded runs (running what is missing).
    Fig5(fig5::Args),
    /// Centre-bias audit: centred vs shifted optima at a fixed budget.
    Bias(bias::Args),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().task {
        Task::Table2(a) => table2::run(a),
        Task::Fig5(a) => fig5::run(a),
        Task::Bias(a) => bias::run(a),
    }
}
