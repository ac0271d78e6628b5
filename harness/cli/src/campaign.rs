//! A `hilbench search` campaign split across machines: each shard searches its own share of
//! the perturbations from its own seed and writes its finding (`search --shard K/N --json F`),
//! and `hilbench merge` combines the findings of every shard into the campaign's.
//!
//! Shard K of N tries ⌈cases / N⌉ perturbations. Shard 1 starts from the campaign's seed, so
//! its perturbations are the first ones an unsharded search of that seed tries; shard K > 1
//! starts from [`shard_seed`]. A proptest search is one sequence (each case's shrinking decides
//! where the next starts), so a sharded campaign tries other perturbations than one unsharded
//! search of N times the cases; it is as reproducible: the same seed and split give the same
//! findings, byte for byte.

use serde::{Deserialize, Serialize};

/// What one search (a shard, or a whole unsharded search) found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// Always `search`: tells a finding from a suite result.
    pub kind: String,
    /// The build that searched.
    pub hilbench_version: String,
    /// The scenario's name and file.
    pub scenario: String,
    /// Its file as given.
    pub file: String,
    /// The case (gain set) searched.
    pub case: String,
    /// The campaign's seed (`--seed`, or the scenario's; a string in JSON).
    #[serde(with = "hilbench_core::result::seed_string")]
    pub campaign_seed: u64,
    /// The seed this search ran from (the campaign's, or the shard's; a string in JSON).
    #[serde(with = "hilbench_core::result::seed_string")]
    pub seed: u64,
    /// `(K, N)` of a shard.
    pub shard: Option<(u32, u32)>,
    /// Perturbations asked for.
    pub cases: u32,
    /// Perturbations that ran and passed before a violation (all of them if none).
    pub passed: u32,
    /// Perturbations refused as invalid scenarios.
    pub rejected: u32,
    /// The violation, if one was found.
    pub violation: Option<ViolationFound>,
}

/// A violation as a finding records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViolationFound {
    /// The case (1-based) whose perturbation failed first.
    pub found_at_case: u32,
    /// Shrinking steps.
    pub shrink_steps: u32,
    /// The minimal perturbation, a line per knob moved.
    pub minimal: Vec<String>,
    /// What failed, a line per check.
    pub failed: Vec<String>,
    /// The reproducer written.
    pub reproducer: String,
}

/// The seed of shard `k` (1-based) of a campaign seeded `seed`: the campaign's own for the
/// first shard, a SplitMix64 step of it and `k` for the others (distinct for every `k`).
pub fn shard_seed(seed: u64, k: u32) -> u64 {
    if k <= 1 {
        return seed;
    }
    let mut z = seed ^ u64::from(k).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The perturbations shard `k` of `n` tries out of a campaign of `cases`: ⌈cases / n⌉.
pub fn shard_cases(cases: u32, n: u32) -> u32 {
    cases.div_ceil(n.max(1)).max(1)
}

/// A whole campaign: every shard's finding, in shard order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Campaign {
    /// Always `search_campaign`.
    pub kind: String,
    /// The build.
    pub hilbench_version: String,
    /// The scenario.
    pub scenario: String,
    /// The case searched.
    pub case: String,
    /// The campaign's seed.
    pub campaign_seed: u64,
    /// Shards.
    pub shards: u32,
    /// Perturbations that ran, over every shard.
    pub passed: u32,
    /// Violations found, over every shard.
    pub violations: u32,
    /// The findings, shard 1 first.
    pub findings: Vec<Finding>,
}

/// Combines the shards' findings (`(file, finding)`): refuses findings of different scenarios,
/// cases, campaign seeds, splits or builds, a shard given twice, an unsharded finding, and a
/// missing shard (a campaign without it would claim a search it did not run).
pub fn merge(inputs: &[(String, Finding)]) -> Result<Campaign, String> {
    let Some((first_file, first)) = inputs.first() else {
        return Err("nothing to merge".into());
    };
    let mut by_shard: Vec<Option<&Finding>> = Vec::new();
    let n = match first.shard {
        Some((_, n)) => n,
        None => {
            return Err(format!(
                "{first_file}: not a shard's finding (search --shard K/N --json FILE): an \
                 unsharded search is a campaign on its own"
            ))
        }
    };
    by_shard.resize(n as usize, None);
    for (file, f) in inputs {
        let differs = |what: &str, a: &dyn std::fmt::Display, b: &dyn std::fmt::Display| {
            format!(
                "{file} searched {what} {a} but {first_file} {b}: findings of different campaigns"
            )
        };
        if f.scenario != first.scenario {
            return Err(differs("scenario", &f.scenario, &first.scenario));
        }
        if f.case != first.case {
            return Err(differs("case", &f.case, &first.case));
        }
        if f.campaign_seed != first.campaign_seed {
            return Err(differs(
                "campaign seed",
                &f.campaign_seed,
                &first.campaign_seed,
            ));
        }
        if f.hilbench_version != first.hilbench_version {
            return Err(differs(
                "with hilbench",
                &f.hilbench_version,
                &first.hilbench_version,
            ));
        }
        let Some((k, m)) = f.shard else {
            return Err(format!("{file}: not a shard's finding"));
        };
        if m != n {
            return Err(format!(
                "{file} is shard {k}/{m} but {first_file} is of a split in {n}: different splits"
            ));
        }
        let slot = by_shard
            .get_mut(k as usize - 1)
            .ok_or_else(|| format!("{file} claims to be shard {k}/{m}: a shard's K is 1..=N"))?;
        if slot.is_some() {
            return Err(format!("shard {k}/{n} is given twice ({file})"));
        }
        *slot = Some(f);
    }
    let missing: Vec<String> = by_shard
        .iter()
        .enumerate()
        .filter(|(_, f)| f.is_none())
        .map(|(k, _)| format!("{}/{n}", k + 1))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "shard(s) {} not given: the campaign would claim perturbations it did not try",
            missing.join(", ")
        ));
    }
    let findings: Vec<Finding> = by_shard.into_iter().flatten().cloned().collect();
    Ok(Campaign {
        kind: "search_campaign".into(),
        hilbench_version: first.hilbench_version.clone(),
        scenario: first.scenario.clone(),
        case: first.case.clone(),
        campaign_seed: first.campaign_seed,
        shards: n,
        passed: findings.iter().map(|f| f.passed).sum(),
        violations: findings.iter().filter(|f| f.violation.is_some()).count() as u32,
        findings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finding(k: u32, n: u32, violated: bool) -> Finding {
        Finding {
            kind: "search".into(),
            hilbench_version: "0.1.0".into(),
            scenario: "s".into(),
            file: "s.toml".into(),
            case: "Kp=2".into(),
            campaign_seed: 7,
            seed: shard_seed(7, k),
            shard: Some((k, n)),
            cases: 8,
            passed: if violated { 3 } else { 8 },
            rejected: 0,
            violation: violated.then(|| ViolationFound {
                found_at_case: 4,
                shrink_steps: 2,
                minimal: vec!["delay 0.2 s".into()],
                failed: vec!["overshoot_pct <= 5 violated: 9.0000".into()],
                reproducer: format!("s-repro-{}.toml", shard_seed(7, k)),
            }),
        }
    }

    #[test]
    fn shard_seeds_are_the_campaign_s_for_the_first_shard_and_distinct_for_the_rest() {
        assert_eq!(shard_seed(7, 1), 7);
        let seeds: std::collections::BTreeSet<u64> = (1..=64).map(|k| shard_seed(7, k)).collect();
        assert_eq!(seeds.len(), 64);
        assert_eq!(shard_cases(64, 4), 16);
        assert_eq!(shard_cases(65, 4), 17);
        assert_eq!(shard_cases(1, 4), 1);
    }

    #[test]
    fn merge_orders_by_shard_and_counts_the_violations() {
        let c = merge(&[
            ("b".into(), finding(2, 2, true)),
            ("a".into(), finding(1, 2, false)),
        ])
        .expect("merges");
        assert_eq!(c.shards, 2);
        assert_eq!(c.violations, 1);
        assert_eq!(c.passed, 11);
        assert_eq!(c.findings[0].shard, Some((1, 2)));
    }

    #[test]
    fn merge_refuses_what_is_not_one_campaign() {
        let mut other_seed = finding(2, 2, false);
        other_seed.campaign_seed = 8;
        let mut unsharded = finding(1, 2, false);
        unsharded.shard = None;
        for (inputs, needle) in [
            (vec![finding(1, 2, false)], "shard(s) 2/2 not given"),
            (
                vec![finding(1, 2, false), finding(1, 2, true)],
                "given twice",
            ),
            (
                vec![finding(1, 2, false), finding(2, 3, false)],
                "different splits",
            ),
            (vec![finding(1, 2, false), other_seed], "campaign seed"),
            (vec![unsharded], "not a shard's finding"),
        ] {
            let inputs: Vec<(String, Finding)> = inputs
                .into_iter()
                .map(|f| ("f.json".to_string(), f))
                .collect();
            let e = merge(&inputs).expect_err("refused");
            assert!(e.contains(needle), "{e}");
        }
    }
}
