//! `cargo xtask sim2real`: networks trained only on synthetic pairs, scored on real frames
//! (issue 25). The camera models come from `--train-frames` (the release `dgmn camera`, with
//! and without the noise texture); the study itself — data, training, the measures of
//! `dgmn.eval`, the report — is `python/examples/sim2real/study.py`, run with the Python that
//! `--python` names (torch, numpy, pillow and the `dgmn` package; README "Does it help?").

use crate::common::repo;
use anyhow::{Context, bail};
use std::collections::BTreeMap;
use std::hash::{DefaultHasher, Hasher};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Arguments of `sim2real`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The camera's frames the camera model is made from (`dgmn camera --photos`).
    #[arg(long)]
    pub train_frames: PathBuf,
    /// Frames of the same camera that the model never saw: every score comes from these.
    #[arg(long)]
    pub test_frames: PathBuf,
    /// Results folder (camera models in OUT/camera and OUT/camera_white, finished trainings in
    /// OUT/trainings: a rerun with the same settings reuses them; `-- --fresh` trains again).
    #[arg(long, default_value = "results/sim2real")]
    pub out: PathBuf,
    /// A quarter of the training steps and pairs: a check of the pipeline (5.5 min instead of
    /// 30 on 2 cores; its networks have not converged).
    #[arg(long)]
    pub quick: bool,
    /// Seeds per source (network initialisation, training data and crop order).
    #[arg(long, default_value_t = 3)]
    pub seeds: usize,
    /// The Python with torch and the `dgmn` package (default: $DGMN_PYTHON, else python3).
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Further options of study.py (e.g. `-- --steps 300 --sources camera,paper`).
    #[arg(last = true)]
    pub study_args: Vec<String>,
}

fn images(dir: &Path, what: &str) -> anyhow::Result<BTreeMap<u64, PathBuf>> {
    let mut out = BTreeMap::new();
    let rd = std::fs::read_dir(dir).with_context(|| format!("{what} {}", dir.display()))?;
    for e in rd {
        let p = e?.path();
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        if !matches!(ext.as_str(), "png" | "jpg" | "jpeg" | "tif" | "tiff") {
            continue;
        }
        let bytes = std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
        let mut h = DefaultHasher::new();
        h.write(&bytes);
        out.insert(h.finish(), p);
    }
    if out.is_empty() {
        bail!("{what} {} holds no PNG, JPEG or TIFF frame", dir.display());
    }
    Ok(out)
}

fn run(cmd: &mut Command, what: &str) -> anyhow::Result<()> {
    eprintln!("$ {cmd:?}");
    let st = cmd.status().with_context(|| format!("starting {what}"))?;
    if !st.success() {
        bail!("{what} failed ({st})");
    }
    Ok(())
}

/// Run `sim2real`.
pub fn run_study(args: Args) -> anyhow::Result<()> {
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    // Leave frames out: no test frame may be a training frame (by content, not by name).
    let train = images(&args.train_frames, "--train-frames")?;
    let test = images(&args.test_frames, "--test-frames")?;
    if let Some((_, p)) = test.iter().find(|(h, _)| train.contains_key(h)) {
        bail!(
            "{} is in both --train-frames and --test-frames: the scores must come from frames \
             the camera model never saw",
            p.display()
        );
    }
    let python = args
        .python
        .clone()
        .or_else(|| std::env::var_os("DGMN_PYTHON").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("python3"));
    let probe = Command::new(&python)
        .args([
            "-c",
            "import torch, PIL, numpy, dgmn, dgmn.eval; print(torch.__version__, dgmn.__version__)",
        ])
        .output()
        .with_context(|| format!("starting {}", python.display()))?;
    if !probe.status.success() {
        bail!(
            "{} cannot import torch, pillow, numpy and dgmn (with dgmn.eval): make the study's \
             environment as the README's \"Does it help?\" section says, then pass --python \
             (or set DGMN_PYTHON).\n{}",
            python.display(),
            String::from_utf8_lossy(&probe.stderr).trim()
        );
    }
    eprintln!(
        "python {}: torch / dgmn {}",
        python.display(),
        String::from_utf8_lossy(&probe.stdout).trim()
    );
    std::fs::create_dir_all(&args.out).with_context(|| format!("{}", args.out.display()))?;
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    run(
        Command::new(cargo).current_dir(repo()).args([
            "build",
            "--release",
            "-q",
            "-p",
            "dgmn-cli",
            "--bin",
            "dgmn",
        ]),
        "cargo build --release -p dgmn-cli",
    )?;
    let dgmn = repo().join("target/release/dgmn");
    let white = args.out.join("texture_white.toml");
    std::fs::write(
        &white,
        "# dgmn fit settings of the ablation: the camera model without its noise texture\n\
         [fit]\ntexture = \"white\"\n",
    )?;
    for (dir, config) in [("camera", None), ("camera_white", Some(&white))] {
        let mut c = Command::new(&dgmn);
        c.arg("camera")
            .arg("--photos")
            .arg(&args.train_frames)
            .arg("--out")
            .arg(args.out.join(dir))
            .arg("--quiet");
        if let Some(f) = config {
            c.arg("--config").arg(f);
        }
        run(&mut c, &format!("dgmn camera ({dir})"))?;
    }
    let mut c = Command::new(&python);
    c.arg(repo().join("python/examples/sim2real/study.py"))
        .arg("--camera")
        .arg(args.out.join("camera"))
        .arg("--camera-white")
        .arg(args.out.join("camera_white"))
        .arg("--test-frames")
        .arg(&args.test_frames)
        .arg("--out")
        .arg(&args.out)
        .arg("--seeds")
        .arg(args.seeds.to_string());
    if args.quick {
        c.arg("--quick");
    }
    c.args(&args.study_args);
    run(&mut c, "study.py")?;
    println!("wrote {}", args.out.join("sim2real.json").display());
    Ok(())
}
