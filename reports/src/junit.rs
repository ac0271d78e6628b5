//! JUnit XML, the format CI systems (GitLab, Jenkins, GitHub test reporters) read: one
//! `<testsuite>` per run, one `<testcase>` per case and trial, and a `<failure>` that names
//! every failed check with its value and threshold, or why the trial ended early.

use crate::text::{end_phrase, stability_phrase};
use hilbench_core::result::{RunResult, TrialResult};
use std::fmt::Write;

/// Escapes text for XML attributes and content.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // XML 1.0 forbids most control characters even when escaped.
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => out.push('?'),
            c => out.push(c),
        }
    }
    out
}

/// Why a trial failed, one line per reason.
fn failure_lines(t: &TrialResult) -> Vec<String> {
    let mut lines = Vec::new();
    lines.extend(end_phrase(&t.end));
    for c in t.checks.iter().filter(|c| !c.passed) {
        lines.push(match (c.metric.as_str(), c.value) {
            ("stability", _) => format!("stability: {}", stability_phrase(&t.stability)),
            (m, Some(v)) => format!("{m} = {v} violates {} {}", c.op, c.limit),
            (m, None) => format!("{m}: not reached (required {} {})", c.op, c.limit),
        });
    }
    lines
}

/// The run as a JUnit XML document.
pub fn render(run: &RunResult) -> String {
    render_suite(std::slice::from_ref(run))
}

/// Several runs (a suite) as one JUnit XML document: one `<testsuite>` per run, each as
/// [`render`] writes it, in the order given.
pub fn render_suite(runs: &[RunResult]) -> String {
    let (tests, failures) = runs
        .iter()
        .map(counts)
        .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        s,
        "<testsuites name=\"hilbench\" tests=\"{tests}\" failures=\"{failures}\">"
    );
    for run in runs {
        write_testsuite(&mut s, run);
    }
    let _ = writeln!(s, "</testsuites>");
    s
}

/// The run's test cases: every case's trials, with their case labels.
fn trial_cases(run: &RunResult) -> Vec<(&str, &TrialResult)> {
    run.cases
        .iter()
        .flat_map(|c| c.trials.iter().map(move |t| (c.label.as_str(), t)))
        .collect()
}

/// (tests, failures) of a run: one test per trial and per case-level check.
fn counts(run: &RunResult) -> (usize, usize) {
    let cases = trial_cases(run);
    let case_checks = run.cases.iter().flat_map(|c| &c.case_checks);
    let tests = cases.len() + case_checks.clone().count();
    let failures =
        cases.iter().filter(|(_, t)| !t.passed).count() + case_checks.filter(|c| !c.passed).count();
    (tests, failures)
}

/// One `<testsuite>` element for the run.
fn write_testsuite(s: &mut String, run: &RunResult) {
    let cases = trial_cases(run);
    let (tests, failures) = counts(run);
    let _ = writeln!(
        s,
        "  <testsuite name=\"{}\" tests=\"{tests}\" failures=\"{failures}\" errors=\"0\" skipped=\"0\">",
        esc(&run.scenario)
    );
    let _ = writeln!(s, "    <properties>");
    for (k, v) in [
        ("file", run.file.as_str()),
        ("plant", run.plant.as_str()),
        ("dut", run.dut.name.as_str()),
    ] {
        let _ = writeln!(s, "      <property name=\"{k}\" value=\"{}\"/>", esc(v));
    }
    let _ = writeln!(s, "      <property name=\"seed\" value=\"{}\"/>", run.seed);
    let _ = writeln!(s, "    </properties>");
    for (label, t) in &cases {
        let name = format!("{label} / trial {}", t.trial);
        let open = format!(
            "    <testcase classname=\"{}\" name=\"{}\"",
            esc(&run.scenario),
            esc(&name)
        );
        let lines = failure_lines(t);
        if t.passed {
            let _ = writeln!(s, "{open}/>");
        } else {
            let first = lines.first().cloned().unwrap_or_else(|| "failed".into());
            let _ = writeln!(s, "{open}>");
            let _ = writeln!(
                s,
                "      <failure message=\"{}\" type=\"graded\">{}</failure>",
                esc(&first),
                esc(&format!("{}\nseed {}", lines.join("\n"), t.seed))
            );
            let _ = writeln!(s, "    </testcase>");
        }
    }
    // Case-level checks (a sweep's bandwidth) are test cases of their own.
    for c in &run.cases {
        for ch in &c.case_checks {
            let open = format!(
                "    <testcase classname=\"{}\" name=\"{}\"",
                esc(&run.scenario),
                esc(&format!("{} / {}", c.label, ch.metric))
            );
            if ch.passed {
                let _ = writeln!(s, "{open}/>");
            } else {
                let msg = match ch.value {
                    Some(v) => format!("{} = {v} violates {} {}", ch.metric, ch.op, ch.limit),
                    None => format!("{}: not found (required {} {})", ch.metric, ch.op, ch.limit),
                };
                let _ = writeln!(s, "{open}>");
                let _ = writeln!(
                    s,
                    "      <failure message=\"{}\" type=\"graded\">{}</failure>",
                    esc(&msg),
                    esc(&msg)
                );
                let _ = writeln!(s, "    </testcase>");
            }
        }
    }
    let _ = writeln!(s, "  </testsuite>");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::tests::{case, run};

    #[test]
    fn a_suite_has_one_testsuite_per_run_and_the_totals_of_all() {
        let a = run("a", vec![case("Kp=1 Ki=0", &[], true)]);
        let b = run(
            "b",
            vec![case("Kp=2 Ki=0", &[], false), case("Kp=3 Ki=0", &[], true)],
        );
        let xml = render_suite(&[a.clone(), b]);
        assert_eq!(xml.matches("<testsuite ").count(), 2, "{xml}");
        assert!(xml.contains("<testsuites name=\"hilbench\" tests=\"3\" failures=\"1\">"));
        assert!(xml.contains("<testsuite name=\"a\" tests=\"1\" failures=\"0\""));
        assert!(xml.contains("<testsuite name=\"b\" tests=\"2\" failures=\"1\""));
        // One run as a suite is the run's own document.
        assert_eq!(render_suite(std::slice::from_ref(&a)), render(&a));
    }
}
