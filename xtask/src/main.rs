//! `cargo xtask <task>`: reproduces the paper's tables and figures.
//!
//! This file only dispatches; each task lives in its own module and the
//! experiment logic in `dgmn-experiments`. To add a task: write
//! `src/<task>.rs` with `pub struct Args` (clap) and `pub fn run(Args)`,
//! then add one `mod` line and one variant + match arm below.

use clap::{Parser, Subcommand};

mod bench;
mod bias;
mod camera;
mod camera_pairs;
mod common;
mod fig5;
mod fig8;
mod fig9;
mod recovery;
mod sim2real;
mod table2;
mod table4;
mod table5;
mod table6;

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
    /// Table 4: droplet fits, every algorithm and the manual baseline (+ Figure 8).
    Table4(table4::Args),
    /// Figure 8: convergence of the droplet fits per image.
    Fig8(fig8::Args),
    /// Table 5: degradation-model ablation M1–M4 (MISABO).
    Table5(table5::Args),
    /// Table 6: optimizer ablation V1–V4 on DGMN.
    Table6(table6::Args),
    /// Figure 9: ideal | BDDF manual | BDDF-MISABO | DGMN-MISABO | real.
    Fig9(fig9::Args),
    /// Recovery of the fixtures' hidden parameters per metric and algorithm.
    Recovery(recovery::Args),
    /// Realism of `dgmn fit`'s camera-adaptive defaults, with ablations (fixtures + photos).
    Camera(camera::Args),
    /// Camera models' training pairs against photographs the model never saw (issue 23).
    CameraPairs(camera_pairs::Args),
    /// Networks trained only on synthetic pairs (camera, paper, generic, camera without
    /// texture), scored on real frames the camera model never saw (issue 25).
    Sim2real(sim2real::Args),
    /// Regenerate the synthetic droplet fixtures X1–X9 (fixtures/droplets).
    DropletFixtures(recovery::FixturesArgs),
    /// Criterion benches with baselines, a run record and a noise-robust
    /// comparison (ratios to a reference workload measured in the same run).
    Bench(bench::Args),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().task {
        Task::Table2(a) => table2::run(a),
        Task::Fig5(a) => fig5::run(a),
        Task::Bias(a) => bias::run(a),
        Task::Table4(a) => table4::run(a),
        Task::Fig8(a) => fig8::run(a),
        Task::Table5(a) => table5::run(a),
        Task::Table6(a) => table6::run(a),
        Task::Fig9(a) => fig9::run(a),
        Task::Recovery(a) => recovery::run(a),
        Task::DropletFixtures(a) => recovery::run_fixtures(a),
        Task::Bench(a) => bench::run(a),
        Task::Camera(a) => camera::run(a),
        Task::CameraPairs(a) => camera_pairs::run(a),
        Task::Sim2real(a) => sim2real::run_study(a),
    }
}
