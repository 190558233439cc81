//! `dgmn kernel`.

use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::process::Stdio;

use crate::common::*;

#[test]
fn kernel_fault_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = d.join("k.npy");
    for (s, needle) in BAD_SETS {
        let r = run([
            OsStr::new("kernel"),
            OsStr::new("--kind"),
            OsStr::new("composite"),
            OsStr::new("--set"),
            OsStr::new(s),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, needle);
    }
    // Under the absolute size limit but far over the memory limit.
    let r = run([
        "kernel",
        "--kind",
        "composite",
        "--set",
        "kd=8191,gk=8191,kv=4096,theta=0",
        "--out",
        out.to_str().unwrap(),
    ]);
    fault(&r, "GiB");
    for (file, needle) in bad_param_files(d) {
        let r = run([
            OsStr::new("kernel"),
            OsStr::new("--kind"),
            OsStr::new("defocus"),
            OsStr::new("--params"),
            file.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, &needle);
    }
    let r = run([
        "kernel", "--kind", "blur", "--set", "na=0.1", "--out", "k.npy",
    ]);
    fault_code(&r, "blur", Some(2));
    let r = run([
        "kernel", "--kind", "motion", "--set", "kv=10", "--out", "k.txt",
    ]);
    fault(&r, "k.txt");
    // `dgmn kernel … | head -1`: the reader takes one line and goes away.
    for _ in 0..3 {
        let mut child = dgmn()
            .args(["kernel", "--kind", "composite", "--set", "na=0.1", "--out"])
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "| head -1: {err}");
        assert!(err.is_empty(), "| head -1 must end quietly: {err}");
    }
    output_faults(&[
        OsStr::new("kernel"),
        OsStr::new("--kind"),
        OsStr::new("composite"),
        OsStr::new("--set"),
        OsStr::new("na=0.1"),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
}
