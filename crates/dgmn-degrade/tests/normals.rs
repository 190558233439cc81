//! The batched normals ([`NormalStream`], [`fill_standard_normals`]) against the reference
//! they replace: `Pcg64Mcg::seed_from_u64(seed)` sampled with `rand_distr::StandardNormal`,
//! bit for bit, for many seeds and lengths, with the slow paths of the ziggurat (wedge and
//! tail, and draws whose extra words lie in the next block) shown to be exercised.

use dgmn_degrade::noise::fill_standard_normals;
use dgmn_degrade::normals::NormalStream;
use ndarray::{Array2, Axis, Slice};
use proptest::prelude::*;
use rand::{Rng, RngCore, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;

/// `Pcg64Mcg` counting the 64-bit words drawn from it.
struct Counting {
    rng: Pcg64Mcg,
    words: u64,
}

impl RngCore for Counting {
    fn next_u32(&mut self) -> u32 {
        self.words += 1;
        self.rng.next_u32()
    }
    fn next_u64(&mut self) -> u64 {
        self.words += 1;
        self.rng.next_u64()
    }
    fn fill_bytes(&mut self, dst: &mut [u8]) {
        self.words += dst.len().div_ceil(8) as u64;
        self.rng.fill_bytes(dst)
    }
}

/// Draws in the reference stream that left the fast path, and how.
#[derive(Default, Debug)]
struct SlowPaths {
    /// Draws that took more than one word (wedge tests, rejections, the tail).
    slow: usize,
    /// Draws beyond the base strip's edge R (the tail).
    tail: usize,
    /// Slow draws that started on the last word of a block (their further words come from
    /// the next block).
    across_blocks: usize,
}

/// The reference normals for `seed` (`f32`, as the noise field), and how many took the
/// slow paths.
fn reference(seed: u64, len: usize) -> (Vec<f32>, SlowPaths) {
    let mut rng = Counting {
        rng: Pcg64Mcg::seed_from_u64(seed),
        words: 0,
    };
    let block = NormalStream::BLOCK_WORDS as u64;
    let mut paths = SlowPaths::default();
    let out = (0..len)
        .map(|_| {
            let start = rng.words;
            let v: f32 = rng.sample(StandardNormal);
            if rng.words - start > 1 {
                paths.slow += 1;
                if start % block == block - 1 {
                    paths.across_blocks += 1;
                }
            }
            // R = 3.654…: only the tail reaches beyond it.
            if v.abs() > 3.654_152_9 {
                paths.tail += 1;
            }
            v
        })
        .collect();
    (out, paths)
}

fn assert_same_bits(ours: &[f32], theirs: &[f32], what: &str) {
    assert_eq!(ours.len(), theirs.len(), "{what}: lengths");
    for (k, (a, b)) in ours.iter().zip(theirs).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "{what}: draw {k}: {a} vs {b}");
    }
}

#[test]
fn fill_is_rand_distr_for_many_seeds_and_lengths() {
    // Lengths at and around the block size and its multiples, odd sizes, a 230×230 image.
    let b = NormalStream::BLOCK_WORDS;
    let lengths = [
        0,
        1,
        2,
        3,
        5,
        b - 1,
        b,
        b + 1,
        2 * b - 1,
        2 * b,
        2 * b + 1,
        3 * b + 7,
        10_007,
        230 * 230,
    ];
    let seeds = (0..48u64).chain([u64::MAX, u64::MAX - 1, 1 << 63, 0x9E37_79B9_7F4A_7C15]);
    let mut total = SlowPaths::default();
    let mut draws = 0usize;
    for seed in seeds {
        for &len in &lengths {
            let (want, paths) = reference(seed, len);
            let mut got = vec![f32::NAN; len];
            NormalStream::new(seed).fill_f32(&mut got);
            assert_same_bits(&got, &want, &format!("seed {seed}, length {len}"));
            total.slow += paths.slow;
            total.tail += paths.tail;
            total.across_blocks += paths.across_blocks;
            draws += len;
        }
    }
    // The comparison covered the rare paths, not only the fast one (≈ 1.2 % of draws are
    // slow, ≈ 0.03 % are in the tail; ≈ 1/512 of the slow ones start on a block's last word).
    eprintln!("{draws} draws, {total:?}");
    assert!(draws > 3_000_000, "{draws}");
    assert!(total.slow > 20_000, "{total:?}");
    assert!(total.tail > 500, "{total:?}");
    assert!(total.across_blocks > 20, "{total:?}");
}

#[test]
fn f64_draws_and_words_are_the_reference() {
    for seed in [0u64, 3, 77, u64::MAX] {
        let mut ours = NormalStream::new(seed);
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        for k in 0..50_000 {
            let want: f64 = rng.sample(StandardNormal);
            assert_eq!(
                ours.normal_f64().to_bits(),
                want.to_bits(),
                "seed {seed}, {k}"
            );
        }
        // And the word stream continues in step after them.
        for k in 0..1000 {
            assert_eq!(ours.next_u64(), rng.next_u64(), "seed {seed}, word {k}");
        }
    }
}

#[test]
fn fill_standard_normals_is_row_major_in_any_layout() {
    let (h, w) = (37, 53);
    let seed = 12;
    let (want, _) = reference(seed, h * w);
    let want = Array2::from_shape_vec((h, w), want).unwrap();

    // Standard layout.
    let mut a = Array2::<f32>::zeros((h, w));
    fill_standard_normals(a.view_mut(), seed);
    assert_eq!(a, want);

    // Contiguous rows with a gap between them (a column window of a wider array).
    let mut wide = Array2::<f32>::zeros((h, w + 9));
    let window = Slice::from(4..4 + w);
    fill_standard_normals(wide.slice_axis_mut(Axis(1), window), seed);
    assert_eq!(wide.slice_axis(Axis(1), window), want);
    assert!(
        wide.slice_axis(Axis(1), Slice::from(..4))
            .iter()
            .all(|&v| v == 0.0)
    );

    // Transposed (column-major memory) and reversed rows: still the logical row-major order.
    let mut t = Array2::<f32>::zeros((w, h));
    fill_standard_normals(t.view_mut().reversed_axes(), seed);
    assert_eq!(t.t(), want);
    let mut r = Array2::<f32>::zeros((h, w));
    let mut reversed = r.view_mut();
    reversed.invert_axis(Axis(1));
    fill_standard_normals(reversed, seed);
    let mut back = r.view();
    back.invert_axis(Axis(1));
    assert_eq!(back, want);
}

/// One step of a mixed use of the stream.
#[derive(Debug, Clone)]
enum Op {
    Fill(usize),
    Normal,
    Word,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => (0usize..1500).prop_map(Op::Fill),
        1 => Just(Op::Normal),
        1 => Just(Op::Word),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any sequence of fills of any lengths, single draws and raw words is the reference
    /// generator doing the same in the same order.
    #[test]
    fn any_split_of_the_stream_is_the_reference(seed in any::<u64>(),
                                                ops in prop::collection::vec(op(), 1..24)) {
        let mut ours = NormalStream::new(seed);
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        for (step, op) in ops.iter().enumerate() {
            match *op {
                Op::Fill(n) => {
                    let mut got = vec![0.0f32; n];
                    ours.fill_f32(&mut got);
                    for (k, v) in got.iter().enumerate() {
                        let want: f32 = rng.sample(StandardNormal);
                        prop_assert_eq!(v.to_bits(), want.to_bits(), "step {}, draw {}", step, k);
                    }
                }
                Op::Normal => {
                    let want: f64 = rng.sample(StandardNormal);
                    prop_assert_eq!(ours.normal_f64().to_bits(), want.to_bits(), "step {}", step);
                }
                Op::Word => prop_assert_eq!(ours.next_u64(), rng.next_u64(), "step {}", step),
            }
        }
    }
}
