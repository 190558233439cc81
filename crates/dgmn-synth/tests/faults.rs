//! The generator's fault corpus, kept as tests: absurd counts and ranges
//! are refused before anything is made, a directory of unknown or other
//! settings is refused, interrupted and failing runs count only what they
//! finished; property tests feed arbitrary text to the manifest and
//! `dataset.toml` readers and arbitrary bytes to the resume check.

use std::sync::atomic::{AtomicBool, Ordering};

use dgmn_degrade::{DgmnParams, ParamRanges};
use dgmn_droplet::RandomDropletConfig;
use dgmn_synth::manifest::{merge_parts, parse_part_file_name};
use dgmn_synth::verify::check_sample_png;
use dgmn_synth::{
    Centre, DatasetInfo, Identity, MAX_COUNT, Planner, Shard, SynthConfig, SynthError, run_samples,
};
use proptest::prelude::*;

fn config() -> SynthConfig {
    let mut c = SynthConfig::new(vec![Centre {
        name: "fit".into(),
        params: DgmnParams {
            na: 0.1,
            kd: 31,
            ks: 0.5,
            gk: 31,
            gs: 3.0,
            kv: 40.0,
            theta: 90.0,
        },
        noise: None,
    }]);
    c.size = 48;
    c.count = 40;
    c.seed = 7;
    c.droplet = RandomDropletConfig {
        px_per_um: 1.0,
        ..RandomDropletConfig::default()
    };
    c
}

#[test]
fn absurd_settings_are_refused_before_anything_is_made() {
    let mut c = config();
    c.count = u64::MAX;
    let e = Planner::new(c).unwrap_err().to_string();
    assert!(
        e.contains("--count") && e.contains(&MAX_COUNT.to_string()),
        "{e}"
    );
    let mut c = config();
    c.ranges = ParamRanges {
        ks: [0.08, 1e308],
        ..ParamRanges::table3()
    };
    let e = Planner::new(c).unwrap_err().to_string();
    assert!(e.contains("ks") && e.contains("1e308"), "{e}");
    // Kernels of the jitter envelope far larger than a 16-pixel image.
    let mut c = config();
    c.size = 16;
    c.centres[0].params.kd = 121;
    let planner = Planner::new(c).unwrap();
    let e = dgmn_synth::Generator::new(&planner)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`kd`") && e.contains("65"), "{e}");
}

#[test]
fn a_directory_of_unknown_or_other_settings_is_refused() {
    let info = DatasetInfo::new(config(), 16);
    assert_eq!(info.check_identity("d", None, 0).unwrap(), Identity::New);
    let text = info.to_toml().unwrap();
    assert_eq!(
        info.check_identity("d", Some(&text), 30).unwrap(),
        Identity::Same
    );
    // Samples but no dataset.toml: refused, saying what to do.
    let e = info.check_identity("d", None, 30).unwrap_err().to_string();
    assert!(
        e.contains("30 dataset files") && e.contains("no dataset.toml") && e.contains("--out"),
        "{e}"
    );
    // Another seed.
    let mut other = config();
    other.seed = 8;
    let theirs = DatasetInfo::new(other, 16).to_toml().unwrap();
    let e = info
        .check_identity("d", Some(&theirs), 30)
        .unwrap_err()
        .to_string();
    assert!(e.contains("config.seed"), "{e}");
    let e = info
        .check_identity("d", Some("generator = 3"), 0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("malformed"), "{e}");
}

#[test]
fn interrupted_and_failing_runs_count_what_they_finished() {
    let planner = Planner::new(config()).unwrap();
    let indices: Vec<u64> = (0..40).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    // Raise the stop flag from the sink after the 5th sample.
    let stop = AtomicBool::new(false);
    let sunk = std::sync::atomic::AtomicU64::new(0);
    let report = pool
        .install(|| {
            run_samples(
                &planner,
                &indices,
                &stop,
                || (),
                |_, _, _, _| -> Result<(), SynthError> {
                    if sunk.fetch_add(1, Ordering::SeqCst) + 1 == 5 {
                        stop.store(true, Ordering::SeqCst);
                    }
                    Ok(())
                },
            )
        })
        .unwrap();
    assert!(report.stopped);
    assert_eq!(report.written, sunk.load(Ordering::SeqCst));
    assert!(report.written >= 5 && report.written < 40, "{report:?}");
    // A sink that fails on its 3rd call ("disk full").
    let stop = AtomicBool::new(false);
    let calls = std::sync::atomic::AtomicU64::new(0);
    let failure = pool
        .install(|| {
            run_samples(
                &planner,
                &indices,
                &stop,
                || (),
                |_, p, _, _| -> Result<(), SynthError> {
                    if calls.fetch_add(1, Ordering::SeqCst) == 2 {
                        Err(SynthError::Generate(format!(
                            "sample {}: disk full",
                            p.index
                        )))
                    } else {
                        Ok(())
                    }
                },
            )
        })
        .unwrap_err();
    assert!(failure.written < calls.load(Ordering::SeqCst));
    assert!(failure.error.to_string().contains("disk full"));
    // Uninterrupted: all of them.
    let stop = AtomicBool::new(false);
    let r = pool
        .install(|| {
            run_samples(
                &planner,
                &indices[..7],
                &stop,
                || (),
                |_, _, _, _| Ok::<(), SynthError>(()),
            )
        })
        .unwrap();
    assert_eq!((r.written, r.stopped), (7, false));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Arbitrary manifest parts: merged (sorted, complete) or refused.
    #[test]
    fn manifest_reader_never_panics(
        parts in proptest::collection::vec(".{0,120}", 1..4),
        count in 0u64..8,
    ) {
        let named: Vec<(String, String)> = parts
            .into_iter()
            .enumerate()
            .map(|(i, t)| (format!("p{i}"), t))
            .collect();
        if let Ok(m) = merge_parts(&named, count) {
            prop_assert_eq!(m.lines().count() as u64, count + 1);
        }
    }

    /// Well-formed rows with arbitrary indices: accepted exactly when they
    /// are 0..count once each.
    #[test]
    fn manifest_rows_are_complete_or_refused(
        idx in proptest::collection::vec(0u64..12, 0..12),
        count in 0u64..12,
    ) {
        let mut text = String::from("index,x\n");
        for i in &idx {
            text.push_str(&format!("{i},v\n"));
        }
        let mut sorted = idx.clone();
        sorted.sort();
        let complete = sorted == (0..count).collect::<Vec<_>>();
        prop_assert_eq!(merge_parts(&[("a".into(), text)], count).is_ok(), complete);
    }

    /// Arbitrary dataset.toml text and part names never panic.
    #[test]
    fn dataset_toml_and_names_never_panic(text in ".{0,300}", name in ".{0,40}") {
        let _ = DatasetInfo::from_toml(&text);
        let info = DatasetInfo::new(config(), 16);
        let _ = info.check_identity("d", Some(&text), 3);
        let _ = parse_part_file_name(&name);
        let _ = name.parse::<Shard>();
    }

    /// The resume check on arbitrary bytes, and on a valid sample with one
    /// byte changed: never a panic, and a changed byte is never kept.
    #[test]
    fn resume_check_never_keeps_a_changed_file(
        bytes in proptest::collection::vec(any::<u8>(), 0..300),
        at in any::<prop::sample::Index>(),
        flip in 1u8..=255,
    ) {
        let _ = check_sample_png("x", &bytes, 8, 16);
        let img = ndarray::Array2::from_shape_fn((8, 8), |(i, j)| ((i * 5 + j * 3) % 7) as f32 / 7.0);
        let mut png = dgmn_io::encode_png(&img, dgmn_io::BitDepth::Sixteen).unwrap();
        prop_assert!(check_sample_png("x", &png, 8, 16).is_ok());
        let i = at.index(png.len());
        png[i] ^= flip;
        prop_assert!(check_sample_png("x", &png, 8, 16).is_err(), "kept a file with byte {} changed", i);
    }
}
