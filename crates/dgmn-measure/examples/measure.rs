//! Print what `dgmn-measure` reads off photographs: noise level function, edge width and blur
//! ellipse. `cargo run --release -p dgmn-measure --example measure -- IMG...`

use dgmn_droplet::{SegmentOptions, ideal_from_real};
use dgmn_measure::{EdgeOptions, NoiseOptions, edge_frame, edge_stats, estimate_noise};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for path in std::env::args().skip(1) {
        let img = dgmn_io::read_gray(&path)?;
        let noise = estimate_noise(&img, None, &NoiseOptions::default())?;
        let scene = ideal_from_real(&img, &SegmentOptions::default())?;
        let frame = edge_frame(&scene, &EdgeOptions::default())?;
        let e = edge_stats(&img, &frame)?;
        println!(
            "{path}: σ {:.4} (a {:.2e}, b {:.2e}; σ at 0.05 {:.4}, at 0.55 {:.4}), ρ1 {:.2}, flat {:.2}, bins {}",
            noise.sigma,
            noise.a,
            noise.b,
            noise.sigma_at(0.05),
            noise.sigma_at(0.55),
            noise.lag1_correlation,
            noise.flat_fraction,
            noise.bins.len()
        );
        println!(
            "    edge 10-90 {:.2} px over {} points; blur {:?}",
            e.width_px, e.points, e.blur
        );
        let sec: Vec<String> = e
            .sectors
            .iter()
            .map(|s| format!("{:.0}°:{:.1}", s.angle_deg, s.width_px))
            .collect();
        println!("    sectors {}", sec.join(" "));
    }
    Ok(())
}
