//! The servo of 003 against the thesis's findings, in kind: what must hold whatever the exact
//! numbers (see the plant's docs for where and why the model and the thesis differ).

use crate::util::{case, load, mean, per_trial, run};
use hilbench_core::result::Stability;

/// Table 8's step test on the datasheet servo (`step_datasheet.toml`): the datasheet-limited
/// slew, a small steady-state error, stability for every gain pair, the I = 0.2 block within the
/// thesis's 5 % and 1 s goals, and overshoot that grows with the integral gain (003 Table 6: k_i
/// increases overshoot).
#[test]
fn the_datasheet_step_has_the_character_of_table_8() {
    let out = run(&load("servo/step_datasheet.toml", Some(4)), false);
    let r = &out.result;
    assert_eq!(r.cases.len(), 12);
    for c in &r.cases {
        for t in &c.trials {
            assert_eq!(
                t.stability,
                Stability::Stable,
                "{} trial {}",
                c.label,
                t.trial
            );
        }
        // 72° (10→90 %) at no more than the 5 V no-load speed of 364 °/s takes ≥ 0.198 s.
        for rise in per_trial(c, "rise_time_s") {
            let rise = rise.expect("reaches 90 %");
            assert!((0.195..0.26).contains(&rise), "{}: rise {rise}", c.label);
        }
        assert!(mean(c, "steady_state_error_deg") < 1.0, "{}", c.label);
        // Overshoot, by I gain. The datasheet servo slews at 364 °/s for 0.2 s, so its
        // integrator winds up further than on 003's rig and it overshoots more than Table 8
        // (1.4-3.9 %) for I >= 0.5: the windows are this model's figures (seed 2014, 4 trials:
        // I = 0.2: 3.40-3.70 %, I = 0.5: 5.91-6.75 %, I = 0.8: 8.19-11.00 % over the four P
        // gains) widened by 1 percentage point, about one Table 8 SD of overshoot (0.77-2.03 %),
        // the rig's own trial-to-trial spread.
        let ki = c.label.split("Ki=").nth(1).expect("Ki in the label");
        let (lo, hi) = match ki {
            "0.2" => (2.4, 4.7),
            "0.5" => (4.9, 7.75),
            "0.8" => (7.2, 12.0),
            other => panic!("unexpected Ki={other}"),
        };
        let os = mean(c, "overshoot_pct");
        assert!((lo..hi).contains(&os), "{}: overshoot {os} %", c.label);
    }
    for kp in ["2", "1.5", "1.2", "1"] {
        let os = |ki: &str| mean(case(r, &format!("Kp={kp} Ki={ki}")), "overshoot_pct");
        assert!(
            os("0.2") < os("0.5") && os("0.5") < os("0.8"),
            "Kp={kp}: {} {} {}",
            os("0.2"),
            os("0.5"),
            os("0.8")
        );
        let c = case(r, &format!("Kp={kp} Ki=0.2"));
        assert!(
            c.passed,
            "Kp={kp} Ki=0.2 meets 003's goals: {:?}",
            c.trials[0].checks
        );
        assert!(mean(c, "settling_time_s") < 1.0);
    }
}

/// Table 8's step on the calibrated servo (`step.toml`, `servo_003.cal.toml`): Table 8's fast
/// rise for P >= 1.5 (0.047-0.053 s) and its slower rise at P = 1, stability everywhere, and the
/// I = 0.2 block within 003's goals.
#[test]
fn the_calibrated_step_rises_as_fast_as_table_8() {
    let out = run(&load("servo/step.toml", Some(4)), false);
    let r = &out.result;
    for c in &r.cases {
        assert!(
            c.trials.iter().all(|t| t.stability == Stability::Stable),
            "{}",
            c.label
        );
    }
    for ki in ["0.2", "0.5", "0.8"] {
        let rise = |kp: &str| mean(case(r, &format!("Kp={kp} Ki={ki}")), "rise_time_s");
        for kp in ["2", "1.5"] {
            // Table 8: 0.047-0.053 s, SDs up to 0.007; the model's within 2 SD of that range.
            assert!(
                (0.04..0.07).contains(&rise(kp)),
                "Kp={kp} Ki={ki}: {}",
                rise(kp)
            );
        }
        assert!(
            rise("1") > rise("2"),
            "Ki={ki}: P = 1 rises slower (Table 8)"
        );
    }
    for kp in ["2", "1.5", "1.2", "1"] {
        let c = case(r, &format!("Kp={kp} Ki=0.2"));
        assert!(
            c.passed,
            "Kp={kp} Ki=0.2 meets 003's goals: {:?}",
            c.trials[0].checks
        );
    }
    // Every gain pair's overshoot within 3 SD of Table 8's (mean and SD over 10 trials, from
    // scenarios/servo/data/003_table8.csv, transcribed from 003): the calibration was fitted on
    // these tables, so the model must be of the rig's spread, not merely under a loose ceiling.
    let table8 =
        std::fs::read_to_string(crate::util::repo().join("scenarios/servo/data/003_table8.csv"))
            .expect("Table 8");
    let mut checked = 0;
    for line in table8.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let [kp, ki, "overshoot_pct", published, sd] = f[..] else {
            continue;
        };
        let (published, sd): (f64, f64) =
            (published.parse().expect("mean"), sd.parse().expect("sd"));
        let os = mean(case(r, &format!("Kp={kp} Ki={ki}")), "overshoot_pct");
        assert!(
            (os - published).abs() <= 3.0 * sd,
            "Kp={kp} Ki={ki}: overshoot {os} %, Table 8 {published} ± {sd}"
        );
        checked += 1;
    }
    assert_eq!(checked, 12, "Table 8 has 12 gain pairs");
}

/// 003 Figure 39: P = 6, I = 0 is unstable; the harness says so and fails the run.
#[test]
fn kp6_is_graded_unstable() {
    let out = run(&load("servo/unstable_kp6.toml", Some(2)), false);
    let c = &out.result.cases[0];
    assert!(!out.result.passed);
    for t in &c.trials {
        match t.stability {
            Stability::SustainedOscillation {
                amplitude_deg,
                frequency_hz,
            } => {
                assert!(
                    amplitude_deg > 2.0 && (1.0..50.0).contains(&frequency_hz),
                    "{:?}",
                    t.stability
                )
            }
            Stability::Diverging { .. } => {}
            ref other => panic!("trial {} graded {other:?}", t.trial),
        }
        assert!(t
            .checks
            .iter()
            .any(|ch| ch.metric == "stability" && !ch.passed));
    }
}

/// Tables 10 and 11: tracking errors of a few degrees at most, falling as the gains rise. (On
/// the calibrated servo the mean errors are 1.2-3× the thesis's, so `triangle.toml` misses its
/// 2° goal at P = 1.2, I = 0.2: a known miss of the calibration, in the README.)
#[test]
fn tracking_improves_with_the_gains_as_in_tables_10_and_11() {
    for file in ["servo/triangle.toml", "servo/muscle.toml"] {
        let out = run(&load(file, Some(2)), false);
        let r = &out.result;
        let e: Vec<f64> = ["Kp=1.2 Ki=0.2", "Kp=1.5 Ki=0.5", "Kp=2 Ki=0.8"]
            .iter()
            .map(|l| mean(case(r, l), "mean_abs_error_deg"))
            .collect();
        assert!(e[0] > e[1] && e[1] > e[2], "{file}: {e:?}");
        assert!(e[0] < 4.0 && e[2] < 1.5, "{file}: {e:?}");
    }
}

/// The sweep finds a -3 dB bandwidth: 0 dB and little phase at low frequency, falling off
/// within the sweep.
///
/// 003 reports -3 dB at 97.87 Hz (section 9) and puts it down to the 200 Hz sampling; no
/// slew-limited hobby servo follows that (see `sweep.toml`), so the window comes from 003's step
/// instead. For a linear loop the 10-90 % rise time and the -3 dB bandwidth satisfy
/// bw·t_r ≈ 0.35 (first order; 0.31-0.36 for a second-order loop with damping 0.5-1, and Table
/// 8's overshoots of 1.4-3.9 % mean damping of about 0.7-0.8). Table 8's rise at these gains
/// (Kp = 2, Ki = 0.8) is 0.052 ± 0.004 s; with t_r within 2 SD (0.044-0.060 s) and bw·t_r in
/// 0.30-0.40: bw in 0.30/0.060 = 5.0 Hz to 0.40/0.044 = 9.1 Hz. The model gives 6.48 Hz.
#[test]
fn sweep_measures_a_closed_loop_bandwidth() {
    let out = run(&load("servo/sweep.toml", None), false);
    let c = &out.result.cases[0];
    let bw = c.case_metrics[0].value.expect("bandwidth found");
    assert!((5.0..9.1).contains(&bw), "bandwidth {bw} Hz");
    let low = &c.trials[0];
    let gain_db = hilbench_core::result::metric(&low.metrics, "gain_db").expect("fit");
    let phase = hilbench_core::result::metric(&low.metrics, "phase_deg").expect("fit");
    assert!(
        gain_db.abs() < 0.5 && phase.abs() < 15.0,
        "{gain_db} dB {phase}°"
    );
    let last = c.trials.last().expect("points");
    assert!(hilbench_core::result::metric(&last.metrics, "gain_db").expect("fit") < -3.0);
}
