//! Time the stages of a default fit of one photograph (prepare, the passes, the outputs):
//! `cargo run --release -p dgmn-fit --example fit_stages -- PHOTO [REPEATS]`.

use dgmn_fit::{FitInput, FitSettings};
use dgmn_optim::NoObserver;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: fit_stages PHOTO [REPEATS]")?;
    let repeats: usize = args.next().map_or(Ok(3), |s| s.parse())?;
    let photo = dgmn_io::read_photo(&path)?;
    let real = photo.image;
    println!("{path}: {} rayon threads", rayon::current_num_threads());
    for _ in 0..repeats {
        let t0 = Instant::now();
        let input = FitInput {
            real: real.clone(),
            ideal: None,
            real_name: path.clone(),
            ideal_name: None,
            jpeg: photo.jpeg_table.clone().map(|table| dgmn_fit::JpegOrigin {
                table,
                grid_offset: [0, 0],
            }),
        };
        let mut prep = dgmn_fit::prepare(&input, &FitSettings::default(), None)?;
        let t1 = Instant::now();
        let res = dgmn_fit::run(&mut prep, &mut NoObserver)?;
        let t2 = Instant::now();
        let out = dgmn_fit::build_outputs(&prep, &res)?;
        let t3 = Instant::now();
        println!(
            "prepare {:.3} s, fit {:.3} s ({} passes), outputs {:.3} s ({} files), total {:.3} s",
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            prep.passes.len(),
            (t3 - t2).as_secs_f64(),
            out.files.len(),
            (t3 - t0).as_secs_f64()
        );
    }
    Ok(())
}
