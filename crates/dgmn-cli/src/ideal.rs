//! `dgmn ideal`: make an ideal (sharp) droplet image, either generated
//! (`--shape round|tail|satellites`, or a random droplet with `--seed`) or derived
//! from a real photograph (`--from real.png`). Prints one JSON object describing
//! what was written.

use std::path::PathBuf;

use anyhow::{Context, bail};
use dgmn_droplet::{
    BrightSpot, DropletSpec, RandomDropletConfig, SegmentOptions, Shape, ideal_from_real,
    render_ideal,
};
use dgmn_io::BitDepth;
use serde_json::json;

/// Arguments of `dgmn ideal`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Generated droplet shape: round, tail or satellites (default round; with --seed,
    /// restricts the random draw to this shape).
    #[arg(long, conflicts_with = "from")]
    pub shape: Option<String>,
    /// Image size in pixels: `N` (square) or `HxW`.
    #[arg(long, default_value = "230", conflicts_with = "from")]
    pub size: String,
    /// Main drop diameter in pixels (default 0.35 × the smaller side; with --seed, drawn
    /// from 12–26 µm at 4 px/µm unless given).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "from")]
    pub diameter: Option<f64>,
    /// Flight angle in degrees (0° = +x, 90° = down; default 90°, the paper's vertical
    /// flight; the tail points the other way).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "from")]
    pub angle: Option<f64>,
    /// Centre of the main drop as `X,Y` in pixels (default: the whole silhouette centred).
    #[arg(long, conflicts_with = "from")]
    pub center: Option<String>,
    /// Draw a random droplet (shape, size, angle, levels, position) from this seed.
    #[arg(long, conflicts_with = "from")]
    pub seed: Option<u64>,
    /// Sample index of the random droplet (with --seed): `dgmn synth` sample i uses index i.
    #[arg(long, default_value_t = 0, requires = "seed")]
    pub index: u64,
    /// Background gray level in [0, 1] (default 0.9, or drawn with --seed).
    #[arg(long, conflicts_with = "from")]
    pub background: Option<f32>,
    /// Droplet gray level in [0, 1] (default 0.1, or drawn with --seed).
    #[arg(long, conflicts_with = "from")]
    pub droplet: Option<f32>,
    /// Add a bright central spot of this diameter (fraction of the drop's, in (0, 1));
    /// off by default: the DGMN ideal is a flat silhouette.
    #[arg(long, conflicts_with = "from")]
    pub spot: Option<f64>,
    /// Gray level of the bright spot.
    #[arg(long, default_value_t = 0.95, requires = "spot")]
    pub spot_level: f32,
    /// Derive the ideal from this real photograph (PNG/TIFF/.npy) instead.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// With --from: also write the droplet mask (white = droplet) here.
    #[arg(long, requires = "from")]
    pub mask_out: Option<PathBuf>,
    /// With --from: Gaussian smoothing σ (px) before thresholding.
    #[arg(long, default_value_t = 1.0, requires = "from")]
    pub sigma: f64,
    /// With --from: fixed threshold instead of Otsu's.
    #[arg(long, allow_negative_numbers = true, requires = "from")]
    pub threshold: Option<f32>,
    /// With --from: drop components smaller than this many pixels.
    #[arg(long, default_value_t = 30, requires = "from")]
    pub min_area: usize,
    /// With --from: quantile of the smoothed dark core taken as the droplet level (0.5 = median;
    /// the default 0.05 copes with blurred droplets, whose core the blur lightens).
    #[arg(long, default_value_t = 0.05, requires = "from")]
    pub droplet_quantile: f32,
    /// With --from: do not anti-alias the painted outline.
    #[arg(long, requires = "from")]
    pub no_antialias: bool,
    /// With --from: the backlight of the ideal: poly2 (default: a field fitted to the
    /// background), poly1–poly4, or flat (the paper's one level).
    #[arg(long, requires = "from")]
    pub backlight: Option<String>,
    /// With --from: the bright central spot: copy (default: the photograph's own), level, or
    /// none (filled dark, as the paper).
    #[arg(long, requires = "from")]
    pub keep_spot: Option<String>,
    /// With --from: the bright rim ring outside the outline: auto (default) or none.
    #[arg(long, requires = "from")]
    pub rim: Option<String>,
    /// With --from: the paper's ideal (flat backlight, spot filled dark, no rim); the three
    /// options above override it.
    #[arg(long, requires = "from")]
    pub paper: bool,
    /// Bits per sample of PNG/TIFF output: 8 or 16 (.npy is float32).
    #[arg(long, default_value = "16")]
    pub bits: String,
    /// Output image: .png, .tif/.tiff or .npy.
    #[arg(long)]
    pub out: PathBuf,
}

fn parse_size(s: &str) -> anyhow::Result<(usize, usize)> {
    let parse = |t: &str| -> anyhow::Result<usize> {
        let v: usize = t
            .trim()
            .parse()
            .with_context(|| format!("--size {s:?}: {t:?} is not a whole number"))?;
        if v == 0 {
            bail!("--size {s:?}: sides must be at least 1 pixel");
        }
        Ok(v)
    };
    match s.split_once(['x', 'X']) {
        Some((h, w)) => Ok((parse(h)?, parse(w)?)),
        None => {
            let n = parse(s)?;
            Ok((n, n))
        }
    }
}

fn parse_center(s: &str) -> anyhow::Result<(f64, f64)> {
    let (x, y) = s
        .split_once(',')
        .with_context(|| format!("--center {s:?}: expected X,Y"))?;
    let p = |t: &str| -> anyhow::Result<f64> {
        t.trim()
            .parse()
            .with_context(|| format!("--center {s:?}: {t:?} is not a number"))
    };
    Ok((p(x)?, p(y)?))
}

/// Run `dgmn ideal`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let bits: BitDepth = args
        .bits
        .parse()
        .map_err(|e: String| crate::exit::usage(format!("--bits: {e}")))?;
    dgmn_io::FileKind::from_path(&args.out).context("--out")?;
    let summary = match &args.from {
        Some(real) => from_real(&args, real, bits)?,
        None => generate(&args, bits)?,
    };
    crate::outln!("{}", serde_json::to_string_pretty(&summary)?)?;
    Ok(())
}

fn generate(args: &Args, bits: BitDepth) -> anyhow::Result<serde_json::Value> {
    let (h, w) = parse_size(&args.size)?;
    let shape: Option<Shape> = args
        .shape
        .as_deref()
        .map(str::parse)
        .transpose()
        .context("--shape")?;
    let mut spec = match args.seed {
        Some(seed) => {
            let cfg = RandomDropletConfig {
                height: h,
                width: w,
                shapes: shape.map_or_else(|| Shape::ALL.to_vec(), |s| vec![s]),
                ..Default::default()
            };
            DropletSpec::random(seed, args.index, &cfg)?
        }
        None => {
            let d = args.diameter.unwrap_or(0.35 * h.min(w) as f64);
            let mut s = DropletSpec::new(shape.unwrap_or(Shape::Round), h, w, d);
            if let Some(a) = args.angle {
                s.angle_deg = a;
            }
            s.centered()
        }
    };
    if args.seed.is_some() {
        // Explicit options override the random draw (the position is kept).
        if let Some(d) = args.diameter {
            let k = d / spec.diameter;
            spec.diameter = d;
            for s in &mut spec.satellites {
                s.behind *= k;
                s.lateral *= k;
                s.diameter *= k;
            }
        }
        if let Some(a) = args.angle {
            spec.angle_deg = a;
        }
    }
    if let Some(c) = &args.center {
        let (x, y) = parse_center(c)?;
        spec.cx = x;
        spec.cy = y;
    }
    if let Some(b) = args.background {
        spec.background = b;
    }
    if let Some(d) = args.droplet {
        spec.droplet = d;
    }
    if let Some(r) = args.spot {
        spec.spot = Some(BrightSpot {
            diameter_ratio: r,
            level: args.spot_level,
        });
    }
    let img = render_ideal(&spec).context("cannot render the droplet")?;
    dgmn_io::write_gray(&args.out, &img, bits)?;
    Ok(json!({
        "out": args.out,
        "bits": bits.to_string(),
        "spec": spec,
    }))
}

fn from_real(
    args: &Args,
    real: &std::path::Path,
    bits: BitDepth,
) -> anyhow::Result<serde_json::Value> {
    if let Some(m) = &args.mask_out {
        dgmn_io::FileKind::from_path(m).context("--mask-out")?;
    }
    let img = dgmn_io::read_gray(real)?;
    let base = if args.paper {
        SegmentOptions::paper()
    } else {
        SegmentOptions::default()
    };
    let mut opts = SegmentOptions {
        smooth_sigma: args.sigma,
        threshold: args.threshold,
        min_area_px: args.min_area,
        antialias: !args.no_antialias,
        droplet_quantile: args.droplet_quantile,
        ..base
    };
    if let Some(b) = &args.backlight {
        opts.backlight = b.parse().context("--backlight")?;
    }
    if let Some(v) = &args.keep_spot {
        opts.spot = v.parse().context("--keep-spot")?;
    }
    if let Some(v) = &args.rim {
        opts.rim = v.parse().context("--rim")?;
    }
    let res = ideal_from_real(&img, &opts)
        .with_context(|| format!("{}: cannot derive an ideal image", real.display()))?;
    dgmn_io::write_gray(&args.out, &res.ideal, bits)?;
    if let Some(m) = &args.mask_out {
        let mask = res.mask.mapv(|v| if v { 1.0f32 } else { 0.0 });
        dgmn_io::write_gray(m, &mask, BitDepth::Eight)?;
    }
    Ok(json!({
        "from": real,
        "out": args.out,
        "mask_out": args.mask_out,
        "bits": bits.to_string(),
        "size": [img.nrows(), img.ncols()],
        "threshold": res.threshold,
        "background": res.background,
        "droplet": res.droplet,
        "filled_px": res.filled_px,
        "components": res.components,
        "options": opts,
        "transmission": res.transmission,
        "backlight_degree": res.backlight.degree,
        "backlight_unevenness": res.backlight.unevenness(),
        "spot": res.spot,
        "rim": res.rim,
        "notes": res.notes,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Wrap {
        #[command(flatten)]
        args: Args,
    }

    fn args(v: &[&str]) -> Args {
        Wrap::try_parse_from(std::iter::once("ideal").chain(v.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn sizes_and_centres_parse() {
        assert_eq!(parse_size("230").unwrap(), (230, 230));
        assert_eq!(parse_size("120x200").unwrap(), (120, 200));
        assert!(parse_size("0").is_err() && parse_size("12xq").is_err());
        assert_eq!(parse_center("3.5, 7").unwrap(), (3.5, 7.0));
        assert!(parse_center("3").is_err());
    }

    #[test]
    fn generate_then_derive_from_the_generated_image() {
        let dir = tempfile::tempdir().unwrap();
        let ideal = dir.path().join("ideal.png");
        let s = ideal.to_str().unwrap();
        run(args(&[
            "--shape",
            "satellites",
            "--size",
            "160",
            "--out",
            s,
        ]))
        .unwrap();
        let img = dgmn_io::read_gray(&ideal).unwrap();
        assert_eq!(img.dim(), (160, 160));
        let back = dir.path().join("back.npy");
        let mask = dir.path().join("mask.png");
        run(args(&[
            "--from",
            s,
            "--out",
            back.to_str().unwrap(),
            "--mask-out",
            mask.to_str().unwrap(),
        ]))
        .unwrap();
        let derived = dgmn_io::read_gray(&back).unwrap();
        let m = dgmn_io::read_gray(&mask).unwrap();
        let mad: f32 = img
            .iter()
            .zip(derived.iter())
            .map(|(a, b)| (a - b).abs())
            .sum::<f32>()
            / img.len() as f32;
        assert!(mad < 3e-3, "{mad}");
        assert!(m.iter().all(|&v| v == 0.0 || v == 1.0));
        assert!(m.iter().any(|&v| v == 1.0));
    }

    #[test]
    fn random_droplets_follow_the_seed_and_options_conflict() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.png");
        let b = dir.path().join("b.png");
        for p in [&a, &b] {
            run(args(&[
                "--seed",
                "9",
                "--index",
                "4",
                "--out",
                p.to_str().unwrap(),
            ]))
            .unwrap();
        }
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert!(
            Wrap::try_parse_from([
                "ideal", "--from", "x.png", "--shape", "round", "--out", "o.png"
            ])
            .is_err()
        );
        let err = run(args(&["--diameter", "-3", "--out", a.to_str().unwrap()])).unwrap_err();
        assert!(format!("{err:#}").contains("diameter"), "{err:#}");
    }
}
