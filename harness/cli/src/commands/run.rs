//! `hilbench run`: run a scenario, print the table and verdict, write the requested files.

use crate::cli::RunArgs;
use crate::Outcome;
use anyhow::Context;
use hilbench_cli::compose::{compose, default_scenario, Composed};
use hilbench_core::record::RecordSink;
use hilbench_core::scenario::Scenario;
use hilbench_engine::record::{CandumpSink, McapSink};
use hilbench_reports::{csv, markdown, text};
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn write_file(path: &Path, what: &str, contents: &str) -> anyhow::Result<()> {
    std::fs::write(path, contents)
        .with_context(|| format!("cannot write the {what} to {}", path.display()))
}

/// The recordings asked for: MCAP and/or candump, either possibly absent.
type Sinks = (
    Option<McapSink<std::io::BufWriter<std::fs::File>>>,
    Option<CandumpSink<std::fs::File>>,
);

fn open_sinks(args: &RunArgs, composed: &Composed) -> anyhow::Result<Sinks> {
    let sc = &composed.scenario;
    let mcap = match &args.record {
        None => None,
        Some(path) => {
            let name = Path::new(&sc.file)
                .file_name()
                .map_or("scenario.toml".into(), |n| n.to_string_lossy().into_owned());
            let seed = sc.seed.to_string();
            let meta = [
                ("hilbench_version", env!("CARGO_PKG_VERSION")),
                ("scenario", sc.name.as_str()),
                ("scenario_file", sc.file.as_str()),
                ("seed", seed.as_str()),
            ];
            Some(
                McapSink::create(path, &name, &sc.source_text, &meta)
                    .with_context(|| format!("cannot create the recording {}", path.display()))?,
            )
        }
    };
    let candump = match &args.candump {
        None => None,
        Some(path) => Some(
            CandumpSink::create(path, composed.total_trials())
                .with_context(|| format!("cannot create the candump log {}", path.display()))?,
        ),
    };
    Ok((mcap, candump))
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
    // Ctrl-C: the trial in progress ends, no other starts, and everything below still runs, so
    // the recordings are finalised and the results written with `interrupted` set.
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        // If a handler cannot be installed (another is), Ctrl-C simply kills the process.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let mut sinks = open_sinks(&args, &composed)?;
    let ran = composed.run_recorded(args.trace.is_some(), &mut progress, &mut sinks, &stop);
    // Finish the recordings whether or not the run succeeded, then report the run's own error
    // first if it had one.
    let finished = sinks.finish();
    let out = ran?;
    finished.context("cannot finish the recording")?;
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
    Ok(if result.interrupted {
        Outcome::Interrupted
    } else if result.passed {
        Outcome::Pass
    } else {
        Outcome::Fail
    })
}
