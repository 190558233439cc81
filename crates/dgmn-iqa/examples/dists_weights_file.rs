//! Write the closed-form DISTS weights (`DistsWeights::closed_form`: the layout and sizes of the
//! real VGG16 + alpha/beta file, deterministic values, **not** a perceptual metric) as a
//! safetensors file that `dgmn metric --metric dists --dists-weights FILE` reads, so that the
//! CLI's DISTS path can be timed without the VGG16 download:
//! `cargo run --release -p dgmn-iqa --example dists_weights_file -- OUT.safetensors`
//! (`tools/dists_cli_timing.sh` uses it).

fn main() {
    let Some(out) = std::env::args().nth(1) else {
        eprintln!("usage: dists_weights_file OUT.safetensors");
        std::process::exit(2);
    };
    let bytes = dgmn_iqa::DistsWeights::closed_form().to_safetensors();
    if let Err(e) = std::fs::write(&out, &bytes) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
    println!(
        "wrote {out} ({:.1} MB, closed-form weights)",
        bytes.len() as f64 / 1e6
    );
}
