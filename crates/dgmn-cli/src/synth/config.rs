//! `dgmn synth`'s arguments read into a [`SynthConfig`] and the PNG encoding.

use std::fs;

use anyhow::{Context, Result, bail};
use dgmn_io::PngCompression;
use dgmn_synth::{Centre, SynthConfig};

use super::Args;
use crate::exit::usage;

/// `--png-compression`'s value.
pub(super) fn parse_png_compression(s: &str) -> Result<PngCompression> {
    Ok(match s {
        "auto" => PngCompression::Auto,
        "fast" => PngCompression::Fast,
        "stored" => PngCompression::Stored,
        "best" => PngCompression::Best,
        other => {
            return Err(usage(format!(
                "--png-compression {other:?}: auto, fast, stored or best"
            )));
        }
    })
}

/// Load the fits (or the single parameter file, or the camera) and the ranges into a config.
pub(super) fn build_config(args: &Args) -> Result<SynthConfig> {
    let scene = match args.scene.as_deref().map(str::trim) {
        None => {
            if args.params.is_some() {
                "procedural"
            } else {
                "camera"
            }
        }
        Some(s @ ("camera" | "procedural")) => s,
        Some(other) => {
            return Err(usage(format!("--scene {other:?}: camera or procedural")));
        }
    };
    if scene == "camera" && args.params.is_some() {
        return Err(usage(
            "--scene camera needs --camera DIR or --fits DIR...: a parameter file has no scene"
                .to_string(),
        ));
    }
    if scene == "procedural" && args.camera.is_some() {
        return Err(usage(
            "--scene procedural cannot be used with --camera (give the fits with --fits)"
                .to_string(),
        ));
    }
    if scene == "camera" && args.shapes.is_some() {
        return Err(usage(
            "--shapes chooses procedural droplets: camera scenes draw the camera's own drop \
             shapes (add --scene procedural to use --shapes with --fits)"
                .to_string(),
        ));
    }
    if scene == "camera" {
        let camera = match &args.camera {
            Some(dir) => dgmn_synth::load_camera(dir)?,
            None => dgmn_synth::camera_of_fits(&args.fits)?,
        };
        let mut config = SynthConfig::for_camera(camera);
        if let Some(p) = &args.ranges {
            let text = fs::read_to_string(p)
                .with_context(|| format!("cannot read the ranges file {}", p.display()))?;
            config.ranges = dgmn_synth::parse_ranges(&text)
                .with_context(|| format!("ranges file {} is malformed", p.display()))?;
        }
        config.seed = args.seed;
        config.count = args.count;
        config.size = args.size;
        let model: dgmn_degrade::Model = args
            .model
            .parse()
            .map_err(|e| usage(format!("--model: {e}")))?;
        if model != config.model {
            return Err(usage(format!(
                "--model {model}: the camera's photographs were fitted with {}",
                config.model
            )));
        }
        if let Some(j) = args.jitter {
            config.jitter = j;
        }
        return Ok(config);
    }
    let mut centres = Vec::new();
    let mut recorded: Vec<Option<dgmn_degrade::ParamRanges>> = Vec::new();
    if let Some(p) = &args.params {
        let text = fs::read_to_string(p)
            .with_context(|| format!("cannot read the parameter file {}", p.display()))?;
        let file = dgmn_synth::parse_params(&text)
            .with_context(|| format!("parameter file {} is malformed", p.display()))?;
        recorded.push(file.ranges);
        centres.push(Centre {
            name: p.display().to_string(),
            params: file.params,
            noise: file.noise,
        });
    }
    for dir in &args.fits {
        if !dir.is_dir() {
            bail!(
                "fit directory {} does not exist or is not a directory",
                dir.display()
            );
        }
        let p = dir.join("params.toml");
        let text = fs::read_to_string(&p).with_context(|| {
            format!(
                "unreadable fit directory {}: cannot read {} (is it the --out of `dgmn fit`?)",
                dir.display(),
                p.display()
            )
        })?;
        let file = dgmn_synth::parse_params(&text)
            .with_context(|| format!("fit {}: params.toml is malformed", dir.display()))?;
        // A fit's params.toml must be the one its set lists (not left by another fit).
        dgmn_io::check_fit_set(dir, &["params.toml"])?;
        recorded.push(file.ranges);
        centres.push(Centre {
            name: dir.display().to_string(),
            params: file.params,
            noise: file.noise,
        });
    }
    let ranges = match &args.ranges {
        Some(p) => {
            let text = fs::read_to_string(p)
                .with_context(|| format!("cannot read the ranges file {}", p.display()))?;
            dgmn_synth::parse_ranges(&text)
                .with_context(|| format!("ranges file {} is malformed", p.display()))?
        }
        // The fits' own ranges (a camera fit records them), joined; Table 3 for files that
        // record none.
        None if recorded.iter().any(Option::is_some) => recorded
            .iter()
            .map(|r| r.unwrap_or_else(dgmn_degrade::ParamRanges::table3))
            .reduce(|a, b| a.hull(&b))
            .unwrap_or_else(dgmn_degrade::ParamRanges::table3),
        None => dgmn_degrade::ParamRanges::table3(),
    };
    let mut config = SynthConfig::new(centres);
    config.seed = args.seed;
    config.count = args.count;
    config.size = args.size;
    config.model = args
        .model
        .parse()
        .map_err(|e| usage(format!("--model: {e}")))?;
    config.jitter = args.jitter.unwrap_or(0.1);
    if let Some(shapes) = &args.shapes {
        config.shapes = dgmn_synth::parse_shapes(shapes).map_err(usage)?;
    }
    config.ranges = ranges;
    if let Some(px) = args.px_per_um {
        config.droplet.px_per_um = px;
    }
    Ok(config)
}
