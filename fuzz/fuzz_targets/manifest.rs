//! Arbitrary text as manifest parts and `dataset.toml`, arbitrary bytes as
//! a sample file on resume.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dgmn_synth::verify::check_sample_png("fuzz", data, 230, 16);
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (a, b) = text.split_at(text.len() / 2);
    let parts = vec![("a".to_string(), a.to_string()), ("b".to_string(), b.to_string())];
    for count in [0, 1, 7] {
        let _ = dgmn_synth::manifest::merge_parts(&parts, count);
    }
    let _ = dgmn_synth::DatasetInfo::from_toml(text);
    let _ = dgmn_synth::manifest::parse_part_file_name(text);
});
