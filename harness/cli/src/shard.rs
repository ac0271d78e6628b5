//! Which shard of a split run this process is: `--shard K/N` as given, or `--shard auto` read
//! from the scheduler that started it.
//!
//! | scheduler | index (as set) | count |
//! |---|---|---|
//! | Slurm job array (`sbatch --array=A-B`) | `SLURM_ARRAY_TASK_ID` (A..=B) | `SLURM_ARRAY_TASK_COUNT`, with `SLURM_ARRAY_TASK_MIN`/`_MAX` |
//! | Kubernetes indexed Job | `JOB_COMPLETION_INDEX` (0-based) | given: `--shard auto/N` |
//! | GitHub Actions matrix, or anything else | `HILBENCH_SHARD_INDEX` (0-based) | `HILBENCH_SHARD_COUNT` |
//!
//! Actions puts no matrix index in the environment; a workflow passes
//! `${{ strategy.job-index }}` and `${{ strategy.job-total }}` as the last pair (see
//! docs/scaling.md).

/// A `--shard` value as written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardArg {
    /// `K/N`: shard K (1-based) of N.
    Fixed(u32, u32),
    /// `auto` or `auto/N`: from the scheduler's environment, with the count if given.
    Auto(Option<u32>),
}

/// Parses `K/N` (1 <= K <= N), `auto` or `auto/N` (N >= 1).
pub fn parse(s: &str) -> Result<ShardArg, String> {
    let err = || {
        format!(
            "`{s}`: expected K/N with 1 <= K <= N (e.g. 2/4), `auto` (from Slurm's \
             SLURM_ARRAY_TASK_ID, or HILBENCH_SHARD_INDEX and HILBENCH_SHARD_COUNT) or `auto/N` \
             (a Kubernetes indexed Job's JOB_COMPLETION_INDEX, N = its completions)"
        )
    };
    let (k, n) = match s.split_once('/') {
        Some((k, n)) => (k.trim(), Some(n.trim())),
        None => (s.trim(), None),
    };
    let n = n.map(|n| n.parse::<u32>().map_err(|_| err())).transpose()?;
    if k == "auto" {
        return match n {
            Some(0) => Err(err()),
            n => Ok(ShardArg::Auto(n)),
        };
    }
    let k: u32 = k.parse().map_err(|_| err())?;
    match n {
        Some(n) if (1..=n).contains(&k) => Ok(ShardArg::Fixed(k, n)),
        _ => Err(err()),
    }
}

/// The shard `(K, N)`, 1-based, and where it came from (for the log), reading the environment
/// through `var`.
pub fn resolve(
    arg: ShardArg,
    var: impl Fn(&str) -> Option<String>,
) -> Result<((u32, u32), String), String> {
    let count = match arg {
        ShardArg::Fixed(k, n) => return Ok(((k, n), "--shard".into())),
        ShardArg::Auto(count) => count,
    };
    let number = |name: &str| -> Result<Option<u32>, String> {
        match var(name) {
            None => Ok(None),
            Some(v) => v.trim().parse::<u32>().map(Some).map_err(|_| {
                format!("--shard auto: {name} = `{v}` is not a whole number 0..=4294967295")
            }),
        }
    };
    let checked = |index: u32, n: u32, what: String| -> Result<((u32, u32), String), String> {
        if n == 0 {
            return Err(format!("--shard auto: {what}: a count of 0 shards"));
        }
        if index >= n {
            return Err(format!(
                "--shard auto: {what}: index {index} is beyond the count (0..={})",
                n - 1
            ));
        }
        Ok(((index + 1, n), what))
    };
    if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
        let n = number("SLURM_ARRAY_TASK_COUNT")?.ok_or(
            "--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not \
             (Slurm sets both for a job array, `sbatch --array=1-N`)",
        )?;
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let max = number("SLURM_ARRAY_TASK_MAX")?;
        if let Some(max) = max {
            // `--array=1,3,5` or `--array=0-10:2` leave gaps: a task's place in the array is
            // not its id less the minimum, and some shards would run twice or never.
            if max < min || u64::from(max - min) + 1 != u64::from(n) {
                return Err(format!(
                    "--shard auto: the Slurm array {min}-{max} holds {n} tasks, not one per id: \
                     submit a contiguous array (`sbatch --array={min}-{}`)",
                    u64::from(min) + u64::from(n) - 1
                ));
            }
        }
        if id < min {
            return Err(format!(
                "--shard auto: SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
            ));
        }
        if let Some(c) = count {
            if c != n {
                return Err(format!(
                    "--shard auto/{c}: the Slurm array has {n} tasks (SLURM_ARRAY_TASK_COUNT)"
                ));
            }
        }
        return checked(
            id - min,
            n,
            format!(
                "Slurm array task {id} of {min}..={}",
                u64::from(min) + u64::from(n) - 1
            ),
        );
    }
    if let Some(index) = number("JOB_COMPLETION_INDEX")? {
        let n = count.ok_or(
            "--shard auto: JOB_COMPLETION_INDEX is set (a Kubernetes indexed Job) but the \
             count is not: use --shard auto/N with N = the Job's completions",
        )?;
        return checked(index, n, format!("Kubernetes JOB_COMPLETION_INDEX {index}"));
    }
    if let Some(index) = number("HILBENCH_SHARD_INDEX")? {
        let n = match (number("HILBENCH_SHARD_COUNT")?, count) {
            (Some(n), Some(c)) if n != c => {
                return Err(format!(
                    "--shard auto/{c}: HILBENCH_SHARD_COUNT says {n} shards"
                ))
            }
            (Some(n), _) | (None, Some(n)) => n,
            (None, None) => {
                return Err(
                    "--shard auto: HILBENCH_SHARD_INDEX is set but HILBENCH_SHARD_COUNT \
                            is not"
                        .into(),
                )
            }
        };
        return checked(index, n, format!("HILBENCH_SHARD_INDEX {index}"));
    }
    Err(
        "--shard auto: no scheduler's shard index in the environment (looked for \
         SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX and HILBENCH_SHARD_INDEX): run under a \
         Slurm job array, a Kubernetes indexed Job or a CI matrix that sets them, or give \
         --shard K/N"
            .into(),
    )
}

/// `--shard` as given to a command: `None`, or the shard resolved from this process's
/// environment, said on stderr with where it came from (even with `-q`: a scheduler's log
/// should show which shard a task ran).
pub fn from_args(arg: Option<ShardArg>) -> Result<Option<(u32, u32)>, String> {
    let Some(arg) = arg else { return Ok(None) };
    let (shard, from) = resolve(arg, |name| std::env::var(name).ok())?;
    eprintln!("shard {}/{} ({from})", shard.0, shard.1);
    Ok(Some(shard))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            pairs
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn parses_fixed_and_auto_and_refuses_the_rest() {
        assert_eq!(parse("2/4"), Ok(ShardArg::Fixed(2, 4)));
        assert_eq!(parse("auto"), Ok(ShardArg::Auto(None)));
        assert_eq!(parse("auto/8"), Ok(ShardArg::Auto(Some(8))));
        for bad in ["0/4", "5/4", "auto/0", "x/4", "2/", "auto/x", "", "4"] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn slurm_arrays_from_one_and_from_zero_give_shards_one_to_n() {
        for (min, max) in [("1", "4"), ("0", "3"), ("10", "13")] {
            let lo: u32 = min.parse().expect("a number");
            let got: Vec<(u32, u32)> = (0..4)
                .map(|i| {
                    let id = (lo + i).to_string();
                    let vars = [
                        ("SLURM_ARRAY_TASK_ID", id.as_str()),
                        ("SLURM_ARRAY_TASK_COUNT", "4"),
                        ("SLURM_ARRAY_TASK_MIN", min),
                        ("SLURM_ARRAY_TASK_MAX", max),
                    ];
                    resolve(ShardArg::Auto(None), env(&vars))
                        .expect("resolves")
                        .0
                })
                .collect();
            assert_eq!(
                got,
                vec![(1, 4), (2, 4), (3, 4), (4, 4)],
                "--array={min}-{max}"
            );
        }
    }

    #[test]
    fn kubernetes_and_the_generic_pair_are_zero_based() {
        let k8s = [("JOB_COMPLETION_INDEX", "2")];
        assert_eq!(
            resolve(ShardArg::Auto(Some(3)), env(&k8s))
                .expect("resolves")
                .0,
            (3, 3)
        );
        let gha = [("HILBENCH_SHARD_INDEX", "0"), ("HILBENCH_SHARD_COUNT", "2")];
        assert_eq!(
            resolve(ShardArg::Auto(None), env(&gha))
                .expect("resolves")
                .0,
            (1, 2)
        );
        // Slurm wins over a stale generic pair.
        let both = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "2"),
            ("HILBENCH_SHARD_INDEX", "0"),
            ("HILBENCH_SHARD_COUNT", "5"),
        ];
        assert_eq!(
            resolve(ShardArg::Auto(None), env(&both))
                .expect("resolves")
                .0,
            (2, 2)
        );
    }

    #[test]
    fn bad_environments_are_refused_naming_the_variable() {
        /// The environment, the count given with `auto/N`, and what the error must say.
        type Case<'a> = (&'a [(&'a str, &'a str)], Option<u32>, &'a str);
        let cases: &[Case] = &[
            (&[], None, "no scheduler's shard index"),
            (
                &[("SLURM_ARRAY_TASK_ID", "3")],
                None,
                "SLURM_ARRAY_TASK_COUNT",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "x"),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ],
                None,
                "SLURM_ARRAY_TASK_ID = `x`",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "5"),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                    ("SLURM_ARRAY_TASK_MIN", "1"),
                ],
                None,
                "index 4 is beyond the count (0..=3)",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "3"),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                    ("SLURM_ARRAY_TASK_MIN", "1"),
                    ("SLURM_ARRAY_TASK_MAX", "5"),
                ],
                None,
                "contiguous",
            ),
            (&[("JOB_COMPLETION_INDEX", "1")], None, "--shard auto/N"),
            (
                &[("JOB_COMPLETION_INDEX", "4")],
                Some(4),
                "index 4 is beyond",
            ),
            (
                &[("HILBENCH_SHARD_INDEX", "1")],
                None,
                "HILBENCH_SHARD_COUNT",
            ),
            (
                &[("HILBENCH_SHARD_INDEX", "1"), ("HILBENCH_SHARD_COUNT", "0")],
                None,
                "a count of 0",
            ),
        ];
        for (vars, count, needle) in cases {
            let e = resolve(ShardArg::Auto(*count), env(vars)).expect_err("refused");
            assert!(e.contains(needle), "{vars:?}: {e}");
        }
    }
}
