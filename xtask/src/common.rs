//! Helpers shared by the tasks: protocol overrides, the progress bar,
//! Ctrl-C, the thread pool.

use anyhow::Context;
use dgmn_experiments::protocol::Overrides;
use dgmn_experiments::runner::RunOptions;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

/// Protocol settings that can be overridden on the command line.
#[derive(clap::Args, Debug, Clone)]
pub struct StudyArgs {
    /// Output directory (tables, figures, raw runs in OUT/raw/).
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Independent runs per algorithm and function.
    #[arg(long)]
    pub runs: Option<usize>,
    /// Population size.
    #[arg(long)]
    pub pop: Option<usize>,
    /// Dimension.
    #[arg(long)]
    pub dim: Option<usize>,
    /// Base seed of the per-run seeds.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Algorithms, comma-separated AlgoSpec names (misabo, sabo, sabo-v2,
    /// sabo-v3, sca, sfo, cmaes, lshade).
    #[arg(long, value_delimiter = ',')]
    pub algos: Option<Vec<String>>,
    /// Functions, comma-separated (F1..F8).
    #[arg(long, value_delimiter = ',')]
    pub fns: Option<Vec<String>>,
    /// Evaluation budget per run.
    #[arg(long)]
    pub max_evals: Option<u64>,
    /// A quick smoke-test protocol (few runs, small budget, D = 10).
    #[arg(long)]
    pub quick: bool,
    /// Delete this study's recorded runs first and run everything again.
    #[arg(long)]
    pub fresh: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

impl StudyArgs {
    /// The overrides (without the table2-only switches).
    pub fn overrides(&self) -> Overrides {
        Overrides {
            runs: self.runs,
            pop: self.pop,
            dim: self.dim,
            seed: self.seed,
            algos: self.algos.clone(),
            fns: self.fns.clone(),
            max_evals: self.max_evals,
            quick: self.quick,
            ..Default::default()
        }
    }

    /// Set up rayon's global pool.
    pub fn init_threads(&self) -> anyhow::Result<()> {
        if let Some(n) = self.threads {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build_global()
                .context("setting up the thread pool")?;
        }
        Ok(())
    }

    /// Delete the raw file if `--fresh`.
    pub fn maybe_fresh(&self, raw: &Path) -> anyhow::Result<()> {
        if self.fresh && raw.exists() {
            std::fs::remove_file(raw).with_context(|| format!("removing {}", raw.display()))?;
            eprintln!("--fresh: removed {}", raw.display());
        }
        Ok(())
    }
}

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The default protocol file `configs/<name>` of the repository.
pub fn default_config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("configs")
        .join(name)
}

/// The repository's `fixtures/paper/table2.csv`.
pub fn paper_table2() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/paper/table2.csv")
}

static CANCEL: AtomicBool = AtomicBool::new(false);
static HANDLER: OnceLock<()> = OnceLock::new();

/// Install the Ctrl-C handler (once): the first Ctrl-C lets the runs in
/// flight finish and be recorded; a second one exits at once.
pub fn cancel_flag() -> &'static AtomicBool {
    HANDLER.get_or_init(|| {
        let _ = ctrlc::set_handler(|| {
            if CANCEL.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\ninterrupt: finishing the runs in flight (Ctrl-C again to quit now)");
        });
    });
    &CANCEL
}

/// A progress bar for `label`, hidden with `--no-progress`.
pub fn progress_bar(label: &str, hidden: bool) -> ProgressBar {
    let pb = if hidden {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40.cyan/blue}] {pos}/{len} runs  {elapsed_precise}  ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}

/// Run `f` with run options wired to a progress bar and Ctrl-C.
pub fn with_progress<T>(label: &str, hidden: bool, f: impl FnOnce(RunOptions<'_>) -> T) -> T {
    let pb = progress_bar(label, hidden);
    let cb = |done: usize, total: usize| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    };
    let opts = RunOptions {
        progress: Some(&cb),
        cancel: Some(cancel_flag()),
    };
    let out = f(opts);
    pb.finish();
    out
}
