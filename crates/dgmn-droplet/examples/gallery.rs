//! Write a gallery of random ideal droplets (4×4 tiles) and the three default shapes.
//!
//! `cargo run -p dgmn-droplet --example gallery -- /tmp/droplet-gallery.png [seed]`

use dgmn_droplet::{DropletSpec, RandomDropletConfig, Shape, render_ideal};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("/tmp/droplet-gallery.png");
    let seed: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let cfg = RandomDropletConfig {
        spot_probability: 0.25,
        ..Default::default()
    };
    let mut tiles = Vec::new();
    for s in Shape::ALL {
        tiles.push(render_ideal(&DropletSpec::new(s, 230, 230, 80.0))?);
    }
    for i in 0..13 {
        tiles.push(render_ideal(&DropletSpec::random(seed, i, &cfg)?)?);
    }
    let (t, n) = (230usize, 4usize);
    let side = n * (t + 4);
    let mut rgb = vec![255u8; side * side * 3];
    for (k, img) in tiles.iter().enumerate() {
        let (y0, x0) = ((k / n) * (t + 4), (k % n) * (t + 4));
        for ((r, c), &v) in img.indexed_iter() {
            let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
            let o = ((y0 + r) * side + x0 + c) * 3;
            rgb[o..o + 3].copy_from_slice(&[g, g, g]);
        }
    }
    dgmn_io::write_rgb_png(out, side as u32, side as u32, &rgb)?;
    Ok(())
}
