//! `dgmn ideal`.

use std::ffi::OsStr;

use crate::common::*;

#[test]
fn ideal_fault_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = d.join("i.png");
    for (img, needle) in bad_images(d) {
        let r = run([
            OsStr::new("ideal"),
            OsStr::new("--from"),
            img.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, &needle);
    }
    for (flag, value, needle) in [
        ("--size", "100000x100000", "100000"),
        ("--size", "0", "size"),
        ("--size", "18446744073709551616", "size"),
        ("--size", "axb", "size"),
        ("--diameter", "nan", "diameter"),
        ("--diameter", "-3", "diameter"),
        ("--center", "x", "center"),
        ("--center", "1e308,nan", "cent"),
        ("--angle", "inf", "angle"),
        ("--background", "2", "background"),
        ("--shape", "blob", "blob"),
        ("--spot", "1.5", "spot"),
    ] {
        let r = run([
            OsStr::new("ideal"),
            OsStr::new(flag),
            OsStr::new(value),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, needle);
    }
    output_faults(&[
        OsStr::new("ideal"),
        OsStr::new("--size"),
        OsStr::new("48"),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
}
