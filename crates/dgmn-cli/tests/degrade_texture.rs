//! `dgmn degrade --params` renders with the noise texture the file records (a fit of a JPEG
//! photograph records the camera's coding), so that a fit's `params.toml` reproduces its
//! `synthetic.png`; `--noise none` leaves the texture out with the noise.

mod common;

use common::{dgmn, ok};
use std::fs;
use std::path::Path;

fn read(p: &Path) -> ndarray::Array2<f32> {
    ndarray_npy::read_npy(p).unwrap()
}

#[test]
fn degrade_codes_with_the_recorded_texture() {
    let dir = tempfile::tempdir().unwrap();
    let ideal = ndarray::Array2::from_shape_fn((64, 64), |(r, c)| {
        let d = ((r as f32 - 31.5).powi(2) + (c as f32 - 30.0).powi(2)).sqrt();
        if d < 14.0 { 0.05f32 } else { 0.6 }
    });
    let ideal_path = dir.path().join("ideal.npy");
    ndarray_npy::write_npy(&ideal_path, &ideal).unwrap();
    let table: Vec<String> = dgmn_degrade::texture::ijg_luma_table(60)
        .iter()
        .map(|v| v.to_string())
        .collect();
    let head = "na = 0.1\nkd = 3\nks = 1.0\ngk = 7\ngs = 1.0\nkv = 2.0\ntheta = 30.0\n\
                model = \"dgmn\"\nnoise_seed = 4\n\n[noise]\nkind = \"poisson_gaussian\"\n\
                a = 0.0002\nb = 0.00001\n";
    let white = dir.path().join("white.toml");
    fs::write(&white, head).unwrap();
    let coded = dir.path().join("coded.toml");
    fs::write(
        &coded,
        format!(
            "{head}\n[texture]\nkind = \"jpeg\"\ntable = [{}]\ngrid_offset = [0, 0]\n",
            table.join(", ")
        ),
    )
    .unwrap();
    let run = |params: &Path, out: &str, extra: &[&str]| {
        let p = dir.path().join(out);
        ok(&dgmn()
            .arg("degrade")
            .arg("--ideal")
            .arg(&ideal_path)
            .arg("--params")
            .arg(params)
            .args(extra)
            .arg("--out")
            .arg(&p)
            .output()
            .unwrap());
        read(&p)
    };
    let w = run(&white, "w.npy", &[]);
    let j = run(&coded, "j.npy", &[]);
    // The same sensor noise, coded: 8-bit values (the coding rounds to 1/255) that differ
    // from the uncoded render.
    assert!(
        j.iter()
            .all(|v| (v * 255.0 - (v * 255.0).round()).abs() < 1e-3),
        "the recorded JPEG texture was not applied"
    );
    assert!(
        w.iter()
            .any(|v| (v * 255.0 - (v * 255.0).round()).abs() > 1e-2)
    );
    // The library's render with the same texture, bit for bit.
    let options = dgmn_degrade::RenderOptions {
        noise: Some(dgmn_degrade::NoiseModel::PoissonGaussian { a: 2e-4, b: 1e-5 }),
        texture: dgmn_degrade::NoiseTexture::Jpeg {
            table: dgmn_degrade::texture::ijg_luma_table(60).to_vec(),
            grid_offset: [0, 0],
            pre_kernel: Vec::new(),
        },
        ..dgmn_degrade::RenderOptions::default()
    };
    let p = dgmn_degrade::DgmnParams {
        na: 0.1,
        kd: 3,
        ks: 1.0,
        gk: 7,
        gs: 1.0,
        kv: 2.0,
        theta: 30.0,
    };
    let want = dgmn_degrade::degrade(
        ideal.view(),
        &p,
        dgmn_degrade::Model::Dgmn,
        &options,
        Some(4),
    )
    .unwrap();
    assert_eq!(j, want);
    // Without noise there is no coding either: the blur alone.
    let n = run(&coded, "n.npy", &["--noise", "none"]);
    let nw = run(&white, "nw.npy", &["--noise", "none"]);
    assert_eq!(n, nw);
}
