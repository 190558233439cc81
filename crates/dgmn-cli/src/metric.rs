//! `dgmn metric`: score one or more candidate images against a reference.
//!
//! The reference is prepared once and the candidates are scored together (DISTS: batched forward
//! passes, so the weights are loaded once and a generation costs less per image). One line per
//! candidate, in the order given: the bare score for a single candidate, `score<TAB>path` for
//! several (or one JSON object per line with `--json`). Scores are in the metric's standard
//! orientation: SSIM and MS-SSIM as similarities
//! (1 = identical), DISTS and the weight-free `sdists` as distances (0 = identical). Without
//! `--metric` it uses the fitting default, MS-SSIM (chosen by the recovery study).

use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `dgmn metric`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Metric: ms-ssim (the fitting default), sdists, ssim or dists (needs --dists-weights).
    #[arg(long, default_value = dgmn_fit::DEFAULT_FIT_METRIC)]
    pub metric: String,
    /// DISTS weights (safetensors), made by `python tools/export_dists_weights.py --out FILE`.
    #[arg(long, value_name = "FILE")]
    pub dists_weights: Option<PathBuf>,
    /// Print the distance form (0 = identical, as fitting minimises) even for SSIM and MS-SSIM.
    #[arg(long)]
    pub distance: bool,
    /// Print a JSON object (metric, orientation, value) instead of the bare number.
    #[arg(long)]
    pub json: bool,
    /// Reference image (PNG, TIFF or .npy).
    pub a: PathBuf,
    /// Candidate image(s), the same size as the reference.
    #[arg(required = true, num_args = 1..)]
    pub b: Vec<PathBuf>,
}

/// Bytes per pixel of a metric's prepared reference and of one candidate being scored, both
/// rounded up from what the code allocates and checked against the peak memory of
/// `dgmn metric REF REF` on a 4000×4000 image (whole process, 16 Mpx): SSIM keeps the
/// reference and its two filtered moments in `f64` (24 B/px; measured 33 B/px in all against
/// the 56 estimated); MS-SSIM that on a pyramid (measured 49 against 88); `sdists` its
/// pyramids and channel sums (measured 59 against 72); DISTS the VGG16 feature maps (64
/// channels of `f32` at full resolution, two of them, and the next stages' at a quarter).
fn metric_bytes_per_pixel(name: &str) -> (u64, u64) {
    match name {
        "ssim" => (24, 24),
        "ms-ssim" => (40, 40),
        "sdists" => (40, 24),
        _ => (1024, 1024),
    }
}

/// Refuse, from the images' headers and before anything is decoded, a metric whose images and
/// working memory would need more than [`crate::limits::MAX_WORKING_BYTES`]: every image is
/// held as `f32` (4 B/px), the reference's prepared form, and one candidate's work per thread.
fn check_memory(metric: &str, args: &Args) -> anyhow::Result<()> {
    let Ok(dims) = dgmn_io::image_size(&args.a) else {
        return Ok(()); // the read below reports the file
    };
    let (prepared, per_candidate) = metric_bytes_per_pixel(metric);
    let threads = rayon::current_num_threads().min(args.b.len()).max(1) as u64;
    let per_px = 4 * (1 + args.b.len() as u64) + prepared + per_candidate * threads;
    crate::limits::check_pixels(
        &args.a,
        dims,
        per_px,
        &format!("--metric {metric} against {} candidate(s)", args.b.len()),
        "crop or downscale the images, or score fewer candidates at once",
    )
}

/// Run `dgmn metric`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let metric = dgmn_iqa::metric_by_name(&args.metric, args.dists_weights.as_deref())?;
    check_memory(metric.name(), &args)?;
    // dgmn-io's errors name the file already.
    let a = dgmn_io::read_gray(&args.a).context("reference image")?;
    let cands = args
        .b
        .iter()
        .map(|p| dgmn_io::read_gray(p).context("candidate image"))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let prepared = metric.prepare(&a)?;
    let refs: Vec<&ndarray::Array2<f32>> = cands.iter().collect();
    let distances = prepared.distance_batch(&refs);
    let similarity = dgmn_iqa::is_similarity(metric.name()) && !args.distance;
    let orientation = if similarity { "similarity" } else { "distance" };
    let many = args.b.len() > 1;
    for (path, d) in args.b.iter().zip(distances) {
        let distance =
            d.with_context(|| format!("scoring {} against {}", path.display(), args.a.display()))?;
        // The readers refuse values beyond ±1e6; should a score still not be a number, it is
        // an error, never a NaN printed with exit 0.
        if !distance.is_finite() {
            anyhow::bail!(
                "scoring {} against {}: the {} score is {distance} (not a number): the images' \
                 values are out of the range the metric computes in",
                path.display(),
                args.a.display(),
                metric.name()
            );
        }
        let value = if similarity { 1.0 - distance } else { distance };
        let line = if args.json {
            let mut j = serde_json::json!({ "metric": metric.name(), "orientation": orientation, "value": value });
            if many {
                j["candidate"] = serde_json::json!(path.display().to_string());
            }
            j.to_string()
        } else if many {
            format!("{value:.6}\t{}", path.display())
        } else {
            format!("{value:.6}")
        };
        crate::outln!("{line}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    fn args(metric: &str, a: PathBuf, b: PathBuf) -> Args {
        Args {
            metric: metric.into(),
            dists_weights: None,
            distance: false,
            json: false,
            a,
            b: vec![b],
        }
    }

    #[test]
    fn scores_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let img = Array2::from_shape_fn((40, 50), |(r, c)| ((r * 3 + c) % 17) as f32 / 17.0);
        let (pa, pb, pc) = (
            dir.path().join("a.png"),
            dir.path().join("b.png"),
            dir.path().join("c.png"),
        );
        dgmn_io::write_gray(&pa, &img, dgmn_io::BitDepth::Eight).unwrap();
        dgmn_io::write_gray(&pb, &img.mapv(|v| 0.9 * v + 0.05), dgmn_io::BitDepth::Eight).unwrap();
        dgmn_io::write_gray(
            &pc,
            &Array2::<f32>::zeros((40, 49)),
            dgmn_io::BitDepth::Eight,
        )
        .unwrap();
        for m in ["sdists", "ssim", "ms-ssim"] {
            run(args(m, pa.clone(), pb.clone())).unwrap();
        }
        let mut several = args("ssim", pa.clone(), pb.clone());
        several.b.push(pa.clone());
        run(several).unwrap();
        let mut bad = args("ssim", pa.clone(), pb.clone());
        bad.b.push(dir.path().join("missing.png"));
        let err = run(bad).unwrap_err();
        assert!(format!("{err:#}").contains("missing.png"), "{err:#}");
        let err = run(args("ssim", pa.clone(), pc)).unwrap_err();
        assert!(format!("{err:#}").contains("sizes differ"), "{err:#}");
        let err = run(args("dists", pa.clone(), pb.clone())).unwrap_err();
        assert!(format!("{err:#}").contains("export_dists_weights.py"));
        assert!(run(args("nope", pa, pb)).is_err());
    }
}
