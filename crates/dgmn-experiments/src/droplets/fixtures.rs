//! The synthetic droplet fixtures X1–X9 (`fixtures/droplets/`): nine
//! 230×230 backlit droplet images made from the ideal-droplet generator and
//! the DGMN renderer with **hidden** parameters spread over the search box
//! (three near the lower corner, three in the middle, three near the upper
//! corner), plus effects DGMN does not model, so that no model fits them
//! perfectly:
//!
//! * uneven backlight: a smooth multiplicative field (linear gradient of a
//!   few percent plus a radial fall-off);
//! * a faint second droplet (X2, X4, X6, X8): a small, strongly defocused
//!   drop elsewhere in the field, 15–25 % contrast;
//! * slight sensor gain and offset differences (gain 0.95–1.04, offset
//!   ±0.02), then 8-bit quantisation.
//!
//! Written: `X{i}.png` (the fixture), `ideal/X{i}.png` (the sharp
//! silhouette the fixture was rendered from, without the second droplet)
//! and `hidden_params.toml` (the truth in physical units and normalised
//! coordinates, the noise seed, the effects), which only the recovery study
//! and its test read.
//!
//! Regenerate with `cargo xtask droplet-fixtures` (writes
//! `fixtures/droplets/`; deterministic for the seeds below).

use crate::{ExpError, Result};
use dgmn_degrade::{DgmnParams, Model, ParamRanges, ParamSpace};
use dgmn_droplet::{DropletSpec, Shape};
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One fixture's recipe.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FixtureSpec {
    /// Name (`X1` … `X9`).
    pub name: String,
    /// Where the truth lies in the box: `lower`, `middle`, `upper`.
    pub region: String,
    /// The hidden parameters in the normalised box (0, 100)^7 (Table 3 ranges).
    pub x_normalised: Vec<f64>,
    /// The hidden parameters in physical units.
    pub params: DgmnParams,
    /// Noise seed of the render.
    pub noise_seed: u64,
    /// The droplet silhouette.
    pub droplet: DropletSpec,
    /// Backlight gradient along x and y (fraction over the image) and radial fall-off.
    pub backlight: [f64; 3],
    /// Sensor gain and offset.
    pub gain_offset: [f64; 2],
    /// Second droplet: centre x, y (px), diameter (px), blur sigma (px), contrast; `None` for none.
    pub second_droplet: Option<[f64; 5]>,
}

/// The file `hidden_params.toml`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HiddenParams {
    /// How the file was made.
    pub note: String,
    /// The fixtures.
    pub fixture: Vec<FixtureSpec>,
}

/// Normalised truths: three near the lower corner, three in the middle,
/// three near the upper corner (coordinates na, kd, ks, gk, gs, kv, theta).
const TRUTHS: [(&str, [f64; 7]); 9] = [
    ("lower", [12.0, 18.0, 10.0, 15.0, 8.0, 12.0, 20.0]),
    ("lower", [8.0, 25.0, 20.0, 10.0, 15.0, 5.0, 30.0]),
    ("lower", [20.0, 12.0, 15.0, 22.0, 12.0, 18.0, 10.0]),
    ("middle", [45.0, 55.0, 50.0, 48.0, 52.0, 40.0, 50.0]),
    ("middle", [55.0, 45.0, 60.0, 55.0, 45.0, 60.0, 45.0]),
    ("middle", [50.0, 60.0, 40.0, 42.0, 58.0, 50.0, 60.0]),
    ("upper", [85.0, 80.0, 88.0, 82.0, 85.0, 90.0, 75.0]),
    ("upper", [90.0, 88.0, 80.0, 90.0, 78.0, 85.0, 88.0]),
    ("upper", [80.0, 92.0, 85.0, 86.0, 90.0, 80.0, 92.0]),
];

/// The nine recipes (deterministic).
///
/// # Errors
/// If the ranges cannot decode the truths.
pub fn fixture_specs() -> Result<Vec<FixtureSpec>> {
    let space = ParamSpace::new(Model::Dgmn, ParamRanges::default()).map_err(inv)?;
    let shapes = [
        Shape::Round,
        Shape::Tail,
        Shape::Round,
        Shape::Satellites,
        Shape::Round,
        Shape::Tail,
        Shape::Round,
        Shape::Satellites,
        Shape::Round,
    ];
    let diam = [96.0, 70.0, 110.0, 64.0, 88.0, 76.0, 100.0, 60.0, 84.0];
    let mut out = Vec::new();
    for (i, (region, x)) in TRUTHS.iter().enumerate() {
        let params = space.decode(x).map_err(inv)?;
        let mut d = DropletSpec::new(shapes[i], 230, 230, diam[i]);
        d.angle_deg = params.theta;
        d.background = 0.88 + 0.01 * (i % 4) as f32;
        d.droplet = 0.08 + 0.02 * (i % 3) as f32;
        let d = d.centered();
        let k = i as f64;
        let second = if i % 2 == 1 {
            Some([
                40.0 + 17.0 * k % 50.0,
                185.0 - 11.0 * k % 40.0,
                22.0 + 2.0 * k,
                6.0,
                0.15 + 0.025 * (k % 4.0),
            ])
        } else {
            None
        };
        out.push(FixtureSpec {
            name: format!("X{}", i + 1),
            region: (*region).into(),
            x_normalised: x.to_vec(),
            params,
            noise_seed: 1000 + i as u64,
            droplet: d,
            backlight: [
                0.04 * ((k * 1.7).sin()),
                0.03 * ((k * 2.3).cos()),
                0.03 + 0.005 * (k % 3.0),
            ],
            gain_offset: [0.95 + 0.01 * (i as f64 % 10.0), 0.02 * ((k * 0.9).sin())],
            second_droplet: second,
        });
    }
    Ok(out)
}

fn inv(e: impl std::fmt::Display) -> ExpError {
    ExpError::Invalid {
        name: "droplet fixture",
        reason: e.to_string(),
    }
}

/// A separable Gaussian blur with edge replication (for the second droplet).
fn gaussian_blur(img: &Array2<f32>, sigma: f64) -> Array2<f32> {
    let r = (3.0 * sigma).ceil() as isize;
    let w: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = w.iter().sum();
    let (h, wd) = img.dim();
    let mut tmp = Array2::<f32>::zeros((h, wd));
    for y in 0..h {
        for x in 0..wd {
            let mut acc = 0.0;
            for (j, wt) in w.iter().enumerate() {
                let xx = (x as isize + j as isize - r).clamp(0, wd as isize - 1) as usize;
                acc += wt * img[[y, xx]] as f64;
            }
            tmp[[y, x]] = (acc / s) as f32;
        }
    }
    let mut out = Array2::<f32>::zeros((h, wd));
    for y in 0..h {
        for x in 0..wd {
            let mut acc = 0.0;
            for (j, wt) in w.iter().enumerate() {
                let yy = (y as isize + j as isize - r).clamp(0, h as isize - 1) as usize;
                acc += wt * tmp[[yy, x]] as f64;
            }
            out[[y, x]] = (acc / s) as f32;
        }
    }
    out
}

/// Apply the effects DGMN does not model to a DGMN render.
pub fn apply_unmodelled(spec: &FixtureSpec, rendered: &Array2<f32>) -> Array2<f32> {
    let (h, w) = rendered.dim();
    let mut img = rendered.clone();
    if let Some([cx, cy, dia, sigma, contrast]) = spec.second_droplet {
        let mut mask = Array2::<f32>::zeros((h, w));
        for ((y, x), m) in mask.indexed_iter_mut() {
            let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
            *m = (0.5 * dia - d + 0.5).clamp(0.0, 1.0) as f32;
        }
        let blurred = gaussian_blur(&mask, sigma);
        img.zip_mut_with(&blurred, |v, &m| *v *= 1.0 - contrast as f32 * m);
    }
    let [gx, gy, rad] = spec.backlight;
    let [gain, offset] = spec.gain_offset;
    let (cxm, cym) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let rmax2 = cxm * cxm + cym * cym;
    for ((y, x), v) in img.indexed_iter_mut() {
        let (u, t) = ((x as f64 - cxm) / w as f64, (y as f64 - cym) / h as f64);
        let r2 = ((x as f64 - cxm).powi(2) + (y as f64 - cym).powi(2)) / rmax2;
        let field = 1.0 + gx * u * 2.0 + gy * t * 2.0 - rad * r2;
        let q = (gain * field * *v as f64 + offset).clamp(0.0, 1.0);
        *v = ((q * 255.0).round() / 255.0) as f32;
    }
    img
}

/// Render one fixture: `(ideal, fixture image)`.
///
/// # Errors
/// Droplet or renderer failures.
pub fn render_fixture(spec: &FixtureSpec) -> Result<(Array2<f32>, Array2<f32>)> {
    let ideal = dgmn_droplet::render_ideal(&spec.droplet).map_err(inv)?;
    let r = dgmn_fit::render_once(
        &ideal,
        &spec.params,
        Model::Dgmn,
        &ParamRanges::default(),
        Some(spec.noise_seed),
    )
    .map_err(inv)?;
    Ok((ideal, apply_unmodelled(spec, &r)))
}

/// Write the fixtures into `dir` (`X{i}.png`, `ideal/X{i}.png`,
/// `hidden_params.toml`).
///
/// # Errors
/// Rendering or I/O failures.
pub fn write_fixtures(dir: &Path) -> Result<Vec<FixtureSpec>> {
    let specs = fixture_specs()?;
    std::fs::create_dir_all(dir.join("ideal")).map_err(|e| ExpError::io(dir, e))?;
    for s in &specs {
        let (ideal, img) = render_fixture(s)?;
        let p = dir.join(format!("{}.png", s.name));
        dgmn_io::write_gray(&p, &img, dgmn_io::BitDepth::Eight).map_err(inv)?;
        let p = dir.join("ideal").join(format!("{}.png", s.name));
        dgmn_io::write_gray(&p, &ideal, dgmn_io::BitDepth::Eight).map_err(inv)?;
    }
    let hidden = HiddenParams {
        note: "Hidden DGMN parameters of the synthetic fixtures X1-X9 (Table 3 ranges). \
               Used only by `cargo xtask recovery` and its test; never by a fit. \
               Regenerate everything with `cargo xtask droplet-fixtures`."
            .into(),
        fixture: specs.clone(),
    };
    let text = toml::to_string(&hidden).map_err(inv)?;
    let p = dir.join("hidden_params.toml");
    dgmn_io::write_atomic(&p, text.as_bytes()).map_err(inv)?;
    Ok(specs)
}

/// Read `hidden_params.toml`.
///
/// # Errors
/// I/O or parse errors.
pub fn read_hidden(path: &Path) -> Result<HiddenParams> {
    let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
    toml::from_str(&text).map_err(|e| ExpError::Config {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
