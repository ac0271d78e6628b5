//! The terminal rendering: a heading, the tables in blocks of four cases, and the verdict.

use crate::table::{is_sweep, rows, Rows};
use hilbench_core::result::{Check, RunResult, Stability};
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
    let _ = writeln!(s);
    s.push_str(&verdict(run));
    s
}

/// The lines above the tables.
pub fn heading(run: &RunResult) -> String {
    let signal = match run.graded_signal {
        hilbench_core::scenario::GradedSignal::Measured => {
            "the rig's sensor (as the thesis measured)"
        }
        hilbench_core::scenario::GradedSignal::Truth => "ground truth",
    };
    format!(
        "{} ({}): plant {}, DUT {} [{}]\n{} trial(s) per case, seed {}, graded on {}, settling band {}% of the step",
        run.scenario, run.file, run.plant, run.dut.name, run.dut.transport, run.trials, run.seed, signal, run.band_pct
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

/// `PASS …` or `FAIL …` with every failed check named with its value and threshold.
pub fn verdict(run: &RunResult) -> String {
    let mut s = String::new();
    let failed: Vec<_> = run.cases.iter().filter(|c| !c.passed).collect();
    if failed.is_empty() {
        let _ = writeln!(
            s,
            "PASS: all {} case(s) met every threshold",
            run.cases.len()
        );
        return s;
    }
    let _ = writeln!(
        s,
        "FAIL: {} of {} case(s) failed",
        failed.len(),
        run.cases.len()
    );
    for c in failed {
        let bad: Vec<_> = c.trials.iter().filter(|t| !t.passed).collect();
        let _ = writeln!(
            s,
            "  {}: {}/{} trial(s) failed",
            c.label,
            bad.len(),
            c.trials.len()
        );
        // Summarise each failing check once per case, with the worst value.
        let mut seen: Vec<String> = Vec::new();
        for t in &bad {
            if let hilbench_core::result::EndReason::ControllerFailed { message } = &t.end {
                let line = format!("controller failed: {message}");
                if !seen.contains(&line) {
                    seen.push(line);
                }
            }
            for ch in t.checks.iter().filter(|ch| !ch.passed) {
                let line = describe(ch, &t.stability);
                if !seen.iter().any(|x| x.starts_with(&ch.metric)) {
                    seen.push(line);
                }
            }
        }
        for ch in c.case_checks.iter().filter(|ch| !ch.passed) {
            seen.push(describe(ch, &Stability::Stable));
        }
        for line in seen {
            let _ = writeln!(s, "    {line}");
        }
    }
    s
}

fn describe(ch: &Check, stability: &Stability) -> String {
    if ch.metric == "stability" {
        let what = match stability {
            Stability::SustainedOscillation {
                amplitude_deg,
                frequency_hz,
            } => {
                format!("sustained oscillation of ±{amplitude_deg:.1}° at {frequency_hz:.1} Hz")
            }
            Stability::Diverging { growth_ratio } => {
                format!("diverging (amplitude ×{growth_ratio:.1} over the window)")
            }
            _ => "unstable".into(),
        };
        return format!("stability: {what} (the scenario requires a stable loop)");
    }
    match ch.value {
        Some(v) => format!("{} = {v:.4} violates {} {}", ch.metric, ch.op, ch.limit),
        None => format!(
            "{}: not reached in the trial (required {} {})",
            ch.metric, ch.op, ch.limit
        ),
    }
}
