//! Parameters, ranges, the normalised box mapping and bad inputs.

use dgmn_degrade::*;
use proptest::prelude::*;

#[test]
fn config_file_is_table3() {
    let text = include_str!("../../../configs/dgmn_ranges.toml");
    assert_eq!(
        ParamRanges::from_toml_str(text).unwrap(),
        ParamRanges::table3()
    );
    let example = include_str!("../../../configs/params_example.toml");
    let p = DgmnParams::from_toml_str(example).unwrap();
    ParamRanges::table3().check(&p, Model::Dgmn).unwrap();
}

#[test]
fn ranges_partial_override() {
    let r = ParamRanges::from_toml_str("theta = [-10.0, 10.0]").unwrap();
    assert_eq!(r, ParamRanges::table3().with_theta(-10.0, 10.0));
    assert!(ParamRanges::from_toml_str("kd = [12, 131]").is_err());
    assert!(ParamRanges::from_toml_str("na = [0.2, 0.1]").is_err());
    assert!(ParamRanges::from_toml_str("bogus = [1, 2]").is_err());
}

#[test]
fn model_names() {
    for m in Model::ALL {
        assert_eq!(m.to_string().parse::<Model>().unwrap(), m);
    }
    assert_eq!("M4".parse::<Model>().unwrap(), Model::Dgmn);
    assert_eq!("DGMN".parse::<Model>().unwrap(), Model::Dgmn);
    assert!(matches!(
        "m5".parse::<Model>(),
        Err(DegradeError::UnknownModel(_))
    ));
    assert!(Model::M2.has_motion() && !Model::M3.has_motion());
}

#[test]
fn dims_and_names() {
    assert_eq!(ParamSpace::table3(Model::M1).dim(), 5);
    assert_eq!(ParamSpace::table3(Model::M3).dim(), 5);
    assert_eq!(ParamSpace::table3(Model::M2).dim(), 7);
    let s = ParamSpace::table3(Model::Dgmn);
    assert_eq!(s.names(), &["na", "kd", "ks", "gk", "gs", "kv", "theta"]);
    let b = s.bounds();
    assert_eq!(b.dim(), 7);
    assert!(b.lower().iter().all(|&v| v == 0.0) && b.upper().iter().all(|&v| v == 100.0));
}

#[test]
fn odd_rounding_at_box_edges() {
    let s = ParamSpace::table3(Model::Dgmn);
    let mut x = vec![50.0; 7];
    let kd = |s: &ParamSpace, x: &[f64]| s.decode(x).unwrap().kd;
    x[1] = 0.0;
    assert_eq!(kd(&s, &x), 11);
    x[1] = 100.0;
    assert_eq!(kd(&s, &x), 131);
    x[1] = 100.0 - 1e-12;
    assert_eq!(kd(&s, &x), 131);
    // 61 equal bins for kd in [11, 131].
    x[1] = 100.0 / 61.0 - 1e-9;
    assert_eq!(kd(&s, &x), 11);
    x[1] = 100.0 / 61.0 + 1e-9;
    assert_eq!(kd(&s, &x), 13);
    x[3] = 100.0;
    assert_eq!(s.decode(&x).unwrap().gk, 121);
    x[3] = 0.0;
    assert_eq!(s.decode(&x).unwrap().gk, 21);
    // Every odd value is reachable, and values are always odd.
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..=10_000 {
        x[1] = i as f64 / 100.0;
        let v = kd(&s, &x);
        assert_eq!(v % 2, 1);
        seen.insert(v);
    }
    assert_eq!(seen.len(), 61);
    // Continuous ends.
    let lo = s.decode(&[0.0; 7]).unwrap();
    let hi = s.decode(&[100.0; 7]).unwrap();
    assert_eq!(
        (lo.na, lo.ks, lo.gs, lo.kv, lo.theta),
        (0.028, 0.08, 1.0, 35.0, 80.0)
    );
    assert!((hi.na - 0.151).abs() < 1e-15 && (hi.theta - 100.0).abs() < 1e-12);
}

proptest! {
    #[test]
    fn decode_encode_round_trip(x in proptest::collection::vec(0.0f64..=100.0, 7)) {
        let s = ParamSpace::table3(Model::Dgmn);
        let p = s.decode(&x).unwrap();
        ParamRanges::table3().check(&p, Model::Dgmn).unwrap();
        let y = s.encode(&p);
        let q = s.decode(&y).unwrap();
        prop_assert_eq!(p.kd, q.kd);
        prop_assert_eq!(p.gk, q.gk);
        for i in [0usize, 2, 4, 5, 6] {
            prop_assert!((x[i] - y[i]).abs() < 1e-9, "coordinate {}", i);
        }
        // Sizes land on their bin centre, within half a bin of x.
        prop_assert!((x[1] - y[1]).abs() <= 0.5 * 100.0 / 61.0 + 1e-9);
        prop_assert!((x[3] - y[3]).abs() <= 0.5 * 100.0 / 51.0 + 1e-9);
        prop_assert!((p.na - q.na).abs() < 1e-12 && (p.theta - q.theta).abs() < 1e-9);
    }

    #[test]
    fn encode_decode_round_trip_m1(na in 0.028f64..0.151, kd in 5usize..=65, ks in 0.08f64..1.0,
                                   gk in 10usize..=60, gs in 1.0f64..10.0) {
        let s = ParamSpace::table3(Model::M1);
        let p = DgmnParams { na, kd: 2 * kd + 1, ks, gk: 2 * gk + 1, gs, kv: 0.0, theta: 90.0 };
        let x = s.try_encode(&p).unwrap();
        prop_assert_eq!(x.len(), 5);
        let q = s.decode(&x).unwrap();
        prop_assert_eq!((q.kd, q.gk), (p.kd, p.gk));
        prop_assert!((q.na - na).abs() < 1e-12 && (q.ks - ks).abs() < 1e-12 && (q.gs - gs).abs() < 1e-12);
    }
}

#[test]
fn bad_inputs_get_clear_errors() {
    let s = ParamSpace::table3(Model::Dgmn);
    assert!(matches!(
        s.decode(&[50.0; 5]),
        Err(DegradeError::Dimension {
            expected: 7,
            got: 5,
            ..
        })
    ));
    let mut x = [50.0; 7];
    x[2] = f64::NAN;
    assert!(matches!(
        s.decode(&x),
        Err(DegradeError::OutsideBox {
            index: 2,
            name: "ks",
            ..
        })
    ));
    x[2] = 100.5;
    assert!(s.decode(&x).is_err());

    let even = "na = 0.1\nkd = 50\nks = 0.5\ngk = 41\ngs = 2.0\n";
    let e = DgmnParams::from_toml_str(even).unwrap_err();
    assert!(
        matches!(
            e,
            DegradeError::EvenKernelSize {
                name: "kd",
                value: 50
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("kd"));
    let nan = "na = nan\nkd = 51\nks = 0.5\ngk = 41\ngs = 2.0\n";
    assert!(matches!(
        DgmnParams::from_toml_str(nan),
        Err(DegradeError::InvalidParam { name: "na", .. })
    ));
    let unknown = "na = 0.1\nkd = 51\nks = 0.5\ngk = 41\ngs = 2.0\nfoo = 1\n";
    assert!(matches!(
        DgmnParams::from_toml_str(unknown),
        Err(DegradeError::Toml(_))
    ));
    let float_size = "na = 0.1\nkd = 51.5\nks = 0.5\ngk = 41\ngs = 2.0\n";
    assert!(DgmnParams::from_toml_str(float_size).is_err());
    let missing = "na = 0.1\nkd = 51\n";
    assert!(DgmnParams::from_toml_str(missing).is_err());

    let p = DgmnParams {
        na: 0.5,
        ..DgmnParams::default()
    };
    assert!(matches!(
        ParamRanges::table3().check(&p, Model::M1),
        Err(DegradeError::OutOfRange { name: "na", .. })
    ));
    let p = DgmnParams {
        theta: 0.0,
        ..DgmnParams::default()
    };
    assert!(ParamRanges::table3().check(&p, Model::M1).is_ok());
    assert!(ParamRanges::table3().check(&p, Model::Dgmn).is_err());
    assert!(s.try_encode(&p).is_err());
    assert!(
        DgmnParams {
            na: 1.2,
            ..DgmnParams::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        DgmnParams {
            gs: 0.0,
            ..DgmnParams::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        DgmnParams {
            kv: -1.0,
            ..DgmnParams::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        DgmnParams {
            gk: 40,
            ..DgmnParams::default()
        }
        .validate()
        .is_err()
    );
}

#[test]
fn overrides_and_toml_round_trip() {
    let mut p = DgmnParams::default();
    p.apply_overrides("na=0.12, kd=61,theta=3.5").unwrap();
    assert_eq!((p.na, p.kd, p.theta), (0.12, 61, 3.5));
    assert!(p.clone().apply_overrides("kd=60").is_err());
    assert!(p.clone().apply_overrides("kd=6.5").is_err());
    assert!(p.clone().apply_overrides("zz=1").is_err());
    assert!(p.clone().apply_overrides("na").is_err());
    let q = DgmnParams::from_toml_str(&p.to_toml_string()).unwrap();
    assert_eq!(p, q);
    let m1 = DgmnParams::from_toml_str("na = 0.1\nkd = 51\nks = 0.5\ngk = 41\ngs = 2.0\n").unwrap();
    assert_eq!((m1.kv, m1.theta), (0.0, 90.0));
    assert!((p.airy_radius_px(0.55) - 0.6098 * 0.55 / 0.12 / p.ks).abs() < 1e-3);
}
