//! The rendered tables, guarded by insta snapshots (`cargo insta review` after an intended
//! change), on a hand-built result so the snapshot does not move with the physics.

use hilbench_core::result::*;
use hilbench_core::scenario::{GradedSignal, Thresholds};
use hilbench_core::DutInfo;

fn trial(k: u32, overshoot: f64, rise: Option<f64>, stable: bool) -> TrialResult {
    let metrics = vec![
        Metric::new("rise_time_s", rise),
        Metric::new("overshoot_deg", Some(overshoot * 0.9)),
        Metric::new("overshoot_pct", Some(overshoot)),
    ];
    let checks = vec![
        Check {
            metric: "overshoot_pct".into(),
            value: Some(overshoot),
            op: "<=".into(),
            limit: 5.0,
            passed: overshoot <= 5.0,
        },
        Check {
            metric: "stability".into(),
            value: None,
            op: "is".into(),
            limit: 0.0,
            passed: stable,
        },
    ];
    let stability = if stable {
        Stability::Stable
    } else {
        Stability::SustainedOscillation {
            amplitude_deg: 5.8,
            frequency_hz: 12.4,
        }
    };
    let passed = overshoot <= 5.0 && stable;
    TrialResult {
        trial: k,
        seed: k.into(),
        metrics,
        stability,
        checks,
        passed,
        end: EndReason::Finished,
        bus: BusSummary::default(),
        dut_wakeups: 3000,
        events: vec![],
        realtime: None,
    }
}

fn case(kp: f64, trials: Vec<TrialResult>, summary: [(f64, f64); 3]) -> CaseResult {
    let names = ["rise_time_s", "overshoot_deg", "overshoot_pct"];
    let passed = trials.iter().all(|t| t.passed);
    CaseResult {
        label: format!("Kp={kp} Ki=0.5"),
        params: vec![Metric::new("kp", Some(kp)), Metric::new("ki", Some(0.5))],
        summary: names
            .iter()
            .zip(summary)
            .map(|(n, (m, sd))| MetricSummary {
                name: (*n).into(),
                mean: Some(m),
                sd: Some(sd),
                n: trials.len() as u32,
                missing: 0,
            })
            .collect(),
        trials,
        case_metrics: vec![],
        case_checks: vec![],
        passed,
    }
}

fn run() -> RunResult {
    RunResult {
        hilbench_version: "0.1.0".into(),
        scenario: "servo-step".into(),
        file: "scenarios/servo/step.toml".into(),
        plant: "servo".into(),
        dut: DutInfo {
            name: "servo-pi (003 reference)".into(),
            transport: "in-process".into(),
            version: None,
        },
        seed: 2014,
        trials: 2,
        graded_signal: GradedSignal::Measured,
        band_pct: 5.0,
        thresholds: Thresholds {
            max_overshoot_pct: Some(5.0),
            ..Thresholds::default()
        },
        cases: vec![
            case(
                2.0,
                vec![
                    trial(0, 3.1, Some(0.2), true),
                    trial(1, 3.5, Some(0.21), true),
                ],
                [(0.205, 0.005), (2.97, 0.18), (3.3, 0.2)],
            ),
            case(
                6.0,
                vec![
                    trial(0, 6.4, Some(0.2), false),
                    trial(1, 7.0, Some(0.2), false),
                ],
                [(0.2, 0.0), (6.03, 0.27), (6.7, 0.3)],
            ),
        ],
        comparison: Some(Comparison {
            label: "003 Table 8".into(),
            rows: vec![ComparisonRow {
                params: vec![Metric::new("kp", Some(2.0)), Metric::new("ki", Some(0.5))],
                metric: "overshoot_pct".into(),
                mean: 3.722,
                sd: Some(0.771),
                mean_decimals: Some(3),
            }],
        }),
        interrupted: false,
        value_names: Vec::new(),
        passed: false,
    }
}

#[test]
fn terminal_table_and_verdict() {
    insta::assert_snapshot!(hilbench_reports::text::render(&run()));
}

#[test]
fn markdown_table() {
    insta::assert_snapshot!(hilbench_reports::markdown::render(&run()));
}

#[test]
fn latex_tables() {
    let tex = hilbench_reports::latex::from_markdown(&hilbench_reports::markdown::render(&run()));
    // Every row of every tabular has as many cells as its column specification.
    for block in tex.split("\\begin{tabular}{").skip(1) {
        let (spec, body) = block.split_once('}').expect("a column specification");
        let body = body.split("\\bottomrule").next().expect("a body");
        for row in body.lines().filter(|l| l.ends_with(" \\\\")) {
            let cells = row.matches(" & ").count() + 1;
            assert_eq!(cells, spec.len(), "{row}");
        }
    }
    insta::assert_snapshot!(tex);
}

#[test]
fn csv_summary() {
    insta::assert_snapshot!(hilbench_reports::csv::summary(&run()));
}

#[test]
fn junit_xml() {
    insta::assert_snapshot!(hilbench_reports::junit::render(&run(), None));
}

#[test]
fn bus_faults_and_unusable_frames_are_summed_over_the_trials_in_the_report() {
    let mut r = run();
    assert!(
        hilbench_reports::text::bus_events_line(&r).is_none(),
        "a clean bus says nothing"
    );
    let n = r.cases.iter().map(|c| c.trials.len()).sum::<usize>();
    for (k, t) in r
        .cases
        .iter_mut()
        .flat_map(|c| c.trials.iter_mut())
        .enumerate()
    {
        t.bus.dropped = 3;
        t.bus.bus_off = u64::from(k == 0);
        t.bus.refused_bus_off = if k == 0 { 21 } else { 0 };
        t.bus.queue_overflows = 2;
    }
    let line = hilbench_reports::text::bus_events_line(&r).expect("a line");
    assert_eq!(
        line,
        format!(
            "bus, over {n} trial(s): {} frame(s) dropped, 1 bus-off(s), 21 frame(s) refused while bus-off, {} frame(s) refused by a full transmit queue",
            3 * n,
            2 * n
        )
    );
    assert!(hilbench_reports::text::render(&r).contains(&line));
}
