//! Performance tracking across commits: read criterion's results, make a
//! run record (every bench's median and interval, the machine, the
//! toolchain) and compare two records robustly on a noisy shared machine.
//!
//! Robustness: every bench binary of `bench-suite` also measures the fixed
//! [`crate::reference_workload`] in the same process, right before its own
//! benches (`reference/<binary>`) and right after them
//! (`reference/<binary>.end`). A bench's *ratio* is its median divided by
//! the geometric mean of its binary's two reference medians (their
//! difference, the machine's drift meanwhile, counts as noise), so a machine that is uniformly
//! slower in one run (another build on the second core, a slower host,
//! frequency scaling) changes the times but not the ratios. [`compare`]
//! judges each bench on its ratio when both runs have one (on the raw time
//! otherwise) and calls it changed only when the change exceeds both a floor
//! and the combined width of the two runs' 95 % confidence intervals.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Errors of the tracking code; each names the file or bench concerned.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A criterion or record file is not what we expect.
    #[error("malformed {path}: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// No results were found for a baseline.
    #[error("no criterion results named '{baseline}' under {dir}")]
    NoResults {
        /// The criterion directory searched.
        dir: PathBuf,
        /// The baseline (sub-directory) name.
        baseline: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, TrackError>;

/// Prefix of the reference-workload bench ids (`reference/<binary>`).
pub const REFERENCE_GROUP: &str = "reference";

/// A point estimate with its 95 % confidence interval, in nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Point estimate.
    pub point: f64,
    /// Lower bound of the confidence interval.
    pub lower: f64,
    /// Upper bound of the confidence interval.
    pub upper: f64,
}

impl Interval {
    /// Half-width of the interval in log space, `ln(upper/lower)/2`: the
    /// relative uncertainty of the point estimate (0 for a degenerate or
    /// invalid interval).
    pub fn log_half_width(&self) -> f64 {
        if self.lower > 0.0 && self.upper >= self.lower {
            0.5 * (self.upper / self.lower).ln()
        } else {
            0.0
        }
    }
}

#[derive(Deserialize)]
struct RawCi {
    lower_bound: f64,
    upper_bound: f64,
}

#[derive(Deserialize)]
struct RawStat {
    confidence_interval: RawCi,
    point_estimate: f64,
}

#[derive(Deserialize)]
struct RawEstimates {
    mean: RawStat,
    median: RawStat,
}

#[derive(Deserialize)]
struct RawBenchmark {
    full_id: String,
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| TrackError::Read {
        path: path.to_path_buf(),
        source,
    })
}

fn interval(s: &RawStat, path: &Path) -> Result<Interval> {
    let iv = Interval {
        point: s.point_estimate,
        lower: s.confidence_interval.lower_bound,
        upper: s.confidence_interval.upper_bound,
    };
    if !(iv.point.is_finite() && iv.point > 0.0 && iv.lower.is_finite() && iv.upper.is_finite()) {
        return Err(TrackError::Malformed {
            path: path.to_path_buf(),
            reason: format!("estimate must be finite and positive, got {iv:?}"),
        });
    }
    Ok(iv)
}

/// Median and mean of one criterion `estimates.json`.
///
/// # Errors
/// [`TrackError::Read`], [`TrackError::Malformed`].
pub fn read_estimates(path: &Path) -> Result<(Interval, Interval)> {
    let raw: RawEstimates =
        serde_json::from_str(&read(path)?).map_err(|e| TrackError::Malformed {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    Ok((interval(&raw.median, path)?, interval(&raw.mean, path)?))
}

/// One bench of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchEntry {
    /// Criterion's full id (`group/function[/value]`).
    pub id: String,
    /// The bench binary (`bench-suite/benches/<target>.rs`) it ran in, if known.
    pub target: Option<String>,
    /// Median time per iteration (ns) with its 95 % interval.
    pub median: Interval,
    /// Mean time per iteration (ns) with its 95 % interval.
    pub mean: Interval,
    /// Median divided by the median of `reference/<target>` of the same run.
    pub ratio: Option<f64>,
    /// Relative (log-space) uncertainty of `ratio`: the two medians'
    /// interval half-widths combined in quadrature.
    pub ratio_log_half_width: Option<f64>,
}

impl BenchEntry {
    /// Whether this is a reference-workload bench.
    pub fn is_reference(&self) -> bool {
        self.id.starts_with(REFERENCE_GROUP) && self.id[REFERENCE_GROUP.len()..].starts_with('/')
    }
}

/// Every bench of a criterion output directory (`target/criterion`) that
/// has results under `baseline` (`new` = the latest run, or a name given
/// to `--save-baseline`), keyed by full id. `targets` maps ids to bench
/// binaries (unknown ids get `None`); with `since`, only results written at
/// or after that time (what one run measured) are taken.
///
/// # Errors
/// [`TrackError::NoResults`] if nothing is found; read and parse errors.
pub fn collect(
    criterion_dir: &Path,
    baseline: &str,
    targets: &BTreeMap<String, String>,
    since: Option<std::time::SystemTime>,
) -> Result<BTreeMap<String, BenchEntry>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![criterion_dir.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if !p.is_dir() {
                continue;
            }
            if p.file_name().is_some_and(|n| n == baseline) {
                let bj = p.join("benchmark.json");
                let ej = p.join("estimates.json");
                let fresh = since.is_none_or(|t| {
                    std::fs::metadata(&ej)
                        .and_then(|m| m.modified())
                        .is_ok_and(|m| m >= t)
                });
                if bj.is_file() && ej.is_file() && fresh {
                    let b: RawBenchmark =
                        serde_json::from_str(&read(&bj)?).map_err(|e| TrackError::Malformed {
                            path: bj.clone(),
                            reason: e.to_string(),
                        })?;
                    let (median, mean) = read_estimates(&ej)?;
                    out.insert(
                        b.full_id.clone(),
                        BenchEntry {
                            target: targets.get(&b.full_id).cloned(),
                            id: b.full_id,
                            median,
                            mean,
                            ratio: None,
                            ratio_log_half_width: None,
                        },
                    );
                }
            } else {
                stack.push(p);
            }
        }
    }
    if out.is_empty() {
        return Err(TrackError::NoResults {
            dir: criterion_dir.to_path_buf(),
            baseline: baseline.to_string(),
        });
    }
    attach_ratios(&mut out);
    Ok(out)
}

/// Fill `ratio` of every non-reference entry whose binary measured a
/// reference (`reference/<target>`).
pub fn attach_ratios(entries: &mut BTreeMap<String, BenchEntry>) {
    let refs: BTreeMap<String, Interval> = entries
        .values()
        .filter(|e| e.is_reference())
        .map(|e| (e.id[REFERENCE_GROUP.len() + 1..].to_string(), e.median))
        .collect();
    for e in entries.values_mut() {
        if e.is_reference() {
            continue;
        }
        let Some(t) = e.target.as_ref() else { continue };
        let Some(start) = refs.get(t) else { continue };
        // With a second reference measured after the binary's benches, the
        // ratio is to their geometric mean and half their log difference
        // (the machine's drift during the binary) adds to the uncertainty.
        let (point, u) = match refs.get(&format!("{t}.end")) {
            Some(end) => (
                (start.point * end.point).sqrt(),
                start.log_half_width().hypot(end.log_half_width()) / 2.0
                    + 0.5 * (start.point / end.point).ln().abs(),
            ),
            None => (start.point, start.log_half_width()),
        };
        e.ratio = Some(e.median.point / point);
        e.ratio_log_half_width = Some(e.median.log_half_width().hypot(u));
    }
}

/// The machine a record was measured on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Machine {
    /// CPU model name.
    pub cpu: String,
    /// Logical CPUs.
    pub cpus: usize,
    /// Memory in GiB.
    pub memory_gib: f64,
    /// Operating system and kernel.
    pub os: String,
    /// 1-minute load average before the benches.
    pub load_before: Option<f64>,
    /// 1-minute load average after the benches.
    pub load_after: Option<f64>,
}

/// The toolchain that built the benches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Toolchain {
    /// `rustc -V`.
    pub rustc: String,
    /// `cargo -V`.
    pub cargo: String,
}

/// One `cargo xtask bench` run: what was measured where.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Format version of this file.
    pub version: u32,
    /// UTC date and time, `YYYY-MM-DDTHH:MM:SSZ`.
    pub date: String,
    /// Commit (short hash) of the measured tree.
    pub commit: String,
    /// Whether the tree had uncommitted changes.
    pub dirty: bool,
    /// Whether criterion ran in `--quick` mode.
    pub quick: bool,
    /// Criterion baseline name the run was saved under.
    pub baseline: String,
    /// Where it ran.
    pub machine: Machine,
    /// What built it.
    pub toolchain: Toolchain,
    /// Every bench, sorted by id.
    pub benches: Vec<BenchEntry>,
}

/// Version of [`Record`]'s format.
pub const RECORD_VERSION: u32 = 1;

impl Record {
    /// Read a record written by [`Record::to_json`].
    ///
    /// # Errors
    /// [`TrackError::Read`], [`TrackError::Malformed`].
    pub fn load(path: &Path) -> Result<Self> {
        serde_json::from_str(&read(path)?).map_err(|e| TrackError::Malformed {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a record always serialises")
    }

    /// The benches keyed by id.
    pub fn by_id(&self) -> BTreeMap<String, BenchEntry> {
        self.benches
            .iter()
            .map(|b| (b.id.clone(), b.clone()))
            .collect()
    }
}

/// Verdict of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// Faster beyond the noise.
    Faster,
    /// Slower beyond the noise.
    Slower,
    /// Within the noise.
    Unchanged,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Faster => "faster",
            Verdict::Slower => "SLOWER",
            Verdict::Unchanged => "~",
        })
    }
}

/// One bench compared between a baseline and a new run.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    /// Bench id.
    pub id: String,
    /// Baseline median (ns).
    pub base_ns: f64,
    /// New median (ns).
    pub new_ns: f64,
    /// `new/base − 1` of the medians.
    pub time_change: f64,
    /// `new/base − 1` of the reference ratios, when both runs have them.
    pub ratio_change: Option<f64>,
    /// The threshold the judged change had to exceed (relative).
    pub threshold: f64,
    /// The verdict (on the ratio if available, else on the time).
    pub verdict: Verdict,
}

/// Compare every bench present in both runs (reference benches excluded).
///
/// The judged quantity is the reference ratio when both entries have one,
/// else the median. Its change `q = new/base` is significant when
/// `|ln q|` exceeds `max(ln(1 + floor), √(u_new² + u_base²))`, where the
/// `u` are the log-space half-widths of the 95 % intervals (of the ratios
/// or of the medians).
pub fn compare(
    base: &BTreeMap<String, BenchEntry>,
    new: &BTreeMap<String, BenchEntry>,
    floor: f64,
) -> Vec<Change> {
    let mut out = Vec::new();
    for (id, n) in new {
        let Some(b) = base.get(id) else { continue };
        if n.is_reference() {
            continue;
        }
        let time_q = n.median.point / b.median.point;
        let ratio_q = match (n.ratio, b.ratio) {
            (Some(rn), Some(rb)) => Some(rn / rb),
            _ => None,
        };
        let (q, noise) = match (ratio_q, n.ratio_log_half_width, b.ratio_log_half_width) {
            (Some(q), Some(un), Some(ub)) => (q, un.hypot(ub)),
            _ => (
                time_q,
                n.median.log_half_width().hypot(b.median.log_half_width()),
            ),
        };
        let limit = (1.0 + floor.max(0.0)).ln().max(noise);
        let verdict = if q.ln() > limit {
            Verdict::Slower
        } else if q.ln() < -limit {
            Verdict::Faster
        } else {
            Verdict::Unchanged
        };
        out.push(Change {
            id: id.clone(),
            base_ns: b.median.point,
            new_ns: n.median.point,
            time_change: time_q - 1.0,
            ratio_change: ratio_q.map(|q| q - 1.0),
            threshold: limit.exp() - 1.0,
            verdict,
        });
    }
    out
}

/// Format nanoseconds with a unit (ns, µs, ms, s).
pub fn human_ns(ns: f64) -> String {
    if ns < 1e3 {
        format!("{ns:.1} ns")
    } else if ns < 1e6 {
        format!("{:.2} µs", ns / 1e3)
    } else if ns < 1e9 {
        format!("{:.2} ms", ns / 1e6)
    } else {
        format!("{:.2} s", ns / 1e9)
    }
}

/// UTC civil date and time `YYYY-MM-DDTHH:MM:SSZ` of a Unix time in seconds.
pub fn utc_datetime(unix_secs: u64) -> String {
    let days = (unix_secs / 86_400) as i64;
    let secs = unix_secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// Parse the bench ids out of criterion's `--list` output
/// (`<id>: benchmark` lines).
pub fn parse_list(output: &str) -> Vec<String> {
    output
        .lines()
        .filter_map(|l| l.strip_suffix(": benchmark"))
        .map(str::to_string)
        .collect()
}
