//! Number formatting in the paper's style.

/// Format `x` as the paper's tables do: two decimals, upper-case `E`, a
/// signed exponent of at least two digits (`1.23E-04`, `0.00E+00`,
/// `-4.50E+12`, `1.00E-300`). Non-finite values print as `inf`, `-inf`,
/// `NaN`.
pub fn sci(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return "0.00E+00".into();
    }
    let s = format!("{x:.2e}");
    let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let e: i32 = exp.parse().unwrap_or(0);
    let sign = if e < 0 { '-' } else { '+' };
    format!("{mant}E{sign}{:02}", e.abs())
}

/// Parse a number written by [`sci`] or any Rust float syntax.
pub fn parse_sci(s: &str) -> Option<f64> {
    let t = s.trim();
    match t {
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        "NaN" => Some(f64::NAN),
        _ => t.parse().ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_format() {
        assert_eq!(sci(0.0), "0.00E+00");
        assert_eq!(sci(-0.0), "0.00E+00");
        assert_eq!(sci(1.234e-4), "1.23E-04");
        assert_eq!(sci(8.5e-201), "8.50E-201");
        assert_eq!(sci(4.36), "4.36E+00");
        assert_eq!(sci(5490.0), "5.49E+03");
        assert_eq!(sci(-2.5e12), "-2.50E+12");
        assert_eq!(sci(9.999), "1.00E+01");
        assert_eq!(sci(4.440892098500626e-16), "4.44E-16");
        assert_eq!(sci(f64::INFINITY), "inf");
        assert_eq!(parse_sci("4.44E-16"), Some(4.44e-16));
    }
}
