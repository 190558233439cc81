//! `dgmn fit`: the inputs that go through the image and parameter layers
//! (the fit's own options belong to its module's tests).

use std::ffi::OsStr;
use std::fs;

use crate::common::*;

#[test]
fn fit_fault_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = d.join("fit");
    let fit = |real: &OsStr, extra: &[&OsStr]| {
        let mut a: Vec<&OsStr> = ["fit", "--quiet", "--agents", "4", "--iters", "1", "--real"]
            .iter()
            .map(OsStr::new)
            .collect();
        a.push(real);
        a.push(OsStr::new("--out"));
        a.push(out.as_os_str());
        a.extend_from_slice(extra);
        run(a)
    };
    for (img, needle) in bad_images(d) {
        fault(&fit(img.as_os_str(), &[]), &needle);
    }
    let real = good_png(d, "real.png", 64);
    for (text, needle) in [
        ("kd = [11, 100001]\n", "kd"),
        ("ks = [0.08, 1e308]\n", "ks"),
        ("gk = [21, 8191]\n", "gk"),
        ("gs = [1, inf]\n", "gs"),
        ("na = [0.0, 0.1]\n", "na"),
    ] {
        let r_path = d.join("ranges.toml");
        fs::write(&r_path, text).unwrap();
        let r = fit(
            real.as_os_str(),
            &[OsStr::new("--ranges"), r_path.as_os_str()],
        );
        fault(&r, needle);
    }
    // Printing the result: closed and full stdout.
    let args: Vec<&OsStr> = ["fit", "--quiet", "--agents", "4", "--iters", "1", "--real"]
        .iter()
        .map(OsStr::new)
        .chain([real.as_os_str(), OsStr::new("--out"), out.as_os_str()])
        .collect();
    let r = with_closed_stdout(&args);
    assert_eq!(r.code, 0, "closed stdout: {}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    if let Some(r) = with_full(&args, false) {
        fault_code(&r, "No space left", Some(1));
    }
}
