//! `sin(πx)` and `cos(πx)`, and `cos(x)` in radians ([`cos`], for F7), in
//! plain `f64` arithmetic: the same bits on every platform and instruction
//! set, and branch-free, so that a loop over them vectorises.
//!
//! SCA draws its angle as `2π·U` and the benchmark functions F5, F6 and F8
//! take `cos(2πx)` or `sin(πy)`. Through `f64::sin`/`f64::cos` those are calls
//! into the platform's libm (glibc, macOS's libm, the MSVC CRT: each rounds its
//! own way), one value at a time and with a data-dependent reduction; in the
//! Table 2 protocol they took about three quarters of SCA's time. Written as
//! turns of π, the argument reduction is exact:
//!
//! 1. `t = 2x` (exact), `k` an integer next to `t/4`, `r = t − 4k`
//!    (exact, `|r| ≤ 4`), `q` = `r` rounded to an integer, `f = r − q`
//!    (exact, `|f| ≤ 1/2`), so `πx = 2πk + (π/2)·(q + f)`;
//! 2. `s = sin(π/2·f)` and `c = cos(π/2·f)` by the minimax polynomials of
//!    fdlibm's `__kernel_sin` and `__kernel_cos` (Sun Microsystems, 1993;
//!    the coefficients below, valid on `|π/2·f| ≤ π/4`);
//! 3. the quadrant `q mod 4` picks `s`, `c`, `−s` or `−c`; `cos(πx)` is
//!    `sin(π(x + 1/2))`, one quadrant further.
//!
//! A reduced argument `|y| < 2⁻²⁷` skips the polynomials: there `sin` is
//! `y + 0` exactly (the cubic term is below a quarter of `y`'s ulp, and
//! `±0` comes out `+0` as from the polynomial) and `cos` is exactly 1
//! (`z/2 < 2⁻⁵⁵`, under half the ulp below 1). The values are the
//! polynomials' own, bit for bit (tested against the polynomial-only code),
//! but the polynomials would pass through subnormal powers of `y`, which on
//! x86 cost a microcode assist per operation: a lane that converges onto an
//! optimum at 0 (Table 2's F5–F7) ran several times slower.
//!
//! Rounding is to nearest by adding and subtracting `1.5·2⁵²` (never a libm
//! call), and every operation is a separate IEEE add or multiply (Rust never
//! fuses them), so scalar code and any SIMD width give the same bits.
//!
//! Accuracy: at most 1 ulp from the exactly rounded value (the test allows 2)
//! over the 2,264 goldens of
//! `fixtures/optim/trig_goldens.json` (mpmath at 50 digits,
//! `tools/trig_goldens.py`); exact at the special points (`sin_pi(n) = ±0`,
//! `cos_pi(n + ½) = ±0`, `cos_pi(n) = ±1` for integers `n`). NaN and ±∞ give
//! NaN.

/// `1.5·2⁵²`: adding and subtracting it rounds `|v| < 2⁵¹` to the nearest
/// integer (ties to even), and the low bits of `v + ROUND` are that integer.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// `1.5·2⁵³`: adding and subtracting it rounds `2⁵¹ ≤ |v| < 2⁵²` to an even
/// integer within 1 of `v`.
const ROUND2: f64 = 13_510_798_882_111_488.0;
/// `2⁻²⁷`: below it (in radians) `sin y` rounds to `y` and `cos y` to 1,
/// in the polynomials as in exact arithmetic.
const TINY: f64 = 7.450_580_596_923_828e-9;
/// `2⁵¹`.
const TWO51: f64 = 2_251_799_813_685_248.0;
/// `2⁵²`: from here on every double is an integer.
const TWO52: f64 = 4_503_599_627_370_496.0;

// fdlibm __kernel_sin (|x| ≤ π/4), as bit patterns.
const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549); // -1.66666666666666324348e-01
const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6); //  8.33333333332248946124e-03
const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5); // -1.98412698298579493134e-04
const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D); //  2.75573137070700676789e-06
const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB); // -2.50507602534068634195e-08
const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C); //  1.58969099521155010221e-10

// fdlibm __kernel_cos (|x| ≤ π/4), as bit patterns.
const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C); //  4.16666666666666019037e-02
const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177); // -1.38888888888741095749e-03
const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590); //  2.48015872894767294178e-05
const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD); // -2.75573143513906633035e-07
const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4); //  2.08757232129817482790e-09
const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4); // -1.13596475577881948265e-11

/// The sine of `πx` when `cosine` is false, its cosine when it is true
/// (branch-free: SCA picks one per coordinate at random).
#[inline(always)]
pub fn sin_or_cos_pi(x: f64, cosine: bool) -> f64 {
    let (x0, quad) = half_turns(x, cosine);
    // Below 2⁻²⁷ the polynomials give exactly `x + 0` (sin) and 1 (cos)
    // (module documentation), but on the way through subnormal powers of
    // `x`, which cost a microcode assist per operation on x86: such a lane
    // evaluates them at 0 instead (sin +0, cos 1) and adds `x` to the sine.
    // (Not a select of the results: the compiler would then see the
    // polynomials' value unused in those lanes and feed them `x` again.)
    // The polynomials stay written out here: moved into a helper that takes
    // the select as its argument (same bits), Table 2 took 14.6 s instead
    // of 11.9 s, measured; presumably LLVM then folds the tiny lanes'
    // constant kernels into a select of the results, as above.
    let tiny = x0.abs() < TINY;
    let x = if tiny { 0.0 } else { x0 };
    let z = x * x;
    // sin: x + x³·(S1 + z·(S2 + … + z·S6)), fdlibm's evaluation order.
    let v = z * x;
    let rs = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let s = x + v * (S1 + z * rs);
    // cos: 1 − z/2 + z²·(C1 + …), with fdlibm's compensation of 1 − z/2.
    let w2 = z * z;
    let rc = z * (C1 + z * (C2 + z * C3)) + w2 * w2 * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * rc);
    // Non-tiny: `s ≠ 0`, so adding +0 changes nothing.
    let s = s + if tiny { x0 } else { 0.0 };
    by_quadrant(s, c, quad)
}

/// The exact reduction of `sin(πx)` (of `cos(πx)` with `cosine`): `y` in
/// `[−π/4, π/4]` (rounded once, `(π/2)·f`) and the quadrant (mod 4) such
/// that the value is `sin` or `cos` of `y` by [`by_quadrant`].
#[inline(always)]
fn half_turns(x: f64, cosine: bool) -> (f64, u64) {
    let t = 2.0 * x;
    let h = 0.25 * t;
    let a = h.abs();
    // r = t − 4k with k an integer near t/4, exact, |r| ≤ 4: below 2⁵¹ k is
    // t/4 rounded to nearest; from 2⁵¹ to 2⁵², where t/4 is a multiple of ½,
    // an even integer within 1 of it; beyond, t is a multiple of 4 and
    // r = t·0 (±0, or NaN for ±∞ and NaN).
    let k1 = (h + ROUND) - ROUND;
    let k2 = (h + ROUND2) - ROUND2;
    let r = if a < TWO51 {
        t - 4.0 * k1
    } else if a < TWO52 {
        t - 4.0 * k2
    } else {
        t * 0.0
    };
    let rq = r + ROUND;
    let q = rq - ROUND;
    let f = r - q;
    let quad = (rq.to_bits().wrapping_add(u64::from(cosine))) & 3;
    (f * std::f64::consts::FRAC_PI_2, quad)
}

/// Quadrant 0 → `s`, 1 → `c`, 2 → `−s`, 3 → `−c`.
#[inline(always)]
fn by_quadrant(s: f64, c: f64, quad: u64) -> f64 {
    let mag = if quad & 1 == 0 { s } else { c };
    f64::from_bits(mag.to_bits() ^ ((quad & 2) << 62))
}

/// `sin(πx)`.
#[inline(always)]
pub fn sin_pi(x: f64) -> f64 {
    sin_or_cos_pi(x, false)
}

/// `cos(πx)`.
#[inline(always)]
pub fn cos_pi(x: f64) -> f64 {
    sin_or_cos_pi(x, true)
}

// fdlibm's `__ieee754_rem_pio2` (medium arguments): π/2 in 33-bit pieces
// and their tails, as bit patterns.
const INV_PIO2: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883); // 6.36619772367581382433e-01
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000); // 1.57079632673412561417e+00
const PIO2_1T: f64 = f64::from_bits(0x3DD0_B461_1A62_6331); // 6.07710050650619224932e-11
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000); // 6.07710050630396597660e-11
const PIO2_2T: f64 = f64::from_bits(0x3BA3_198A_2E03_7073); // 2.02226624879595063154e-21
const PIO2_3: f64 = f64::from_bits(0x3BA3_198A_2E00_0000); // 2.02226624871116645580e-21
const PIO2_3T: f64 = f64::from_bits(0x397B_839A_2520_49C1); // 8.47842766036889956997e-32

/// Largest `|x|` [`cos_medium`] takes: `2¹⁹·π/2`, fdlibm's bound for its
/// medium-argument reduction (the multiple of π/2 has at most 20 bits, so
/// `n·PIO2_1` is exact).
pub const COS_MEDIUM_MAX: f64 = 823_549.6;

/// `cos(x)` for `|x| ≤` [`COS_MEDIUM_MAX`] in plain `f64` arithmetic,
/// branch-free (a loop over it vectorises) and with the same bits on every
/// platform; NaN for NaN, and meaningless beyond the bound (use [`cos`]).
///
/// `x = n·π/2 + (y₀ + y₁)` by fdlibm's medium-argument Cody–Waite
/// reduction (`__ieee754_rem_pio2`: up to three rounds of π/2 in 33-bit
/// pieces; here all three are computed and fdlibm's test picks one, so the
/// reduced argument is fdlibm's), then fdlibm's `__kernel_cos(y₀, y₁)` or
/// `__kernel_sin(y₀, y₁, 1)` by the quadrant. Within 1 ulp of the exactly
/// rounded value on the goldens (`tests/trig.rs`).
#[inline(always)]
pub fn cos_medium(x: f64) -> f64 {
    let v = x * INV_PIO2 + ROUND;
    let fnum = v - ROUND;
    let quad = v.to_bits();
    let expo = |y: f64| (y.to_bits() >> 52) & 0x7ff;
    let j = expo(x);
    // Round 1 (r1 exact: n has at most 20 bits, PIO2_1 33), good to 85 bits.
    let r1 = x - fnum * PIO2_1;
    let w1 = fnum * PIO2_1T;
    let y1st = r1 - w1;
    // Round 2, good to 118 bits.
    let w = fnum * PIO2_2;
    let r2 = r1 - w;
    let w2 = fnum * PIO2_2T - ((r1 - r2) - w);
    let y2nd = r2 - w2;
    // Round 3, 151 bits.
    let w = fnum * PIO2_3;
    let r3 = r2 - w;
    let w3 = fnum * PIO2_3T - ((r2 - r3) - w);
    let y3rd = r3 - w3;
    // fdlibm's choice: a later round where the earlier one cancelled more
    // than 16 (then 49) bits of x's exponent.
    let second = j.wrapping_sub(expo(y1st)) as i64 > 16;
    let third = second & (j.wrapping_sub(expo(y2nd)) as i64 > 49);
    let (r, w, y0) = if third {
        (r3, w3, y3rd)
    } else if second {
        (r2, w2, y2nd)
    } else {
        (r1, w1, y1st)
    };
    let y1 = (r - y0) - w;
    // As in `sin_or_cos_pi`: a tiny reduced argument (only near 0: a double
    // is never within 2⁻⁶¹ of a non-zero multiple of π/2 in this range)
    // has `cos = 1` exactly and would take subnormal powers in the kernels.
    let tiny = y0.abs() < TINY;
    let (y0, y0_in, y1) = if tiny { (0.0, y0, 0.0) } else { (y0, 0.0, y1) };
    // __kernel_cos(y0, y1).
    let z = y0 * y0;
    let zz = z * z;
    let rc = z * (C1 + z * (C2 + z * C3)) + zz * zz * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let wc = 1.0 - hz;
    let c = wc + (((1.0 - wc) - hz) + (z * rc - y0 * y1));
    // __kernel_sin(y0, y1, 1).
    let vz = z * y0;
    let rs = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let s = y0 - ((z * (0.5 * y1 - vz * rs) - y1) - vz * S1);
    // Tiny lanes: the kernels at 0 give sin +0 and cos exactly 1 (see
    // `sin_or_cos_pi` for why not a select); non-tiny, `s ≠ 0`.
    let s = s + y0_in;
    // cos: quadrant 0 → c, 1 → −s, 2 → −c, 3 → s.
    let mag = if quad & 1 == 0 { c } else { s };
    f64::from_bits(mag.to_bits() ^ ((quad.wrapping_add(1) & 2) << 62))
}

/// `cos(x)`: [`cos_medium`] for `|x| ≤` [`COS_MEDIUM_MAX`] (the same bits
/// on every platform), the platform's libm beyond (and for ±∞).
#[inline]
pub fn cos(x: f64) -> f64 {
    if x.abs() <= COS_MEDIUM_MAX {
        cos_medium(x)
    } else {
        x.cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let scale = b.abs().max(f64::MIN_POSITIVE);
        let ulp = f64::EPSILON * 2f64.powi(scale.log2().floor() as i32);
        (a - b).abs() / ulp
    }

    /// `sin_or_cos_pi` as it was before the tiny-argument skip: the same
    /// reduction and quadrant, the polynomials (frozen here as they were)
    /// for every argument.
    fn sin_or_cos_pi_polynomials(x: f64, cosine: bool) -> f64 {
        let (x, quad) = half_turns(x, cosine);
        let z = x * x;
        let v = z * x;
        let rs = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
        let s = x + v * (S1 + z * rs);
        let w2 = z * z;
        let rc = z * (C1 + z * (C2 + z * C3)) + w2 * w2 * (C4 + z * (C5 + z * C6));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        let c = w + (((1.0 - w) - hz) + z * rc);
        by_quadrant(s, c, quad)
    }

    #[test]
    fn tiny_arguments_are_the_polynomials_bit_for_bit() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            1e-300,
            -1e-200,
        ];
        // Around the threshold: `sin_pi(x)` reduces to `y = π·x`, so
        // `|x| ≈ 2⁻²⁷/π`, a few hundred doubles either side.
        let t = TINY / std::f64::consts::PI;
        for k in 0..300u64 {
            for v in [
                f64::from_bits(t.to_bits() - k),
                f64::from_bits(t.to_bits() + k),
            ] {
                xs.extend([v, -v, 0.5 + v, 1.0 - v]);
            }
        }
        // Half-integers plus tiny offsets: `f` is tiny there too.
        for e in (-1074..=-20).step_by(7) {
            let d = 2f64.powi(e);
            for base in [0.0, 0.5, 1.0, -1.5, 2.0, 37.5, -1024.0] {
                xs.extend([base + d, base - d, d * 1.37, -d * 0.71]);
            }
        }
        for x in xs {
            for cosine in [false, true] {
                assert_eq!(
                    sin_or_cos_pi(x, cosine).to_bits(),
                    sin_or_cos_pi_polynomials(x, cosine).to_bits(),
                    "x = {x:e}, cosine {cosine}"
                );
            }
        }
    }

    #[test]
    fn special_points_are_exact() {
        for n in -40..=40 {
            let n = f64::from(n);
            assert_eq!(sin_pi(n), 0.0, "sin_pi({n})");
            assert_eq!(cos_pi(n).abs(), 1.0, "cos_pi({n})");
            assert_eq!(cos_pi(n), if n.rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 });
            assert_eq!(cos_pi(n + 0.5), 0.0, "cos_pi({n} + 0.5)");
            assert_eq!(sin_pi(n + 0.5).abs(), 1.0);
        }
        assert_eq!(sin_pi(1e300), 0.0);
        assert_eq!(cos_pi(1e300), 1.0);
        assert_eq!(cos_pi(TWO51 + 0.5), 0.0);
        assert_eq!(cos_pi(2f64.powi(52) + 1.0), -1.0);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(sin_pi(bad).is_nan() && cos_pi(bad).is_nan());
        }
    }

    #[test]
    fn symmetries_hold_bit_for_bit() {
        // Multiples of 2⁻²⁰, so that x + 2 and 1 − x are exact.
        for i in -7_654_321i32..7_654_321 {
            if i % 97 != 0 {
                continue;
            }
            let x = f64::from(i) * 2f64.powi(-20);
            assert_eq!(sin_pi(-x), -sin_pi(x), "odd at {x}");
            assert_eq!(cos_pi(-x), cos_pi(x), "even at {x}");
            assert_eq!(sin_pi(x + 2.0), sin_pi(x), "periodic at {x}");
            assert_eq!(cos_pi(x + 2.0), cos_pi(x), "periodic at {x}");
            assert_eq!(sin_pi(x + 0.5), cos_pi(x), "shift at {x}");
        }
    }

    #[test]
    fn close_to_libm_on_small_arguments() {
        // For |x| ≤ 1/4, fl(πx) is within 1 ulp of πx and libm is within
        // 1 ulp of sin of that; allow 3 ulp between the two.
        let mut worst = 0.0f64;
        let n = 200_000;
        for i in 0..=n {
            let x = -0.25 + 0.5 * f64::from(i) / f64::from(n);
            let px = std::f64::consts::PI * x;
            worst = worst.max(ulps(sin_pi(x), px.sin()));
            worst = worst.max(ulps(cos_pi(x), px.cos()));
        }
        assert!(worst <= 3.0, "worst {worst} ulp against libm");
    }
}
