//! Running `dgmn`, the shared corpus of bad images, and the assertions.

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use dgmn_io::BitDepth;
use ndarray::Array2;

/// The binary under test.
pub fn dgmn() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dgmn"));
    c.env_remove("RUST_BACKTRACE");
    c
}

/// What one run did.
#[derive(Debug)]
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
    pub what: String,
}

/// Run `dgmn` with `args` (paths as `&Path` go through `arg`).
pub fn run<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let args: Vec<std::ffi::OsString> = args.into_iter().map(|a| a.as_ref().to_owned()).collect();
    let what = args
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ");
    let o = dgmn().args(&args).output().expect("run dgmn");
    Run {
        code: o.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        what,
    }
}

/// Exit code of bad input (README's table: "1 error: bad input or a failed read or write").
pub const BAD_INPUT: i32 = 1;
/// Exit code of a malformed command line (README's table: "2 usage").
pub const USAGE: i32 = 2;

/// A bad-input error exit, exactly [`BAD_INPUT`] (1), without a panic, whose message names
/// `needle` (case-insensitive).
pub fn fault(r: &Run, needle: &str) {
    fault_code(r, needle, Some(BAD_INPUT))
}

/// A usage error exit, exactly [`USAGE`] (2), whose message names `needle`.
pub fn usage_fault(r: &Run, needle: &str) {
    fault_code(r, needle, Some(USAGE))
}

/// As [`fault`], with the exact exit code (`None`: [`BAD_INPUT`]; every case asserts the
/// README's exit code, never just "an error").
pub fn fault_code(r: &Run, needle: &str, code: Option<i32>) {
    let ctx = format!("`dgmn {}`\nexit {}\nstderr: {}", r.what, r.code, r.stderr);
    assert_eq!(r.code, code.unwrap_or(BAD_INPUT), "exit code: {ctx}");
    assert!(!r.stderr.contains("panicked"), "panic: {ctx}");
    assert!(
        r.stderr.to_lowercase().contains(&needle.to_lowercase()),
        "message does not name {needle:?}: {ctx}"
    );
    assert!(
        r.stderr.len() < 2000,
        "message too long ({}): {ctx}",
        r.stderr.len()
    );
}

/// A successful run.
pub fn success(r: &Run) {
    assert_eq!(r.code, 0, "`dgmn {}` failed: {}", r.what, r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
}

/// Run with stdout closed before the command writes: must end quietly with 0.
pub fn with_closed_stdout(args: &[&std::ffi::OsStr]) -> Run {
    let mut child = dgmn()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    Run {
        code: status.code().unwrap_or(-1),
        stdout: String::new(),
        stderr: err,
        what: format!("{args:?} >&-"),
    }
}

/// Whether `/dev/full` exists: the full-device cases are separate tests, marked
/// `#[ignore]` with the reason by `build.rs` when it does not (`cfg(dgmn_no_dev_full)`), so a
/// skipped case shows as ignored instead of passing.
pub fn have_dev_full() -> bool {
    Path::new("/dev/full").exists()
}

/// Run with stdout (`stderr = false`) or stderr on /dev/full; `None` when
/// there is no /dev/full.
pub fn with_full(args: &[&std::ffi::OsStr], stderr: bool) -> Option<Run> {
    let full = Path::new("/dev/full");
    if !full.exists() {
        return None;
    }
    let f = fs::OpenOptions::new().write(true).open(full).unwrap();
    let mut cmd = dgmn();
    cmd.args(args);
    if stderr {
        cmd.stderr(Stdio::from(f)).stdout(Stdio::piped());
    } else {
        cmd.stdout(Stdio::from(f)).stderr(Stdio::piped());
    }
    let o = cmd.output().unwrap();
    Some(Run {
        code: o.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        what: format!("{args:?} on /dev/full"),
    })
}

/// The closed-pipe, full-stdout and full-stderr cases of a command that
/// prints a result.
pub fn output_faults(args: &[&std::ffi::OsStr]) {
    let r = with_closed_stdout(args);
    assert_eq!(r.code, 0, "closed stdout: {}", r.stderr);
    assert!(
        r.stderr.is_empty(),
        "closed stdout must end quietly: {}",
        r.stderr
    );
    if let Some(r) = with_full(args, false) {
        fault_code(&r, "standard output", Some(1));
        assert!(r.stderr.contains("No space left"), "{}", r.stderr);
    }
    if let Some(r) = with_full(args, true) {
        assert_eq!(r.code, 0, "a full stderr must not fail a finished command");
    }
}

/// A small droplet image.
pub fn droplet(n: usize) -> Array2<f32> {
    Array2::from_shape_fn((n, n), |(i, j)| {
        if (i as f32 - n as f32 / 2.0).hypot(j as f32 - n as f32 / 2.0) < n as f32 / 4.0 {
            0.1
        } else {
            0.9
        }
    })
}

/// A valid 16-bit PNG of a droplet, `n`×`n`.
pub fn good_png(dir: &Path, name: &str, n: usize) -> PathBuf {
    let p = dir.join(name);
    dgmn_io::write_gray(&p, &droplet(n), BitDepth::Sixteen).unwrap();
    p
}

fn crc(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// The bad images every image-reading command must refuse: `(file, what
/// the message must contain)`.
pub fn bad_images(dir: &Path) -> Vec<(PathBuf, String)> {
    let good = fs::read(good_png(dir, "good.png", 48)).unwrap();
    let mut out = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        fs::write(&p, bytes).unwrap();
        out.push((p, name.to_string()));
    };
    put("empty.png", b"");
    put("text.png", b"this is not an image\n");
    put("truncated.png", &good[..good.len() / 2]);
    put("header-only.png", &good[..33]);
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    for b in &mut flipped[mid..mid + 60] {
        *b ^= 0x5A;
    }
    put("flipped.png", &flipped);
    let mut bomb = good.clone();
    bomb[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    bomb[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let c = crc(&bomb[12..29]);
    bomb[29..33].copy_from_slice(&c.to_be_bytes());
    put("bomb.png", &bomb);
    put("png-content.tif", &good);
    put(
        "random.tif",
        &(0..500u32)
            .map(|i| (i * 7919 % 251) as u8)
            .collect::<Vec<_>>(),
    );
    put("truncated.tif", b"II*\0\x08\0\0\0");
    // .npy: NaN, wrong dtype, 3-D, a header claiming a huge shape.
    let mut nan = Array2::<f32>::zeros((4, 4));
    nan[[1, 2]] = f32::NAN;
    {
        use ndarray_npy::WriteNpyExt;
        let mut v = Vec::new();
        nan.write_npy(&mut v).unwrap();
        put("nan.npy", &v);
        let mut v = Vec::new();
        Array2::<i64>::zeros((3, 3)).write_npy(&mut v).unwrap();
        put("int.npy", &v);
        let mut v = Vec::new();
        ndarray::Array3::<f32>::zeros((2, 2, 2))
            .write_npy(&mut v)
            .unwrap();
        put("cube.npy", &v);
    }
    let mut h =
        "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000, 1000000000), }".to_string();
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend_from_slice(&(h.len() as u16).to_le_bytes());
    v.extend_from_slice(h.as_bytes());
    put("huge.npy", &v);
    put("image.bmp", &good);
    out.push((dir.join("missing.png"), "missing.png".into()));
    let sub = dir.join("a-directory.png");
    fs::create_dir_all(&sub).unwrap();
    out.push((sub, "a-directory.png".into()));
    out
}

/// Parameter files (TOML) every parameter-reading command must refuse:
/// `(file, what the message must contain)`.
pub fn bad_param_files(dir: &Path) -> Vec<(PathBuf, String)> {
    let base = "na = 0.1\nks = 0.5\ngk = 21\ngs = 2.0\nkv = 10\ntheta = 90\n";
    let cases: Vec<(&str, String, &str)> = vec![
        ("syntax.toml", "na = = 0.1\n".into(), "syntax.toml"),
        ("unknown.toml", format!("{base}kd = 21\nfoo = 1\n"), "foo"),
        ("missing.toml", "na = 0.1\n".into(), "missing.toml"),
        ("type.toml", format!("{base}kd = \"big\"\n"), "kd"),
        ("huge-kd.toml", format!("{base}kd = 100001\n"), "kd"),
        ("float-kd.toml", format!("{base}kd = 1e308\n"), "kd"),
        ("even-kd.toml", format!("{base}kd = 20\n"), "kd"),
        (
            "huge-ks.toml",
            "na = 0.1\nks = 1e308\ngk = 21\ngs = 2.0\nkd = 21\n".into(),
            "ks",
        ),
        (
            "nan-na.toml",
            "na = nan\nks = 0.5\ngk = 21\ngs = 2.0\nkd = 21\n".into(),
            "na",
        ),
        (
            "inf-gs.toml",
            "na = 0.1\nks = 0.5\ngk = 21\ngs = inf\nkd = 21\n".into(),
            "gs",
        ),
        (
            "neg-kv.toml",
            "na = 0.1\nks = 0.5\ngk = 21\ngs = 2\nkd = 21\nkv = -5\n".into(),
            "kv",
        ),
        (
            "binary.toml",
            "\u{0}\u{1}\u{2}garbage\u{ff}".into(),
            "binary.toml",
        ),
    ];
    cases
        .into_iter()
        .map(|(name, text, needle)| {
            let p = dir.join(name);
            fs::write(&p, text).unwrap();
            (p, needle.to_string())
        })
        .collect()
}

/// `--set` values every `--set` command must refuse: `(value, what the
/// message must contain)`.
pub const BAD_SETS: [(&str, &str); 14] = [
    ("kd=100001", "kd"),
    ("gk=100001", "gk"),
    ("kd=1e308", "kd"),
    ("ks=1e308", "ks"),
    ("ks=1e20", "ks"),
    ("gs=1e308", "gs"),
    ("na=nan", "na"),
    ("theta=inf", "theta"),
    ("kv=-1", "kv"),
    ("na=2", "na"),
    ("foo=1", "foo"),
    ("na=0.1,na=0.2", "twice"),
    ("na", "name=value"),
    ("kd=20", "kd"),
];
