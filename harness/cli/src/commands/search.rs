//! `hilbench search`: look for a perturbation that breaks a case's contract, print the shrunk
//! one, write it as a reproducer and check that the written file fails as the search saw.

use crate::cli::SearchArgs;
use crate::Outcome;
use anyhow::Context;
use hilbench_cli::campaign::{shard_cases, shard_seed, Finding, ViolationFound};
use hilbench_cli::compose::compose;
use hilbench_cli::search::{
    failures, is_sweep, Progress, Search, SearchOptions, SearchOutcome, Space,
};
use hilbench_core::scenario::Scenario;
use std::io::{IsTerminal, Write};
use std::time::Instant;

/// Runs the search; exit code 3 when a violation is found.
pub fn run(args: SearchArgs) -> anyhow::Result<Outcome> {
    let scenario = Scenario::load(&args.scenario)?;
    let campaign_seed = args.seed.unwrap_or(scenario.seed);
    let shard = hilbench_cli::shard::from_args(args.shard).map_err(anyhow::Error::msg)?;
    let (seed, cases) = match shard {
        None => (campaign_seed, args.cases),
        Some((k, n)) => (shard_seed(campaign_seed, k), shard_cases(args.cases, n)),
    };
    // An unwritable --json, or one that is the scenario, is found before the search runs.
    if let Some(json) = &args.json {
        hilbench_cli::outputs::check(&[("--json", json)], &[("scenario", &args.scenario)])?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the output directory {}", args.out.display()))?;
    let space = Space {
        max_delay_s: args.max_delay_s,
        max_jitter_s: args.max_jitter_s,
        max_noise_scale: args.max_noise_scale,
        max_spike_probability: args.max_spike_probability,
        plant_spread: args.plant_spread,
        max_drop_probability: args.max_drop_probability,
        vary_initial_angle: !args.fixed_initial_angle,
    };
    let options = SearchOptions {
        cases,
        seed,
        case: args.case.clone(),
        out_dir: args.out.clone(),
        space,
        jobs: args.jobs.map_or_else(crate::every_core, |j| j as usize),
        registry: hilbench_cli::rigs::Registry::builtin(),
    };
    let search = Search::new(scenario, &args.scenario, options)?;
    let sc = search.scenario();
    let seed_note = if args.seed.is_some() {
        ""
    } else {
        " (the scenario's; --seed to change)"
    };
    outln!(
        "search: {} ({}), case \"{}\", {} case(s), seed {seed}{seed_note}",
        sc.name,
        args.scenario.display(),
        search.label(),
        cases
    );
    if let Some((k, n)) = shard {
        outln!(
            "  shard {k}/{n} of a campaign of {} case(s), seed {campaign_seed}",
            args.cases
        );
    }
    if is_sweep(sc) {
        outln!("  a sweep: each perturbation runs every frequency point");
    }
    outln!("perturbation space:");
    for line in search.describe_space() {
        outln!("  {line}");
    }

    let show = !args.quiet && std::io::stderr().is_terminal();
    let started = Instant::now();
    let mut progress = |p: Progress| {
        if show {
            match p {
                Progress::Exploring { n, of } => {
                    let eta = crate::progress::eta(started.elapsed(), n as usize, of as usize);
                    eprint!("\rcase {n}/{of}{eta}\x1b[K")
                }
                Progress::Shrinking { n } => eprint!("\rshrinking: step {n}\x1b[K"),
            }
            let _ = std::io::stderr().flush();
        }
    };
    let outcome = search.search(&mut progress);
    if show {
        eprint!("\r\x1b[K");
    }
    let elapsed = started.elapsed().as_secs_f64();
    let mut finding = Finding {
        kind: "search".into(),
        hilbench_version: env!("CARGO_PKG_VERSION").into(),
        scenario: sc.name.clone(),
        file: args.scenario.display().to_string(),
        case: search.label().to_string(),
        campaign_seed,
        seed,
        shard,
        cases,
        passed: 0,
        rejected: 0,
        violation: None,
    };
    let write_finding = |f: &Finding| -> anyhow::Result<()> {
        if let Some(path) = &args.json {
            let json = serde_json::to_string_pretty(f)?;
            std::fs::write(path, json + "\n")
                .with_context(|| format!("cannot write the finding {}", path.display()))?;
        }
        Ok(())
    };
    match outcome? {
        SearchOutcome::Passed { cases, rejected } => {
            let refused = if rejected > 0 {
                format!(", {rejected} perturbation(s) refused as invalid scenarios")
            } else {
                String::new()
            };
            outln!(
                "PASS: {cases} case(s) ran, no violation of the contract (seed {seed}, \
                 {elapsed:.1} s{refused})"
            );
            finding.passed = cases;
            finding.rejected = rejected;
            write_finding(&finding)?;
            Ok(Outcome::Pass)
        }
        SearchOutcome::Violated(v) => {
            outln!(
                "VIOLATION: case {} of {} failed; shrunk in {} step(s) ({elapsed:.1} s)",
                v.found_at_case,
                cases,
                v.shrink_steps
            );
            outln!("minimal perturbation:");
            let minimal = v.minimal.describe(search.baseline());
            if minimal.is_empty() {
                outln!("  none: the scenario as written fails");
            }
            for line in minimal {
                outln!("  {line}");
            }
            outln!("what failed:");
            for line in failures(&v.result) {
                outln!("  {line}");
            }
            std::fs::write(&v.path, &v.reproducer)
                .with_context(|| format!("cannot write the reproducer {}", v.path.display()))?;
            // The file must fail as the search saw it fail.
            let again = Scenario::load(&v.path)?;
            let out = compose(again)?.run(false, &mut |_, _| {})?;
            let reproduced = out
                .result
                .cases
                .first()
                .is_some_and(|c| !c.passed && failures(c) == failures(&v.result));
            if !reproduced {
                anyhow::bail!(
                    "{}: the reproducer does not fail as the search saw (a bug in search)",
                    v.path.display()
                );
            }
            outln!(
                "wrote {} (hilbench run on it fails the same checks: exit 3)",
                v.path.display()
            );
            finding.passed = v.found_at_case.saturating_sub(1);
            finding.violation = Some(ViolationFound {
                found_at_case: v.found_at_case,
                shrink_steps: v.shrink_steps,
                minimal: v.minimal.describe(search.baseline()),
                failed: failures(&v.result),
                reproducer: v.path.display().to_string(),
            });
            write_finding(&finding)?;
            Ok(Outcome::Fail)
        }
    }
}
