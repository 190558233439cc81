//! List the objects `dgmn_droplet::analyze_frame` finds in frames, and the fit window of the
//! main drop: `cargo run --release -p dgmn-droplet --example frame_objects -- FRAME...`.

fn main() {
    for path in std::env::args().skip(1) {
        let t = std::time::Instant::now();
        let img = match dgmn_io::read_gray(&path) {
            Ok(i) => i,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let t_read = t.elapsed().as_secs_f64();
        match dgmn_droplet::analyze_frame(&img, &dgmn_droplet::FrameOptions::default()) {
            Ok(a) => {
                println!(
                    "{path}: {}×{}, read {:.3} s, analysed {:.3} s, flight {:?} ({})",
                    a.width,
                    a.height,
                    t_read,
                    t.elapsed().as_secs_f64() - t_read,
                    a.flight_deg.map(|d| d.round()),
                    a.flight_from
                );
                for l in a.describe() {
                    println!("  {l}");
                }
                if let Some(m) = a.main_drop() {
                    println!("  window: {:?}", dgmn_droplet::fit_window(&a, m, 256, 512));
                }
            }
            Err(e) => eprintln!("{path}: {e}"),
        }
    }
}
