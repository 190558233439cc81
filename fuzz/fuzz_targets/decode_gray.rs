//! Arbitrary bytes as PNG, TIFF and .npy: `decode_gray` and `check_png`
//! must return (an image or an error), never panic or abort.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for kind in [dgmn_io::FileKind::Png, dgmn_io::FileKind::Tiff, dgmn_io::FileKind::Npy] {
        if let Ok(img) = dgmn_io::decode_gray("fuzz", data, kind) {
            assert!(img.iter().all(|v| v.is_finite()));
        }
    }
    let _ = dgmn_io::check_png("fuzz", data);
});
