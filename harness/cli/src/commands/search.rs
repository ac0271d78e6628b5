//! `hilbench search`: look for a perturbation that breaks a case's contract, print the shrunk
//! one, write it as a reproducer and check that the written file fails as the search saw.

use crate::cli::SearchArgs;
use crate::Outcome;
use anyhow::Context;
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
    let seed = args.seed.unwrap_or(scenario.seed);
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
        cases: args.cases,
        seed,
        case: args.case.clone(),
        out_dir: args.out.clone(),
        space,
        jobs: args.jobs.map_or_else(crate::every_core, |j| j as usize),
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
        args.cases
    );
    if is_sweep(sc) {
        outln!("  a sweep: each perturbation runs every frequency point");
    }
    outln!("perturbation space:");
    for line in search.describe_space() {
        outln!("  {line}");
    }

    let show = !args.quiet && std::io::stderr().is_terminal();
    let mut progress = |p: Progress| {
        if show {
            match p {
                Progress::Exploring { n, of } => eprint!("\rcase {n}/{of}\x1b[K"),
                Progress::Shrinking { n } => eprint!("\rshrinking: step {n}\x1b[K"),
            }
            let _ = std::io::stderr().flush();
        }
    };
    let started = Instant::now();
    let outcome = search.search(&mut progress);
    if show {
        eprint!("\r\x1b[K");
    }
    let elapsed = started.elapsed().as_secs_f64();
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
            Ok(Outcome::Pass)
        }
        SearchOutcome::Violated(v) => {
            outln!(
                "VIOLATION: case {} of {} failed; shrunk in {} step(s) ({elapsed:.1} s)",
                v.found_at_case,
                args.cases,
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
            Ok(Outcome::Fail)
        }
    }
}
