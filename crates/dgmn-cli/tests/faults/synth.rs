//! `dgmn synth`: bad settings and files, another dataset in the directory,
//! damaged files, kill -9, Ctrl-C and a full disk, then resume.

use std::ffi::OsStr;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use crate::common::*;

const PARAMS: &str = "na = 0.1\nkd = 21\nks = 0.5\ngk = 21\ngs = 2.0\nkv = 40\ntheta = 90.0\n";

fn params(dir: &Path) -> PathBuf {
    let p = dir.join("params.toml");
    fs::write(&p, PARAMS).unwrap();
    p
}

/// `dgmn synth --params P --out OUT --size 48 --seed 7 --count N …`.
fn synth_args(p: &Path, out: &Path, count: u64, extra: &[&str]) -> Vec<std::ffi::OsString> {
    let mut v: Vec<std::ffi::OsString> = ["synth", "--quiet", "--size", "48"]
        .iter()
        .map(Into::into)
        .collect();
    if !extra.contains(&"--seed") {
        v.push("--seed".into());
        v.push("7".into());
    }
    v.push("--count".into());
    v.push(count.to_string().into());
    v.push("--params".into());
    v.push(p.into());
    v.push("--out".into());
    v.push(out.into());
    v.extend(extra.iter().map(Into::into));
    v
}

fn pngs(dir: &Path) -> usize {
    fs::read_dir(dir)
        .map(|d| {
            d.filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_str()
                    .unwrap()
                    .ends_with(".png")
            })
            .count()
        })
        .unwrap_or(0)
}

fn same_dataset(a: &Path, b: &Path, count: u64) {
    for i in 0..count {
        for sub in ["sharp", "degraded"] {
            let name = format!("{sub}/{i:06}.png");
            assert!(
                fs::read(a.join(&name)).unwrap() == fs::read(b.join(&name)).unwrap(),
                "{name} differs from the uninterrupted run"
            );
        }
    }
    assert_eq!(
        fs::read(a.join("manifest.csv")).unwrap(),
        fs::read(b.join("manifest.csv")).unwrap()
    );
    assert_eq!(pngs(&a.join("sharp")), pngs(&b.join("sharp")));
}

/// Spawn a run and wait until it has written `files` sharp images.
fn spawn_until(args: &[std::ffi::OsString], out: &Path, files: usize) -> Child {
    let child = dgmn()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while pngs(&out.join("sharp")) < files {
        assert!(t0.elapsed() < Duration::from_secs(60), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

#[test]
fn synth_bad_settings_and_files() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let p = params(d);
    let out = d.join("ds");
    for (file, needle) in bad_param_files(d) {
        let r = run(synth_args(&file, &out, 10, &[]));
        fault(&r, &needle);
    }
    assert!(!out.exists(), "a refused run left a dataset skeleton");
    for (text, needle) in [
        ("ks = [0.08, 1e308]\n", "ks"),
        ("kd = [11, 100001]\n", "kd"),
        ("gs = [1, 1e308]\n", "gs"),
        ("kv = [0, nan]\n", "kv"),
        ("na = [0.2, 0.1]\n", "na"),
        ("theta = [\n", "ranges"),
    ] {
        let r_path = d.join("ranges.toml");
        fs::write(&r_path, text).unwrap();
        let r = run(synth_args(
            &p,
            &out,
            10,
            &["--ranges", r_path.to_str().unwrap()],
        ));
        fault(&r, needle);
    }
    assert!(!out.exists(), "a refused run left a dataset skeleton");
    for (extra, needle, code) in [
        (vec!["--count", "18446744073709551615"], "count", None),
        (vec!["--count", "0"], "count", None),
        (vec!["--count=-1"], "count", Some(2)),
        (vec!["--size", "10"], "size", None),
        (vec!["--size", "100000"], "size", None),
        (vec!["--jitter", "nan"], "jitter", None),
        (vec!["--jitter", "1e308"], "jitter", None),
        (vec!["--px-per-um", "inf"], "px", None),
        (vec!["--shard", "0/3"], "0/3", Some(2)),
        (vec!["--shard", "4/3"], "4/3", Some(2)),
        (vec!["--shard", "x"], "shard", Some(2)),
        (vec!["--bit-depth", "12"], "bit-depth", Some(2)),
        (vec!["--model", "m9"], "m9", Some(2)),
        (vec!["--shapes", "blob"], "blob", Some(2)),
        (vec!["--index", "10"], "index", Some(2)),
        (vec!["--threads=-2"], "threads", Some(2)),
    ] {
        // --count given twice is a clap usage error, so drop the default one.
        let count = if extra[0].starts_with("--count") {
            0
        } else {
            10
        };
        let mut args = synth_args(&p, &out, 10, &extra);
        if count == 0 {
            let at = args.iter().position(|a| a == "--count").unwrap();
            args.drain(at..at + 2);
        }
        // Likewise the default --size (given twice, clap refused the repetition, exit 2,
        // and the size's own check was never reached).
        if extra[0] == "--size" {
            let at = args.iter().position(|a| a == "--size").unwrap();
            args.drain(at..at + 2);
        }
        let r = run(args);
        fault_code(&r, needle, code);
    }
    assert!(!out.exists(), "a refused run left a dataset skeleton");
    // Fit directories: missing, without params.toml, with a broken one.
    let nofit = d.join("nofit");
    let empty = d.join("emptyfit");
    fs::create_dir_all(&empty).unwrap();
    let broken = d.join("brokenfit");
    fs::create_dir_all(&broken).unwrap();
    fs::write(broken.join("params.toml"), "na = \n").unwrap();
    for (dir, needle) in [
        (&nofit, "nofit"),
        (&empty, "emptyfit"),
        (&broken, "brokenfit"),
    ] {
        let r = run([
            OsStr::new("synth"),
            OsStr::new("--fits"),
            dir.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, needle);
    }
    // --merge of something that is not a dataset.
    let r = run([OsStr::new("synth"), OsStr::new("--merge"), d.as_os_str()]);
    fault(&r, "dataset.toml");
    // A dataset, then its dataset.toml lost: samples of unknown settings
    // are refused, whatever the new settings; other settings too.
    success(&run(synth_args(&p, &out, 12, &[])));
    let r = run(synth_args(&p, &out, 12, &["--seed", "8"]));
    fault_code(&r, "config.seed", Some(1));
    fs::remove_file(out.join("dataset.toml")).unwrap();
    for seed in ["7", "8"] {
        let r = run(synth_args(&p, &out, 12, &["--seed", seed]));
        fault_code(&r, "no dataset.toml", Some(1));
        assert!(!out.join("dataset.toml").exists());
    }
    fs::write(out.join("dataset.toml"), "generator = [\n").unwrap();
    let r = run(synth_args(&p, &out, 12, &[]));
    fault(&r, "dataset.toml");
}

#[test]
fn synth_resume_after_damage_kill_interrupt_and_full_disk() {
    const N: u64 = 40;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let p = params(d);
    let reference = d.join("ref");
    success(&run(synth_args(&p, &reference, N, &["--threads", "2"])));

    // Damage: 60 flipped bytes inside a stored image, a truncated file, a
    // deleted one, a stray temporary; the resume redoes exactly those.
    let damaged = d.join("damaged");
    fs::create_dir_all(damaged.join("sharp")).unwrap();
    fs::create_dir_all(damaged.join("degraded")).unwrap();
    for f in ["dataset.toml", "manifest.csv"] {
        fs::copy(reference.join(f), damaged.join(f)).unwrap();
    }
    for i in 0..N {
        for sub in ["sharp", "degraded"] {
            let name = format!("{sub}/{i:06}.png");
            fs::copy(reference.join(&name), damaged.join(&name)).unwrap();
        }
    }
    let f = damaged.join("degraded/000010.png");
    let mut b = fs::read(&f).unwrap();
    let mid = b.len() / 2;
    for x in &mut b[mid..mid + 60] {
        *x ^= 0x5A;
    }
    fs::write(&f, &b).unwrap();
    let f = damaged.join("sharp/000020.png");
    let b = fs::read(&f).unwrap();
    fs::write(&f, &b[..b.len() - 20]).unwrap();
    fs::remove_file(damaged.join("degraded/000030.png")).unwrap();
    fs::write(damaged.join("sharp/.000031.png.999-0.tmp"), b"partial").unwrap();
    let r = run(synth_args(&p, &damaged, N, &[]));
    success(&r);
    assert!(
        r.stderr.contains(&format!("{} of {N}", N - 3)),
        "{}",
        r.stderr
    );
    same_dataset(&reference, &damaged, N);
    assert!(!damaged.join("sharp/.000031.png.999-0.tmp").exists());

    // kill -9 in the middle, then resume: byte-identical.
    const BIG: u64 = 1500;
    let big_ref = d.join("bigref");
    success(&run(synth_args(&p, &big_ref, BIG, &[])));
    let killed = d.join("killed");
    let args = synth_args(&p, &killed, BIG, &["--threads", "1"]);
    let mut child = spawn_until(&args, &killed, 20);
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(status.code().is_none(), "the run ended before the kill");
    let left = pngs(&killed.join("sharp"));
    assert!((left as u64) < BIG, "nothing left to resume");
    success(&run(synth_args(&p, &killed, BIG, &[])));
    same_dataset(&big_ref, &killed, BIG);

    // Ctrl-C: exit 130, the message counts exactly the samples written.
    let stopped = d.join("stopped");
    let args = synth_args(&p, &stopped, BIG, &["--threads", "1"]);
    let child = spawn_until(&args, &stopped, 20);
    let k = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let written: usize = err
        .split("interrupted by SIGINT: ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {err:?}"));
    assert_eq!(written, pngs(&stopped.join("sharp")), "{err}");
    assert_eq!(written, pngs(&stopped.join("degraded")), "{err}");
    success(&run(synth_args(&p, &stopped, BIG, &[])));
    same_dataset(&big_ref, &stopped, BIG);

    // stderr on a full device: the dataset is made, the exit is 0;
    // --index prints its row on a closed stdout quietly.
    let quiet = d.join("quiet");
    let args = synth_args(&p, &quiet, N, &[]);
    let os: Vec<&OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    if let Some(r) = with_full(&os, true) {
        assert_eq!(r.code, 0, "a full stderr failed the run: {}", r.stdout);
        same_dataset(&reference, &quiet, N);
    }
    let one = d.join("one");
    let args = synth_args(&p, &one, N, &["--index", "3"]);
    let os: Vec<&OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    output_faults(&os);
}

/// The full-disk case on its own, ignored with the reason where the machine cannot mount a
/// tmpfs unprivileged (`build.rs` checks).
#[test]
#[cfg_attr(
    dgmn_no_tmpfs,
    ignore = "cannot mount a tmpfs with `unshare -r -m` here (no unprivileged user and mount \
              namespaces): the full-disk case needs one"
)]
fn synth_full_disk_then_resume() {
    const N: u64 = 40;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let p = params(d);
    let reference = d.join("reference");
    success(&run(synth_args(&p, &reference, N, &[])));
    full_disk_then_resume(d, &p, &reference, N);
}

/// A full disk: a 300 KiB tmpfs in a user and mount namespace (`unshare
/// -rm`), where the dataset does not fit; the run fails naming the file and
/// the cause and keeps what it finished; with the tmpfs enlarged, a rerun
/// completes it byte-identically.
fn full_disk_then_resume(d: &Path, p: &Path, reference: &Path, n: u64) {
    let mnt = d.join("mnt");
    fs::create_dir_all(&mnt).unwrap();
    let copy = d.join("from-tmpfs");
    let args = synth_args(p, &mnt.join("ds"), n, &[]);
    let dgmn = env!("CARGO_BIN_EXE_dgmn");
    let quote = |s: &OsStr| format!("'{}'", s.to_str().unwrap().replace('\'', "'\\''"));
    let cmdline: Vec<String> = args.iter().map(|a| quote(a)).collect();
    let script = format!(
        "mount -t tmpfs -o size=300k tmpfs {m} || exit 97
         {dgmn} {a} 2> {d}/first.err; echo $? > {d}/first.code
         mount -o remount,size=64m {m} || exit 98
         {dgmn} {a} 2> {d}/second.err; echo $? > {d}/second.code
         cp -r {m}/ds {c}",
        m = quote(mnt.as_os_str()),
        a = cmdline.join(" "),
        d = quote(d.as_os_str()),
        c = quote(copy.as_os_str()),
    );
    let st = std::process::Command::new("unshare")
        .args(["-r", "-m", "sh", "-c", &script])
        .env_remove("RUST_BACKTRACE")
        .stderr(Stdio::null())
        .status();
    // build.rs found that a tmpfs can be mounted: a failure here is a failure.
    assert!(
        st.as_ref().is_ok_and(|s| s.success()),
        "cannot mount a tmpfs with `unshare -rm`: {st:?}"
    );
    let code = fs::read_to_string(d.join("first.code")).unwrap();
    let err = fs::read_to_string(d.join("first.err")).unwrap();
    assert_eq!(code.trim(), "1", "full disk: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(
        err.contains(".png") || err.contains("manifest"),
        "names no file: {err}"
    );
    assert!(err.contains("were finished and are kept"), "{err}");
    // A full disk can go away: the message says to rerun.
    assert!(err.contains("rerun the same command to go on"), "{err}");
    let code = fs::read_to_string(d.join("second.code")).unwrap();
    let err2 = fs::read_to_string(d.join("second.err")).unwrap();
    assert_eq!(code.trim(), "0", "after freeing space: {err2}");
    same_dataset(reference, &copy, n);
}
