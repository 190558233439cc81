//! `dgmn`: the command line of the DGMN droplet-image toolkit.
//!
//! `main` only parses, dispatches and maps the outcome to the exit code
//! (0 done, 1 error, 2 usage, 128 + signal interrupted: 130, 143, 129; see [`exit`], where a
//! subcommand finds [`exit::Interrupted`], [`exit::Usage`], `outln!` and
//! `note!`); each subcommand lives in its own module.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[macro_use]
pub mod exit;

mod camera;
mod compare;
mod degrade;
mod fit;
mod ideal;
mod kernel;
pub mod limits;
mod metric;
mod optimize;
pub mod signals;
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
    /// Realism report of a synthetic image against a photograph (noise, edges, structure), or
    /// with --dataset of a dataset against a camera's photographs (statistics, classifiers).
    Compare(compare::Args),
    /// Generate a paired (sharp, degraded) dataset for restoration training.
    Synth(synth::Args),
    /// Build a camera model from a folder of the camera's photographs (frames or crops).
    Camera(camera::Args),
}

fn main() -> ExitCode {
    exit::install_panic_hook();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout (code 0), errors to stderr (code 2).
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() {
                exit::USAGE
            } else {
                exit::SUCCESS
            });
        }
    };
    let result = match cli.command {
        Command::Optimize(a) => optimize::run(a),
        Command::Ideal(a) => ideal::run(a),
        Command::Degrade(a) => degrade::run(a),
        Command::Kernel(a) => kernel::run(a),
        Command::Metric(a) => metric::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Camera(a) => camera::run(a),
    }
    .and_then(|()| Ok(exit::flush_stdout()?));
    match result {
        Ok(()) => ExitCode::from(exit::SUCCESS),
        // `fit` has its own interruption type; `exit::Interrupted` is the shared one.
        Err(e) if e.chain().any(|c| c.is::<fit::Interrupted>()) => {
            note!("dgmn: {e:#}");
            ExitCode::from(signals::exit_code())
        }
        Err(e) => ExitCode::from(exit::report(&e)),
    }
}
