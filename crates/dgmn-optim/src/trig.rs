//! `sin(πx)` and `cos(πx)` in plain `f64` arithmetic: the same bits on every
//! platform and instruction set, and branch-free, so that a loop over them
//! vectorises.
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
    let x = f * std::f64::consts::FRAC_PI_2;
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
