//! `hilbench run`: run a scenario, print the table and verdict, write the requested files.

use crate::cli::RunArgs;
use crate::Outcome;
use anyhow::Context;
use hilbench_cli::compose::{compose, default_scenario};
use hilbench_core::scenario::Scenario;
use hilbench_reports::{csv, markdown, text};
use std::io::{IsTerminal, Write};
use std::path::Path;

fn write_file(path: &Path, what: &str, contents: &str) -> anyhow::Result<()> {
    std::fs::write(path, contents)
        .with_context(|| format!("cannot write the {what} to {}", path.display()))
}

/// Runs the scenario; exit code 3 when a case fails its thresholds.
pub fn run(args: RunArgs) -> anyhow::Result<Outcome> {
    let mut scenario = match &args.scenario {
        Some(p) => Scenario::load(p)?,
        None => default_scenario()?,
    };
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(trials) = args.trials {
        if !(1..=100_000).contains(&trials) {
            anyhow::bail!("--trials {trials}: allowed 1..=100000");
        }
        scenario.trials = trials;
    }
    let composed = compose(scenario)?;
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let name = composed.scenario.name.clone();
    let mut progress = |done: usize, total: usize| {
        if show_progress {
            eprint!("\r{name}: trial {done}/{total}");
            if done == total {
                eprint!("\r\x1b[K");
            }
            let _ = std::io::stderr().flush();
        }
    };
    let out = composed.run(args.trace.is_some(), &mut progress)?;
    let result = &out.result;

    let json_to_stdout = args.json.as_deref() == Some(Path::new("-"));
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(result)?;
        if json_to_stdout {
            println!("{json}");
        } else {
            write_file(path, "JSON result", &json)?;
        }
    }
    if let Some(path) = &args.csv {
        write_file(path, "CSV summary", &csv::summary(result))?;
    }
    if let Some(path) = &args.trials_csv {
        write_file(path, "per-trial CSV", &csv::trials(result))?;
    }
    if let Some(path) = &args.markdown {
        write_file(path, "Markdown report", &markdown::render(result))?;
    }
    if let Some(dir) = &args.trace {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the trace directory {}", dir.display()))?;
        for (case, trial, trace) in &out.traces {
            let label = composed.cases[*case].label.replace([' ', '='], "_");
            let path = dir.join(format!("{}_{label}_trial{trial:02}.csv", result.scenario));
            let file = std::fs::File::create(&path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            trace
                .write_csv(std::io::BufWriter::new(file), &out.probe_names)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        if !args.quiet {
            eprintln!(
                "wrote {} trace file(s) to {}",
                out.traces.len(),
                dir.display()
            );
        }
    }
    if !json_to_stdout {
        print!("{}", text::render(result));
    }
    Ok(if result.passed {
        Outcome::Pass
    } else {
        Outcome::Fail
    })
}
