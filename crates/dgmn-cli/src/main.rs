//! `dgmn`: the command line of the DGMN droplet-image toolkit.
//!
//! `main` only parses and dispatches; each subcommand lives in its own module.

use clap::{Parser, Subcommand};

mod compare;
mod degrade;
mod fit;
mod ideal;
mod kernel;
mod metric;
mod optimize;
mod synth;

/// Realistic synthetic droplet images for inkjet printing (DGMN-MISABO).
#[derive(Debug, Parser)]
#[command(name = "dgmn", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Minimise a benchmark function (F1–F8) with one of the optimizers; prints JSON.
    Optimize(optimize::Args),
    /// Make an ideal (sharp) droplet image: generated, or derived from a real photograph.
    Ideal(ideal::Args),
    /// Degrade an ideal image with a DGMN model (M1–M3 or full DGMN).
    Degrade(degrade::Args),
    /// Write a blur kernel (diffraction, defocus, motion or composite) as .npy.
    Kernel(kernel::Args),
    /// Score two images with an image-quality metric.
    Metric(metric::Args),
    /// Fit DGMN parameters so that a synthetic image matches a real one.
    Fit(fit::Args),
    /// Realism report of a synthetic image against a photograph (noise, edges, structure).
    Compare(compare::Args),
    /// Generate a paired (sharp, degraded) dataset for restoration training.
    Synth(synth::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<fit::Interrupted>().is_some() => {
            eprintln!("{e}");
            std::process::ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Optimize(a) => optimize::run(a),
        Command::Ideal(a) => ideal::run(a),
        Command::Degrade(a) => degrade::run(a),
        Command::Kernel(a) => kernel::run(a),
        Command::Metric(a) => metric::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Compare(a) => compare::run(a),
    }
}
