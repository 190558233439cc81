//! Arbitrary text as a parameter file, a ranges file and `--set` overrides.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(p) = dgmn_degrade::DgmnParams::from_toml_str(text) {
        assert!(p.validate().is_ok());
    }
    let _ = dgmn_degrade::ParamRanges::from_toml_str(text);
    let mut p = dgmn_degrade::DgmnParams::default();
    if p.apply_overrides(text).is_ok() {
        assert!(p.validate().is_ok());
    }
});
