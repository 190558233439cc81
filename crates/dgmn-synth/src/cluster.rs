//! `--shard auto`: shard `K/M` from the job-array variables of an existing
//! cluster engine, so that one job script serves every array task.
//!
//! * **Slurm job arrays** (`sbatch --array=LO-HI`): `SLURM_ARRAY_TASK_ID`
//!   with `SLURM_ARRAY_TASK_MIN` and `SLURM_ARRAY_TASK_MAX` (Slurm sets all
//!   three, and `SLURM_ARRAY_TASK_COUNT`): `K = ID − MIN + 1`,
//!   `M = MAX − MIN + 1`. The array must be contiguous (step 1: a
//!   `SLURM_ARRAY_TASK_STEP` other than 1, or a `COUNT` other than
//!   `MAX − MIN + 1`, is refused, since some shards would never run). Without
//!   `MIN`/`MAX`, `SLURM_ARRAY_TASK_COUNT` with indices `0..COUNT` is used.
//! * **Kubernetes Indexed Jobs** (`completionMode: Indexed`):
//!   `JOB_COMPLETION_INDEX` (0-based) gives `K = index + 1`; the number of
//!   completions is not in the environment, so `--shards M` must be given.
//!
//! With `--shards M` and Slurm, `M` must agree with the array. Neither
//! engine's variables set, or both, is an error that says what to do. The
//! environment is passed in as a lookup function, so the rules are tested
//! without touching the process environment.

use crate::SynthError;
use crate::shard::Shard;

/// Which engine a shard came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// A Slurm job array.
    Slurm,
    /// A Kubernetes Indexed Job.
    Kubernetes,
}

impl std::fmt::Display for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Engine::Slurm => "Slurm job array",
            Engine::Kubernetes => "Kubernetes Indexed Job",
        })
    }
}

fn bad(msg: String) -> SynthError {
    SynthError::BadShard(format!("--shard auto: {msg}"))
}

fn number(env: &dyn Fn(&str) -> Option<String>, name: &str) -> Result<Option<u64>, SynthError> {
    match env(name) {
        None => Ok(None),
        Some(v) if v.trim().is_empty() => Ok(None),
        Some(v) => v
            .trim()
            .parse::<u64>()
            .map(Some)
            .map_err(|_| bad(format!("{name}={v:?} is not a non-negative integer"))),
    }
}

fn to_u32(v: u64, what: &str) -> Result<u32, SynthError> {
    u32::try_from(v).map_err(|_| bad(format!("{what} {v} is too large")))
}

/// The shard of this process from the job-array variables (`env` looks a
/// variable up), and the engine that defined it; `shards` is `--shards M`.
///
/// # Errors
/// [`SynthError::BadShard`] when no engine's variables are set, both are,
/// a value is malformed, the Slurm array is not contiguous, `--shards`
/// disagrees with it, or a Kubernetes index comes without `--shards`.
pub fn shard_from_env(
    env: &dyn Fn(&str) -> Option<String>,
    shards: Option<u32>,
) -> Result<(Shard, Engine), SynthError> {
    let slurm_id = number(env, "SLURM_ARRAY_TASK_ID")?;
    let k8s_index = number(env, "JOB_COMPLETION_INDEX")?;
    match (slurm_id, k8s_index) {
        (None, None) => Err(bad(
            "neither a Slurm job array (SLURM_ARRAY_TASK_ID) nor a Kubernetes Indexed Job \
             (JOB_COMPLETION_INDEX) is visible in the environment; run inside a job array \
             (see docs/cluster.md) or give the shard yourself with --shard K/M"
                .into(),
        )),
        (Some(_), Some(_)) => Err(bad(
            "both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set; unset the one that \
             does not belong to this job, or give --shard K/M"
                .into(),
        )),
        (None, Some(index)) => {
            let m = shards.ok_or_else(|| {
                bad(format!(
                    "JOB_COMPLETION_INDEX={index} (a Kubernetes Indexed Job) but the number of \
                     shards is not in the environment: pass --shards M equal to the Job's \
                     `completions`"
                ))
            })?;
            let k = to_u32(index, "JOB_COMPLETION_INDEX")?
                .checked_add(1)
                .ok_or_else(|| bad("JOB_COMPLETION_INDEX is too large".into()))?;
            if k > m {
                return Err(bad(format!(
                    "JOB_COMPLETION_INDEX={index} is outside --shards {m} (indices 0..{m}); \
                     --shards must equal the Job's `completions`"
                )));
            }
            Ok((Shard::new(k, m)?, Engine::Kubernetes))
        }
        (Some(id), None) => {
            let min = number(env, "SLURM_ARRAY_TASK_MIN")?;
            let max = number(env, "SLURM_ARRAY_TASK_MAX")?;
            let count = number(env, "SLURM_ARRAY_TASK_COUNT")?;
            if let Some(step) = number(env, "SLURM_ARRAY_TASK_STEP")?
                && step != 1
            {
                return Err(bad(format!(
                    "SLURM_ARRAY_TASK_STEP={step}: the array must be contiguous \
                     (--array=0-{{M-1}} without a step), or some shards never run"
                )));
            }
            let (lo, m) = match (min, max) {
                (Some(lo), Some(hi)) => {
                    if hi < lo {
                        return Err(bad(format!(
                            "SLURM_ARRAY_TASK_MAX={hi} is below SLURM_ARRAY_TASK_MIN={lo}"
                        )));
                    }
                    let m = hi - lo + 1;
                    if let Some(c) = count
                        && c != m
                    {
                        return Err(bad(format!(
                            "SLURM_ARRAY_TASK_COUNT={c} but the array spans {lo}..={hi} \
                             ({m} tasks): use a contiguous --array=LO-HI without gaps"
                        )));
                    }
                    (lo, m)
                }
                _ => match count.or(shards.map(u64::from)) {
                    Some(c) => (0, c),
                    None => {
                        return Err(bad(format!(
                            "SLURM_ARRAY_TASK_ID={id} without SLURM_ARRAY_TASK_MIN/MAX or \
                             SLURM_ARRAY_TASK_COUNT: pass --shards M"
                        )));
                    }
                },
            };
            if id < lo || id - lo >= m {
                return Err(bad(format!(
                    "SLURM_ARRAY_TASK_ID={id} is outside the array {lo}..{}",
                    lo + m
                )));
            }
            let m32 = to_u32(m, "the array size")?;
            if let Some(s) = shards
                && s != m32
            {
                return Err(bad(format!(
                    "--shards {s} disagrees with the Slurm array of {m} tasks"
                )));
            }
            Ok((
                Shard::new(to_u32(id - lo + 1, "the task")?, m32)?,
                Engine::Slurm,
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    fn ok(vars: &[(&str, &str)], shards: Option<u32>) -> (u32, u32, Engine) {
        let (s, e) = shard_from_env(&env(vars), shards).unwrap();
        (s.k(), s.m(), e)
    }

    fn fails(vars: &[(&str, &str)], shards: Option<u32>, words: &[&str]) {
        let e = shard_from_env(&env(vars), shards).unwrap_err().to_string();
        for w in words {
            assert!(e.contains(w), "{e:?} lacks {w:?}");
        }
    }

    #[test]
    fn slurm_arrays() {
        let full = |id: &'static str| {
            [
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_STEP", "1"),
            ]
        };
        assert_eq!(ok(&full("1"), None), (1, 4, Engine::Slurm));
        assert_eq!(ok(&full("4"), Some(4)), (4, 4, Engine::Slurm));
        let zero = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(ok(&zero, None), (1, 3, Engine::Slurm));
        fails(&full("5"), None, &["outside"]);
        fails(&full("2"), Some(3), &["--shards 3", "4 tasks"]);
        let gap = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        fails(&gap, None, &["contiguous"]);
        fails(
            &[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_STEP", "2")],
            Some(2),
            &["STEP=2"],
        );
        fails(&[("SLURM_ARRAY_TASK_ID", "0")], None, &["--shards M"]);
        fails(
            &[("SLURM_ARRAY_TASK_ID", "x")],
            None,
            &["not a non-negative integer"],
        );
    }

    #[test]
    fn kubernetes_and_neither() {
        assert_eq!(
            ok(&[("JOB_COMPLETION_INDEX", "0")], Some(3)),
            (1, 3, Engine::Kubernetes)
        );
        assert_eq!(
            ok(&[("JOB_COMPLETION_INDEX", "2")], Some(3)),
            (3, 3, Engine::Kubernetes)
        );
        fails(
            &[("JOB_COMPLETION_INDEX", "0")],
            None,
            &["--shards M", "completions"],
        );
        fails(&[("JOB_COMPLETION_INDEX", "3")], Some(3), &["outside"]);
        fails(
            &[],
            None,
            &["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "--shard K/M"],
        );
        fails(
            &[("JOB_COMPLETION_INDEX", "0"), ("SLURM_ARRAY_TASK_ID", "0")],
            Some(1),
            &["both"],
        );
    }
}
