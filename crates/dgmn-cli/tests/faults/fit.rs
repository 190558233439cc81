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

/// `SIGTERM` and `SIGHUP` stop a fit like Ctrl-C: the best result so far is written, the
/// exit code is 128 + the signal (143, 129), the message says how far it got.
#[test]
fn fit_stops_on_sigterm_and_sighup() {
    let tmp = tempfile::tempdir().unwrap();
    let real = good_png(tmp.path(), "real.png", 64);
    for (sig, code) in [("TERM", 143), ("HUP", 129), ("INT", 130)] {
        let out = tmp.path().join(format!("fit-{sig}"));
        let child = dgmn()
            .args(["fit", "--quiet", "--iters", "1000000", "--real"])
            .arg(&real)
            .arg("--out")
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let st = std::process::Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(code), "SIG{sig}: {err}");
        assert!(err.contains("interrupted after"), "{err}");
        assert!(
            out.join("params.toml").is_file(),
            "SIG{sig}: no result written"
        );
    }
}
