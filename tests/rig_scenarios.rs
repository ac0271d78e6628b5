//! The elbow's Appendix B scenarios and the CPM's gain tables through the whole engine, as
//! `hilbench run` runs them: the theses' findings in kind, safety failures graded rather than
//! crashed on, and bit-for-bit repeatability.

use crate::util::{load, mean, run};
use hilbench_core::result::{metric, EndReason};

/// 000 Table 5, P/S held at -90 deg (the tuned position): F/E error SD of order a degree and a
/// lag of tenths of a second; the held P/S within section 4.1's 1 deg goal.
#[test]
fn elbow_table5_at_minus_90_tracks_fe_and_holds_ps_within_the_goal() {
    let out = run(&load("elbow/table5_ps_m90.toml", None), false);
    let c = &out.result.cases[0];
    let lag = mean(c, "fe_displacement_deg.lag_s");
    let sd = mean(c, "fe_displacement_deg.error_sd");
    let max = mean(c, "fe_displacement_deg.max_abs_error");
    assert!((0.1..1.0).contains(&lag), "lag {lag} s (thesis 0.38)");
    // 000 Table 5 at −90°: 1.06° (p. 89). The window is the span of 000's F/E SDs over the
    // triceps loads of Table 3 at this P/S angle (8/12/16 lb: 1.07, 1.72, 1.06°, p. 88), which
    // section 4.3.1 says had "no appreciable impact" (p. 54), rounded out to 0.1°. The
    // calibrated rig gives 1.28°.
    assert!((1.0..1.8).contains(&sd), "F/E error SD {sd} (thesis 1.06)");
    assert!(max < 10.0, "F/E max error {max} (thesis 4.49)");
    // The goal checks on the held degree of freedom pass.
    for t in &c.trials {
        for name in ["abs_mean_error", "error_sd"] {
            let check = t
                .checks
                .iter()
                .find(|k| k.metric == format!("ps_displacement_deg.{name}"))
                .expect("goal check");
            assert!(check.passed, "{check:?}");
        }
        assert_eq!(t.end, EndReason::Finished);
    }
    let p = metric(&c.case_metrics, "ps_displacement_deg.precision").expect("precision");
    assert!(p < 1.0, "P/S precision {p}");
}

/// Section 3.3.2's failure: an obstacle in the arm's path makes the displacement loop wind the
/// cable in until the loads pass full scale and the PLC trips. Graded as a safety failure; the
/// trial runs its length (the harness neither crashes nor hangs).
#[test]
fn an_obstacle_in_the_arms_path_is_graded_as_a_safety_failure() {
    let out = run(&load("elbow/obstacle.toml", Some(1)), false);
    let t = &out.result.cases[0].trials[0];
    assert!(!t.passed);
    assert_eq!(t.end, EndReason::Finished);
    let kinds: Vec<&str> = t.events.iter().map(|e| e.kind.as_str()).collect();
    assert!(kinds.contains(&"obstacle_contact"), "{kinds:?}");
    assert!(
        kinds.contains(&"load_overload") || kinds.contains(&"plc_latch"),
        "{kinds:?}"
    );
    let failed: Vec<&str> = t
        .checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.metric.as_str())
        .collect();
    assert!(
        failed.iter().any(|m| m.starts_with("events.")),
        "{failed:?}"
    );
}

/// Same scenario, same seed: the same result, bit for bit (all three trials, every channel).
#[test]
fn elbow_and_cpm_runs_repeat_bit_for_bit() {
    for rel in ["elbow/table3_triceps.toml", "cpm/table5_manual.toml"] {
        let a = run(&load(rel, Some(2)), false).result;
        let b = run(&load(rel, Some(2)), false).result;
        let (ja, jb) = (
            serde_json::to_string(&a).expect("json"),
            serde_json::to_string(&b).expect("json"),
        );
        assert_eq!(ja, jb, "{rel}");
    }
}

/// 002 Tables 4-5 through the engine: the auto-tune gains trip the following-error limit under
/// every loading condition; the manual gains hold the motor alone and trip under load.
#[test]
fn cpm_auto_tune_always_trips_and_manual_gains_trip_only_under_load() {
    let out = run(&load("cpm/table4_autotune.toml", None), false);
    for c in &out.result.cases {
        let t = mean(c, "fault_code.first_over_limit_s");
        assert!(t < 5.0, "{}: tripped at {t} s (thesis: under 5 s)", c.label);
    }
    let out = run(&load("cpm/table5_manual.toml", None), false);
    let cases = &out.result.cases;
    assert!(cases[0].passed, "condition 1 (motor alone) holds");
    for c in &cases[1..] {
        assert!(!c.passed, "{} should lose stability", c.label);
        let t = mean(c, "fault_code.first_over_limit_s");
        assert!(t < 5.0, "{}: {t} s", c.label);
    }
}
