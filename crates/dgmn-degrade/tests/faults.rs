//! The fault corpus of the parameter layer, kept as tests: huge, tiny and
//! non-finite values, unknown and repeated overrides, kernels far larger
//! than the image or than memory allows. Every case is an error that names
//! the parameter (and its value, compactly); property tests feed arbitrary
//! text and numbers to the `--set`, parameter-file and ranges parsers and
//! to the kernels, which must never panic.

use dgmn_degrade::{
    DegradeError, DgmnParams, Model, ParamRanges, RenderOptions, Renderer, degrade,
    parse_overrides, psf, psf_parts,
};
use ndarray::Array2;
use proptest::prelude::*;

fn ideal(n: usize) -> Array2<f32> {
    Array2::from_shape_fn((n, n), |(i, j)| {
        if (i as f32 - n as f32 / 2.0).hypot(j as f32 - n as f32 / 2.0) < n as f32 / 4.0 {
            0.1
        } else {
            0.9
        }
    })
}

fn with(set: &str) -> Result<DgmnParams, DegradeError> {
    let mut p = DgmnParams::default();
    p.apply_overrides(set)?;
    Ok(p)
}

/// Render `set` on an `n`×`n` ideal; the error text.
fn degrade_err(n: usize, set: &str) -> String {
    let r = with(set).and_then(|p| {
        degrade(
            ideal(n).view(),
            &p,
            Model::Dgmn,
            &RenderOptions::default(),
            Some(1),
        )
    });
    match r {
        Ok(_) => panic!("{set} on {n}×{n} should fail"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn huge_kernels_are_refused_before_allocating() {
    // Above the absolute limit (no image needed).
    for set in ["kd=100001", "gk=100001", "kd=10001"] {
        let e = with(set).unwrap_err().to_string();
        assert!(e.contains("8191") && e.contains(&set[..2]), "{set}: {e}");
    }
    // Under it, but far larger than a 230-pixel image.
    let e = degrade_err(230, "kd=2001");
    assert!(
        e.contains("`kd`") && e.contains("2001") && e.contains("921"),
        "{e}"
    );
    let e = degrade_err(230, "gk=1001");
    assert!(e.contains("`gk`") && e.contains("921"), "{e}");
    let e = degrade_err(40, "kv=400");
    assert!(e.contains("`kv`") && e.contains("161"), "{e}");
    // A composite PSF of the largest kernels would need tens of GiB.
    let p = with("kd=8191,gk=8191,kv=4096").unwrap();
    let e = psf(&p, Model::Dgmn, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("GiB") && e.contains("kd = 8191"), "{e}");
    // Ranges that reach such kernels are refused when the renderer is planned.
    let ranges = ParamRanges {
        kd: [11, 8191],
        ..ParamRanges::table3()
    };
    let e = Renderer::new(ideal(230).view(), &ranges, RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("`kd`") && e.contains("8191"), "{e}");
    let ranges = ParamRanges {
        kd: [11, 100001],
        ..ParamRanges::table3()
    };
    let e = ranges.validate().unwrap_err().to_string();
    assert!(e.contains("kd") && e.contains("8191"), "{e}");
}

#[test]
fn unresolvable_airy_patterns_name_ks_and_the_limit() {
    for set in ["ks=1e20", "ks=1e308", "na=1,ks=2.1"] {
        let e = degrade_err(64, set);
        assert!(e.contains("`ks`") && e.contains("Airy"), "{set}: {e}");
        assert!(e.len() < 600, "{e}");
    }
    let p = with("ks=1e20").unwrap();
    let e = psf_parts(&p, Model::M1, &RenderOptions::default()).unwrap_err();
    assert!(e.to_string().contains("1e20"), "{e}");
    // Just inside the limit (NA·ks = 2.0 at λ = 0.55 µm) it renders.
    let p = with("na=1,ks=2.0,kd=11,gk=11,gs=1").unwrap();
    let k = psf(&p, Model::M1, &RenderOptions::default()).unwrap();
    assert!((k.sum() - 1.0).abs() < 1e-9);
    // The ranges' worst corner is checked when a renderer is planned.
    let ranges = ParamRanges {
        ks: [0.08, 1e308],
        ..ParamRanges::table3()
    };
    let e = Renderer::new(ideal(64).view(), &ranges, RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("ranges allow") && e.contains("1e308"), "{e}");
}

#[test]
fn huge_and_non_finite_values_name_the_parameter() {
    let cases = [
        ("gs=1e308", "`gs`"),
        ("gs=5000", "`gs`"),
        ("kv=1e9", "`kv`"),
        ("na=nan", "`na`"),
        ("theta=inf", "`theta`"),
        ("ks=-1", "`ks`"),
        ("na=0", "`na`"),
        ("kd=0", "`kd`"),
        ("kd=-3", "`kd`"),
        ("kd=1e308", "`kd`"),
        ("kd=18446744073709551616", "`kd`"),
        ("gk=x", "`gk`"),
    ];
    for (set, name) in cases {
        let e = with(set).unwrap_err().to_string();
        assert!(e.contains(name), "{set}: {e}");
        assert!(!e.contains("NaN") || set.contains("nan"), "{set}: {e}");
        assert!(e.len() < 300, "{set}: {} characters: {e}", e.len());
    }
    // 1e308 is printed as such, not as 309 digits.
    let e = with("gs=1e308").unwrap_err().to_string();
    assert!(e.contains("1e308"), "{e}");
}

#[test]
fn unknown_repeated_and_malformed_overrides() {
    let e = with("foo=1").unwrap_err().to_string();
    assert!(e.contains("unknown parameter `foo`"), "{e}");
    assert!(!e.contains("NaN") && !e.contains("`set`"), "{e}");
    let e = with("na=0.1,na=0.2").unwrap_err().to_string();
    assert!(e.contains("`na`") && e.contains("twice"), "{e}");
    let e = parse_overrides(&["na=0.1", "kd=31,na=0.2"])
        .unwrap_err()
        .to_string();
    assert!(e.contains("twice"), "{e}");
    let e = with("na").unwrap_err().to_string();
    assert!(e.contains("name=value"), "{e}");
    let e = with("=3").unwrap_err().to_string();
    assert!(e.contains("name=value"), "{e}");
    let long = format!("na={}", "9".repeat(5000));
    let e = with(&long).unwrap_err().to_string();
    assert!(e.len() < 300, "{e}");
    assert_eq!(
        parse_overrides(&[" na = 0.1 ,, kd=31 "]).unwrap(),
        vec![("na".into(), "0.1".into()), ("kd".into(), "31".into())]
    );
}

#[test]
fn parameter_and_ranges_files_with_huge_values() {
    let base = "na = 0.1\nks = 0.5\ngk = 41\ngs = 2.0\n";
    for (kd, needle) in [
        ("100001", "8191"),
        ("1e308", "kd"),
        ("-1", "kd"),
        ("18446744073709551616", "kd"),
    ] {
        let e = DgmnParams::from_toml_str(&format!("{base}kd = {kd}\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "kd = {kd}: {e}");
    }
    for (text, needle) in [
        ("ks = [0.08, 1e308]", ""),
        ("kd = [11, 100001]", "8191"),
        ("gs = [1, 1e308]", "gs"),
        ("kv = [0, inf]", "kv"),
        ("na = [nan, 0.1]", "na"),
        ("gk = [21, 20]", "gk"),
    ] {
        let r = ParamRanges::from_toml_str(text);
        if needle.is_empty() {
            // Valid on its own; refused with the wavelength (above).
            assert!(r.is_ok(), "{text}");
        } else {
            let e = r.unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }
}

const NAMES: [&str; 8] = ["na", "kd", "ks", "gk", "gs", "kv", "theta", "zz"];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Arbitrary `--set` text: an error or valid parameters, never a panic.
    #[test]
    fn overrides_never_panic(text in ".{0,80}") {
        let mut p = DgmnParams::default();
        if p.apply_overrides(&text).is_ok() {
            prop_assert!(p.validate().is_ok());
        }
    }

    /// Well-formed overrides with arbitrary values (including huge, tiny
    /// and non-finite numbers): valid parameters render a small PSF or fail
    /// with an error; nothing panics.
    #[test]
    fn override_values_never_panic(
        name in 0usize..8,
        value in prop_oneof![
            any::<f64>().prop_map(|v| v.to_string()),
            any::<u64>().prop_map(|v| v.to_string()),
            Just("1e308".to_string()),
            Just("-0".to_string()),
            Just("NaN".to_string()),
        ],
    ) {
        let mut p = DgmnParams { kd: 11, gk: 11, ..DgmnParams::default() };
        let set = format!("{}={}", NAMES[name], value);
        if p.apply_overrides(&set).is_ok() && p.kd <= 301 && p.gk <= 301 {
            let _ = psf(&p, Model::Dgmn, &RenderOptions::default());
        }
    }

    /// Arbitrary parameter-file and ranges-file text never panics.
    #[test]
    fn toml_readers_never_panic(text in ".{0,200}") {
        let _ = DgmnParams::from_toml_str(&text);
        let _ = ParamRanges::from_toml_str(&text);
    }

    /// Ranges files with arbitrary numbers: accepted ranges plan a renderer
    /// or give an error, never a panic or an abort.
    #[test]
    fn ranges_values_never_panic(
        lo in prop_oneof![any::<f64>(), 0.0f64..2.0],
        hi in prop_oneof![any::<f64>(), 0.0f64..1e30],
        klo in 0u64..200,
        khi in prop_oneof![0u64..400, any::<u64>()],
        which in 0usize..5,
    ) {
        let cont = ["na", "ks", "gs", "kv", "theta"][which];
        let text = format!("{cont} = [{lo:?}, {hi:?}]\nkd = [{klo}, {khi}]\n");
        if let Ok(r) = ParamRanges::from_toml_str(&text) {
            let _ = Renderer::new(ideal(32).view(), &r, RenderOptions::default());
        }
    }
}
