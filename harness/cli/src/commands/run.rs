//! `hilbench run`: run a scenario, print the table and verdict, write the requested files.

use crate::cli::RunArgs;
use crate::signals::Stop;
use crate::Outcome;
use anyhow::Context;
use hilbench_cli::compose::{compose, default_scenario, Composed};
use hilbench_core::record::RecordSink;
use hilbench_core::scenario::Scenario;
use hilbench_engine::record::{CandumpSink, McapSink};
use hilbench_engine::trial::Pacing;
use hilbench_reports::{csv, markdown, text};
use std::io::{IsTerminal, Write};
use std::path::Path;

use super::write_output as write_file;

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
            let format = args.record_format.map(Into::into).unwrap_or_default();
            Some(
                McapSink::create_with_format(path, format, &name, &sc.source_text, &meta)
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

/// The report's note when a channel limits the precision across trials and the run has one
/// trial a case: that check needs two or more, so it fails as "not reached".
fn precision_needs_trials(sc: &Scenario) -> Option<String> {
    if sc.trials >= 2 {
        return None;
    }
    let limited: Vec<String> = sc
        .grading
        .channels
        .iter()
        .filter(|c| c.pass.max_precision.is_some())
        .map(|c| format!("{}.precision", c.name))
        .collect();
    (!limited.is_empty()).then(|| {
        format!(
            "note: {} trial per case: the precision across trials needs at least 2, so {} \
             cannot pass (run with --trials 2 or more)\n",
            sc.trials,
            limited.join(", ")
        )
    })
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
    refuse_flags_the_controller_ignores(&args)?;
    let mut composed = compose(scenario)?;
    {
        let sc = &composed.scenario;
        let outs: Vec<(&str, &Path)> = [
            ("--json", &args.json),
            ("--csv", &args.csv),
            ("--trials-csv", &args.trials_csv),
            ("--markdown", &args.markdown),
            ("--latex", &args.latex),
            ("--junit", &args.junit),
            ("--record", &args.record),
            ("--candump", &args.candump),
            ("--html", &args.html),
        ]
        .into_iter()
        .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
        .collect();
        let mut ins: Vec<(&str, &Path)> = vec![("scenario", Path::new(&sc.file))];
        if let hilbench_core::scenario::DbcSource::File { path, .. } = &sc.dbc {
            ins.push(("scenario's DBC", path));
        }
        if let Some(c) = &sc.calibration {
            ins.push(("scenario's calibration", c));
        }
        hilbench_cli::outputs::check(&outs, &ins)?;
        let outs: Vec<(&str, Option<&Path>)> = outs.iter().map(|(f, p)| (*f, Some(*p))).collect();
        super::take_stdout(&outs, &["--record", "--candump"])?;
    }
    // SIGINT, SIGTERM, SIGHUP: the trial in progress ends, no other starts, and everything
    // below still runs, so the recordings are finalised and the results written with
    // `interrupted` set. Installed before the controller is, so that its waits (a socketcand
    // client connecting, a handshake) end on a signal too.
    let stop = Stop::install();
    let installed = hilbench_cli::dut::install(
        &mut composed,
        args.dut
            .as_ref()
            .unwrap_or(&hilbench_cli::dut::DutSpec::Reference),
        &hilbench_cli::dut::DutOptions {
            realtime: args.realtime,
            lockstep_timeout: std::time::Duration::from_millis(
                args.lockstep_timeout_ms.unwrap_or(2000),
            ),
            connect_timeout: std::time::Duration::from_secs(args.connect_timeout_s.unwrap_or(120)),
            channel: args.channel.clone().unwrap_or_else(|| "vcan0".into()),
            stop: stop.shared(),
            mcu: args.mcu.clone(),
            mcu_hz: args.mcu_hz,
        },
        args.case.as_ref(),
    );
    match installed {
        // Stopped while waiting for the controller (socketcand's client): nothing ran.
        Err(_) if stop.requested() => {
            return Ok(Outcome::Interrupted {
                signal: stop.signal(),
            })
        }
        r => r?,
    }
    if args.realtime {
        // Asked for before anything is written: a refusal leaves no files.
        let scheduling = match args.rt_priority {
            Some(p) => crate::rt::request(p).map_err(anyhow::Error::msg)?,
            None => "normal scheduler (no --rt-priority)".into(),
        };
        composed.pacing = Pacing::WallClock {
            scheduling,
            spin: std::time::Duration::from_micros(args.spin_us),
            max_stall: std::time::Duration::from_nanos(
                composed.scenario.max_harness_stall.as_nanos(),
            ),
        };
    }
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let name = composed.scenario.name.clone();
    let t_start = std::time::Instant::now();
    let mut progress = |done: usize, total: usize| {
        if show_progress {
            let eta = crate::progress::eta(t_start.elapsed(), done, total);
            eprint!("\r\x1b[K{name}: trial {done}/{total}{eta}");
            if done == total {
                eprint!("\r\x1b[K");
            }
            let _ = std::io::stderr().flush();
        }
    };
    // The HTML report plots traces too.
    let keep_traces = args.trace.is_some() || args.html.is_some();
    // Before the recordings are created: a run refused for its memory leaves no files.
    composed.check_memory(keep_traces)?;
    let mut sinks = open_sinks(&args, &composed)?;
    let started = std::time::Instant::now();
    let recording = args.record.is_some() || args.candump.is_some();
    let ran = if recording {
        composed.run_recorded(keep_traces, &mut progress, &mut sinks, stop.flag())
    } else {
        let jobs = args.jobs.map_or_else(crate::every_core, |j| j as usize);
        composed.run_parallel(keep_traces, jobs, &mut progress, stop.flag())
    };
    let wall_s = started.elapsed().as_secs_f64();
    // Finish the recordings whether or not the run succeeded, then report the run's own error
    // first if it had one.
    let finished = sinks.finish();
    let out = ran?;
    finished.context("cannot finish the recording")?;
    let result = &out.result;

    if let Some(path) = &args.json {
        write_file(path, "JSON result", &serde_json::to_string_pretty(result)?)?;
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
    if let Some(path) = &args.latex {
        let tex = hilbench_reports::latex::from_markdown(&markdown::render(result));
        write_file(path, "LaTeX tables", &tex)?;
    }
    if let Some(path) = &args.junit {
        write_file(
            path,
            "JUnit XML",
            &hilbench_reports::junit::render(result, Some(wall_s)),
        )?;
    }
    if let Some(dir) = &args.trace {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the trace directory {}", dir.display()))?;
        for (case, trial, trace) in &out.traces {
            // Names from the scenario file are sanitised: `name = "../../x"` stays inside DIR.
            let label = composed.cases[*case].label.replace([' ', '='], "_");
            let path = dir.join(hilbench_cli::search::file_safe(&format!(
                "{}_{label}_trial{trial:02}.csv",
                result.scenario
            )));
            let file = std::fs::File::create(&path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            trace
                .write_csv(std::io::BufWriter::new(file), &out.columns)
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
    if let Some(path) = &args.html {
        write_file(path, "HTML report", &html_report(&out, &composed))?;
    }
    {
        let mut report = text::render(result);
        // Say which plant parameters ran: a calibrated rig is not the datasheet one.
        if let Some(cal) = &composed.scenario.calibration {
            let at = report.find('\n').map_or(report.len(), |i| i + 1);
            report.insert_str(
                at,
                &format!(
                    "plant parameters: calibration {} (fitted by hilbench fit), then the scenario's [plant_params]\n",
                    cal.display()
                ),
            );
        }
        // A precision limit with one trial a case cannot pass, and its "not reached" alone does
        // not say why (a lab's quick `--trials 1` of an Appendix B scenario, say).
        if let Some(note) = precision_needs_trials(&composed.scenario) {
            let at = report.find('\n').map_or(report.len(), |i| i + 1);
            report.insert_str(at, &note);
        }
        out!("{report}");
        if args.verbose {
            out!("\n{}", text::trials(result));
        }
    }
    // A trial the host ended (the harness fell behind the wall clock) grades nothing: the run is
    // an environment error, after every output above is written.
    let overran: Vec<String> = result
        .cases
        .iter()
        .flat_map(|c| c.trials.iter().map(move |t| (c, t)))
        .filter(|(_, t)| t.end.is_environment_error())
        .map(|(c, t)| format!("{} trial {}", c.label, t.trial))
        .collect();
    if !overran.is_empty() {
        anyhow::bail!(
            "harness overrun in {} trial(s) ({}): the harness fell behind the wall clock by more \
             than [realtime] max_harness_stall_s ({:.1} ms), so those trials grade the host, not \
             the controller. An environment error: rerun on a quieter host, or raise the tolerance",
            overran.len(),
            overran.join(", "),
            composed.scenario.max_harness_stall.as_secs_f64() * 1e3
        );
    }
    Ok(if result.interrupted {
        Outcome::Interrupted {
            signal: stop.signal(),
        }
    } else if result.passed {
        Outcome::Pass
    } else {
        Outcome::Fail
    })
}

/// The HTML report: the tables and, for each case, the plots of its first recorded trial,
/// drawn as the rig's module describes them ([`hilbench_cli::rigs::RigSpec::plots`]).
fn html_report(out: &hilbench_engine::run::RunOutput, composed: &Composed) -> String {
    hilbench_reports::html::render(
        &out.result,
        &html_plots(out, composed),
        composed.rig().spec().plots,
    )
}

/// The plots of a run's HTML report (or of its section of a suite's page): each case's first
/// recorded trial (trial 0 unless interrupted), every trace column by name.
pub(super) fn html_plots<'a>(
    out: &'a hilbench_engine::run::RunOutput,
    composed: &'a Composed,
) -> Vec<hilbench_reports::html::TrialPlot<'a>> {
    let labels: Vec<&str> = composed.cases.iter().map(|c| c.label.as_str()).collect();
    hilbench_cli::plot::trial_plots(&labels, &out.traces, &out.columns)
}

/// A flag that would do nothing with the chosen controller is refused (exit 2), not ignored:
/// the lockstep timeout bounds only an external controller's answer in lockstep, and the
/// connect timeout and channel are the socketcand server's.
fn refuse_flags_the_controller_ignores(args: &RunArgs) -> anyhow::Result<()> {
    use hilbench_cli::dut::DutSpec;
    let spec = args.dut.as_ref().unwrap_or(&DutSpec::Reference);
    let waits_in_lockstep = !args.realtime
        && matches!(
            spec,
            DutSpec::Exec(_) | DutSpec::Cabi(_) | DutSpec::Socketcand(_) | DutSpec::SocketCan(_)
        );
    let socketcand = matches!(spec, DutSpec::Socketcand(_));
    let mut refused = Vec::new();
    if args.lockstep_timeout_ms.is_some() && !waits_in_lockstep {
        refused.push(format!(
            "--lockstep-timeout-ms bounds the wait for an external controller's answer in \
             lockstep; --dut {spec}{} has no such wait",
            if args.realtime { " --realtime" } else { "" }
        ));
    }
    for (flag, given) in [
        ("--connect-timeout-s", args.connect_timeout_s.is_some()),
        ("--channel", args.channel.is_some()),
    ] {
        if given && !socketcand {
            refused.push(format!(
                "{flag} is for the socketcand server (--dut socketcand or serve); --dut {spec} \
                 has none"
            ));
        }
    }
    if refused.is_empty() {
        return Ok(());
    }
    crate::cli::usage_error(refused.join("\n"))
}
