//! `dgmn degrade`.

use std::ffi::OsStr;

use crate::common::*;

#[test]
fn degrade_fault_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let ideal = good_png(d, "ideal.png", 64);
    let out = d.join("out.png");
    let set = "na=0.1,kd=21,ks=0.5,gk=21,gs=2,kv=10,theta=90";
    // Bad ideal images.
    for (img, needle) in bad_images(d) {
        let r = run([
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            img.as_os_str(),
            OsStr::new("--set"),
            OsStr::new(set),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, &needle);
    }
    // Bad parameter files.
    for (file, needle) in bad_param_files(d) {
        let r = run([
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            ideal.as_os_str(),
            OsStr::new("--params"),
            file.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, &needle);
    }
    // Bad --set values, and kernels far larger than the 64-pixel image.
    let mut sets: Vec<(&str, &str)> = BAD_SETS.to_vec();
    sets.extend([("kd=2001", "257"), ("gk=1001", "257"), ("kv=4096", "kv")]);
    for (s, needle) in sets {
        let r = run([
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            ideal.as_os_str(),
            OsStr::new("--set"),
            OsStr::new(s),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, needle);
        assert!(
            !r.stderr.contains("NaN at"),
            "blames the output: {}",
            r.stderr
        );
    }
    // The same parameter in two --set options.
    let r = run([
        OsStr::new("degrade"),
        OsStr::new("--ideal"),
        ideal.as_os_str(),
        OsStr::new("--set"),
        OsStr::new("na=0.1"),
        OsStr::new("--set"),
        OsStr::new("na=0.2"),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
    fault(&r, "twice");
    // Outputs that cannot be written; usage errors (code 2).
    for (o, needle) in [
        (d.join("x.bmp"), "x.bmp"),
        (d.join("no/such/dir/x.png"), "x.png"),
        (d.join("a-directory.png"), "a-directory.png"),
    ] {
        let r = run([
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            ideal.as_os_str(),
            OsStr::new("--set"),
            OsStr::new(set),
            OsStr::new("--out"),
            o.as_os_str(),
        ]);
        fault(&r, needle);
    }
    for (flag, value) in [
        ("--model", "m9"),
        ("--noise", "loud"),
        ("--bits", "12"),
        ("--motion", "zigzag"),
    ] {
        let r = run([
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            ideal.as_os_str(),
            OsStr::new("--set"),
            OsStr::new(set),
            OsStr::new(flag),
            OsStr::new(value),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault_code(&r, value, Some(2));
    }
    // Values out of range are bad input (1); a value clap cannot parse as its type (a
    // negative seed for an unsigned one) is a usage error (2).
    for (flag, value, needle, code) in [
        ("--wavelength", "nan", "wavelength", BAD_INPUT),
        ("--wavelength", "1e-300", "ks", BAD_INPUT),
        ("--fixed-sigma", "-1", "sigma", BAD_INPUT),
        ("--seed", "-1", "seed", USAGE),
    ] {
        let r = run([
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            ideal.as_os_str(),
            OsStr::new("--set"),
            OsStr::new(set),
            OsStr::new(&format!("{flag}={value}")),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault_code(&r, needle, Some(code));
    }
    // Printing the summary: closed and full stdout, full stderr.
    output_faults(&[
        OsStr::new("degrade"),
        OsStr::new("--ideal"),
        ideal.as_os_str(),
        OsStr::new("--set"),
        OsStr::new(set),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
    assert!(out.is_file());
}
