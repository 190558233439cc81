//! `dgmn kernel`: write a blur kernel (diffraction, defocus, motion or the
//! composite PSF of a model) as a float64 `.npy` (or, for a look, a PNG/TIFF
//! scaled to its maximum). Prints one JSON object describing it.
//!
//! ```text
//! dgmn kernel --kind composite --params params.toml --out k.npy
//! dgmn kernel --kind motion --set kv=40,theta=30 --motion literal --out v.png
//! ```

use std::path::PathBuf;

use anyhow::Context;
use dgmn_degrade::{Model, psf, psf_parts};
use dgmn_io::BitDepth;
use serde_json::json;

use crate::degrade::ParamArgs;

/// Arguments of `dgmn kernel`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// diffraction (D), defocus (Σ α_m G_m), motion (V) or composite (the model's PSF).
    #[arg(long)]
    pub kind: String,
    /// Model of the composite kernel (m1/m3 have no motion blur).
    #[arg(long, default_value = "dgmn")]
    pub model: String,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Output: .npy (float64, sums to 1) or .png/.tif (scaled so that the maximum is white).
    #[arg(long)]
    pub out: PathBuf,
}

/// The kernels `--kind` names.
const KINDS: [&str; 4] = ["diffraction", "defocus", "motion", "composite"];

/// Run `dgmn kernel`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let summary = kernel(&args)?;
    crate::outln!("{}", serde_json::to_string_pretty(&summary)?)?;
    Ok(())
}

fn kernel(args: &Args) -> anyhow::Result<serde_json::Value> {
    let model: Model = args
        .model
        .parse()
        .map_err(|e| crate::exit::usage(format!("--model: {e}")))?;
    let kind = args.kind.trim().to_ascii_lowercase();
    // The kind first: an unknown one is named before any parameter is asked for.
    if !KINDS.contains(&kind.as_str()) {
        return Err(crate::exit::usage(format!(
            "--kind must be diffraction, defocus, motion or composite, got {:?}",
            args.kind
        )));
    }
    let out_kind = dgmn_io::FileKind::from_path(&args.out).context("--out")?;
    let params = args.params.load()?.params;
    let options = args.params.options()?;
    let k = match kind.as_str() {
        "diffraction" => psf_parts(&params, Model::M1, &options)?.diffraction,
        "defocus" => psf_parts(&params, Model::M1, &options)?.defocus,
        "motion" => psf_parts(&params, Model::Dgmn, &options)?
            .motion
            .context("motion kernel missing")?,
        "composite" => psf(&params, model, &options)?,
        other => {
            return Err(crate::exit::usage(format!(
                "--kind must be diffraction, defocus, motion or composite, got {other:?}"
            )));
        }
    };
    match out_kind {
        dgmn_io::FileKind::Npy => dgmn_io::write_npy_f64(&args.out, k.array())?,
        _ => {
            let max = k.array().fold(0.0f64, |a, &b| a.max(b));
            let img = k.array().mapv(|v| (v / max) as f32);
            dgmn_io::write_gray(&args.out, &img, BitDepth::Sixteen)?;
        }
    }
    let m = k.moments();
    Ok(json!({
        "command": "kernel",
        "kind": kind,
        "model": model.to_string(),
        "out": args.out.display().to_string(),
        "params": params,
        "motion_kernel": options.motion.to_string(),
        "size": [k.dim().0, k.dim().1],
        "sum": k.sum(),
        "moments": { "mean_x": m.mean_x, "mean_y": m.mean_y, "var_x": m.var_x, "var_y": m.var_y, "cov_xy": m.cov_xy },
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        a: Args,
    }

    #[test]
    fn writes_npy_that_sums_to_one() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("k.npy");
        let o = out.display().to_string();
        for kind in ["diffraction", "defocus", "motion", "composite"] {
            let a = Cli::parse_from([
                "x",
                "--kind",
                kind,
                "--set",
                "na=0.1,kd=21,ks=0.5,gk=15,gs=2,kv=9,theta=30",
                "--out",
                &o,
            ])
            .a;
            let s = kernel(&a).unwrap();
            let k = dgmn_io::read_npy_f64(&out).unwrap();
            assert!((k.sum() - 1.0).abs() < 1e-9, "{kind}");
            assert_eq!(s["size"][0].as_u64().unwrap() as usize, k.nrows());
        }
        let a = Cli::parse_from(["x", "--kind", "blur", "--set", "na=0.1", "--out", &o]).a;
        assert!(kernel(&a).is_err());
    }
}
