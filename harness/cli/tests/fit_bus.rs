//! `hilbench fit` from bus recordings: a closed-loop run of the calibrated servo, recorded as
//! candump and as MCAP by `hilbench run`, gives back the calibration's values when the
//! datasheet servo is fitted to it, through the DBC as an outside tool would decode it.

mod common;

use common::{hilbench, repo, s, scratch, stdout};

#[test]
fn the_calibration_is_recovered_from_a_candump_and_an_mcap_of_a_run_on_it() {
    let dir = scratch("fit-bus");
    let (log, mcap) = (dir.join("run.log"), dir.join("run.mcap"));
    let o = hilbench(&[
        "run",
        "-q",
        "scenarios/servo/step.toml",
        "--trials",
        "1",
        "--candump",
        s(&log),
        "--record",
        s(&mcap),
    ]);
    // The calibrated step fails one gain pair's overshoot goal: graded, exit 3.
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stdout(&o));
    let fit = dir.join("bus.fit.toml");
    let scenario = repo().join("scenarios/servo/step_datasheet.toml");
    std::fs::write(
        &fit,
        format!(
            "[fit]\nscenario = {:?}\noutput = \"cal.toml\"\nmax_evaluations = 150\n\n\
             [fit.free]\nspeed_factor = {{ min = 1.0, max = 6.0, start = 2.0 }}\n\
             full_drive_us = {{ min = 10.0, max = 900.0, start = 200.0 }}\n\n\
             [[fit.data]]\nfile = \"run.log\"\n\n[[validate]]\nfile = \"run.mcap\"\n",
            scenario.display().to_string()
        ),
    )
    .expect("write the fit file");
    let o = hilbench(&["fit", s(&fit), "-q"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let written = std::fs::read_to_string(dir.join("cal.toml")).expect("cal");
    // `--out -`: the same calibration on stdout (the report on stderr). Only the line naming
    // the fit file may differ: beside the calibration it is named alone.
    let o2 = hilbench(&["fit", s(&fit), "-q", "--out", "-"]);
    assert_eq!(
        o2.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    let lines = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.starts_with("fit_file = "))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(lines(&stdout(&o2)), lines(&written));
    assert!(
        String::from_utf8_lossy(&o2.stderr).contains("wrote the calibration to standard output")
    );
    let cal: toml::Table = toml::from_str(&written).expect("toml");
    let shipped: toml::Table = toml::from_str(
        &std::fs::read_to_string(repo().join("scenarios/servo/servo_003.cal.toml")).expect("cal"),
    )
    .expect("toml");
    for name in ["speed_factor", "full_drive_us"] {
        let got = cal["plant_params"][name].as_float().expect("fitted");
        let truth = shipped["plant_params"][name].as_float().expect("shipped");
        // The ADC quantises the reading to 0.27 deg: 0.5 % is what one trial pins down.
        assert!(
            (got / truth - 1.0).abs() < 0.005,
            "{name}: fitted {got}, the run's {truth}"
        );
    }
    // The log's first interface (case 0, trial 0) and the MCAP's first trial are the same
    // frames: the held-out cost equals the fitted one.
    let text = stdout(&o);
    let costs: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("(run.log)") || l.contains("(run.mcap)"))
        .filter_map(|l| l.split("cost ").nth(1))
        .collect();
    assert_eq!(costs.len(), 2, "{text}");
    assert_eq!(costs[0], costs[1], "{text}");
}

#[test]
fn a_bus_log_that_the_dbc_does_not_decode_is_refused_with_its_file() {
    let dir = scratch("fit-bus-bad");
    std::fs::write(
        dir.join("run.log"),
        "(0.000100) can0 555#0102\n(0.000200) can0 555#0102\n",
    )
    .expect("write");
    std::fs::write(dir.join("bad.log"), "(0.1) can0 12G#00\n").expect("write");
    let scenario = repo().join("scenarios/servo/step_datasheet.toml");
    for (file, want) in [("run.log", "does the DBC match"), ("bad.log", "line 1")] {
        let fit = dir.join("f.fit.toml");
        std::fs::write(
            &fit,
            format!(
                "[fit]\nscenario = {:?}\noutput = \"cal.toml\"\n[fit.free]\nspeed_factor = [1, 2]\n\
                 [[fit.data]]\nfile = {file:?}\n",
                scenario.display().to_string()
            ),
        )
        .expect("write");
        let o = hilbench(&["fit", s(&fit), "-q"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(file) && err.contains(want), "{err}");
    }
}
