//! The terminal rendering: a heading, the tables in blocks of four cases, and the verdict.

use crate::table::{is_sweep, rows, Rows};
use hilbench_core::phrase;
use hilbench_core::result::{CaseResult, Check, EndReason, Latency, RunResult, Stability};
use std::fmt::Write;

/// Cases per table block (003 Table 8 prints four gain sets per block).
pub const BLOCK: usize = 4;

/// The whole terminal report.
pub fn render(run: &RunResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", heading(run));
    for block in run.cases.chunks(BLOCK) {
        let _ = writeln!(s);
        s.push_str(&grid(&rows(run, block)));
    }
    if is_sweep(run) {
        let _ = writeln!(s);
        s.push_str(&sweep_table(run));
    }
    if let Some(line) = latency_line(run) {
        let _ = writeln!(s);
        let _ = writeln!(s, "{line}");
    }
    if let Some(line) = realtime_line(run) {
        let _ = writeln!(s);
        let _ = writeln!(s, "{line}");
    }
    if let Some(line) = bus_events_line(run) {
        let _ = writeln!(s);
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s);
    s.push_str(&verdict(run));
    s
}

/// Every trial on its own (`run -v`): its seed, verdict, how it ended, the checks it failed,
/// its events by kind, and its metrics.
pub fn trials(run: &RunResult) -> String {
    let mut s = String::from("trials:\n");
    for c in &run.cases {
        for t in &c.trials {
            let verdict = if t.passed { "PASS" } else { "FAIL" };
            let _ = write!(
                s,
                "  {}, trial {} (seed {}): {verdict}",
                c.label, t.trial, t.seed
            );
            if let Some(end) = end_phrase(&t.end) {
                let _ = write!(s, "; {end}");
            }
            let _ = writeln!(s);
            for k in t.checks.iter().filter(|k| !k.passed) {
                let _ = writeln!(s, "      {:.4}", phrase::check(k, &t.stability));
            }
            let mut kinds: Vec<(&str, usize)> = Vec::new();
            for e in &t.events {
                match kinds.iter_mut().find(|(k, _)| *k == e.kind) {
                    Some((_, n)) => *n += 1,
                    None => kinds.push((&e.kind, 1)),
                }
            }
            if !kinds.is_empty() {
                let listed: Vec<String> = kinds.iter().map(|(k, n)| format!("{k} ×{n}")).collect();
                let _ = writeln!(s, "      events: {}", listed.join(", "));
            }
            let metrics: Vec<String> = t
                .metrics
                .iter()
                .map(|m| {
                    let v = m.value.map_or("n/a".to_string(), |v| format!("{v:.4}"));
                    format!("{} {v}", m.name)
                })
                .collect();
            if !metrics.is_empty() {
                let _ = writeln!(s, "      {}", metrics.join(", "));
            }
        }
    }
    s
}

/// What went wrong on the bus, summed over every trial: injected faults (drops, bit errors,
/// duplicates, delays, bus-off) and what the controller sent that could not be used (a full
/// transmit queue, unknown ids, undecodable or out-of-range frames). `None` when nothing did.
pub fn bus_events_line(run: &RunResult) -> Option<String> {
    let trials: Vec<_> = run.cases.iter().flat_map(|c| &c.trials).collect();
    let sum = |f: fn(&hilbench_core::result::BusSummary) -> u64| -> u64 {
        trials.iter().map(|t| f(&t.bus)).sum()
    };
    let counts = [
        (sum(|b| b.dropped), "frame(s) dropped"),
        (
            sum(|b| b.error_frames),
            "error frame(s) (bit errors, retransmitted)",
        ),
        (sum(|b| b.duplicates), "duplicate(s)"),
        (sum(|b| b.delayed), "frame(s) delayed"),
        (sum(|b| b.bus_off), "bus-off(s)"),
        (sum(|b| b.refused_bus_off), "frame(s) refused while bus-off"),
        (
            sum(|b| b.queue_overflows),
            "frame(s) refused by a full transmit queue",
        ),
        (
            sum(|b| b.unknown_frames),
            "frame(s) with an id the DBC lacks",
        ),
        (sum(|b| b.bad_frames), "undecodable frame(s)"),
        (
            sum(|b| b.out_of_range_commands),
            "command(s) out of the DBC's range (not applied)",
        ),
    ];
    let said: Vec<String> = counts
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
    (!said.is_empty()).then(|| format!("bus, over {} trial(s): {}", trials.len(), said.join(", ")))
}

/// Each percentile's largest value over `all` (the worst trial, percentile by percentile);
/// `None` when there is none.
fn worst<'a>(all: impl IntoIterator<Item = &'a Latency>) -> Option<Latency> {
    all.into_iter().fold(None, |w: Option<Latency>, l| {
        Some(match w {
            None => l.clone(),
            Some(w) => Latency {
                n: w.n.max(l.n),
                p50_us: w.p50_us.max(l.p50_us),
                p95_us: w.p95_us.max(l.p95_us),
                p99_us: w.p99_us.max(l.p99_us),
                max_us: w.max_us.max(l.max_us),
            },
        })
    })
}

/// Command latency through the bus and command-to-motion latency through the bus and the
/// plant's actuator chain, as the worst trial's percentiles.
pub fn latency_line(run: &RunResult) -> Option<String> {
    let buses: Vec<_> = run
        .cases
        .iter()
        .flat_map(|c| &c.trials)
        .map(|t| &t.bus)
        .collect();
    let bus = worst(buses.iter().filter_map(|b| b.command_latency.as_ref()))?;
    let mut line = format!(
        "latency (worst trial): command over the bus p50 {:.0} µs, p99 {:.0} µs",
        bus.p50_us, bus.p99_us
    );
    if let Some(m) = worst(buses.iter().filter_map(|b| b.command_to_motion.as_ref())) {
        let _ = write!(
            line,
            "; command to motion p50 {:.2} ms, p95 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            m.p50_us / 1e3,
            m.p95_us / 1e3,
            m.p99_us / 1e3,
            m.max_us / 1e3
        );
    }
    Some(line)
}

/// For a run in real time: how late the controller's wake-ups came, over every trial.
pub fn realtime_line(run: &RunResult) -> Option<String> {
    let stats: Vec<_> = run
        .cases
        .iter()
        .flat_map(|c| &c.trials)
        .filter_map(|t| t.realtime.as_ref())
        .collect();
    let first = stats.first()?;
    let late = worst(stats.iter().map(|s| &s.period_error))?;
    let overruns: u64 = stats.iter().map(|s| s.overruns).sum();
    let wakeups: u64 = stats.iter().map(|s| s.period_error.n).sum();
    let (what, period, wakes) = match first.poll_us {
        Some(us) => (
            format!("link poll (every {us:.0} µs)"),
            "poll period",
            "polls",
        ),
        None => ("controller wake-up".to_string(), "loop period", "wake-ups"),
    };
    let scheduling = first
        .scheduling
        .as_deref()
        .map_or(String::new(), |s| format!(", {s}"));
    Some(format!(
        "real time ({}{scheduling}): {what} lateness p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs \
         (worst trial); {overruns} overrun(s) of a {period} in {wakeups} {wakes}",
        first.pacer, late.p50_us, late.p99_us, late.max_us,
    ))
}

/// The lines above the tables.
pub fn heading(run: &RunResult) -> String {
    let signal = match run.graded_signal {
        hilbench_core::scenario::GradedSignal::Measured => {
            "the rig's sensor (as the thesis measured)"
        }
        hilbench_core::scenario::GradedSignal::Truth => "ground truth",
    };
    let band = if crate::table::metric_rows(run)
        .iter()
        .any(|m| m == "settling_time_s")
    {
        format!(", settling band {}% of the step", run.band_pct)
    } else {
        String::new()
    };
    format!(
        "{} ({}): plant {}, DUT {} [{}]\n{} trial(s) per case, seed {}, graded on {}{band}",
        run.scenario,
        run.file,
        run.plant,
        run.dut.name,
        run.dut.transport,
        run.trials,
        run.seed,
        signal
    )
}

/// Aligned columns.
pub fn grid(rows: &Rows) -> String {
    let w0 = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0);
    let w1 = rows.iter().map(|r| r.1.chars().count()).max().unwrap_or(0);
    let ncol = rows.iter().map(|r| r.2.len()).max().unwrap_or(0);
    let widths: Vec<usize> = (0..ncol)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.2.get(c))
                .map(|x| x.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut s = String::new();
    for (label, unit, cells) in rows {
        let _ = write!(s, "{label:<w0$}  {unit:<w1$}");
        for (c, w) in cells.iter().zip(&widths) {
            let _ = write!(s, "  {c:>w$}");
        }
        s.push('\n');
    }
    s
}

/// Per-frequency gain and phase of a sweep, one row per frequency, one column pair per case.
pub fn sweep_table(run: &RunResult) -> String {
    let mut rows: Rows = Vec::new();
    let n = run.cases.first().map_or(0, |c| c.trials.len());
    let mut header = vec![];
    for c in &run.cases {
        header.push(format!("{} gain dB", c.label));
        header.push("phase °".into());
    }
    rows.push(("Frequency".into(), "(Hz)".into(), header));
    for k in 0..n {
        let f = run.cases[0].trials[k]
            .metrics
            .iter()
            .find(|m| m.name == "frequency_hz")
            .and_then(|m| m.value);
        let mut cells = vec![];
        for c in &run.cases {
            let get = |name: &str| {
                c.trials
                    .get(k)
                    .and_then(|t| t.metrics.iter().find(|m| m.name == name))
                    .and_then(|m| m.value)
            };
            cells.push(get("gain_db").map_or("—".into(), |v| format!("{v:.2}")));
            cells.push(get("phase_deg").map_or("—".into(), |v| format!("{v:.1}")));
        }
        rows.push((
            f.map_or("—".into(), |f| format!("{f}")),
            String::new(),
            cells,
        ));
    }
    grid(&rows)
}

/// `PASS …` or `FAIL …`, naming each failed check once per case with how many trials failed
/// it and the worst value.
pub fn verdict(run: &RunResult) -> String {
    let mut s = String::new();
    if run.interrupted {
        let ran: usize = run.cases.iter().map(|c| c.trials.len()).sum();
        let _ = writeln!(
            s,
            "INTERRUPTED: stopped by the user after {ran} trial(s); the tables hold what ran"
        );
    }
    let failed: Vec<_> = run.cases.iter().filter(|c| !c.passed).collect();
    if failed.is_empty() {
        if !run.interrupted {
            let _ = writeln!(
                s,
                "PASS: all {} case(s) met every threshold",
                run.cases.len()
            );
        }
        return s;
    }
    let _ = writeln!(
        s,
        "FAIL: {} of {} case(s) failed",
        failed.len(),
        run.cases.len()
    );
    for c in failed {
        let bad = c.trials.iter().filter(|t| !t.passed).count();
        let _ = writeln!(s, "  {}: {bad}/{} trial(s) failed", c.label, c.trials.len());
        let mut lines: Vec<String> = Vec::new();
        let mut ended: Vec<String> = Vec::new();
        for t in &c.trials {
            if let Some(line) = end_phrase(&t.end) {
                if !ended.contains(&line) {
                    ended.push(line.clone());
                    lines.push(line);
                }
            }
        }
        for (_, failing) in failing_checks(c) {
            let n = format!("{}/{}", failing.len(), c.trials.len());
            lines.push(format!("{:.4}", phrase::over_trials(&failing, &n)));
        }
        for ch in c.case_checks.iter().filter(|ch| !ch.passed) {
            lines.push(format!("{:.4}", phrase::check(ch, &Stability::Stable)));
        }
        for line in lines {
            let _ = writeln!(s, "    {line}");
        }
    }
    s
}

/// Why a trial ended before its end, in words; `None` for a trial that finished.
pub fn end_phrase(end: &EndReason) -> Option<String> {
    match end {
        EndReason::Finished => None,
        EndReason::ControllerFailed { message } => Some(format!("controller failed: {message}")),
        EndReason::DutExited {
            status,
            stderr_tail,
            t_s,
        } => Some(if stderr_tail.is_empty() {
            format!("the controller exited at {t_s:.3} s ({status}); it wrote nothing to stderr")
        } else {
            format!("the controller exited at {t_s:.3} s ({status}); its stderr ended: {stderr_tail}")
        }),
        EndReason::DutTimedOut { message, t_s } => {
            Some(format!("the controller timed out at {t_s:.3} s: {message}"))
        }
        EndReason::ControllerFlood { message, t_s } => Some(format!(
            "controller flood at {t_s:.3} s: {message}; the trial ended"
        )),
        EndReason::WatchdogExpired {
            last_command_s,
            timeout_s,
        } => Some(format!(
            "watchdog: no valid command for {timeout_s:.3} s after {last_command_s:.3} s; the harness stopped the actuators"
        )),
        EndReason::Interrupted => Some("interrupted (Ctrl-C) before the trial's end".into()),
        EndReason::HarnessOverrun {
            t_s,
            late_s,
            tolerance_s,
        } => Some(format!(
            "harness overrun: the harness reached t = {t_s:.3} s {:.1} ms late (tolerance \
             {:.1} ms), so the host, not the controller, stopped this trial; the actuators were \
             stopped. An environment error, not a graded result: rerun on a quieter host or \
             raise [realtime] max_harness_stall_s",
            late_s * 1e3,
            tolerance_s * 1e3
        )),
    }
}

/// A case's failed checks, grouped by check across its trials, in the order the trials report
/// them: each with every (failed check, that trial's stability). Only checks that failed in at
/// least one trial appear, so each group is non-empty.
fn failing_checks(c: &CaseResult) -> Vec<(&str, Vec<(&Check, &Stability)>)> {
    let names = c
        .trials
        .first()
        .map(|t| t.checks.iter().map(|ch| ch.metric.as_str()))
        .into_iter()
        .flatten();
    names
        .filter_map(|name| {
            let failing: Vec<(&Check, &Stability)> = c
                .trials
                .iter()
                .filter_map(|t| {
                    t.checks
                        .iter()
                        .find(|ch| ch.metric == name && !ch.passed)
                        .map(|ch| (ch, &t.stability))
                })
                .collect();
            (!failing.is_empty()).then_some((name, failing))
        })
        .collect()
}

/// The run's worst failure in one line, for suite summaries, with its worst value, case and
/// trial count; `None` if every case passed. E.g. `overshoot_pct <= 5 violated: 11.0025 (Kp=1
/// Ki=0.8, 10/10 trials)` ([`phrase::check`]). Worst first: a trial that ended early, an unstable loop, a metric never
/// reached, a count above a zero limit, then the check that misses its limit by the largest
/// fraction of it.
pub fn worst_failure(run: &RunResult) -> Option<String> {
    let mut worst: Option<(f64, String)> = None;
    let mut offer = |severity: f64, line: String| {
        if worst.as_ref().is_none_or(|(s, _)| severity > *s) {
            worst = Some((severity, line));
        }
    };
    for c in run.cases.iter().filter(|c| !c.passed) {
        let n = c.trials.len();
        let ended = c
            .trials
            .iter()
            .filter(|t| t.end != EndReason::Finished)
            .count();
        if ended > 0 {
            offer(
                f64::INFINITY,
                format!("{ended}/{n} trial(s) ended early ({})", c.label),
            );
        }
        for (name, failing) in failing_checks(c) {
            let count = format!("{}, {}/{n} trials", c.label, failing.len());
            if name == phrase::STABILITY {
                let (first, stability) = failing[0];
                offer(
                    UNSTABLE,
                    format!("{} ({count})", phrase::check(first, stability)),
                );
                continue;
            }
            // The trial that misses the limit by the most (the first of equals).
            let (severity, (worst, stability)) = failing
                .iter()
                .map(|&(ch, st)| (exceedance(ch), (ch, st)))
                .reduce(|a, b| if b.0 > a.0 { b } else { a })
                .unwrap_or((f64::NEG_INFINITY, failing[0]));
            offer(
                severity,
                format!("{:.4} ({count})", phrase::check(worst, stability)),
            );
        }
        for ch in c.case_checks.iter().filter(|ch| !ch.passed) {
            offer(
                exceedance(ch),
                format!("{:.4} ({})", phrase::check(ch, &Stability::Stable), c.label),
            );
        }
    }
    worst.map(|(_, line)| line)
}

/// Severities of [`worst_failure`] above any fraction of a limit (an ended trial is infinite).
const UNSTABLE: f64 = f64::MAX;
const NOT_REACHED: f64 = f64::MAX / 2.0;
const OVER_ZERO: f64 = f64::MAX / 4.0;

/// By how much of its limit a failed check misses it.
fn exceedance(ch: &Check) -> f64 {
    let Some(v) = ch.value else {
        return NOT_REACHED;
    };
    let over = if ch.op == ">=" {
        ch.limit - v
    } else {
        v - ch.limit
    };
    if ch.limit == 0.0 {
        if over > 0.0 {
            OVER_ZERO
        } else {
            over
        }
    } else {
        over / ch.limit.abs()
    }
}
