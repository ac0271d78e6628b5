//! Unit tests of baselines: recording, tolerances, directions and the comparison.

use super::*;
use hilbench_core::result::{Check, EndReason, Metric, MetricSummary, Stability, TrialResult};
use hilbench_core::scenario::{GradedSignal, Thresholds};
use hilbench_core::DutInfo;

/// A case with these metric means, one trial, and a passing protocol check.
pub(crate) fn case(label: &str, means: &[(&str, Option<f64>)], passed: bool) -> CaseResult {
    let trial = TrialResult {
        trial: 0,
        seed: 1,
        metrics: means.iter().map(|(n, v)| Metric::new(n, *v)).collect(),
        stability: Stability::Stable,
        checks: vec![
            Check {
                metric: "overshoot_pct".into(),
                value: Some(6.4),
                op: "<=".into(),
                limit: 5.0,
                passed,
            },
            Check {
                metric: "unknown_frames_from_dut".into(),
                value: Some(0.0),
                op: "<=".into(),
                limit: 0.0,
                passed: true,
            },
        ],
        passed,
        end: EndReason::Finished,
        bus: Default::default(),
        dut_wakeups: 10,
        events: vec![],
        realtime: None,
    };
    CaseResult {
        label: label.into(),
        params: vec![],
        trials: vec![trial],
        summary: means
            .iter()
            .map(|(n, v)| MetricSummary {
                name: (*n).into(),
                mean: *v,
                sd: v.map(|_| 0.0),
                n: u32::from(v.is_some()),
                missing: u32::from(v.is_none()),
            })
            .collect(),
        case_metrics: vec![],
        case_checks: vec![],
        passed,
    }
}

pub(crate) fn run(scenario: &str, cases: Vec<CaseResult>) -> RunResult {
    RunResult {
        hilbench_version: "0.1.0".into(),
        scenario: scenario.into(),
        file: format!("scenarios/{scenario}.toml"),
        plant: "servo".into(),
        dut: DutInfo {
            name: "servo-pi".into(),
            transport: "in-process".into(),
            version: None,
        },
        seed: 1,
        trials: 1,
        graded_signal: GradedSignal::Measured,
        band_pct: 5.0,
        thresholds: Thresholds::default(),
        passed: cases.iter().all(|c| c.passed),
        cases,
        comparison: None,
        interrupted: false,
        value_names: Vec::new(),
    }
}

fn step(overshoot: f64, settle: Option<f64>) -> RunResult {
    run(
        "servo-step",
        vec![case(
            "Kp=2 Ki=0.5",
            &[
                ("overshoot_pct", Some(overshoot)),
                ("settling_time_s", settle),
                ("gain_db", Some(-3.0)),
            ],
            false,
        )],
    )
}

#[test]
fn a_run_equal_to_its_baseline_has_no_changes() {
    let r = [step(6.076, Some(1.2))];
    let b = Baseline::from_runs(&r, None);
    assert_eq!(diff(&b, &r), vec![]);
    // The protocol check is recorded as a figure beside the metrics.
    let figures = &b.scenarios["servo-step"]["Kp=2 Ki=0.5"];
    assert_eq!(figures["unknown_frames_from_dut"], Some(0.0));
    assert_eq!(figures.len(), 4, "{figures:?}");
}

#[test]
fn larger_overshoot_is_worse_and_shorter_settling_is_better() {
    let b = Baseline::from_runs(&[step(6.076, Some(1.2))], None);
    let changes = diff(&b, &[step(6.4, Some(1.0))]);
    assert_eq!(changes.len(), 2, "{changes:?}");
    assert_eq!(changes[0].kind, ChangeKind::Worse);
    assert_eq!(changes[0].metric.as_deref(), Some("overshoot_pct"));
    assert_eq!(changes[1].kind, ChangeKind::Better);
    assert_eq!(changes[1].metric.as_deref(), Some("settling_time_s"));
    assert!(changes[0].kind.is_regression() && !changes[1].kind.is_regression());
}

#[test]
fn a_move_within_tolerance_is_no_change_and_rel_scales_with_the_baseline() {
    let mut b = Baseline::from_runs(&[step(6.076, Some(1.2))], None);
    b.tolerance.insert(
        "overshoot_pct".into(),
        Tolerance {
            abs: 0.01,
            rel: 0.0,
        },
    );
    b.tolerance
        .insert("settling_time_s".into(), Tolerance { abs: 0.0, rel: 0.1 });
    // +0.009 % and +0.1 s (8 % of 1.2 s) are within tolerance.
    assert_eq!(diff(&b, &[step(6.085, Some(1.3))]), vec![]);
    // +0.011 % and +0.2 s are not.
    let c = diff(&b, &[step(6.087, Some(1.4))]);
    assert_eq!(c.len(), 2, "{c:?}");
    assert!((c[1].allowed - 0.12).abs() < 1e-12);
}

#[test]
fn a_change_without_a_better_direction_and_a_value_turning_null_are_regressions() {
    let base = Baseline::from_runs(&[step(6.0, Some(1.2))], None);
    let mut r = step(6.0, None);
    r.cases[0].summary[2].mean = Some(-2.0);
    let c = diff(&base, &[r]);
    let kinds: Vec<_> = c.iter().map(|c| (c.metric.as_deref(), c.kind)).collect();
    assert_eq!(
        kinds,
        vec![
            (Some("settling_time_s"), ChangeKind::Changed),
            (Some("gain_db"), ChangeKind::Changed),
        ]
    );
    assert!(c.iter().all(|c| c.kind.is_regression()));
}

#[test]
fn smaller_bandwidth_is_worse_and_a_larger_bias_magnitude_is_worse() {
    assert_eq!(
        classify("bandwidth_3db_hz", Some(10.0), Some(9.0), 1e-9),
        Some(ChangeKind::Worse)
    );
    assert_eq!(
        classify("bandwidth_3db_hz", Some(10.0), Some(11.0), 1e-9),
        Some(ChangeKind::Better)
    );
    assert_eq!(
        classify("mean_error_deg", Some(-0.1), Some(-0.5), 1e-9),
        Some(ChangeKind::Worse)
    );
    assert_eq!(
        classify("mean_error_deg", Some(-0.5), Some(0.1), 1e-9),
        Some(ChangeKind::Better)
    );
    assert_eq!(
        classify("mean_error_deg", Some(-0.5), Some(0.5), 1e-9),
        Some(ChangeKind::Changed)
    );
    assert_eq!(
        classify("x", Some(1.0), Some(f64::NAN), 1.0),
        Some(ChangeKind::Changed)
    );
    for m in [
        "rise_time_s",
        "steady_state_error_pct",
        "max_abs_error_deg",
        "overshoot_deg",
    ] {
        assert_eq!(direction(m), Direction::LargerIsWorse, "{m}");
    }
    for m in [
        "bad_frames_from_dut",
        "out_of_range_commands",
        "dut_heartbeat_lapses",
    ] {
        assert_eq!(direction(m), Direction::LargerIsWorse, "{m}");
    }
    assert_eq!(direction("phase_deg"), Direction::Either);
}

/// One gain changed: the case's label changes with it, and it is compared with the case it
/// replaced, so the regression names what moved, not just "missing" and "new".
#[test]
fn a_case_with_one_changed_gain_is_compared_with_the_one_it_replaced() {
    let mut two = step(6.0, Some(1.2));
    two.cases
        .push(case("Kp=1 Ki=0.5", &[("overshoot_pct", Some(2.0))], true));
    let b = Baseline::from_runs(&[two], None);
    let mut r = step(6.0, Some(1.2));
    r.cases
        .push(case("Kp=1.1 Ki=0.5", &[("overshoot_pct", Some(2.5))], true));
    let c = diff(&b, &[r]);
    let kinds: Vec<_> = c
        .iter()
        .map(|c| (c.case.as_str(), c.metric.as_deref(), c.kind))
        .collect();
    assert_eq!(
        kinds,
        vec![
            ("Kp=1 Ki=0.5 → Kp=1.1 Ki=0.5", None, ChangeKind::Changed),
            (
                "Kp=1 Ki=0.5 → Kp=1.1 Ki=0.5",
                Some("overshoot_pct"),
                ChangeKind::Worse
            ),
        ]
    );
    assert!(c.iter().all(|c| c.kind.is_regression()));
    assert!(
        c[1].to_string().contains("overshoot_pct: 2.000 -> 2.500"),
        "{}",
        c[1]
    );
}

#[test]
fn missing_cases_and_metrics_are_regressions_new_ones_are_not() {
    let mut two = step(6.0, Some(1.2));
    two.cases
        .push(case("Kp=1 Ki=0.5", &[("overshoot_pct", Some(2.0))], true));
    let b = Baseline::from_runs(&[two], None);
    let mut r = step(6.0, Some(1.2));
    r.cases[0].summary.remove(1); // settling_time_s
    r.cases[0].summary.push(MetricSummary {
        name: "rise_time_s".into(),
        mean: Some(0.2),
        sd: None,
        n: 1,
        missing: 0,
    });
    r.cases
        .push(case("Kp=3 Ki=0.5", &[("overshoot_pct", Some(9.0))], false));
    // Two new cases for one missing: no pairing.
    r.cases
        .push(case("Kp=4 Ki=0.5", &[("overshoot_pct", Some(12.0))], false));
    let c = diff(&b, &[r]);
    let kinds: Vec<_> = c
        .iter()
        .map(|c| (c.case.as_str(), c.metric.as_deref(), c.kind))
        .collect();
    assert_eq!(
        kinds,
        vec![
            ("Kp=2 Ki=0.5", Some("rise_time_s"), ChangeKind::New),
            ("Kp=2 Ki=0.5", Some("settling_time_s"), ChangeKind::Missing),
            ("Kp=3 Ki=0.5", None, ChangeKind::New),
            ("Kp=4 Ki=0.5", None, ChangeKind::New),
            ("Kp=1 Ki=0.5", None, ChangeKind::Missing),
        ]
    );
    // A scenario absent from the runs is not compared, but is listed.
    assert_eq!(not_run(&b, &[]), vec!["servo-step"]);
    assert_eq!(diff(&b, &[]), vec![]);
}

#[test]
fn changes_print_scenario_case_metric_values_and_tolerance() {
    let mut b = Baseline::from_runs(&[step(6.076, Some(1.2))], None);
    b.tolerance.insert(
        "overshoot_pct".into(),
        Tolerance {
            abs: 0.01,
            rel: 0.0,
        },
    );
    let c = diff(&b, &[step(6.4, Some(1.2 - 2e-6))]);
    assert_eq!(
        c[0].to_string(),
        "servo-step / Kp=2 Ki=0.5 / overshoot_pct: 6.076 -> 6.400 (+0.324, tolerance 0.01) WORSE"
    );
    // Enough decimals to show a small move.
    assert_eq!(
        c[1].to_string(),
        "servo-step / Kp=2 Ki=0.5 / settling_time_s: 1.2000000 -> 1.1999980 (-0.0000020, tolerance 1e-9) BETTER"
    );
    let missing = Change {
        metric: None,
        kind: ChangeKind::Missing,
        ..c[0].clone()
    };
    assert_eq!(
        missing.to_string(),
        "servo-step / Kp=2 Ki=0.5: case missing from the run MISSING"
    );
}

#[test]
fn the_baseline_format_parses_with_default_tolerances() {
    let json = r#"{
        "tolerance": { "default": { "abs": 1e-6 }, "overshoot_pct": { "abs": 0.01, "rel": 0.001 } },
        "scenarios": { "servo-step": { "Kp=2 Ki=0.5": { "overshoot_pct": 6.076, "rise_time_s": null } } }
    }"#;
    let b: Baseline = serde_json::from_str(json).expect("parses");
    assert_eq!(b.tolerance_for("overshoot_pct").rel, 0.001);
    assert_eq!(b.tolerance_for("rise_time_s").abs, 1e-6);
    assert_eq!(
        b.scenarios["servo-step"]["Kp=2 Ki=0.5"]["rise_time_s"],
        None
    );
    let none: Baseline = serde_json::from_str(r#"{ "scenarios": {} }"#).expect("parses");
    // issue 14: a misspelt tolerance key was ignored; it is refused, with a suggestion.
    let typo: Baseline = serde_json::from_str(
        r#"{ "tolerance": { "overshot_pct": { "abs": 0.1 } },
             "scenarios": { "s": { "c": { "overshoot_pct": 1.0 } } } }"#,
    )
    .expect("parses");
    let e = typo.check().expect_err("misspelt");
    assert!(e.contains("did you mean \"overshoot_pct\""), "{e}");
    let fine: Baseline = serde_json::from_str(
        r#"{ "tolerance": { "default": { "abs": 1e-9 }, "overshoot_pct": { "abs": 0.1 } },
             "scenarios": { "s": { "c": { "overshoot_pct": 1.0 } } } }"#,
    )
    .expect("parses");
    assert_eq!(fine.check(), Ok(()));
    let negative: Baseline =
        serde_json::from_str(r#"{ "tolerance": { "default": { "abs": -1 } }, "scenarios": {} }"#)
            .expect("parses");
    assert!(negative
        .check()
        .expect_err("negative")
        .contains("tolerance.default.abs"));
    assert_eq!(none.tolerance_for("x"), Tolerance::DEFAULT);
    let e = serde_json::from_str::<Baseline>(r#"{ "scenarios": {}, "tolerances": {} }"#);
    assert!(e.is_err(), "unknown fields are errors");
}

#[test]
fn one_suite_verdict_from_the_runs_and_the_baseline() {
    let failing = step(6.0, Some(0.8));
    let runs = std::slice::from_ref(&failing);
    // No baseline: a failing case fails the suite.
    assert_eq!(suite_verdict(runs, None), SuiteVerdict::Fail { failed: 1 });
    assert!(!suite_verdict(runs, None).passed());
    // The baseline records the failing case as it is: a known failure, and a pass.
    let b = Baseline::from_runs(runs, None);
    let same = diff(&b, runs);
    assert!(same.is_empty());
    let v = suite_verdict(runs, Some((&b, &same)));
    assert_eq!(v, SuiteVerdict::NoRegression { known: 1 });
    assert!(v.passed());
    assert_eq!(v.headline(), "no regression (1 known failure)");
    assert_eq!(
        known_failures(&b, runs, &same)
            .into_iter()
            .collect::<Vec<_>>(),
        vec![("servo-step".to_string(), "Kp=2 Ki=0.5".to_string())]
    );
    // Overshoot worse than recorded: a regression, and no longer a known failure.
    let worse = step(7.0, Some(0.8));
    let runs = std::slice::from_ref(&worse);
    let changes = diff(&b, runs);
    let v = suite_verdict(runs, Some((&b, &changes)));
    assert_eq!(v, SuiteVerdict::Regression { regressions: 1 });
    assert!(!v.passed());
    assert!(known_failures(&b, runs, &changes).is_empty());
    // A failing case the baseline does not record.
    let other = run("other", vec![case("Kp=1 Ki=0", &[], false)]);
    let runs = [failing.clone(), other];
    let changes = diff(&b, &runs);
    assert!(
        changes.iter().all(|c| !c.kind.is_regression()),
        "{changes:?}"
    );
    assert_eq!(
        suite_verdict(&runs, Some((&b, &changes))),
        SuiteVerdict::Unrecorded {
            cases: vec!["other / Kp=1 Ki=0".into()]
        }
    );
}
