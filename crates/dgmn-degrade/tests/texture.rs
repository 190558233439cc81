//! The noise textures against independent references: the JPEG stage against libjpeg's own
//! round trips (Pillow, `tools/jpeg_goldens.py`), the kernel texture's statistics.

use dgmn_degrade::texture::{ijg_luma_table, jpeg_code};
use ndarray::Array2;

#[derive(serde::Deserialize)]
struct Case {
    table_name: String,
    image: String,
    shape: [usize; 2],
    table: Vec<u16>,
    input: Vec<u8>,
    decoded: Vec<u8>,
}

#[derive(serde::Deserialize)]
struct Goldens {
    cases: Vec<Case>,
}

/// libjpeg's integer DCT rounds differently from the exact transform, so agreement is within
/// a level or two on most pixels, never far off anywhere, and the error has no bias.
#[test]
fn jpeg_stage_agrees_with_libjpeg() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/degrade/jpeg_goldens.json"
    ))
    .expect("fixtures/degrade/jpeg_goldens.json (tools/jpeg_goldens.py)");
    let g: Goldens = serde_json::from_str(&text).unwrap();
    assert_eq!(g.cases.len(), 9);
    for c in &g.cases {
        if c.table_name == "q75" {
            assert_eq!(c.table, ijg_luma_table(75).to_vec());
        }
        let [h, w] = c.shape;
        let mut img =
            Array2::from_shape_fn((h, w), |(r, col)| f32::from(c.input[r * w + col]) / 255.0);
        jpeg_code(img.view_mut(), &c.table, [0, 0]).unwrap();
        let (mut same, mut within1, mut worst, mut bias) = (0usize, 0usize, 0i32, 0i64);
        let mut changed = 0usize;
        for (i, (&ours, &theirs)) in img.iter().zip(&c.decoded).enumerate() {
            let o = (ours * 255.0).round() as i32;
            let d = o - i32::from(theirs);
            same += usize::from(d == 0);
            within1 += usize::from(d.abs() <= 1);
            worst = worst.max(d.abs());
            bias += i64::from(d);
            changed += usize::from(i32::from(c.input[i]) != i32::from(theirs));
        }
        let n = (h * w) as f64;
        let (fs, f1) = (same as f64 / n, within1 as f64 / n);
        eprintln!(
            "{} {}: {:.1} % equal, {:.1} % within 1, worst {worst}, bias {:.3}, libjpeg changed {:.1} %",
            c.table_name,
            c.image,
            100.0 * fs,
            100.0 * f1,
            bias as f64 / n,
            100.0 * changed as f64 / n
        );
        // Where a coefficient lies near a rounding boundary, the two DCTs can round it to
        // neighbouring multiples of its step: a step of q then moves the block's pixels by up to
        // about q/8 levels (10 at quality 75's coarsest steps). Such flips are rare, more so
        // without the droplet's strong edges.
        let smooth = c.image != "drop";
        assert!(
            f1 > if smooth { 0.95 } else { 0.9 },
            "{} {}: {f1}",
            c.table_name,
            c.image
        );
        assert!(fs > 0.8, "{} {}: {fs}", c.table_name, c.image);
        assert!(
            worst <= if smooth { 4 } else { 12 },
            "{} {}: worst {worst}",
            c.table_name,
            c.image
        );
        if smooth {
            // The noise the coding leaves: same σ and lag-1 correlation as libjpeg's.
            let theirs =
                Array2::from_shape_fn((h, w), |(r, col)| f32::from(c.decoded[r * w + col]) / 255.0);
            let (s1, r1) = sigma_and_lag1(&img);
            let (s2, r2) = sigma_and_lag1(&theirs);
            assert!(
                (s1 / s2 - 1.0).abs() < 0.05,
                "{} {}: σ {s1} vs {s2}",
                c.table_name,
                c.image
            );
            assert!(
                (r1 - r2).abs() < 0.05,
                "{} {}: lag-1 {r1} vs {r2}",
                c.table_name,
                c.image
            );
        }
        assert!(
            (bias as f64 / n).abs() < 0.1,
            "{} {}",
            c.table_name,
            c.image
        );
        // The coding changed the image: agreement is not that of two identities.
        assert!(changed as f64 / n > 0.3, "{} {}", c.table_name, c.image);
    }
}

/// σ and horizontal lag-1 correlation after removing a plane (the tilted image's gradient).
fn sigma_and_lag1(img: &Array2<f32>) -> (f64, f64) {
    let (h, w) = img.dim();
    // Least-squares plane a + b·x + c·y.
    let (mut sx, mut sy, mut sz, mut sxx, mut syy, mut sxz, mut syz) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let n = (h * w) as f64;
    for ((r, c), &v) in img.indexed_iter() {
        let (x, y, z) = (c as f64, r as f64, f64::from(v));
        sx += x;
        sy += y;
        sz += z;
        sxx += x * x;
        syy += y * y;
        sxz += x * z;
        syz += y * z;
    }
    // x and y are uncorrelated on a full grid.
    let b = (sxz - sx * sz / n) / (sxx - sx * sx / n);
    let c = (syz - sy * sz / n) / (syy - sy * sy / n);
    let a = sz / n - b * sx / n - c * sy / n;
    let res = Array2::from_shape_fn((h, w), |(r, col)| {
        f64::from(img[[r, col]]) - a - b * col as f64 - c * r as f64
    });
    let var = res.iter().map(|v| v * v).sum::<f64>() / n;
    let mut s = 0.0;
    for r in 0..h {
        for col in 0..w - 1 {
            s += res[[r, col]] * res[[r, col + 1]];
        }
    }
    (var.sqrt(), s / (h * (w - 1)) as f64 / var)
}

/// Blurring once and adding the noise afterwards (`blur_into` + `add_noise`) is `render`, bit
/// for bit; `set_texture` gives what a renderer made with that texture gives, and refuses an
/// invalid texture.
#[test]
fn noise_on_a_blurred_image_is_the_render_and_textures_can_be_swapped() {
    use dgmn_degrade::texture::separable_pre_kernel;
    use dgmn_degrade::{
        DgmnParams, Model, NoiseModel, NoiseTexture, ParamRanges, RenderOptions, Renderer,
    };
    let ideal = Array2::from_shape_fn((96, 80), |(r, c)| {
        if (r as f32 - 48.0).hypot(c as f32 - 40.0) < 20.0 {
            0.05
        } else {
            0.6
        }
    });
    let jpeg = |pre_kernel: Vec<f32>| NoiseTexture::Jpeg {
        table: ijg_luma_table(80).to_vec(),
        grid_offset: [3, 1],
        pre_kernel,
    };
    let noise = NoiseModel::PoissonGaussian { a: 3e-4, b: 1e-5 };
    let params = DgmnParams {
        na: 0.15,
        kd: 11,
        ks: 1.0,
        gk: 21,
        gs: 1.0,
        kv: 1.0,
        theta: 30.0,
    };
    let make = |texture: NoiseTexture| {
        Renderer::new(
            ideal.view(),
            &ParamRanges::table3(),
            RenderOptions {
                noise: Some(noise),
                texture,
                ..RenderOptions::default()
            },
        )
        .unwrap()
    };
    let (white, textured) = (jpeg(vec![]), jpeg(separable_pre_kernel(0.2, 0.4)));
    let reference = |texture: NoiseTexture| {
        let r = make(texture);
        let mut s = r.scratch();
        let mut out = Array2::zeros(r.dim());
        r.render(&params, Model::M3, Some(9), &mut s, &mut out)
            .unwrap();
        out
    };
    let mut r = make(white.clone());
    let mut s = r.scratch();
    let mut blurred = Array2::zeros(r.dim());
    r.blur_into(&params, Model::M3, &mut s, &mut blurred)
        .unwrap();
    let mut out = blurred.clone();
    r.add_noise(noise, 9, &mut s, &mut out).unwrap();
    assert_eq!(out, reference(white.clone()));
    // The same scratch, its normals drawn for the white texture: swapped, they are redrawn.
    r.set_texture(textured.clone(), &mut s).unwrap();
    let mut out2 = blurred.clone();
    r.add_noise(noise, 9, &mut s, &mut out2).unwrap();
    assert_eq!(out2, reference(textured));
    assert_ne!(out2, out);
    // One scratch passed between two renderers of one plan with other textures: each
    // renders its own noise, not the normals the other drew for the same seed.
    let other = make(white.clone());
    let mut out3 = blurred.clone();
    other.add_noise(noise, 9, &mut s, &mut out3).unwrap();
    assert_eq!(out3, out);
    let mut out4 = blurred.clone();
    r.add_noise(noise, 9, &mut s, &mut out4).unwrap();
    assert_eq!(out4, out2);
    let bad = NoiseTexture::Jpeg {
        table: vec![16; 10],
        grid_offset: [0, 0],
        pre_kernel: vec![],
    };
    assert!(r.set_texture(bad, &mut s).is_err());
    let mut wrong = Array2::zeros((10, 10));
    assert!(r.add_noise(noise, 9, &mut s, &mut wrong).is_err());
}
