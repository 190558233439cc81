//! `dgmn synth` as one writer per dataset or shard, with the built binary: two runs of
//! different seeds started together on one `--out` (one is refused, the dataset is the
//! other's), eight shards started at once (all succeed, `--merge` gives the whole manifest),
//! the output removed mid-run (an error, not "N samples"), tampered tar shards redone, a
//! foreign manifest part refused by `--merge`, `SIGTERM`/`SIGHUP` (143/129, a count, no
//! temporary left) and stray temporaries of dead writers removed by the rerun.

mod common;

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{dgmn, exit_code, files, ok_stderr, params_file_with, stderr};

/// Lighter kernels than [`common::PARAMS`], for the many runs of these tests.
const SMALL_PARAMS: &str =
    "na = 0.1\nkd = 21\nks = 0.5\ngk = 21\ngs = 2.0\nkv = 40\ntheta = 90.0\n";

/// `dgmn synth --quiet --size 48 --seed SEED --count N --params P --out OUT …`.
fn synth_cmd(p: &Path, out: &Path, seed: u64, count: u64, extra: &[&str]) -> Command {
    let mut c = dgmn();
    c.args(["synth", "--quiet", "--size", "48", "--seed"])
        .arg(seed.to_string())
        .arg("--count")
        .arg(count.to_string())
        .arg("--params")
        .arg(p)
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

fn run(mut c: Command) -> Output {
    c.output().unwrap()
}

#[track_caller]
fn fails(o: &Output, exit: i32, needle: &str) -> String {
    let e = stderr(o);
    assert_eq!(exit_code(o), exit, "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.contains(needle), "message does not name {needle:?}: {e}");
    e
}

/// Hidden temporaries (`.*.tmp`) anywhere under `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = fs::read_dir(&d) else { continue };
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                if name.starts_with('.') && name.ends_with(".tmp") {
                    out.push(p.display().to_string());
                }
            }
        }
    }
    out
}

fn pngs(dir: &Path) -> usize {
    fs::read_dir(dir)
        .map(|d| {
            d.filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .ends_with(".png")
            })
            .count()
        })
        .unwrap_or(0)
}

/// Spawn `c` and wait until `ready()`.
fn spawn_until(mut c: Command, ready: impl Fn() -> bool) -> Child {
    let mut child = c
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !ready() {
        if let Ok(Some(st)) = child.try_wait() {
            panic!("the run ended ({st}) before the test could act on it");
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

fn kill(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// The seed recorded in a dataset's `dataset.toml`.
fn recorded_seed(dir: &Path) -> u64 {
    let text = fs::read_to_string(dir.join("dataset.toml")).unwrap();
    dgmn_synth::DatasetInfo::from_toml(&text)
        .unwrap()
        .config
        .seed
}

#[test]
fn two_runs_of_different_seeds_on_one_out_one_is_refused() {
    // Small and repeated: without the locks both runs succeeded in about a third of the
    // races on a 2-core machine, so twelve races catch it most of the time.
    const N: u64 = 30;
    let tmp = tempfile::tempdir().unwrap();
    let p = params_file_with(tmp.path(), SMALL_PARAMS);
    let fresh: Vec<BTreeMap<String, Vec<u8>>> = [7u64, 8]
        .iter()
        .map(|&seed| {
            let d = tmp.path().join(format!("fresh-{seed}"));
            ok_stderr(&run(synth_cmd(&p, &d, seed, N, &[])));
            files(&d)
        })
        .collect();
    for round in 0..12 {
        let out = tmp.path().join(format!("ds-{round}"));
        let children: Vec<Child> = [7u64, 8]
            .iter()
            .map(|&seed| {
                synth_cmd(&p, &out, seed, N, &["--threads", "1"])
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let outputs: Vec<Output> = children
            .into_iter()
            .map(|c| c.wait_with_output().unwrap())
            .collect();
        let codes: Vec<i32> = outputs.iter().map(exit_code).collect();
        let winners: Vec<usize> = (0..2).filter(|&i| codes[i] == 0).collect();
        assert_eq!(
            winners.len(),
            1,
            "round {round}: exactly one run may succeed: exits {codes:?}\n{}\n{}",
            stderr(&outputs[0]),
            stderr(&outputs[1])
        );
        let w = winners[0];
        let loser = &outputs[1 - w];
        let e = stderr(loser);
        assert_eq!(exit_code(loser), 1, "{e}");
        assert!(
            e.contains("another `dgmn synth` is writing") || e.contains("other settings"),
            "{e}"
        );
        assert!(e.contains(&out.display().to_string()), "{e}");
        // The dataset is the winner's alone, as dataset.toml says.
        let seed = recorded_seed(&out);
        assert_eq!(seed, [7, 8][w], "round {round}");
        assert!(
            files(&out) == fresh[w],
            "round {round}: files differ from seed {seed}'s"
        );
        // The loser's settings stay refused; the winner's rerun finds it complete.
        fails(
            &run(synth_cmd(&p, &out, [7, 8][1 - w], N, &[])),
            1,
            "other settings",
        );
        let e = ok_stderr(&run(synth_cmd(&p, &out, seed, N, &[])));
        assert!(e.contains(&format!("{N} of {N}")), "{e}");
    }
}

#[test]
fn eight_shards_started_at_once_all_succeed_and_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let p = params_file_with(tmp.path(), SMALL_PARAMS);
    for format in [
        &["--format", "png"][..],
        &["--format", "webdataset", "--shard-size", "2"],
    ] {
        let one = tmp.path().join(format!("one-{}", format[1]));
        ok_stderr(&run(synth_cmd(&p, &one, 3, 16, format)));
        let out = tmp.path().join(format!("sharded-{}", format[1]));
        let children: Vec<Child> = (1..=8)
            .map(|k| {
                let shard = format!("{k}/8");
                let mut extra = format.to_vec();
                extra.extend(["--shard", &shard, "--threads", "1"]);
                synth_cmd(&p, &out, 3, 16, &extra)
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for (k, c) in children.into_iter().enumerate() {
            let o = c.wait_with_output().unwrap();
            assert_eq!(
                exit_code(&o),
                0,
                "shard {}/8 ({}): {}",
                k + 1,
                format[1],
                stderr(&o)
            );
        }
        ok_stderr(&run({
            let mut c = dgmn();
            c.args(["synth", "--merge"]).arg(&out);
            c
        }));
        assert!(
            files(&out) == files(&one),
            "{}: not the one-run dataset",
            format[1]
        );
        assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
    }
}

#[test]
fn output_removed_mid_run_is_an_error() {
    const BIG: u64 = 1500;
    let tmp = tempfile::tempdir().unwrap();
    let p = params_file_with(tmp.path(), SMALL_PARAMS);
    // The whole directory removed.
    let out = tmp.path().join("gone");
    let child = spawn_until(synth_cmd(&p, &out, 7, BIG, &["--threads", "1"]), || {
        pngs(&out.join("sharp")) >= 10
    });
    fs::remove_dir_all(&out).ok();
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert_eq!(exit_code(&o), 1, "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!e.contains(&format!("{BIG} samples")), "{e}");
    // One finished sample removed while the run goes on: named, not reported as written.
    let out = tmp.path().join("lost");
    let child = spawn_until(synth_cmd(&p, &out, 7, BIG, &["--threads", "1"]), || {
        pngs(&out.join("degraded")) >= 10
    });
    let lost = out.join("degraded").join("000000.png");
    fs::remove_file(&lost).unwrap();
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert_eq!(exit_code(&o), 1, "{e}");
    assert!(e.contains("000000.png") && e.contains("missing"), "{e}");
    ok_stderr(&run(synth_cmd(&p, &out, 7, BIG, &[])));
    assert!(lost.is_file());
}

/// The tar member `name` of `tar` and its data's byte offset.
fn member_offset(tar: &Path, name: &str) -> (u64, u64) {
    let mut ar = tar::Archive::new(fs::File::open(tar).unwrap());
    for e in ar.entries().unwrap() {
        let e = e.unwrap();
        if e.path().unwrap().to_string_lossy() == name {
            return (e.raw_file_position(), e.size());
        }
    }
    panic!("{name} not in {}", tar.display());
}

#[test]
fn tampered_tar_shards_are_regenerated() {
    let tmp = tempfile::tempdir().unwrap();
    let p = params_file_with(tmp.path(), SMALL_PARAMS);
    let out = tmp.path().join("wds");
    let args = ["--format", "webdataset", "--shard-size", "3"];
    ok_stderr(&run(synth_cmd(&p, &out, 3, 7, &args)));
    let before = files(&out);
    // One digit of a JSON member changed (the size and every header stay valid).
    let t0 = out.join("shard-000000.tar");
    let (at, len) = member_offset(&t0, "000001.json");
    let mut bytes = fs::read(&t0).unwrap();
    let json = &mut bytes[at as usize..(at + len) as usize];
    let text = String::from_utf8(json.to_vec()).unwrap();
    let digit = text.find("\"na\":").unwrap() + 7;
    assert!(json[digit].is_ascii_digit(), "{text}");
    json[digit] = if json[digit] == b'7' { b'3' } else { b'7' };
    fs::write(&t0, &bytes).unwrap();
    // Garbage after the end-of-archive blocks.
    let t1 = out.join("shard-000001.tar");
    let mut bytes = fs::read(&t1).unwrap();
    bytes.extend_from_slice(b"garbage after the end of the archive");
    fs::write(&t1, &bytes).unwrap();
    let e = ok_stderr(&run(synth_cmd(&p, &out, 3, 7, &args)));
    assert!(e.contains("2 tar shards written"), "{e}");
    assert!(
        e.contains("shard-000000.tar: 000001.json differs from its manifest row"),
        "{e}"
    );
    assert!(
        e.contains("shard-000001.tar:") && e.contains("after its last member"),
        "{e}"
    );
    assert!(files(&out) == before, "not regenerated as before");
    let e = ok_stderr(&run(synth_cmd(&p, &out, 3, 7, &args)));
    assert!(e.contains("0 tar shards written"), "{e}");
}

#[test]
fn merge_refuses_a_part_of_another_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let p = params_file_with(tmp.path(), SMALL_PARAMS);
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for k in ["1/2", "2/2"] {
        ok_stderr(&run(synth_cmd(&p, &a, 7, 8, &["--shard", k])));
    }
    ok_stderr(&run(synth_cmd(&p, &b, 8, 8, &["--shard", "2/2"])));
    let part = "manifest.part-2-of-2.csv";
    fs::copy(b.join(part), a.join(part)).unwrap();
    let merge = |d: &Path| {
        let mut c = dgmn();
        c.args(["synth", "--merge"]).arg(d);
        run(c)
    };
    let e = fails(&merge(&a), 1, part);
    assert!(e.contains("another dataset"), "{e}");
    assert!(!a.join("manifest.csv").exists());
    // The shard rerun writes its part again; then the merge goes through.
    ok_stderr(&run(synth_cmd(&p, &a, 7, 8, &["--shard", "2/2"])));
    ok_stderr(&merge(&a));
}

/// The count of "interrupted by SIG…: N new …".
fn interrupted_count(e: &str, sig: &str) -> usize {
    e.split(&format!("interrupted by {sig}: "))
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count after {sig} in {e:?}"))
}

#[test]
fn sigterm_and_sighup_stop_with_a_count_and_no_temporary() {
    // Long enough to be running when the test acts (the signal ends it early).
    const BIG: u64 = 5000;
    let tmp = tempfile::tempdir().unwrap();
    let p = params_file_with(tmp.path(), SMALL_PARAMS);
    for (sig, exit) in [("TERM", 143), ("HUP", 129)] {
        let out = tmp.path().join(format!("png-{sig}"));
        let child = spawn_until(synth_cmd(&p, &out, 7, BIG, &["--threads", "1"]), || {
            pngs(&out.join("sharp")) >= 10
        });
        // A second writer of the same dataset is refused at once while the first runs.
        let e = fails(
            &run(synth_cmd(&p, &out, 7, BIG, &["--threads", "1"])),
            1,
            "another `dgmn synth` is writing",
        );
        assert!(e.contains(&out.display().to_string()), "{e}");
        kill(&child, sig);
        let o = child.wait_with_output().unwrap();
        let e = stderr(&o);
        assert_eq!(exit_code(&o), exit, "SIG{sig}: {e}");
        let n = interrupted_count(&e, &format!("SIG{sig}"));
        assert_eq!(n, pngs(&out.join("sharp")), "{e}");
        assert_eq!(n, pngs(&out.join("degraded")), "{e}");
        assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
    }
    // A tar shard being written when SIGTERM comes: left out, its temporary removed.
    let out = tmp.path().join("wds");
    let child = spawn_until(
        synth_cmd(
            &p,
            &out,
            7,
            BIG,
            &[
                "--threads",
                "1",
                "--format",
                "webdataset",
                "--shard-size",
                "5000",
            ],
        ),
        || !temporaries(&out).is_empty(),
    );
    kill(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert_eq!(exit_code(&o), 143, "{e}");
    assert_eq!(interrupted_count(&e, "SIGTERM"), 0, "{e}");
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
    assert!(!out.join("shard-000000.tar").exists());
}

#[test]
fn stray_temporaries_of_dead_writers_are_removed_and_others_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let p = params_file_with(tmp.path(), SMALL_PARAMS);
    let out = tmp.path().join("ds");
    ok_stderr(&run(synth_cmd(&p, &out, 7, 6, &[])));
    // What killed writers (pid 4000000000 is never alive) left behind.
    let stray = [
        out.join(".manifest.csv.4000000000-0.tmp"),
        out.join(".dataset.toml.4000000000-1.tmp"),
        out.join("sharp").join(".000001.png.4000000000-2.tmp"),
        out.join("degraded").join(".000004.png.4000000000-3.tmp"),
    ];
    for s in &stray {
        fs::write(s, b"partial").unwrap();
    }
    ok_stderr(&run(synth_cmd(&p, &out, 7, 6, &[])));
    for s in &stray {
        assert!(!s.exists(), "{} left behind", s.display());
    }
    // A shard removes its own temporaries, never another shard's.
    let sharded = tmp.path().join("sharded");
    ok_stderr(&run(synth_cmd(&p, &sharded, 7, 6, &["--shard", "1/2"])));
    let own = [
        sharded.join(".manifest.part-1-of-2.csv.4000000000-0.tmp"),
        sharded.join("sharp").join(".000002.png.4000000000-1.tmp"),
    ];
    let others = [
        sharded.join(".manifest.part-2-of-2.csv.4000000000-0.tmp"),
        sharded.join("sharp").join(".000001.png.4000000000-1.tmp"),
    ];
    for s in own.iter().chain(&others) {
        fs::write(s, b"partial").unwrap();
    }
    ok_stderr(&run(synth_cmd(&p, &sharded, 7, 6, &["--shard", "1/2"])));
    for s in &own {
        assert!(!s.exists(), "{} left behind", s.display());
    }
    for s in &others {
        assert!(s.exists(), "{} of another shard removed", s.display());
    }
}
