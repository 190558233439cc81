//! Print the noise level and the noise texture (autocorrelation at small lags) of images:
//! `cargo run --release -p dgmn-measure --example noise_texture -- IMAGE...`.

use dgmn_measure::{NoiseOptions, estimate_correlation, estimate_noise};

fn main() {
    let opts = NoiseOptions::default();
    for path in std::env::args().skip(1) {
        let img = match dgmn_io::read_gray(&path) {
            Ok(i) => i,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let nlf = match estimate_noise(&img, None, &opts) {
            Ok(n) => n,
            Err(e) => {
                eprintln!("{path}: {e}");
                continue;
            }
        };
        match estimate_correlation(&img, None, &nlf, &opts) {
            Ok(c) => println!(
                "{path}: σ {:.4}  ρ(0,1) {:.3} ρ(1,0) {:.3} ρ(1,1) {:.3} ρ(0,2) {:.3} ρ(2,0) {:.3}  lag1 {:.3} ± {:.3} lag2 {:.3}",
                nlf.sigma,
                c.horizontal,
                c.vertical,
                c.diagonal,
                c.at(0, 2),
                c.at(2, 0),
                c.lag1,
                c.standard_error,
                c.lag2
            ),
            Err(e) => eprintln!("{path}: {e}"),
        }
    }
}
