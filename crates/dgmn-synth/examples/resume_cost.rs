//! What the resume check costs per sample, by method, on an existing
//! dataset (`dgmn synth` output):
//!
//! ```text
//! cargo run --release -p dgmn-synth --example resume_cost -- DATASET [THREADS]
//! ```
//!
//! For every `sharp/*.png` and `degraded/*.png` it times, in separate
//! passes over all files (a first pass warms the page cache): reading the
//! bytes; reading + [`dgmn_synth::verify::check_sample_png`] (every chunk
//! CRC: the rule `dgmn synth` uses); reading + a CRC-32 of the whole file
//! (what comparing a checksum recorded in a manifest costs); reading + a
//! full decode with the `image` crate (`dgmn_io::decode_gray` without the
//! CRC walk). Prints seconds per pass and µs per pair.

use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;

fn main() {
    let mut args = std::env::args().skip(1);
    let root = PathBuf::from(args.next().expect("usage: resume_cost DATASET [THREADS]"));
    let threads: usize = args
        .next()
        .map(|t| t.parse().expect("threads"))
        .unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let info = std::fs::read_to_string(root.join("dataset.toml")).expect("dataset.toml");
    let info = dgmn_synth::DatasetInfo::from_toml(&info).expect("dataset.toml");
    let (size, bits) = (info.config.size, info.bit_depth);
    let mut files: Vec<PathBuf> = Vec::new();
    for sub in ["sharp", "degraded"] {
        for e in std::fs::read_dir(root.join(sub)).expect("listing") {
            let p = e.expect("entry").path();
            if p.extension().is_some_and(|x| x == "png") {
                files.push(p);
            }
        }
    }
    files.sort();
    let pairs = files.len() as f64 / 2.0;
    let bytes: u64 = files
        .iter()
        .map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))
        .sum();
    println!(
        "{} files ({pairs} pairs, {:.2} GB), {} threads",
        files.len(),
        bytes as f64 / 1e9,
        pool.current_num_threads()
    );
    type Check = fn(&[u8], usize, u8) -> bool;
    let methods: [(&str, Check); 5] = [
        ("warm-up read", |_, _, _| true),
        ("read only", |_, _, _| true),
        ("read + every chunk CRC (dgmn synth)", |b, s, d| {
            dgmn_synth::verify::check_sample_png("f", b, s, d).is_ok()
        }),
        (
            "read + CRC-32 of the file (recorded checksum)",
            |b, _, _| {
                let mut h = crc32fast::Hasher::new();
                h.update(b);
                h.finalize() != 0
            },
        ),
        ("read + full decode (image crate)", |b, _, _| {
            image::load_from_memory_with_format(b, image::ImageFormat::Png).is_ok()
        }),
    ];
    for (name, check) in methods {
        let t = Instant::now();
        let ok = pool.install(|| {
            files
                .par_iter()
                .filter(|p| {
                    let b = std::fs::read(p).expect("read");
                    check(&b, size, bits)
                })
                .count()
        });
        let s = t.elapsed().as_secs_f64();
        println!(
            "{name:48} {s:8.2} s  {:8.1} µs/pair  ({ok} of {} files pass)",
            s / pairs * 1e6,
            files.len()
        );
    }
}
