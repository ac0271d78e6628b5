//! JUnit XML, the format CI systems (GitLab, Jenkins, GitHub test reporters) read: one
//! `<testsuite>` per run, one `<testcase>` per case and trial, and a `<failure>` that names
//! every failed check with its value and threshold, or why the trial ended early.

use crate::text::end_phrase;
use hilbench_core::phrase;
use hilbench_core::result::{RunResult, Stability, TrialResult};
use std::fmt::Write;

use crate::html::escape as esc;

/// Why a trial failed, one line per reason; values in full ([`phrase::check`] without a
/// precision), for the tools that read them.
fn failure_lines(t: &TrialResult) -> Vec<String> {
    let mut lines = Vec::new();
    lines.extend(end_phrase(&t.end));
    for c in t.checks.iter().filter(|c| !c.passed) {
        lines.push(phrase::check(c, &t.stability).to_string());
    }
    lines
}

/// Failing cases a baseline records, as (scenario, case label): written as skipped, not as
/// failures ([`crate::baseline::known_failures`]).
pub type Known = std::collections::BTreeSet<(String, String)>;

/// The run as a JUnit XML document; `wall_s` is the run's wall time, which each test case
/// carries as an even share.
pub fn render(run: &RunResult, wall_s: Option<f64>) -> String {
    render_suite(std::slice::from_ref(run), &[wall_s], &Known::new(), None)
}

/// Several runs (a suite) as one JUnit XML document: one `<testsuite>` per run, in the order
/// given, `walls[i]` the wall time of `runs[i]` (missing or `None`: no `time`). A failing case
/// in `known` is a known failure: its trials are `<skipped>` with the reason, so the document's
/// failures are the regressions the suite's verdict counts.
///
/// `regressions` are the baseline's regressed figures (`(baseline file, changes)`): each is a
/// failing test case of a `<testsuite name="baseline …">` of its own, so a regression of a
/// case that still passes its thresholds fails the document as it fails the command.
pub fn render_suite(
    runs: &[RunResult],
    walls: &[Option<f64>],
    known: &Known,
    regressions: Option<(&str, &[crate::baseline::Change])>,
) -> String {
    let regressed: Vec<&crate::baseline::Change> = regressions
        .map(|(_, c)| c.iter().filter(|c| c.kind.is_regression()).collect())
        .unwrap_or_default();
    let totals = runs.iter().map(|r| counts(r, known)).fold(
        Counts {
            tests: regressed.len(),
            failures: regressed.len(),
            ..Counts::default()
        },
        |a, b| Counts {
            tests: a.tests + b.tests,
            failures: a.failures + b.failures,
            errors: a.errors + b.errors,
            skipped: a.skipped + b.skipped,
        },
    );
    let Counts {
        tests,
        failures,
        errors,
        skipped,
    } = totals;
    let time: Option<f64> = if walls.len() == runs.len() && walls.iter().all(Option::is_some) {
        Some(walls.iter().flatten().sum())
    } else {
        None
    };
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        s,
        "<testsuites name=\"hilbench\" tests=\"{tests}\" failures=\"{failures}\" errors=\"{errors}\" skipped=\"{skipped}\"{}>",
        time_attr(time)
    );
    for (i, run) in runs.iter().enumerate() {
        write_testsuite(&mut s, run, walls.get(i).copied().flatten(), known);
    }
    if let Some((file, _)) = regressions.filter(|_| !regressed.is_empty()) {
        let n = regressed.len();
        let _ = writeln!(
            s,
            "  <testsuite name=\"baseline {}\" tests=\"{n}\" failures=\"{n}\" errors=\"0\" skipped=\"0\">",
            esc(file)
        );
        for c in regressed {
            let name = format!(
                "{} / {} / {}",
                c.scenario,
                c.case,
                c.metric.as_deref().unwrap_or("(whole case)")
            );
            let _ = writeln!(
                s,
                "    <testcase classname=\"baseline\" name=\"{}\">",
                esc(&name)
            );
            let msg = c.to_string();
            let _ = writeln!(
                s,
                "      <failure message=\"{}\" type=\"regression\">{}</failure>",
                esc(msg.trim()),
                esc(msg.trim())
            );
            let _ = writeln!(s, "    </testcase>");
        }
        let _ = writeln!(s, "  </testsuite>");
    }
    let _ = writeln!(s, "</testsuites>");
    s
}

/// ` time="1.234"`, or nothing.
fn time_attr(t: Option<f64>) -> String {
    t.filter(|t| t.is_finite() && *t >= 0.0)
        .map_or(String::new(), |t| format!(" time=\"{t:.3}\""))
}

/// The run's test cases: every case's trials, with their case labels.
fn trial_cases(run: &RunResult) -> Vec<(&str, &TrialResult)> {
    run.cases
        .iter()
        .flat_map(|c| c.trials.iter().map(move |t| (c.label.as_str(), t)))
        .collect()
}

fn is_known(run: &RunResult, label: &str, known: &Known) -> bool {
    known.contains(&(run.scenario.clone(), label.to_string()))
}

/// A run's test cases by outcome.
#[derive(Clone, Copy, Default)]
struct Counts {
    tests: usize,
    failures: usize,
    /// Trials the host, not the controller, ended (a harness overrun): `<error>`.
    errors: usize,
    skipped: usize,
}

/// What a failing test case is.
enum Failing {
    /// A graded failure: `<failure>`.
    Graded,
    /// A failure the baseline records: `<skipped>`.
    Known,
    /// An environment error (the harness overran in real time): `<error>`.
    Environment,
}

/// The counts of a run: one test per trial and per case-level check; the failing ones of a
/// known failure are skipped, and trials the host ended are errors.
fn counts(run: &RunResult, known: &Known) -> Counts {
    let cases = trial_cases(run);
    let case_checks: Vec<(&str, bool)> = run
        .cases
        .iter()
        .flat_map(|c| {
            c.case_checks
                .iter()
                .map(move |k| (c.label.as_str(), k.passed))
        })
        .collect();
    let tests = cases.len() + case_checks.len();
    let failing = cases
        .iter()
        .map(|(l, t)| (*l, t.passed, t.end.is_environment_error()))
        .chain(case_checks.iter().map(|(l, p)| (*l, *p, false)))
        .filter(|(_, passed, _)| !passed);
    let mut n = Counts {
        tests,
        ..Counts::default()
    };
    for (label, _, environment) in failing {
        if environment {
            n.errors += 1;
        } else if is_known(run, label, known) {
            n.skipped += 1;
        } else {
            n.failures += 1;
        }
    }
    n
}

/// A failing test case: `<failure>`, `<skipped>` for a known failure, `<error>` for one the
/// host ended.
fn write_failing(s: &mut String, open: &str, kind: Failing, first: &str, body: &str) {
    let _ = writeln!(s, "{open}>");
    if let Failing::Environment = kind {
        let _ = writeln!(
            s,
            "      <error message=\"{}\" type=\"harness_overrun\">{}</error>",
            esc(first),
            esc(body)
        );
    } else if let Failing::Known = kind {
        let _ = writeln!(
            s,
            "      <skipped message=\"{}\"/>",
            esc(&format!(
                "known failure (recorded in the baseline): {first}"
            ))
        );
    } else {
        let _ = writeln!(
            s,
            "      <failure message=\"{}\" type=\"graded\">{}</failure>",
            esc(first),
            esc(body)
        );
    }
    let _ = writeln!(s, "    </testcase>");
}

/// One `<testsuite>` element for the run.
fn write_testsuite(s: &mut String, run: &RunResult, wall_s: Option<f64>, known: &Known) {
    let cases = trial_cases(run);
    let Counts {
        tests,
        failures,
        errors,
        skipped,
    } = counts(run, known);
    // Trials are not timed one by one (results hold no wall-clock figures, so that they are
    // reproducible bit for bit): each test case carries an even share of the run's time.
    let share = wall_s.map(|w| w / tests.max(1) as f64);
    let _ = writeln!(
        s,
        "  <testsuite name=\"{}\" tests=\"{tests}\" failures=\"{failures}\" errors=\"{errors}\" skipped=\"{skipped}\"{}>",
        esc(&run.scenario),
        time_attr(wall_s)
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
            "    <testcase classname=\"{}\" name=\"{}\"{}",
            esc(&run.scenario),
            esc(&name),
            time_attr(share)
        );
        if t.passed {
            let _ = writeln!(s, "{open}/>");
        } else {
            let lines = failure_lines(t);
            let first = lines.first().cloned().unwrap_or_else(|| "failed".into());
            let body = format!("{}\nseed {}", lines.join("\n"), t.seed);
            let kind = if t.end.is_environment_error() {
                Failing::Environment
            } else if is_known(run, label, known) {
                Failing::Known
            } else {
                Failing::Graded
            };
            write_failing(s, &open, kind, &first, &body);
        }
    }
    // Case-level checks (a sweep's bandwidth) are test cases of their own.
    for c in &run.cases {
        for ch in &c.case_checks {
            let open = format!(
                "    <testcase classname=\"{}\" name=\"{}\"{}",
                esc(&run.scenario),
                esc(&format!("{} / {}", c.label, ch.metric)),
                time_attr(share)
            );
            if ch.passed {
                let _ = writeln!(s, "{open}/>");
            } else {
                let msg = phrase::check(ch, &Stability::Stable).to_string();
                let kind = if is_known(run, &c.label, known) {
                    Failing::Known
                } else {
                    Failing::Graded
                };
                write_failing(s, &open, kind, &msg, &msg);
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
        let xml = render_suite(&[a.clone(), b], &[], &Known::new(), None);
        assert_eq!(xml.matches("<testsuite ").count(), 2, "{xml}");
        assert!(xml.contains(
            "<testsuites name=\"hilbench\" tests=\"3\" failures=\"1\" errors=\"0\" skipped=\"0\">"
        ));
        assert!(xml.contains("<testsuite name=\"a\" tests=\"1\" failures=\"0\""));
        assert!(xml.contains("<testsuite name=\"b\" tests=\"2\" failures=\"1\""));
        // One run as a suite is the run's own document.
        assert_eq!(
            render_suite(std::slice::from_ref(&a), &[Some(2.0)], &Known::new(), None),
            render(&a, Some(2.0))
        );
    }

    #[test]
    fn known_failures_are_skipped_and_every_test_case_carries_its_share_of_the_time() {
        let b = run(
            "b",
            vec![case("Kp=2 Ki=0", &[], false), case("Kp=3 Ki=0", &[], false)],
        );
        let known = Known::from([("b".to_string(), "Kp=2 Ki=0".to_string())]);
        let xml = render_suite(std::slice::from_ref(&b), &[Some(3.0)], &known, None);
        // One failure left (the case the baseline does not know), one skipped.
        assert!(
            xml.contains(
                "<testsuites name=\"hilbench\" tests=\"2\" failures=\"1\" errors=\"0\" skipped=\"1\" time=\"3.000\">"
            ),
            "{xml}"
        );
        assert_eq!(
            xml.matches("<skipped message=\"known failure").count(),
            1,
            "{xml}"
        );
        assert_eq!(xml.matches("<failure ").count(), 1, "{xml}");
        assert_eq!(xml.matches("<testcase ").count(), 2);
        assert_eq!(xml.matches(" time=\"1.500\"").count(), 2, "{xml}");
        // Without a wall time, no time attribute (nothing made up).
        assert!(!render(&b, None).contains("time="));
    }

    #[test]
    fn a_trial_the_host_ended_is_an_error_not_a_failure_even_when_known() {
        let mut b = run(
            "b",
            vec![case("Kp=2 Ki=0", &[], false), case("Kp=3 Ki=0", &[], false)],
        );
        b.cases[0].trials[0].end = hilbench_core::result::EndReason::HarnessOverrun {
            t_s: 1.0,
            late_s: 0.15,
            tolerance_s: 0.02,
        };
        // Known or not, a harness overrun is not the controller's: never skipped as recorded.
        let known = Known::from([("b".to_string(), "Kp=2 Ki=0".to_string())]);
        let xml = render_suite(std::slice::from_ref(&b), &[None], &known, None);
        assert!(
            xml.contains("<testsuites name=\"hilbench\" tests=\"2\" failures=\"1\" errors=\"1\" skipped=\"0\">"),
            "{xml}"
        );
        assert_eq!(
            xml.matches("<error message=\"harness overrun:").count(),
            1,
            "{xml}"
        );
        assert_eq!(xml.matches("<failure ").count(), 1, "{xml}");
        assert_eq!(xml.matches("<skipped ").count(), 0, "{xml}");
    }
}
