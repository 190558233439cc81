//! `dgmn metric`.

use std::ffi::OsStr;

use crate::common::*;

#[test]
fn metric_fault_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let a = good_png(d, "a.png", 48);
    for (img, needle) in bad_images(d) {
        for order in [
            [a.as_os_str(), img.as_os_str()],
            [img.as_os_str(), a.as_os_str()],
        ] {
            let r = run([
                OsStr::new("metric"),
                OsStr::new("--metric"),
                OsStr::new("ssim"),
                order[0],
                order[1],
            ]);
            fault(&r, &needle);
        }
    }
    let small = good_png(d, "small.png", 40);
    let r = run([
        OsStr::new("metric"),
        OsStr::new("--metric"),
        OsStr::new("ssim"),
        a.as_os_str(),
        small.as_os_str(),
    ]);
    fault(&r, "size");
    let r = run([
        OsStr::new("metric"),
        OsStr::new("--metric"),
        OsStr::new("foo"),
        a.as_os_str(),
        a.as_os_str(),
    ]);
    fault(&r, "foo");
    let bad_weights = d.join("w.safetensors");
    std::fs::write(&bad_weights, b"not safetensors").unwrap();
    let r = run([
        OsStr::new("metric"),
        OsStr::new("--metric"),
        OsStr::new("dists"),
        OsStr::new("--dists-weights"),
        bad_weights.as_os_str(),
        a.as_os_str(),
        a.as_os_str(),
    ]);
    fault(&r, "w.safetensors");
    output_faults(&[
        OsStr::new("metric"),
        OsStr::new("--metric"),
        OsStr::new("ms-ssim"),
        a.as_os_str(),
        a.as_os_str(),
    ]);
}
