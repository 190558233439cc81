//! Write inspection panels of `ideal_from_real` on the real photographs.
//!
//! `cargo run -p dgmn-droplet --example panels -- /work/shared/droplets /tmp/droplet-panels`
//! writes `panel_1.png` … (three photographs per file; each row: photograph | outline of the
//! mask in red, filled holes in green | ideal). Photographs: GitHub `DropletDynamics/InkJetDroplet`
//! by Alireza Hashemi (EUPL-1.2), cropped.

use std::path::PathBuf;

use dgmn_droplet::{SegmentOptions, ideal_from_real};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let src = PathBuf::from(
        args.get(1)
            .map(String::as_str)
            .unwrap_or("../shared/droplets"),
    );
    let out = PathBuf::from(
        args.get(2)
            .map(String::as_str)
            .unwrap_or("/tmp/droplet-panels"),
    );
    std::fs::create_dir_all(&out)?;
    let opts = SegmentOptions::default();
    for group in 0..3 {
        let mut rows = Vec::new();
        for k in 0..3 {
            let i = group * 3 + k + 1;
            let img = dgmn_io::read_gray(src.join(format!("x{i}.png")))?;
            let res = ideal_from_real(&img, &opts)?;
            println!(
                "x{i}: threshold {:.3} background {:.3} droplet {:.3} filled {} px, components {:?}",
                res.threshold,
                res.background,
                res.droplet,
                res.filled_px,
                res.components
                    .iter()
                    .map(|c| (c.area, c.bbox, c.touches_border))
                    .collect::<Vec<_>>()
            );
            rows.push((img, res));
        }
        let (h, w) = rows[0].0.dim();
        let (pw, ph) = (3 * w + 8, 3 * h + 8);
        let mut rgb = vec![255u8; pw * ph * 3];
        for (k, (img, res)) in rows.iter().enumerate() {
            let y0 = k * (h + 4);
            for r in 0..h {
                for c in 0..w {
                    let g = (img[[r, c]].clamp(0.0, 1.0) * 255.0).round() as u8;
                    let m = res.mask[[r, c]];
                    let edge = m
                        && [(0isize, 1isize), (0, -1), (1, 0), (-1, 0)]
                            .iter()
                            .any(|(dr, dc)| {
                                let (rr, cc) = (r as isize + dr, c as isize + dc);
                                rr < 0
                                    || cc < 0
                                    || rr >= h as isize
                                    || cc >= w as isize
                                    || !res.mask[[rr as usize, cc as usize]]
                            });
                    let filled = m && img[[r, c]] > res.threshold;
                    let overlay = if edge {
                        [255, 0, 0]
                    } else if filled {
                        [g / 2, 255, g / 2]
                    } else {
                        [g, g, g]
                    };
                    let ideal = (res.ideal[[r, c]].clamp(0.0, 1.0) * 255.0).round() as u8;
                    for (j, px) in [[g, g, g], overlay, [ideal, ideal, ideal]]
                        .iter()
                        .enumerate()
                    {
                        let x = j * (w + 4) + c;
                        let o = ((y0 + r) * pw + x) * 3;
                        rgb[o..o + 3].copy_from_slice(px);
                    }
                }
            }
        }
        dgmn_io::write_rgb_png(
            out.join(format!("panel_{}.png", group + 1)),
            pw as u32,
            ph as u32,
            &rgb,
        )?;
    }
    Ok(())
}
