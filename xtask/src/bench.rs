//! `cargo xtask bench`: run the criterion benches of `bench-suite`, save
//! them as a criterion baseline, write a run record and compare with an
//! earlier baseline or record. The logic (criterion files, records,
//! comparison) is `bench_suite::track`; this module runs cargo and prints.

use anyhow::{Context, bail};
use bench_suite::track::{self, BenchEntry, Machine, Record, Toolchain, Verdict};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Arguments of `bench`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Criterion's quick mode (stops once the estimate is stable; a few
    /// seconds per bench instead of the configured measurement times).
    #[arg(long)]
    pub quick: bool,
    /// Save this run as criterion baseline NAME (default: `base`).
    #[arg(long, value_name = "NAME")]
    pub save: Option<String>,
    /// Compare with criterion baseline NAME (saved by an earlier `--save
    /// NAME`) or with a record file (`results/bench/<date>-<commit>.json`).
    #[arg(long, value_name = "NAME|FILE")]
    pub compare: Option<String>,
    /// Directory of the run records.
    #[arg(long, value_name = "DIR", default_value = "results/bench")]
    pub out: PathBuf,
    /// Bench binaries to run (default: every file in bench-suite/benches).
    #[arg(long, value_delimiter = ',')]
    pub benches: Option<Vec<String>>,
    /// Only benches whose id matches this regular expression (criterion's
    /// filter; the reference workload always runs).
    #[arg(long)]
    pub filter: Option<String>,
    /// Smallest relative change reported as a change, whatever the noise.
    #[arg(long, default_value_t = 0.05)]
    pub floor: f64,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    c
}

fn output_of(cmd: &str, args: &[&str]) -> String {
    Command::new(cmd)
        .args(args)
        .current_dir(root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn machine() -> Machine {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .and_then(|l| l.split(':').nth(1))
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let memory_gib = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .find_map(|l| l.strip_prefix("MemTotal:"))
                .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
        })
        .map(|kib| kib / (1024.0 * 1024.0))
        .unwrap_or(0.0);
    Machine {
        cpu,
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        memory_gib,
        os: format!("{} {}", std::env::consts::OS, output_of("uname", &["-r"])),
        load_before: None,
        load_after: None,
    }
}

fn bench_targets(args: &Args) -> anyhow::Result<Vec<String>> {
    if let Some(b) = &args.benches {
        return Ok(b.clone());
    }
    let dir = root().join("bench-suite/benches");
    let mut v: Vec<String> = std::fs::read_dir(&dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .flatten()
        .filter_map(|e| {
            let p = e.path();
            if p.extension()? == "rs" {
                Some(p.file_stem()?.to_string_lossy().into_owned())
            } else {
                None
            }
        })
        .collect();
    v.sort();
    Ok(v)
}

/// Run the benches and write the record (and the comparison).
pub fn run(args: Args) -> anyhow::Result<()> {
    let targets = bench_targets(&args)?;
    let baseline = args.save.clone().unwrap_or_else(|| "base".to_string());
    if baseline == "new" || baseline == "change" {
        bail!("--save {baseline}: that name is criterion's own, choose another");
    }
    let start = std::time::SystemTime::now();
    let mut mach = machine();
    mach.load_before = load_average();
    let mut owner = BTreeMap::new();
    for t in &targets {
        eprintln!("== bench {t}");
        let list = cargo()
            .args([
                "bench",
                "-q",
                "-p",
                "bench-suite",
                "--bench",
                t,
                "--",
                "--list",
            ])
            .output()
            .with_context(|| format!("running cargo bench --bench {t} -- --list"))?;
        if !list.status.success() {
            bail!(
                "cargo bench --bench {t} failed:\n{}",
                String::from_utf8_lossy(&list.stderr)
            );
        }
        for id in track::parse_list(&String::from_utf8_lossy(&list.stdout)) {
            owner.insert(id, t.clone());
        }
        let mut cmd = cargo();
        cmd.args(["bench", "-q", "-p", "bench-suite", "--bench", t, "--"]);
        cmd.args(["--noplot", "--save-baseline", &baseline]);
        if args.quick {
            cmd.arg("--quick");
        }
        if let Some(f) = &args.filter {
            cmd.arg(format!("^{}/|{f}", track::REFERENCE_GROUP));
        }
        let st = cmd
            .status()
            .with_context(|| format!("running cargo bench --bench {t}"))?;
        if !st.success() {
            bail!("cargo bench --bench {t} failed ({st})");
        }
    }
    mach.load_after = load_average();

    let crit = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
        .join("criterion");
    // Only what this run measured (the criterion directory keeps older benches).
    let measured = track::collect(&crit, &baseline, &owner, Some(start))?;

    let commit = output_of("git", &["rev-parse", "--short=12", "HEAD"]);
    let dirty = !output_of("git", &["status", "--porcelain", "--untracked-files=no"]).is_empty();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let date = track::utc_datetime(now);
    let record = Record {
        version: track::RECORD_VERSION,
        date: date.clone(),
        commit: if commit.is_empty() {
            "unknown".into()
        } else {
            commit.clone()
        },
        dirty,
        quick: args.quick,
        baseline: baseline.clone(),
        machine: mach,
        toolchain: Toolchain {
            rustc: output_of("rustc", &["-V"]),
            cargo: output_of("cargo", &["-V"]),
        },
        benches: measured.values().cloned().collect(),
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let stem = format!(
        "{}-{}{}",
        &date[..10],
        record.commit,
        if dirty { "-dirty" } else { "" }
    );
    let mut path = args.out.join(format!("{stem}.json"));
    let mut k = 2;
    while path.exists() {
        path = args.out.join(format!("{stem}-{k}.json"));
        k += 1;
    }
    std::fs::write(&path, record.to_json())
        .with_context(|| format!("writing {}", path.display()))?;

    println!(
        "{:<60} {:>12} {:>22} {:>9}",
        "bench", "median", "95% interval", "ratio"
    );
    for e in measured.values() {
        println!(
            "{:<60} {:>12} {:>22} {:>9}",
            e.id,
            track::human_ns(e.median.point),
            format!(
                "{} – {}",
                track::human_ns(e.median.lower),
                track::human_ns(e.median.upper)
            ),
            e.ratio.map_or("-".into(), |r| format!("{r:.3}"))
        );
    }
    println!(
        "saved as criterion baseline '{baseline}'; wrote {} (load {:?} → {:?})",
        path.display(),
        record.machine.load_before,
        record.machine.load_after
    );

    if let Some(c) = &args.compare {
        let base: BTreeMap<String, BenchEntry> = if c.ends_with(".json") || Path::new(c).is_file() {
            Record::load(Path::new(c))?.by_id()
        } else {
            track::collect(&crit, c, &owner, None)?
        };
        let changes = track::compare(&base, &measured, args.floor);
        if changes.is_empty() {
            println!("no bench in common with '{c}'");
            return Ok(());
        }
        println!(
            "\nagainst '{c}' (judged on the ratio to the reference workload where both runs have it):"
        );
        println!(
            "{:<60} {:>11} {:>11} {:>8} {:>8} {:>7}  verdict",
            "bench", "base", "new", "time", "ratio", "noise"
        );
        let mut changed = 0;
        for ch in &changes {
            if ch.verdict != Verdict::Unchanged {
                changed += 1;
            }
            println!(
                "{:<60} {:>11} {:>11} {:>+7.1}% {:>8} {:>6.1}%  {}",
                ch.id,
                track::human_ns(ch.base_ns),
                track::human_ns(ch.new_ns),
                100.0 * ch.time_change,
                ch.ratio_change
                    .map_or("-".into(), |r| format!("{:+.1}%", 100.0 * r)),
                100.0 * ch.threshold,
                ch.verdict
            );
        }
        println!(
            "{changed} of {} benches changed beyond their noise",
            changes.len()
        );
    }
    Ok(())
}
