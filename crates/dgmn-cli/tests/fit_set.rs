//! A fit directory's files are one set (`outputs.crc32`): a directory that mixes two fits'
//! files (a fit killed while writing, a full disk, two fits on one --out) is refused by every
//! reader, naming the file, instead of being used as if it were one fit.

mod common;

use std::fs;
use std::path::Path;
use std::process::Output;

use common::{code, dgmn, fixture};

fn fit(photo: &str, out: &Path, cfg: &Path) {
    let o = dgmn()
        .args(["fit", "--quiet", "--real"])
        .arg(fixture(photo))
        .arg("--out")
        .arg(out)
        .arg("--config")
        .arg(cfg)
        .output()
        .unwrap();
    code(&o, 0);
}

fn synth(fits: &[&Path], out: &Path, extra: &[&str]) -> Output {
    let mut c = dgmn();
    c.args(["synth", "--quiet", "--count", "2", "--size", "64", "--fits"]);
    for f in fits {
        c.arg(f);
    }
    c.arg("--out").arg(out).args(extra).output().unwrap()
}

#[test]
fn mixed_fit_directories_are_refused_by_their_readers() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("fit.toml");
    fs::write(&cfg, "[fit]\nagents = 6\niters = 2\nrefine_ideal = false\n").unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    fit("X1.png", &a, &cfg);
    fit("X3.png", &b, &cfg);
    let set = fs::read_to_string(a.join("outputs.crc32")).unwrap();
    for f in ["params.toml", "report.json", "ideal.png", "synthetic.png"] {
        assert!(set.contains(f), "{set}");
    }
    // A whole fit is read (camera scenes and procedural ones), and reproduced by degrade.
    code(&synth(&[&a, &b], &tmp.path().join("ok"), &[]), 0);
    let degrade = |dir: &Path, out: &Path| {
        dgmn()
            .args(["degrade", "--params"])
            .arg(dir.join("params.toml"))
            .arg("--ideal")
            .arg(dir.join("ideal.png"))
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    code(&degrade(&a, &tmp.path().join("s.png")), 0);
    // Fit b's params.toml over fit a's: the mix is named by every reader, exit 1.
    fs::copy(b.join("params.toml"), a.join("params.toml")).unwrap();
    for o in [
        synth(&[&a], &tmp.path().join("m1"), &[]),
        synth(&[&a], &tmp.path().join("m2"), &["--scene", "procedural"]),
        degrade(&a, &tmp.path().join("m.png")),
    ] {
        let t = code(&o, 1);
        assert!(
            t.contains("params.toml") && t.contains("mixes two fits"),
            "{t}"
        );
    }
    // A fit stopped while writing its files leaves the marker: refused as interrupted.
    fs::write(
        b.join("outputs.crc32"),
        "# dgmn fit outputs: being written (an interrupted fit leaves this)\n",
    )
    .unwrap();
    let t = code(&synth(&[&b], &tmp.path().join("m3"), &[]), 1);
    assert!(t.contains("rerun the fit"), "{t}");
    // Rerunning the fit makes the directory whole again.
    fit("X3.png", &b, &cfg);
    code(&synth(&[&b], &tmp.path().join("m4"), &[]), 0);
}
