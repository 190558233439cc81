//! `dgmn degrade`: degrade an ideal image with a DGMN model (M1–M3 or full
//! DGMN). Prints one JSON object describing what was written.
//!
//! ```text
//! dgmn degrade --ideal ideal.png --model dgmn --params params.toml --seed 7 --out degraded.png
//! dgmn degrade --ideal ideal.png --set na=0.1,kd=51,ks=0.5,gk=41,gs=2.5,kv=40,theta=90 --noise none --out blur.npy
//! ```

use std::path::{Path, PathBuf};

use anyhow::Context;
use dgmn_degrade::{DgmnParams, Model, MotionModel, NoiseModel, ParamsFile, RenderOptions};
use dgmn_io::BitDepth;
use serde_json::json;

/// Arguments of `dgmn degrade`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The ideal (sharp) image: PNG, TIFF (8/16-bit, colour is converted to gray) or .npy.
    #[arg(long)]
    pub ideal: PathBuf,
    /// Degradation model: m1 (BDDF), m2 (+motion), m3 (+eq. 1 noise), dgmn (= m4, both).
    /// Default: the model recorded in the --params file, else dgmn.
    #[arg(long)]
    pub model: Option<String>,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Noise seed (the same parameters and seed give the same image). Default: the
    /// `noise_seed` recorded in the --params file (a fit's seed), else 0.
    #[arg(long)]
    pub seed: Option<u64>,
    /// `model` (default: the noise model recorded in the --params file, e.g. a fit's
    /// measured camera noise with its texture, else the model's paper noise), `paper` (fixed σ for m1/m2,
    /// eq. 1 for m3/dgmn, whatever the file records) or `none` (the blur alone, clipped to
    /// [0, 1]).
    #[arg(long, default_value = "model")]
    pub noise: String,
    /// Fixed σ of m1/m2 (default 0.02 = (σ_min + σ_max)/2).
    #[arg(long)]
    pub fixed_sigma: Option<f64>,
    /// Output: .png or .tif (gray, --bits) or .npy (float32, for NumPy).
    #[arg(long)]
    pub out: PathBuf,
    /// Bit depth of PNG/TIFF output: 8 or 16.
    #[arg(long, default_value = "16")]
    pub bits: String,
}

/// Parameter sources shared by `dgmn degrade` and `dgmn kernel`.
#[derive(Debug, clap::Args)]
pub struct ParamArgs {
    /// DGMN parameters in physical units (TOML: na, kd, ks, gk, gs, kv, theta; see
    /// configs/params_example.toml). Without it, --set starts from the centre of Table 3.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Overrides, e.g. `--set na=0.1,kd=51,theta=0` (kd and gk odd integers).
    #[arg(long = "set")]
    pub set: Vec<String>,
    /// Motion kernel: `line` (physical, default) or `literal` (the paper's eq. 4–5 as printed).
    #[arg(long, default_value = "line")]
    pub motion: String,
    /// Wavelength of the diffraction (Airy) kernel in µm.
    #[arg(long, default_value_t = dgmn_optics::DEFAULT_WAVELENGTH_UM)]
    pub wavelength: f64,
}

impl ParamArgs {
    /// The parameters from the file and overrides, validated (with what the file records
    /// besides them: model, noise model, noise seed).
    pub fn load(&self) -> anyhow::Result<ParamsFile> {
        if self.params.is_none() && self.set.is_empty() {
            return Err(crate::exit::usage(
                "give the parameters with --params FILE.toml and/or --set name=value,...",
            ));
        }
        let mut f = match &self.params {
            Some(path) => load_params_file(path)?,
            None => ParamsFile::from_params(DgmnParams::default()),
        };
        // One list over every --set, so that a parameter given twice is an error.
        if !self.set.is_empty() {
            let joined = self.set.join(",");
            f.params
                .apply_overrides(&joined)
                .with_context(|| format!("--set {}", self.set.join(" --set ")))?;
        }
        Ok(f)
    }

    /// Render options from the flags (noise σ as in the paper).
    pub fn options(&self) -> anyhow::Result<RenderOptions> {
        let motion: MotionModel = self
            .motion
            .parse()
            .map_err(|e| crate::exit::usage(format!("--motion: {e}")))?;
        let o = RenderOptions {
            motion,
            wavelength_um: self.wavelength,
            ..RenderOptions::default()
        };
        o.validate().context("--wavelength")?;
        Ok(o)
    }
}

fn load_params_file(path: &Path) -> anyhow::Result<ParamsFile> {
    let text = dgmn_io::read_text(path)
        .with_context(|| format!("cannot read parameter file {}", path.display()))?;
    ParamsFile::from_toml_str(&text).with_context(|| format!("parameter file {}", path.display()))
}

/// A `params.toml` (and an `ideal.png` beside it) read from a fit directory must come from
/// that directory's one fit (`dgmn_io::check_fit_set`): a mixed pair would not reproduce the
/// fit's synthetic image. Files of other names, or directories without a set file, are not
/// checked.
fn check_fit_files(params: Option<&Path>, ideal: &Path) -> anyhow::Result<()> {
    let Some(params) = params else {
        return Ok(());
    };
    let dir_of = |p: &Path| -> std::path::PathBuf {
        let d = p.parent().unwrap_or(Path::new(""));
        let d = if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        };
        d.canonicalize().unwrap_or_else(|_| d.to_path_buf())
    };
    let dir = dir_of(params);
    if !dir.join(dgmn_io::FIT_SET_FILE).is_file() {
        return Ok(());
    }
    let mut names: Vec<&str> = Vec::new();
    for p in [params, ideal] {
        if let Some(n) = p.file_name().and_then(|n| n.to_str())
            && dgmn_fit::OUTPUT_FILES.contains(&n)
            && dir_of(p) == dir
        {
            names.push(n);
        }
    }
    dgmn_io::check_fit_set(&dir, &names)?;
    Ok(())
}

/// Run `dgmn degrade`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let summary = degrade(&args)?;
    crate::outln!("{}", serde_json::to_string_pretty(&summary)?)?;
    Ok(())
}

fn degrade(args: &Args) -> anyhow::Result<serde_json::Value> {
    let bits: BitDepth = args
        .bits
        .parse()
        .map_err(|e: String| crate::exit::usage(format!("--bits: {e}")))?;
    dgmn_io::FileKind::from_path(&args.out).context("--out")?;
    let file = args.params.load()?;
    let params = file.params;
    let model: Model = match &args.model {
        Some(m) => m
            .parse()
            .map_err(|e| crate::exit::usage(format!("--model: {e}")))?,
        None => file.model.unwrap_or_default(),
    };
    let mut options = args.params.options()?;
    let noise_seed = args.seed.or(file.noise_seed).unwrap_or(0);
    let seed = match args.noise.trim().to_ascii_lowercase().as_str() {
        "model" => {
            file.apply_recorded_noise(&mut options);
            Some(noise_seed)
        }
        "paper" => Some(noise_seed),
        "none" => None,
        other => {
            return Err(crate::exit::usage(format!(
                "--noise must be `model`, `paper` or `none`, got {other:?}"
            )));
        }
    };
    if let Some(s) = args.fixed_sigma {
        options.fixed_sigma = s;
        options.noise = None;
        options.validate().context("--fixed-sigma")?;
    }
    let ideal = dgmn_io::read_gray(&args.ideal).context("--ideal")?;
    check_fit_files(args.params.params.as_deref(), &args.ideal)?;
    // A fit's params.toml records the ranges it was planned for: planning the same FFT grid
    // reproduces its synthetic image exactly (another padding changes the last bits).
    let out = match &file.ranges {
        Some(r) => {
            let renderer =
                dgmn_degrade::Renderer::new(ideal.view(), &r.including(&params), options.clone())
                    .context("degradation failed")?;
            let mut scratch = renderer.scratch();
            let mut out = ndarray::Array2::zeros(renderer.dim());
            renderer
                .render(&params, model, seed, &mut scratch, &mut out)
                .context("degradation failed")?;
            out
        }
        None => dgmn_degrade::degrade(ideal.view(), &params, model, &options, seed)
            .context("degradation failed")?,
    };
    dgmn_io::write_gray(&args.out, &out, bits)?;
    let noise = match seed {
        Some(_) => options.noise_for(model),
        None => NoiseModel::None,
    };
    Ok(json!({
        "command": "degrade",
        "ideal": args.ideal.display().to_string(),
        "out": args.out.display().to_string(),
        "model": model.to_string(),
        "params": params,
        "motion_kernel": options.motion.to_string(),
        "wavelength_um": options.wavelength_um,
        "noise": noise,
        "seed": seed,
        "size": [out.nrows(), out.ncols()],
        "airy_radius_px": params.airy_radius_px(options.wavelength_um),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(dir: &Path, extra: &[&str]) -> Args {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            a: Args,
        }
        let ideal = dir.join("ideal.png");
        let img = ndarray::Array2::from_shape_fn((40, 40), |(i, j)| {
            if (i as f32 - 20.0).hypot(j as f32 - 20.0) < 8.0 {
                0.1
            } else {
                0.9
            }
        });
        dgmn_io::write_gray(&ideal, &img, BitDepth::Sixteen).unwrap();
        let mut v = vec![
            "x".to_string(),
            "--ideal".into(),
            ideal.display().to_string(),
        ];
        v.extend(extra.iter().map(|s| s.to_string()));
        Cli::parse_from(v).a
    }

    #[test]
    fn degrade_writes_png_and_npy_deterministically() {
        let dir = tempfile::tempdir().unwrap();
        let set = "na=0.1,kd=21,ks=0.5,gk=21,gs=1.5,kv=10,theta=45";
        for ext in ["png", "npy"] {
            let out = dir.path().join(format!("d.{ext}"));
            let o = out.display().to_string();
            let a = args(dir.path(), &["--set", set, "--seed", "3", "--out", &o]);
            degrade(&a).unwrap();
            let first = dgmn_io::read_gray(&out).unwrap();
            degrade(&a).unwrap();
            assert_eq!(first, dgmn_io::read_gray(&out).unwrap());
            assert_eq!(first.dim(), (40, 40));
        }
        let out = dir.path().join("n.npy").display().to_string();
        let a = args(
            dir.path(),
            &[
                "--set", set, "--noise", "none", "--model", "m1", "--out", &out,
            ],
        );
        let s = degrade(&a).unwrap();
        assert_eq!(s["noise"]["kind"], "none");
    }

    #[test]
    fn degrade_bad_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let o = dir.path().join("d.png").display().to_string();
        let e = degrade(&args(dir.path(), &["--set", "kd=50", "--out", &o])).unwrap_err();
        assert!(format!("{e:#}").contains("kd"), "{e:#}");
        assert!(degrade(&args(dir.path(), &["--out", &o])).is_err());
        assert!(
            degrade(&args(
                dir.path(),
                &["--set", "na=0.1", "--model", "m9", "--out", &o]
            ))
            .is_err()
        );
        assert!(
            degrade(&args(
                dir.path(),
                &["--set", "na=0.1", "--noise", "loud", "--out", &o]
            ))
            .is_err()
        );
        let bad = dir.path().join("d.bmp").display().to_string();
        assert!(degrade(&args(dir.path(), &["--set", "na=0.1", "--out", &bad])).is_err());
        let toml = dir.path().join("p.toml");
        std::fs::write(&toml, "na = 0.1\nkd = 52\nks = 0.5\ngk = 21\ngs = 1.0\n").unwrap();
        let t = toml.display().to_string();
        let e = degrade(&args(dir.path(), &["--params", &t, "--out", &o])).unwrap_err();
        assert!(
            format!("{e:#}").contains("`kd` = 52 must be an odd"),
            "{e:#}"
        );
    }
}
