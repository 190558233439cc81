//! Measure rustfft/realfft per size, the evidence behind `good_fft_size`'s rule.
//!
//! ```text
//! cargo run --release -p dgmn-optics --example fft_sizes > docs/fft_sizes.md
//! ```
//!
//! For every even size from 200 to 1200 whose prime factors are 2, 3, 5 and 7 it times a
//! complex transform (in place, a batch of 200 columns, as the column passes run) and a real
//! forward transform (one row), best of seven repetitions, and prints a Markdown table with
//! the time per point and per log₂ of the size, and whether `good_fft_size` allows the size.

use std::time::Instant;

use rustfft::{FftPlanner, num_complex::Complex};

fn factors(mut m: usize) -> [u32; 4] {
    let mut e = [0u32; 4];
    for (k, p) in [2, 3, 5, 7].into_iter().enumerate() {
        while m % p == 0 {
            m /= p;
            e[k] += 1;
        }
    }
    if m == 1 { e } else { [u32::MAX; 4] }
}

fn main() {
    let mut planner = FftPlanner::<f32>::new();
    let mut real = realfft::RealFftPlanner::<f32>::new();
    println!(
        "# rustfft and realfft per size (`cargo run --release -p dgmn-optics --example fft_sizes`)\n"
    );
    println!(
        "Complex: a batch of 200 in-place transforms (µs per transform); real: one forward row \
         transform (µs). `ns/(n·log₂n)`: the time per point and per log₂ of the size. \
         `allowed`: chosen by `good_fft_size` (at most one factor of 5 or 7). Best of seven.\n"
    );
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let threads = std::thread::available_parallelism().map_or(0, |n| n.get());
    println!(
        "Machine: {cpu}, {threads} hardware threads, {}.\n",
        std::env::consts::ARCH
    );
    let mut per_size: Vec<Measured> = Vec::new();
    println!(
        "| n | 2^a·3^b·5^c·7^d | complex µs | ns/(n·log₂n) | real µs | ns/(n·log₂n) | allowed |"
    );
    println!("|---|---|---|---|---|---|---|");
    for m in (200..=1200).step_by(2) {
        let e = factors(m);
        if e[0] == u32::MAX {
            continue;
        }
        let cols = 200usize;
        let fft = planner.plan_fft_forward(m);
        let rfft = real.plan_fft_forward(m);
        let mut buf = vec![Complex::new(0.5f32, 0.25); m * cols];
        let mut scratch = vec![Complex::new(0.0f32, 0.0); fft.get_inplace_scratch_len()];
        let mut rin = vec![0.5f32; m];
        let mut rout = rfft.make_output_vec();
        let mut rscratch = rfft.make_scratch_vec();
        let (mut c_best, mut r_best) = (f64::MAX, f64::MAX);
        for _ in 0..7 {
            let t = Instant::now();
            fft.process_with_scratch(&mut buf, &mut scratch);
            c_best = c_best.min(t.elapsed().as_secs_f64() / cols as f64);
            let t = Instant::now();
            for _ in 0..50 {
                // The input is scratch space of realfft: refill it each time.
                rin.fill(0.5);
                if let Err(err) = rfft.process_with_scratch(&mut rin, &mut rout, &mut rscratch) {
                    eprintln!("size {m}: {err}");
                    std::process::exit(1);
                }
            }
            r_best = r_best.min(t.elapsed().as_secs_f64() / 50.0);
        }
        let allowed = dgmn_optics::good_fft_size(m) == m;
        per_size.push(Measured {
            n: m,
            allowed,
            complex: c_best,
            real: r_best,
        });
        println!(
            "| {m} | 2^{}·3^{}·5^{}·7^{} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
            e[0],
            e[1],
            e[2],
            e[3],
            c_best * 1e6,
            per_point(m, c_best),
            r_best * 1e6,
            per_point(m, r_best),
            if allowed { "yes" } else { "no" }
        );
    }
    let median = |mut v: Vec<f64>| -> f64 {
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            f64::NAN
        } else {
            v[v.len() / 2]
        }
    };
    println!("\n| sizes | count | median complex ns/(n·log₂n) | median real ns/(n·log₂n) |");
    println!("|---|---|---|---|");
    for (label, want) in [
        ("allowed", true),
        ("excluded (two or more factors of 5 or 7)", false),
    ] {
        let sel: Vec<&Measured> = per_size.iter().filter(|s| s.allowed == want).collect();
        println!(
            "| {label} | {} | {:.3} | {:.3} |",
            sel.len(),
            median(sel.iter().map(|s| per_point(s.n, s.complex)).collect()),
            median(sel.iter().map(|s| per_point(s.n, s.real)).collect())
        );
    }
    // For every needed size n, the time of the size a rule picks against the fastest measured
    // size >= n (the best any rule could do with these transforms).
    println!(
        "\nFor every needed size n from 200 to 1,000: the time of the chosen size divided by the \
         fastest measured size ≥ n.\n"
    );
    println!(
        "| rule | complex: mean | median | 90th percentile | max | real: mean | median | max |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (label, new_rule) in [
        ("any even 2·3·5·7-smooth size (before)", false),
        ("`good_fft_size`", true),
    ] {
        let mut ratios = [Vec::new(), Vec::new()];
        for n in 200..=1000 {
            let pick = per_size
                .iter()
                .find(|s| s.n >= n && (!new_rule || s.allowed))
                .expect("a measured size above 1,000");
            for (k, r) in ratios.iter_mut().enumerate() {
                let time = |s: &Measured| if k == 0 { s.complex } else { s.real };
                let best = per_size
                    .iter()
                    .filter(|s| s.n >= n)
                    .map(time)
                    .fold(f64::INFINITY, f64::min);
                r.push(time(pick) / best);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        let p90 = |v: &[f64]| {
            let mut w = v.to_vec();
            w.sort_by(f64::total_cmp);
            w[w.len() * 9 / 10]
        };
        println!(
            "| {label} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            mean(&ratios[0]),
            median(ratios[0].clone()),
            p90(&ratios[0]),
            max(&ratios[0]),
            mean(&ratios[1]),
            median(ratios[1].clone()),
            max(&ratios[1])
        );
    }
}

/// One measured size.
struct Measured {
    n: usize,
    allowed: bool,
    /// Seconds per complex transform.
    complex: f64,
    /// Seconds per real forward transform.
    real: f64,
}

/// Nanoseconds per point and per log₂ of the size.
fn per_point(n: usize, t: f64) -> f64 {
    t * 1e9 / (n as f64 * (n as f64).log2())
}
