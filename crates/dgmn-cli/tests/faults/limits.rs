//! Issue 24's limits and messages, as a user met them: memory refused before it is allocated
//! (a metric on a 20000² PNG, `fit --agents 100000000`), thread counts capped at once, device
//! files and oversized text refused naming the cap, finite but huge pixel values refused
//! (never a NaN with exit 0), huge angles reduced exactly, and messages that name the real
//! cause. Each case asserts the README's exit code.

use std::ffi::OsStr;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::*;

/// A `side`×`side` 8-bit gray PNG of one level, written row by row (never held whole): about
/// 2 MB for 20000² (fast deflate; the was 439 KB), whose 400 MB of pixels are under the
/// 512 MiB decoding cap.
fn flat_png(path: &Path, side: u32) {
    let f = std::io::BufWriter::new(fs::File::create(path).unwrap());
    let mut enc = png::Encoder::new(f, side, side);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut w = enc.write_header().unwrap();
    let mut s = w.stream_writer().unwrap();
    let row = vec![200u8; side as usize];
    for _ in 0..side {
        s.write_all(&row).unwrap();
    }
    s.finish().unwrap();
}

/// A 32×32 float TIFF whose values are finite but huge (`3e38`, just under `f32::MAX`).
fn huge_tiff(path: &Path) {
    let f = fs::File::create(path).unwrap();
    let mut enc = tiff::encoder::TiffEncoder::new(f).unwrap();
    let data = vec![3e38f32; 32 * 32];
    enc.write_image::<tiff::encoder::colortype::Gray32Float>(32, 32, &data)
        .unwrap();
}

fn os(v: &[&str]) -> Vec<std::ffi::OsString> {
    v.iter().map(Into::into).collect()
}

fn quick(r: &Run, limit: Duration, start: Instant) {
    assert!(
        start.elapsed() < limit,
        "`dgmn {}` took {:?} (limit {limit:?}): the limit must be checked before the work",
        r.what,
        start.elapsed()
    );
}

#[test]
fn metric_refuses_a_huge_image_before_decoding() {
    let tmp = tempfile::tempdir().unwrap();
    let big = tmp.path().join("big.png");
    flat_png(&big, 20000);
    let bytes = fs::metadata(&big).unwrap().len();
    assert!(bytes < 4 << 20, "{bytes} bytes");
    for metric in ["ssim", "ms-ssim", "sdists"] {
        let t = Instant::now();
        let r = run([
            OsStr::new("metric"),
            OsStr::new("--metric"),
            OsStr::new(metric),
            big.as_os_str(),
            big.as_os_str(),
        ]);
        fault(&r, "big.png");
        assert!(r.stderr.contains("limit of 4.0 GiB"), "{}", r.stderr);
        assert!(r.stderr.contains("20000×20000"), "{}", r.stderr);
        quick(&r, Duration::from_secs(5), t);
    }
    // fit and compare: the pixel budget, with the way out named.
    let out = tmp.path().join("fit");
    let t = Instant::now();
    let r = run([
        OsStr::new("fit"),
        OsStr::new("--quiet"),
        OsStr::new("--real"),
        big.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
    fault(&r, "--roi");
    assert!(r.stderr.contains("big.png"), "{}", r.stderr);
    quick(&r, Duration::from_secs(5), t);
    let r = run([OsStr::new("compare"), big.as_os_str(), big.as_os_str()]);
    fault(&r, "big.png");
    assert!(r.stderr.contains("crop"), "{}", r.stderr);
}

#[test]
fn fit_refuses_populations_beyond_memory() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let real = good_png(d, "real.png", 48);
    let out = d.join("fit");
    for (flag, value, needle) in [
        ("--agents", "100000000", "agents"),
        ("--iters", "100000000000", "iterations"),
    ] {
        let t = Instant::now();
        let r = run([
            OsStr::new("fit"),
            OsStr::new("--quiet"),
            OsStr::new(flag),
            OsStr::new(value),
            OsStr::new("--real"),
            real.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, needle);
        assert!(r.stderr.contains("limit 4 GiB"), "{}", r.stderr);
        quick(&r, Duration::from_secs(5), t);
    }
}

#[test]
fn threads_are_capped_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let photos = d.join("photos");
    fs::create_dir_all(&photos).unwrap();
    good_png(&photos, "a.png", 48);
    let t = Instant::now();
    let r = run([
        OsStr::new("camera"),
        OsStr::new("--photos"),
        photos.as_os_str(),
        OsStr::new("--threads"),
        OsStr::new("100000"),
        OsStr::new("--out"),
        d.join("cam").as_os_str(),
    ]);
    usage_fault(&r, "--threads 100000 is above the limit of");
    assert!(r.stderr.contains("per core"), "{}", r.stderr);
    quick(&r, Duration::from_secs(5), t);
    // synth too, before any thread starts (it used to start them and overflow a stack).
    let params = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/params_example.toml");
    let t = Instant::now();
    let r = run([
        OsStr::new("synth"),
        OsStr::new("--params"),
        params.as_os_str(),
        OsStr::new("--count"),
        OsStr::new("2"),
        OsStr::new("--threads"),
        OsStr::new("100000"),
        OsStr::new("--out"),
        d.join("ds").as_os_str(),
    ]);
    usage_fault(&r, "--threads 100000 is above the limit of");
    quick(&r, Duration::from_secs(5), t);
    assert!(!d.join("ds").exists());
}

#[test]
fn devices_directories_and_oversized_text_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let good = good_png(d, "good.png", 48);
    let out = d.join("out.png");
    let zero = Path::new("/dev/zero");
    // A device as an image: refused before reading a byte.
    for args in [
        vec![OsStr::new("metric"), zero.as_os_str(), good.as_os_str()],
        vec![OsStr::new("metric"), good.as_os_str(), zero.as_os_str()],
        vec![
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            zero.as_os_str(),
            OsStr::new("--set"),
            OsStr::new("na=0.1,kd=21,ks=0.5,gk=21,gs=2,kv=10,theta=90"),
            OsStr::new("--out"),
            out.as_os_str(),
        ],
        // A device as a TOML file.
        vec![
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            good.as_os_str(),
            OsStr::new("--params"),
            zero.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ],
        vec![
            OsStr::new("fit"),
            OsStr::new("--real"),
            good.as_os_str(),
            OsStr::new("--config"),
            zero.as_os_str(),
            OsStr::new("--out"),
            d.join("fit").as_os_str(),
        ],
    ] {
        if !zero.exists() {
            break;
        }
        let t = Instant::now();
        let r = run(&args);
        fault(&r, "/dev/zero: is a device or socket, not a regular file");
        quick(&r, Duration::from_secs(3), t);
    }
    // A directory, whatever its name says.
    let dir = d.join("frames");
    fs::create_dir_all(&dir).unwrap();
    let r = run([OsStr::new("metric"), good.as_os_str(), dir.as_os_str()]);
    fault(&r, "frames: is a directory, not a regular file");
    // A text file above the 16 MiB cap (sparse: no disk is used).
    let big = d.join("params.toml");
    fs::File::create(&big)
        .unwrap()
        .set_len((16 << 20) + 1)
        .unwrap();
    let r = run([
        OsStr::new("degrade"),
        OsStr::new("--ideal"),
        good.as_os_str(),
        OsStr::new("--params"),
        big.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
    fault(&r, "params.toml: larger than the limit of 16 MiB");
}

#[test]
fn huge_finite_values_are_refused_never_nan() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let tif = d.join("huge.tif");
    huge_tiff(&tif);
    let npy = d.join("huge.npy");
    {
        use ndarray_npy::WriteNpyExt;
        let mut a = ndarray::Array2::<f64>::from_elem((16, 16), 0.5);
        a[[3, 4]] = 3e38;
        a.write_npy(fs::File::create(&npy).unwrap()).unwrap();
    }
    for (img, needle) in [
        (&tif, "huge.tif: value 3.000e38 at [0, 0]"),
        (&npy, "huge.npy: value 3.000e38 at [3, 4]"),
    ] {
        for metric in ["ssim", "ms-ssim", "sdists"] {
            let r = run([
                OsStr::new("metric"),
                OsStr::new("--metric"),
                OsStr::new(metric),
                img.as_os_str(),
                img.as_os_str(),
            ]);
            fault(&r, needle);
            assert!(
                r.stderr.contains("outside the accepted range"),
                "{}",
                r.stderr
            );
            assert!(!r.stdout.contains("NaN"), "{}", r.stdout);
        }
    }
}

/// `theta = 1e20` is exactly 280 mod 360: the same image as `theta = 280`, byte for byte.
#[test]
fn huge_angles_render_as_their_residue() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let ideal = good_png(d, "ideal.png", 64);
    let render = |theta: &str| -> Vec<u8> {
        let out = d.join(format!("out-{theta}.png"));
        let set = format!("na=0.1,kd=21,ks=0.5,gk=21,gs=2,kv=10,theta={theta}");
        success(&run([
            OsStr::new("degrade"),
            OsStr::new("--ideal"),
            ideal.as_os_str(),
            OsStr::new("--set"),
            OsStr::new(&set),
            OsStr::new("--out"),
            out.as_os_str(),
        ]));
        fs::read(out).unwrap()
    };
    let reference = render("280");
    assert!(
        render("1e20") == reference,
        "theta=1e20 renders unlike theta=280"
    );
    assert!(
        render("2800") == reference,
        "theta=2800 renders unlike theta=280"
    );
}

#[test]
fn messages_name_the_real_cause() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let a = good_png(d, "a.png", 48);
    // A negative number is parsed as a value, and refused as out of range: no tip to use `--`.
    let r = run([
        OsStr::new("compare"),
        OsStr::new("--lowpass-sigma"),
        OsStr::new("-1"),
        a.as_os_str(),
        a.as_os_str(),
    ]);
    fault(&r, "lowpass_sigma");
    assert!(!r.stderr.contains("-- -1"), "{}", r.stderr);
    let r = run(os(&[
        "fit", "--agents", "-1", "--real", "a.png", "--out", "x",
    ]));
    usage_fault(&r, "-1");
    assert!(!r.stderr.contains("-- -1"), "{}", r.stderr);
    assert!(!r.stderr.contains("unexpected argument"), "{}", r.stderr);
    // An unknown kernel kind is named before any parameter is asked for.
    let r = run(os(&["kernel", "--kind", "blob", "--out", "k.npy"]));
    usage_fault(&r, "--kind must be");
    assert!(r.stderr.contains("blob"), "{}", r.stderr);
    assert!(!r.stderr.contains("--params"), "{}", r.stderr);
    // A threshold outside the gray range says so, not "must be inverted".
    let out: PathBuf = d.join("i.png");
    for t in ["2", "0", "-0.5"] {
        let r = run([
            OsStr::new("ideal"),
            OsStr::new("--from"),
            a.as_os_str(),
            OsStr::new("--threshold"),
            OsStr::new(t),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
        fault(&r, "threshold");
        assert!(r.stderr.contains("outside (0, 1)"), "{}", r.stderr);
        assert!(!r.stderr.contains("inverted"), "{}", r.stderr);
    }
}
