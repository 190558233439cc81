//! Compare PNG compression/filter settings on 230×230 droplet-like images (speed and size).
//!
//! `cargo run --release -p dgmn-io --example png_settings`
//!
//! Two test images: "sharp" (a flat disc on a flat background, like an ideal image) and
//! "degraded" (the disc blurred, plus pseudo-random noise of σ ≈ 0.02, like a DGMN output).

use std::time::Instant;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use ndarray::Array2;

fn images() -> Vec<(&'static str, Array2<f32>)> {
    let sharp = Array2::from_shape_fn((230, 230), |(r, c)| {
        let d = ((r as f32 - 115.0).powi(2) + (c as f32 - 110.0).powi(2)).sqrt() - 40.0;
        0.9 - 0.8 * (0.5 - d).clamp(0.0, 1.0)
    });
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut noise = move || {
        // xorshift64*, sum of 4 uniforms ≈ Gaussian
        let mut s = 0.0f32;
        for _ in 0..4 {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            s += (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32;
        }
        (s - 2.0) * 0.035
    };
    let degraded = Array2::from_shape_fn((230, 230), |(r, c)| {
        let d = ((r as f32 - 115.0).powi(2) + (c as f32 - 110.0).powi(2)).sqrt() - 40.0;
        (0.9 - 0.8 / (1.0 + (d / 6.0).exp()) + noise()).clamp(0.0, 1.0)
    });
    vec![("sharp", sharp), ("degraded", degraded)]
}

/// Size and time of 16-bit Fast+Sub vs stored, as the noise level grows, with the mean absolute
/// horizontal difference that `encode_png` uses to decide.
fn noise_sweep() {
    for sigma in [0.0f32, 0.0005, 0.001, 0.002, 0.004, 0.008, 0.02] {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let img = Array2::from_shape_fn((230, 230), |(r, c)| {
            let d = ((r as f32 - 115.0).powi(2) + (c as f32 - 110.0).powi(2)).sqrt() - 40.0;
            let mut s = 0.0f32;
            for _ in 0..4 {
                state ^= state >> 12;
                state ^= state << 25;
                state ^= state >> 27;
                s += (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32;
            }
            (0.9 - 0.8 / (1.0 + (d / 6.0).exp()) + (s - 2.0) * 1.73 * sigma).clamp(0.0, 1.0)
        });
        let mut mad = 0.0f64;
        for r in 0..230 {
            for c in 1..230 {
                mad += ((img[[r, c]] - img[[r, c - 1]]) * 65535.0).abs() as f64;
            }
        }
        mad /= 230.0 * 229.0;
        let mut samples = Vec::new();
        for &v in img.iter() {
            samples.extend_from_slice(&((v * 65535.0).round() as u16).to_ne_bytes());
        }
        let mut row = format!("noise σ {sigma:6.4}  mean|Δ| {mad:7.1}");
        for (cn, comp, f) in [
            ("fast+sub", CompressionType::Fast, FilterType::Sub),
            (
                "stored",
                CompressionType::Uncompressed,
                FilterType::NoFilter,
            ),
        ] {
            let n = 100;
            let mut out = Vec::new();
            let t = Instant::now();
            for _ in 0..n {
                out.clear();
                PngEncoder::new_with_quality(&mut out, comp, f)
                    .write_image(&samples, 230, 230, image::ExtendedColorType::L16)
                    .unwrap();
            }
            let us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
            row += &format!("  {cn} {us:6.1} µs {:6} B", out.len());
        }
        println!("{row}");
    }
}

fn main() {
    noise_sweep();
    let comps = [
        ("Fast", CompressionType::Fast),
        ("Default", CompressionType::Default),
        ("Uncompressed", CompressionType::Uncompressed),
        ("Level(1)", CompressionType::Level(1)),
    ];
    let filters = [
        ("NoFilter", FilterType::NoFilter),
        ("Sub", FilterType::Sub),
        ("Up", FilterType::Up),
        ("Paeth", FilterType::Paeth),
        ("Adaptive", FilterType::Adaptive),
    ];
    for (name, img) in images() {
        for bits in [8u32, 16] {
            let mut samples = Vec::new();
            for &v in img.iter() {
                if bits == 8 {
                    samples.push((v * 255.0).round() as u8);
                } else {
                    samples.extend_from_slice(&((v * 65535.0).round() as u16).to_ne_bytes());
                }
            }
            let ct = if bits == 8 {
                image::ExtendedColorType::L8
            } else {
                image::ExtendedColorType::L16
            };
            for (cn, comp) in comps {
                for (fname, filt) in filters {
                    let n = 200;
                    let mut out = Vec::new();
                    let t = Instant::now();
                    for _ in 0..n {
                        out.clear();
                        PngEncoder::new_with_quality(&mut out, comp, filt)
                            .write_image(&samples, 230, 230, ct)
                            .unwrap();
                    }
                    let us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
                    println!(
                        "{name:9} {bits:2}-bit {cn:13} {fname:9} {us:8.1} µs  {:7} bytes",
                        out.len()
                    );
                }
            }
        }
    }
}
