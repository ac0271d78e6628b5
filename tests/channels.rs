//! Graded channels and named harness signals end to end: a second published reference reaches
//! the bus, and each channel is graded against its own reference with 000 section 4.1's
//! metrics.

use crate::util::{load_text, repo, run};
use hilbench_core::result::metric;

const SCENARIO: &str = "name = \"c\"\nplant = \"servo\"\nduration_s = 6.0\ntrials = 3\n\
[reference]\nkind = \"sine\"\noffset = 90.0\namplitude = 30.0\nfreq_hz = 0.5\nt0_s = 0.0\n\
[[dut.gains]]\nkp = 1.5\nki = 0.2\n";

/// servo.dbc plus a harness message carrying a second reference.
fn dbc_with_aux() -> std::path::PathBuf {
    let base = include_str!("../scenarios/servo/servo.dbc");
    let extra = "BO_ 274 AuxSetpoint: 2 HARNESS\n SG_ aux_setpoint_deg : 0|16@1- (0.01,0) \
                 [-327.68|327.67] \"deg\" DUT\n\n";
    let text = base.replacen(
        "BO_ 1792 HarnessHeartbeat",
        &format!("{extra}BO_ 1792 HarnessHeartbeat"),
        1,
    ) + "BA_ \"GenMsgCycleTime\" BO_ 274 10;\n";
    let dir = std::env::temp_dir().join(format!("hilbench-channels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("aux.dbc");
    std::fs::write(&path, text).expect("write dbc");
    path
}

#[test]
fn each_channel_is_graded_against_its_own_reference_with_lag_removed() {
    let dbc = dbc_with_aux();
    let text = format!(
        "{SCENARIO}[bus]\ndbc = \"{}\"\n\
         [references.aux_setpoint_deg]\nkind = \"constant\"\nvalue = 12.5\n\
         [[grading.channels]]\nname = \"shaft\"\nreference = \"setpoint_deg\"\n\
         probe = \"shaft_angle_deg\"\nremove_lag = true\nmax_lag_s = 0.5\nfrom_s = 2.0\n\
         [grading.channels.pass]\nmax_error_sd = 1000.0\nmax_precision = 1000.0\n\
         [[grading.channels]]\nname = \"held\"\nreference = \"aux_setpoint_deg\"\n\
         probe = \"shaft_angle_deg\"\n\
         [[grading.channels]]\nname = \"target\"\ntarget = 0.0\nprobe = \"shaft_angle_deg\"\n",
        dbc.display()
    );
    let out = run(&load_text(&text), true);
    let case = &out.result.cases[0];
    let t0 = &case.trials[0];
    // The servo follows a 0.5 Hz sine with a lag of some tens of ms: the lag is found and is
    // positive (the measurement lags), and removing it leaves an error SD below the raw one.
    let lag = metric(&t0.metrics, "shaft.lag_s").expect("lag");
    assert!(lag > 0.0 && lag < 0.5, "lag {lag}");
    let sd = metric(&t0.metrics, "shaft.error_sd").expect("sd");
    let trace = &out.traces[0].2;
    let from = trace.t_s.partition_point(|&t| t < 2.0);
    let raw: Vec<f64> = trace.probes[0][from..]
        .iter()
        .zip(&trace.reference[from..])
        .map(|(y, r)| y - r)
        .collect();
    let mean = raw.iter().sum::<f64>() / raw.len() as f64;
    let raw_sd =
        (raw.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (raw.len() - 1) as f64).sqrt();
    assert!(
        sd < raw_sd,
        "lag removal must shrink the SD: {sd} vs raw {raw_sd}"
    );
    // The second reference was published and recorded; the held channel is graded against it
    // (12.5 deg), the target channel against 0: their mean errors differ by exactly 12.5.
    assert!(trace.harness[0].iter().all(|v| *v == 12.5));
    let held = metric(&t0.metrics, "held.mean_error").expect("held");
    let target = metric(&t0.metrics, "target.mean_error").expect("target");
    assert!((target - held - 12.5).abs() < 1e-9, "{target} vs {held}");
    // A channel graded without lag removal reports no lag.
    assert_eq!(metric(&t0.metrics, "held.lag_s"), None);
    // Precision is a case metric over the three trials (seeded noise makes it non-zero), and
    // its limit is checked.
    let p = metric(&case.case_metrics, "shaft.precision").expect("precision");
    assert!(p > 0.0 && p < 5.0, "precision {p}");
    assert!(case
        .case_checks
        .iter()
        .any(|c| c.metric == "shaft.precision" && c.passed));
    assert!(t0
        .checks
        .iter()
        .any(|c| c.metric == "shaft.error_sd" && c.passed));
}

#[test]
fn a_dbc_harness_signal_the_scenario_does_not_define_is_refused_by_name() {
    let dbc = dbc_with_aux();
    // Refused when the scenario is composed, before anything runs (so `validate` refuses it).
    let text = format!("{SCENARIO}[bus]\ndbc = \"{}\"\n", dbc.display());
    let sc = hilbench_core::scenario::Scenario::from_toml(
        &text,
        "test.toml",
        &repo().join("scenarios/servo"),
    )
    .expect("valid scenario");
    let m = hilbench_cli::compose::compose(sc)
        .expect_err("unbound")
        .to_string();
    assert!(
        m.contains("aux_setpoint_deg") && m.contains("[references.<name>]"),
        "{m}"
    );
}

/// The primary grade is one of the channels: with it turned off, its `[grading.pass]` limits
/// would grade nothing, so the run refuses them instead of passing; with it on, its checks
/// come first among the trial's, before the tracking channels'.
#[test]
fn primary_limits_need_the_primary_grade_and_its_checks_come_first() {
    let channel = "[[grading.channels]]\nname = \"held\"\ntarget = 90.0\n\
                   probe = \"shaft_angle_deg\"\n[grading.channels.pass]\nmax_error_sd = 1000.0\n";
    let off = format!(
        "{SCENARIO}[grading]\nprimary = false\n[grading.pass]\nmax_max_abs_error_deg = 5.0\n\
         {channel}"
    );
    let m = load_text(&off)
        .run(false, &mut |_, _| {})
        .expect_err("a primary limit without the primary grade")
        .to_string();
    assert!(
        m.contains("max_max_abs_error_deg") && m.contains("grading.primary = false"),
        "{m}"
    );
    // Without the limit the same scenario runs, graded on its channel alone.
    let only = format!("{SCENARIO}[grading]\nprimary = false\n{channel}");
    let out = run(&load_text(&only), false);
    let t0 = &out.result.cases[0].trials[0];
    assert_eq!(metric(&t0.metrics, "mean_abs_error_deg"), None);
    assert_eq!(t0.checks[0].metric, "held.error_sd");
    // With it on: the primary's metrics and checks, then the channel's.
    let on = format!("{SCENARIO}[grading.pass]\nmax_max_abs_error_deg = 50.0\n{channel}");
    let out = run(&load_text(&on), false);
    let t0 = &out.result.cases[0].trials[0];
    assert_eq!(t0.metrics[0].name, "mean_abs_error_deg");
    let names: Vec<&str> = t0.checks.iter().map(|c| c.metric.as_str()).collect();
    assert_eq!(
        &names[..3],
        ["max_abs_error_deg", "stability", "held.error_sd"]
    );
}

/// The run binds its DBC to the plant kind before any plant exists, so a factory that builds
/// another kind of plant would have its signals read at the wrong indices: refused by name.
#[test]
fn a_factory_that_builds_another_kind_of_plant_is_refused() {
    let composed = load_text(SCENARIO);
    let mut build = |case: usize, seed: u64| -> Result<hilbench_engine::Rig, String> {
        let elbow = hilbench_plants::elbow::Elbow::new(&Default::default(), seed)
            .map_err(|e| e.to_string())?;
        Ok((Box::new(elbow), composed.reference(case)?))
    };
    let e = hilbench_engine::run_scenario(
        &composed.scenario,
        &composed.dbc,
        composed.rig().spec().plant,
        &composed.cases,
        &mut build,
        &hilbench_engine::trial::Pacing::Virtual,
        false,
        &mut |_, _| {},
        &mut (),
        &std::sync::atomic::AtomicBool::new(false),
    )
    .expect_err("an elbow for a servo run");
    assert!(
        e.to_string()
            .contains("the factory built a `elbow` plant for a run bound to `servo`"),
        "{e}"
    );
}
