//! `dgmn compare`.

use std::ffi::OsStr;

use crate::common::*;

#[test]
fn compare_fault_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let a = good_png(d, "a.png", 64);
    for (img, needle) in bad_images(d) {
        for order in [
            [a.as_os_str(), img.as_os_str()],
            [img.as_os_str(), a.as_os_str()],
        ] {
            let r = run([OsStr::new("compare"), order[0], order[1]]);
            fault(&r, &needle);
        }
    }
    let small = good_png(d, "small.png", 48);
    let r = run([OsStr::new("compare"), a.as_os_str(), small.as_os_str()]);
    fault(&r, "small.png");
    for sigma in ["nan", "-1", "1e308"] {
        let r = run([
            OsStr::new("compare"),
            OsStr::new(&format!("--lowpass-sigma={sigma}")),
            a.as_os_str(),
            a.as_os_str(),
        ]);
        fault(&r, "lowpass_sigma");
    }
    output_faults(&[OsStr::new("compare"), a.as_os_str(), a.as_os_str()]);
}
