//! Criterion benchmarks of the toolkit's hot paths live in `benches/`; this
//! library holds what they and `cargo xtask bench` share: the fixed
//! [`reference_workload`] every bench binary measures beside its own benches,
//! and [`track`] (criterion results → run records → robust comparisons).

pub mod track;

/// Bench [`reference_workload`] as `reference/<name>` (criterion's id). Each
/// bench binary calls it first with its own name and last with
/// `<name>.end`, so [`track`] sees how much the machine drifted meanwhile.
pub fn bench_reference(c: &mut criterion::Criterion, name: &str) {
    c.benchmark_group(track::REFERENCE_GROUP)
        .sample_size(30)
        .measurement_time(std::time::Duration::from_secs(2))
        .bench_function(name, |b| {
            b.iter(|| std::hint::black_box(reference_workload()))
        });
}

/// A fixed CPU workload (about 0.3 ms on the 2-core development VM) that
/// does not change with the code under test: a 48×48 matrix product in
/// `f64`, an integer hash-and-sort of 4,096 keys and a strided pass over a
/// 256 KiB buffer. Each bench binary measures it as `reference/<binary>`, so
/// every hot path can also be reported as a ratio to it measured in the same
/// process (see [`track`]). Never change it: that would break comparisons
/// with older records.
pub fn reference_workload() -> f64 {
    const N: usize = 48;
    let a: Vec<f64> = (0..N * N)
        .map(|i| ((i * 7919) % 113) as f64 / 113.0)
        .collect();
    let b: Vec<f64> = (0..N * N)
        .map(|i| ((i * 104_729) % 127) as f64 / 127.0)
        .collect();
    let mut c = vec![0.0f64; N * N];
    for i in 0..N {
        for k in 0..N {
            let aik = a[i * N + k];
            for j in 0..N {
                c[i * N + j] += aik * b[k * N + j];
            }
        }
    }
    let mut keys: Vec<u64> = (0..4096u64)
        .map(|i| {
            let mut z = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z ^ (z >> 27)
        })
        .collect();
    keys.sort_unstable();
    let buf: Vec<u32> = (0..65_536u32)
        .map(|i| i.wrapping_mul(2_654_435_761))
        .collect();
    let mut acc = 0u64;
    let mut idx = 0usize;
    for _ in 0..65_536 {
        idx = (idx + 4099) & 65_535;
        acc = acc.wrapping_add(u64::from(buf[idx]));
    }
    c.iter().sum::<f64>() + (keys[2048] >> 40) as f64 + (acc & 0xFFFF) as f64
}
