//! `hilbench merge OUT.json IN.json…`: join the results of a sharded suite (`hilbench suite
//! --shard K/N --json IN.json` on each machine) into one, as if the suite had run in one piece,
//! and report on it like `suite` (JUnit, Markdown, baseline).

use super::suite::{by_file, report, scenario_line, suite_json};
use crate::cli::MergeArgs;
use crate::Outcome;
use anyhow::Context;
use hilbench_reports::baseline::SuiteResult;
use std::path::{Path, PathBuf};

fn read(path: &Path) -> anyhow::Result<SuiteResult> {
    let text = hilbench_core::files::read_text(path)
        .with_context(|| format!("cannot read the suite result {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a suite result (hilbench suite --json)",
            path.display()
        )
    })
}

/// Joins the shards' runs in scenario-file order; refuses two runs of the same scenario (by
/// file or by name), shards of different suites (`--shard K/N` with different N, or the same
/// K twice), a K outside 1..=N and results of different hilbench versions.
pub fn merge(inputs: &[(PathBuf, SuiteResult)]) -> anyhow::Result<SuiteResult> {
    let Some((first_path, first)) = inputs.first() else {
        anyhow::bail!("nothing to merge");
    };
    let version = first.hilbench_version.clone();
    for (path, s) in inputs {
        if s.hilbench_version != version {
            anyhow::bail!(
                "{} comes from hilbench {} but {} from hilbench {version}: merge results of one build",
                path.display(),
                s.hilbench_version,
                first_path.display()
            );
        }
    }
    // One suite: the same `--trials` and the same scenario tree (its seeds, trials and every
    // other setting), or the merged result would grade a mixture as one suite.
    for (path, s) in inputs {
        if s.trials != first.trials {
            let say = |t: Option<u32>| {
                t.map_or("each scenario's own trials".into(), |n| {
                    format!("--trials {n}")
                })
            };
            anyhow::bail!(
                "{} ran with {} but {} with {}: shards of one suite run the same trials",
                path.display(),
                say(s.trials),
                first_path.display(),
                say(first.trials)
            );
        }
        if let (Some(a), Some(b)) = (&s.tree, &first.tree) {
            if a != b {
                anyhow::bail!(
                    "{} ran on scenario tree {a} but {} on {b}: shards of one suite run the same \
                     scenario files (seeds, trials and settings); rerun them from one checkout",
                    path.display(),
                    first_path.display()
                );
            }
        }
    }
    let shards: Vec<(&PathBuf, (u32, u32))> = inputs
        .iter()
        .filter_map(|(p, s)| s.shard.map(|k| (p, k)))
        .collect();
    for (i, (path, (k, n))) in shards.iter().enumerate() {
        if !(1..=*n).contains(k) {
            anyhow::bail!(
                "{} claims to be shard {k}/{n}: a shard's K is 1..=N",
                path.display()
            );
        }
        for (other, (k2, n2)) in &shards[..i] {
            if n != n2 {
                anyhow::bail!(
                    "{} is shard {k}/{n} but {} is shard {k2}/{n2}: shards of different splits",
                    path.display(),
                    other.display()
                );
            }
            if k == k2 {
                anyhow::bail!(
                    "{} and {} are both shard {k}/{n}: shards overlap",
                    other.display(),
                    path.display()
                );
            }
        }
    }
    let mut runs: Vec<(&PathBuf, hilbench_core::result::RunResult)> = inputs
        .iter()
        .flat_map(|(p, s)| s.runs.iter().map(move |r| (p, r.clone())))
        .collect();
    runs.sort_by(|a, b| by_file(&a.1, &b.1));
    for (i, (path, run)) in runs.iter().enumerate() {
        if let Some((other, prev)) = runs[..i]
            .iter()
            .find(|(_, r)| r.file == run.file || r.scenario == run.scenario)
        {
            anyhow::bail!(
                "scenario `{}` ({}) is in both {} and {}: shards overlap",
                run.scenario,
                if prev.file == run.file {
                    run.file.clone()
                } else {
                    format!("{} and {}", prev.file, run.file)
                },
                other.display(),
                path.display()
            );
        }
    }
    Ok(SuiteResult {
        hilbench_version: version,
        shard: None,
        trials: first.trials,
        tree: first.tree.clone(),
        runs: runs.into_iter().map(|(_, r)| r).collect(),
    })
}

/// Merges, writes OUT, prints the per-scenario lines and reports like `suite`.
pub fn run(args: MergeArgs) -> anyhow::Result<Outcome> {
    // OUT is positional and first: refuse to overwrite an input given in its place by mistake.
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if let Some(p) = args.inputs.iter().find(|p| same(p, &args.out)) {
        anyhow::bail!(
            "{} is both the output and an input (usage: hilbench merge OUT.json IN.json...)",
            p.display()
        );
    }
    if let Some(first) = args.inputs.first() {
        if is_finding(first)? {
            return merge_campaign(&args);
        }
    }
    let inputs = args
        .inputs
        .iter()
        .map(|p| read(p).map(|s| (p.clone(), s)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let merged = merge(&inputs)?;
    if let Some(&(_, n)) = inputs.iter().find_map(|(_, s)| s.shard.as_ref()) {
        let given: Vec<u32> = inputs
            .iter()
            .filter_map(|(_, s)| s.shard)
            .map(|s| s.0)
            .collect();
        let missing: Vec<String> = (1..=n)
            .filter(|k| !given.contains(k))
            .map(|k| format!("{k}/{n}"))
            .collect();
        // A merge that silently lacks a shard would report PASS on part of the suite.
        if !missing.is_empty() {
            anyhow::bail!(
                "shard(s) {} not given: the merged result would lack their scenarios",
                missing.join(", ")
            );
        }
    }
    // OUT may be `-` (stdout; the report then goes to stderr), as may one other output.
    super::take_stdout(
        &[
            ("OUT.json", Some(args.out.as_path())),
            ("--html", args.html.as_deref()),
            ("--junit", args.report.junit.as_deref()),
            ("--markdown", args.report.markdown.as_deref()),
            ("--latex", args.report.latex.as_deref()),
            ("--csv", args.report.csv.as_deref()),
        ],
        &[],
    )?;
    super::write_output(&args.out, "merged result", &suite_json(&merged)?)?;
    let width = merged
        .runs
        .iter()
        .map(|r| r.scenario.chars().count())
        .max()
        .unwrap_or(0);
    for run in &merged.runs {
        outln!("{}", scenario_line(run, width, None));
    }
    let sections: Vec<String> = merged
        .runs
        .iter()
        .map(|r| hilbench_reports::html::section(r, &[], hilbench_cli::rigs::plots(&r.plant)))
        .collect();
    let html = args.html.as_deref().map(|p| (p, sections.as_slice()));
    report(&merged, &args.report, None, 0, &[], html)
}

/// Whether `path` holds a search finding (`search --json`) rather than a suite result.
fn is_finding(path: &Path) -> anyhow::Result<bool> {
    let text = hilbench_core::files::read_text(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    Ok(v.get("kind").and_then(|k| k.as_str()) == Some("search"))
}

/// Merges the findings of a sharded search campaign; exit 3 when any shard found a violation.
fn merge_campaign(args: &MergeArgs) -> anyhow::Result<Outcome> {
    let r = &args.report;
    if r.junit.is_some()
        || r.markdown.is_some()
        || r.latex.is_some()
        || r.csv.is_some()
        || r.baseline.is_some()
        || args.html.is_some()
    {
        anyhow::bail!(
            "--junit, --markdown, --latex, --csv, --html and --baseline apply to suite results; these are search findings"
        );
    }
    let mut inputs = Vec::with_capacity(args.inputs.len());
    for p in &args.inputs {
        let text = hilbench_core::files::read_text(p)
            .with_context(|| format!("cannot read the finding {}", p.display()))?;
        let f: hilbench_cli::campaign::Finding =
            serde_json::from_str(&text).with_context(|| {
                format!(
                    "{}: not a search finding (hilbench search --json)",
                    p.display()
                )
            })?;
        inputs.push((p.display().to_string(), f));
    }
    let campaign = hilbench_cli::campaign::merge(&inputs).map_err(anyhow::Error::msg)?;
    let json = serde_json::to_string_pretty(&campaign)? + "\n";
    std::fs::write(&args.out, json)
        .with_context(|| format!("cannot write the campaign to {}", args.out.display()))?;
    outln!(
        "search campaign: {}, case \"{}\", seed {}, {} shard(s)",
        campaign.scenario,
        campaign.case,
        campaign.campaign_seed,
        campaign.shards
    );
    for f in &campaign.findings {
        let (k, n) = f.shard.unwrap_or((1, 1));
        match &f.violation {
            None => outln!(
                "  shard {k}/{n} (seed {}): PASS, {} perturbation(s)",
                f.seed,
                f.passed
            ),
            Some(v) => {
                outln!(
                    "  shard {k}/{n} (seed {}): VIOLATION at case {}: {}",
                    f.seed,
                    v.found_at_case,
                    v.reproducer
                );
                for line in &v.failed {
                    outln!("      {line}");
                }
            }
        }
    }
    if campaign.violations > 0 {
        outln!(
            "FAIL: {} of {} shard(s) found a violation",
            campaign.violations,
            campaign.shards
        );
        Ok(Outcome::Fail)
    } else {
        outln!(
            "PASS: {} perturbation(s) over {} shard(s), no violation",
            campaign.passed,
            campaign.shards
        );
        Ok(Outcome::Pass)
    }
}
