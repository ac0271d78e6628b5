//! Unit tests of the scenario schema.

use super::*;

const STEP: &str = r#"
name = "t"
plant = "servo"
duration_s = 15.0
trials = 3
[reference]
kind = "step"
t_s = 1.0
from = 0.0
to = 90.0
"#;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(text, "test.toml", Path::new("."))
}

#[test]
fn named_references_become_harness_signals_and_foreign_tables_are_kept_for_their_owners() {
    let s = parse(&format!(
        "{STEP}\n[references.ps_setpoint_deg]\nkind = \"constant\"\nvalue = -90.0\n\
         [panel]\nspeed_deg_per_min = 750\nrun_s = 2.0\n[table]\nid = 3\n"
    ))
    .expect("valid");
    let names: Vec<&str> = s.harness_signals.iter().map(|(n, _)| n.as_str()).collect();
    // The rig turns its `[panel]` into signals when it sets the scenario up; core only keeps it.
    assert_eq!(names, ["ps_setpoint_deg"]);
    assert_eq!(s.harness_signals[0].1.value(5.0), -90.0);
    let keys: Vec<&str> = s.sections.keys().map(String::as_str).collect();
    assert_eq!(keys, ["panel", "table"]);
    assert_eq!(
        s.sections["panel"].get("speed_deg_per_min"),
        Some(&toml::Value::Integer(750))
    );
    assert_eq!(parse(STEP).expect("valid").sections.len(), 0);
}

/// Every name in the lists the messages give is one core reads (a table core defines never
/// ends up among the sections), and a plain unknown key is an error naming it, its line and
/// the nearest field.
#[test]
fn core_s_own_tables_never_become_sections_and_unknown_keys_are_refused() {
    for name in TOP_LEVEL_TABLES {
        // An empty table may be refused (`[reference]` needs its kind); it is never kept.
        if let Ok(s) = parse(&format!("{STEP}\n[{name}]\n")) {
            assert!(!s.sections.contains_key(*name), "{name}");
        }
    }
    for name in TOP_LEVEL_FIELDS {
        // The field given as an array (a type core refuses) instead of as the file gives it.
        let body: String = STEP
            .lines()
            .filter(|l| !l.starts_with(&format!("{name} =")))
            .map(|l| format!("{l}\n"))
            .collect();
        let e = parse(&format!("{name} = [1]\n{body}")).expect_err(name);
        assert!(!e.to_string().contains("unknown field"), "{name}: {e}");
    }
    let e = parse(&STEP.replace("trials = 3", "trails = 3")).expect_err("misspelt");
    let m = e.to_string();
    assert!(
        m.starts_with("test.toml: line 5: unknown field `trails`") && m.contains("\"trials\"?"),
        "{m}"
    );
}

#[test]
fn a_bad_named_reference_or_channel_names_its_field() {
    let e = parse(&format!(
        "{STEP}\n[references.ps]\nkind = \"sine\"\noffset = 0.0\namplitude = 1.0\n\
         freq_hz = -1.0\nt0_s = 0.0\n"
    ))
    .expect_err("negative frequency");
    assert!(e.to_string().contains("references.ps.freq_hz"), "{e}");
    // Whether anything sends a named reference is the run's to say, once it knows the rig's
    // signals; a name that cannot be a signal is refused here.
    let e = parse(&format!(
        "{STEP}\n[[grading.channels]]\nname = \"fe\"\nreference = \"no pe\"\nprobe = \"x\"\n"
    ))
    .expect_err("not a signal name");
    let m = e.to_string();
    assert!(
        m.contains("grading.channels[0].reference") && m.contains("a DBC signal name"),
        "{m}"
    );
    let e = parse(&format!(
        "{STEP}\n[[grading.channels]]\nname = \"fe\"\nreference = \"setpoint_deg\"\n\
         target = 1.0\nprobe = \"x\"\n"
    ))
    .expect_err("both");
    assert!(e.to_string().contains("exactly one of"), "{e}");
    let ok = parse(&format!(
        "{STEP}\n[[grading.channels]]\nname = \"triceps_load_lb\"\ntarget = 8.0\n\
         probe = \"x\"\nfrom_s = 5.0\n[grading.channels.pass]\nmax_error_sd = 1.0\n"
    ))
    .expect("valid");
    let c = &ok.grading.channels[0];
    assert_eq!(c.reference, ChannelReference::Target(8.0));
    assert_eq!(c.from_s, 5.0);
    assert_eq!(c.pass.max_error_sd, Some(1.0));
}

#[test]
fn pass_variation_is_parsed_and_bounded_below_the_period() {
    let with = |v: &str| parse(&format!("{STEP}\n[loop_period]\nperiod_s = 0.04\n{v}\n"));
    let s = with("pass_variation = { kind = \"uniform\", max_s = 0.005 }").expect("valid");
    assert_eq!(
        s.pass_variation,
        Some(PassVariation::Uniform { max_s: 0.005 })
    );
    assert_eq!(parse(STEP).expect("valid").pass_variation, None);
    let s = with("[loop_period.pass_variation]\nkind = \"normal\"\nsd_s = 0.003").expect("valid");
    assert_eq!(
        s.pass_variation,
        Some(PassVariation::Normal { sd_s: 0.003 })
    );
    for bad in [
        "pass_variation = { kind = \"uniform\", max_s = 0.04 }",
        "pass_variation = { kind = \"uniform\", max_s = -0.001 }",
        "pass_variation = { kind = \"uniform\", max_s = nan }",
        "pass_variation = { kind = \"normal\", sd_s = 0.014 }",
    ] {
        let e = with(bad).expect_err(bad);
        assert!(e.to_string().contains("loop_period.pass_variation."), "{e}");
    }
    let e = with("pass_variation = { kind = \"uniform\", max = 0.001 }").expect_err("unknown");
    assert!(e.to_string().contains("max"), "{e}");
}

#[test]
fn minimal_step_has_defaults() {
    let s = parse(STEP).expect("valid");
    assert_eq!(s.trials, 3);
    assert_eq!(s.bitrate, 500_000);
    assert_eq!(s.loop_period, SimTime::from_millis(5));
    assert_eq!(s.trace_period, SimTime::from_millis(5));
    assert_eq!(s.grading.band_frac, 0.05);
    assert_eq!(s.grading.signal, GradedSignal::Measured);
}

#[test]
fn unknown_field_is_named_with_its_line() {
    let e = parse(&format!("{STEP}\ncolour = 3\n")).expect_err("unknown field");
    let m = e.to_string();
    assert!(m.starts_with("test.toml:"), "{m}");
    assert!(m.contains("colour"), "{m}");
    assert!(m.contains("line"), "{m}");
}

#[test]
fn negative_trials_names_field_and_range() {
    let e = parse(&STEP.replace("trials = 3", "trials = -2")).expect_err("negative");
    let m = e.to_string();
    assert!(m.contains("`trials`") && m.contains("1..=100000"), "{m}");
}

#[test]
fn nan_threshold_and_bad_band_are_refused() {
    let e = parse(&format!("{STEP}\n[grading]\nband_pct = nan\n")).expect_err("nan");
    assert!(e.to_string().contains("grading.band_pct"), "{e}");
    let e = parse(&format!(
        "{STEP}\n[grading.pass]\nmax_overshoot_pct = -1.0\n"
    ))
    .expect_err("neg");
    assert!(
        e.to_string().contains("grading.pass.max_overshoot_pct"),
        "{e}"
    );
}

#[test]
fn missing_trace_file_names_both_files() {
    let text = STEP.replace(
        "kind = \"step\"\nt_s = 1.0\nfrom = 0.0\nto = 90.0",
        "kind = \"trace\"\nfile = \"nope.csv\"",
    );
    let e = parse(&text).expect_err("missing");
    let m = e.to_string();
    assert!(m.contains("nope.csv") && m.contains("test.toml"), "{m}");
}

#[test]
fn sweep_sorts_frequencies_and_needs_no_duration() {
    let text = r#"
name = "sweep"
plant = "servo"
[reference]
kind = "sweep"
offset = 45.0
amplitude = 5.0
frequencies_hz = [4.0, 1.0, 2.0]
settle_cycles = 2
measure_cycles = 4
"#;
    let s = parse(text).expect("valid");
    match s.reference {
        ReferencePlan::Sweep { frequencies_hz, .. } => {
            assert_eq!(frequencies_hz, [1.0, 2.0, 4.0])
        }
        other => panic!("expected a sweep, got {other:?}"),
    }
}

#[test]
fn a_calibration_gives_plant_params_and_the_pass_variation_under_the_scenario_s_own() {
    let cal = "[plant_params]\nspeed_factor = 2.5\n[loop_period]\n\
               pass_variation = { kind = \"uniform\", max_s = 0.0015 }\n";
    let with = |text: &str, cal: &'static str| {
        let read = move |rel: &str| {
            let p = PathBuf::from(rel);
            if rel == "c.cal.toml" {
                (p, Ok(cal.to_string()))
            } else {
                (p, Err(std::io::Error::from(std::io::ErrorKind::NotFound)))
            }
        };
        Scenario::from_toml_with(text, "t.toml", &read)
    };
    let base = format!("calibration = \"c.cal.toml\"\n{STEP}");
    let s = with(&base, cal).expect("valid");
    assert_eq!(s.plant_params["speed_factor"].as_float(), Some(2.5));
    assert_eq!(
        s.pass_variation,
        Some(PassVariation::Uniform { max_s: 0.0015 })
    );
    // The scenario's own settings win over the calibration's.
    let own = format!(
        "{base}[plant_params]\nspeed_factor = 1.0\n[loop_period]\n\
         pass_variation = {{ kind = \"normal\", sd_s = 0.0001 }}\n"
    );
    let s = with(&own, cal).expect("valid");
    assert_eq!(s.plant_params["speed_factor"].as_float(), Some(1.0));
    assert_eq!(
        s.pass_variation,
        Some(PassVariation::Normal { sd_s: 0.0001 })
    );
    // A calibration's [loop_period] holds the pass variation only, and is checked like the
    // scenario's own (here: more than the 5 ms default period).
    let e = with(&base, "[plant_params]\n[loop_period]\nperiod_s = 0.01\n").expect_err("period");
    assert!(
        e.to_string().contains("c.cal.toml") && e.to_string().contains("pass_variation"),
        "{e}"
    );
    let e = with(
        &base,
        "[loop_period]\npass_variation = { kind = \"uniform\", max_s = 0.006 }\n",
    )
    .expect_err("too long");
    assert!(
        e.to_string().contains("loop_period.pass_variation.max_s"),
        "{e}"
    );
}
