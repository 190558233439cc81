//! Time the JPEG coding stage on an image of a given size:
//! `cargo run --release -p dgmn-degrade --example jpeg_timing -- [ROWS COLS REPEATS]`.

use dgmn_degrade::texture::{ijg_luma_table, jpeg_code};
use ndarray::Array2;
use std::time::Instant;

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let (h, w, n) = (
        a.first().copied().unwrap_or(296),
        a.get(1).copied().unwrap_or(512),
        a.get(2).copied().unwrap_or(200),
    );
    let mut s = 7u32;
    let img = Array2::from_shape_fn((h, w), |_| {
        s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        0.4 + 0.2 * (s >> 8) as f32 / (1u32 << 24) as f32
    });
    let table = ijg_luma_table(75);
    let mut x = img.clone();
    let t = Instant::now();
    for _ in 0..n {
        x.assign(&img);
        jpeg_code(x.view_mut(), &table, [3, 5]).unwrap();
    }
    let dt = t.elapsed().as_secs_f64() / n as f64;
    println!(
        "{h}×{w}: {:.3} ms per coding ({:.1} ns per pixel)",
        dt * 1e3,
        dt * 1e9 / (h * w) as f64
    );
}
