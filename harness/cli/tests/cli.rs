//! The `hilbench` binary as a user meets it: exit codes, files written, and errors that name
//! the file, the field and the allowed range without a panic.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Command;

const STEP: &str = r#"
name = "t"
plant = "servo"
duration_s = 3.0
trials = 1
[reference]
kind = "step"
t_s = 1.0
from = 0.0
to = 90.0
[[dut.gains]]
kp = 2.0
ki = 0.5
"#;

/// Writes `text` as a scenario and runs `hilbench run` on it; returns (exit code, stderr).
fn run_text(name: &str, text: &str) -> (Option<i32>, String, PathBuf) {
    let dir = scratch(name);
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).expect("write scenario");
    let out = hilbench(&["run", "-q", path.to_str().expect("utf-8 path")]);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        path,
    )
}

fn assert_clean_error(code: Option<i32>, stderr: &str, needles: &[&str]) {
    assert_eq!(code, Some(1), "exit code; stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks `{n}`: {stderr}");
    }
}

#[test]
fn unknown_field_names_file_field_and_line() {
    let (code, err, path) = run_text(
        "unknown",
        &STEP.replace("trials = 1", "trials = 1\nspeed = 3"),
    );
    assert_clean_error(
        code,
        &err,
        &[
            path.to_str().expect("utf-8"),
            "unknown field `speed`",
            "line",
        ],
    );
}

#[test]
fn unknown_gain_field_names_the_gain_set_and_the_accepted_fields() {
    let (code, err, _) = run_text("unknown-gain", &format!("{STEP}kd = 3\n"));
    assert_clean_error(
        code,
        &err,
        &["dut.gains[0]", "unknown field `kd`", "`kp` or `ki`"],
    );
    assert_eq!(err.matches("unknown field").count(), 1, "said once: {err}");
}

#[test]
fn nan_gain_names_the_gain_and_range() {
    let (code, err, _) = run_text("nan", &STEP.replace("kp = 2.0", "kp = nan"));
    assert_clean_error(code, &err, &["dut.gains[0].kp", "NaN", "0..=1000"]);
}

#[test]
fn zero_bit_adc_names_the_parameter_and_range() {
    let (code, err, _) = run_text("adc", &format!("{STEP}\n[plant_params]\nadc_bits = 0\n"));
    assert_clean_error(code, &err, &["plant_params.adc_bits", "1..=24"]);
}

#[test]
fn negative_trial_count_names_the_field_and_range() {
    let (code, err, _) = run_text("trials", &STEP.replace("trials = 1", "trials = -3"));
    assert_clean_error(code, &err, &["`trials`", "-3", "1..=100000"]);
}

#[test]
fn missing_file_is_named() {
    let out = hilbench(&["run", "-q", "no/such/scenario.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_clean_error(
        out.status.code(),
        &err,
        &["no/such/scenario.toml", "cannot read"],
    );
}

#[test]
fn a_dbc_without_the_controllers_messages_is_refused_before_running() {
    let dir = scratch("dbc");
    std::fs::write(dir.join("bad.dbc"), "VERSION \"\"\nBU_: PLANT DUT\nBO_ 32 Other: 2 DUT\n SG_ servo_write : 0|16@1- (0.01,0) [-90|90] \"\" PLANT\n").expect("write dbc");
    let (code, err, _) = run_text(
        "dbc-run",
        &format!(
            "{STEP}\n[bus]\ndbc = \"{}\"\n",
            dir.join("bad.dbc").display()
        ),
    );
    assert_clean_error(code, &err, &["bad.dbc", "ServoFeedback"]);
}

#[test]
fn usage_errors_exit_2() {
    let out = hilbench(&["run", "--trials"]);
    assert_eq!(out.status.code(), Some(2));
    // A flag that does not apply is refused, not ignored: serve's controller is its client.
    let out = hilbench(&["serve", "--dut", "exec:true"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--dut exec:true does not apply"), "{err}");
    // --spin-us is for --realtime.
    let out = hilbench(&["run", "--spin-us", "10"]);
    assert_eq!(out.status.code(), Some(2));
    // Flags of another controller than the one chosen would be ignored: refused instead.
    for (args, says) in [
        (
            &["run", "--lockstep-timeout-ms", "10"][..],
            "--lockstep-timeout-ms bounds",
        ),
        (
            &["run", "--channel", "can1"],
            "--channel is for the socketcand server",
        ),
        (
            &["run", "--connect-timeout-s", "5", "--dut", "exec:true"],
            "--connect-timeout-s is for",
        ),
    ] {
        let out = hilbench(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn a_passing_run_exits_0_and_writes_what_was_asked() {
    let dir = scratch("outputs");
    let scenario = dir.join("s.toml");
    std::fs::write(
        &scenario,
        STEP.replace(
            "[[dut.gains]]\nkp = 2.0\nki = 0.5\n",
            "[[dut.gains]]\nkp = 2.0\nki = 0.2\n",
        ),
    )
    .expect("write");
    let json = dir.join("r.json");
    let csv = dir.join("r.csv");
    let md = dir.join("r.md");
    let trace = dir.join("trace");
    let out = hilbench(&[
        "run",
        "-q",
        scenario.to_str().expect("utf-8"),
        "--json",
        json.to_str().expect("utf-8"),
        "--csv",
        csv.to_str().expect("utf-8"),
        "--markdown",
        md.to_str().expect("utf-8"),
        "--trace",
        trace.to_str().expect("utf-8"),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("PASS"), "{stdout}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json written"))
            .expect("valid json");
    assert_eq!(r["passed"], true);
    assert_eq!(r["cases"][0]["label"], "Kp=2 Ki=0.2");
    assert!(std::fs::read_to_string(&csv)
        .expect("csv")
        .starts_with("scenario,case,params,metric,mean,sd,n,missing,unit,published_mean,published_sd,published\n"));
    assert!(std::fs::read_to_string(&md)
        .expect("md")
        .contains("| Rise time | (s) |"));
    let files: Vec<_> = std::fs::read_dir(&trace).expect("trace dir").collect();
    assert_eq!(files.len(), 1);
    let text =
        std::fs::read_to_string(files[0].as_ref().expect("entry").path()).expect("trace csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t_s,reference,shaft_angle_deg,shaft_speed_dps,pot_angle_deg,measured_angle_deg,servo_write,drive,bus_load_pct"));
    // 3 s at 5 ms: samples at 0, 5, …, 3000 ms.
    assert_eq!(lines.count(), 601);
}

#[test]
fn the_unstable_scenario_exits_3_naming_the_oscillation() {
    let out = hilbench(&[
        "run",
        "-q",
        "scenarios/servo/unstable_kp6.toml",
        "--trials",
        "1",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("FAIL") && stdout.contains("oscillat"),
        "{stdout}"
    );
}

/// Issue 13 (002's CPM): section 4.1.1's test move with Table 4's gains trips the following-error
/// limit under every loading condition (positive and negative errors among them) and each trip
/// fails the run; a tuned run, its knee graded from the first commanded angle (not against a 0°
/// while idle and homing), passes.
#[test]
fn cpm_following_error_trips_fail_the_run_and_a_tuned_run_passes() {
    let out = hilbench(&["run", "-q", "scenarios/cpm/test_move_autotune.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert_eq!(
        text.matches("following_error_trip.max_abs_error <= 0 violated")
            .count(),
        5,
        "{text}"
    );
    // The fault code reads as cpm.dbc names it (`VAL_ 48 report_fault_code … 1
    // "following_error"`), not as a mean of codes.
    // Every block's row (the table prints four cases a block).
    let fault_row = |text: &str| {
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("fault_code: worst value"))
            .collect();
        (!rows.is_empty()).then(|| rows.join("\n"))
    };
    let row = fault_row(&text).unwrap_or_else(|| panic!("a fault_code row: {text}"));
    assert_eq!(row.matches("following_error").count(), 5, "{row}");
    assert!(!text.contains("fault_code: mean error"), "{text}");
    let out = hilbench(&["run", "-q", "scenarios/cpm/tuned_750.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("PASS: all 5 case(s)"), "{text}");
    let row = fault_row(&text).unwrap_or_else(|| panic!("a fault_code row: {text}"));
    assert_eq!(row.matches(" none").count(), 5, "{row}");
}

#[test]
fn validate_checks_every_shipped_scenario() {
    let out = hilbench(&["validate", "scenarios"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.lines().filter(|l| l.starts_with("ok")).count() >= 5,
        "{stdout}"
    );
}

#[test]
fn the_default_run_needs_nothing_from_the_working_directory() {
    let dir = scratch("elsewhere");
    let out = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "-q", "--trials", "1"])
        .current_dir(&dir)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    // Exit 3: on the calibrated servo the thesis's overshoot goal still fails at P = 2, I = 0.8.
    assert_eq!(
        out.status.code(),
        Some(3),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("003 Table 8") && stdout.contains("Kp=2 Ki=0.8"),
        "{stdout}"
    );
}

/// Determinism across processes, not only within one: two invocations print the same JSON.
#[test]
fn two_processes_print_identical_results() {
    let args = [
        "run",
        "-q",
        "scenarios/servo/triangle.toml",
        "--trials",
        "2",
        "--json",
        "-",
    ];
    let (a, b) = (hilbench(&args), hilbench(&args));
    // Graded (0 or 3; the calibrated servo misses Table 10's error goal), not an error.
    assert!(matches!(a.status.code(), Some(0 | 3)), "{:?}", a.status);
    assert!(!a.stdout.is_empty());
    assert_eq!(a.stdout, b.stdout);
}

/// The same scenario and seed record the same file, byte for byte, in two processes: as
/// protobuf and as JSON.
#[test]
fn two_processes_record_identical_files() {
    let dir = scratch("record-determinism");
    for format in ["protobuf", "json"] {
        let files: Vec<Vec<u8>> = ["a", "b"]
            .iter()
            .map(|k| {
                let path = dir.join(format!("{format}_{k}.mcap"));
                let out = hilbench(&[
                    "run",
                    "-q",
                    "scenarios/servo/step.toml",
                    "--case",
                    "0",
                    "--trials",
                    "2",
                    "--record",
                    path.to_str().expect("utf-8"),
                    "--record-format",
                    format,
                ]);
                assert!(matches!(out.status.code(), Some(0 | 3)), "{out:?}");
                std::fs::read(&path).expect("the recording")
            })
            .collect();
        assert!(files[0].len() > 100_000, "{format}: two trials recorded");
        assert!(files[0] == files[1], "{format}: the two recordings differ");
    }
}

/// Runs `tests/data/check_recording.py`, or returns `None` when Python checks are skipped.
fn check_recording(args: &[&Path]) -> Option<String> {
    if std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("SKIP: HILBENCH_SKIP_PYTHON=1");
        return None;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/check_recording.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .expect("python3 runs (install it, then pip install -r tests/requirements.txt)");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(
        out.status.success(),
        "check_recording.py failed (missing packages? pip install -r tests/requirements.txt):\n{stdout}{stderr}"
    );
    Some(stdout.into_owned())
}

/// cantools decodes the run's candump log with the repo's DBC, and every decoded value equals
/// the value the run itself recorded in its MCAP for that frame, as the published decoders
/// (mcap-protobuf-support; json for `--record-format json`) decode it; the python mcap reader
/// reads every channel.
#[test]
fn recordings_agree_with_cantools_and_the_mcap_reader() {
    let dir = scratch("record");
    let (mcap, log) = (dir.join("run.mcap"), dir.join("run.log"));
    let out = hilbench(&[
        "run",
        "-q",
        "scenarios/servo/triangle.toml",
        "--trials",
        "1",
        "--record",
        mcap.to_str().expect("utf-8"),
        "--candump",
        log.to_str().expect("utf-8"),
    ]);
    // Three gain sets, one trial each: make it one trial in all so the log is one bus (can0).
    // Graded (0 or 3; the calibrated servo misses Table 10's error goal), not an error.
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dut = scratch("record1");
    let (mcap1, log1) = (dut.join("run.mcap"), dut.join("run.log"));
    let single = dut.join("one.toml");
    let text = std::fs::read_to_string(repo().join("scenarios/servo/triangle.toml")).expect("read");
    let one_case = text.replace(
        "[[dut.gains]]\nkp = 1.2\nki = 0.2\n[[dut.gains]]\nkp = 1.5\nki = 0.5\n",
        "",
    );
    assert_ne!(
        one_case, text,
        "the triangle scenario's first two gain sets were removed"
    );
    std::fs::write(
        &single,
        one_case
            .replace(
                "data/003_table10.csv",
                &repo()
                    .join("scenarios/servo/data/003_table10.csv")
                    .display()
                    .to_string(),
            )
            .replace(
                "\"servo_003.cal.toml\"",
                &format!(
                    "{:?}",
                    repo()
                        .join("scenarios/servo/servo_003.cal.toml")
                        .display()
                        .to_string()
                ),
            ),
    )
    .expect("write");
    let out = hilbench(&[
        "run",
        "-q",
        single.to_str().expect("utf-8"),
        "--trials",
        "1",
        "--record",
        mcap1.to_str().expect("utf-8"),
        "--candump",
        log1.to_str().expect("utf-8"),
    ]);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The same run recorded as JSON.
    let mcap_json = dut.join("run_json.mcap");
    let out = hilbench(&[
        "run",
        "-q",
        single.to_str().expect("utf-8"),
        "--trials",
        "1",
        "--record",
        mcap_json.to_str().expect("utf-8"),
        "--record-format",
        "json",
    ]);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dbc = repo().join("scenarios/servo/servo.dbc");
    for (recording, encodings) in [
        (&mcap1, "ENCODINGS json protobuf"),
        (&mcap_json, "ENCODINGS json\n"),
    ] {
        if let Some(report) = check_recording(&[&dbc, recording, &log1]) {
            let matched: usize = report
                .lines()
                .find_map(|l| l.strip_prefix("MATCHED "))
                .and_then(|n| n.trim().parse().ok())
                .expect("a MATCHED line");
            // 23 s at 200 Hz × 3 messages plus 10 Hz heartbeats each way.
            assert!(matched > 13_000, "{report}");
            assert!(report.contains("INTERRUPTED false"), "{report}");
            assert!(report.contains(encodings), "{report}");
        }
    }
    if let Some(report) = check_recording(&[&dbc, &mcap]) {
        // 3 trials × (can, 5 messages, truth, reference, bus, result) + /run/result.
        assert!(report.contains("TOPICS 31"), "{report}");
    }
}

/// Ctrl-C mid-run: exit 130, the trial in progress ends, and the MCAP is finalised and readable,
/// with a run result that says it was interrupted.
#[test]
fn ctrl_c_leaves_a_readable_recording_and_exits_130() {
    let dir = scratch("sigint");
    let mcap = dir.join("run.mcap");
    let child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args([
            "run",
            "-q",
            "scenarios/servo/step.toml",
            "--trials",
            "100000",
            "--record",
        ])
        .arg(&mcap)
        .current_dir(repo())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    // Long enough to install the handler and start recording; the run would take minutes.
    std::thread::sleep(std::time::Duration::from_millis(700));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    let out = child.wait_with_output().expect("exits");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(130), "{stdout}");
    assert!(stdout.contains("INTERRUPTED"), "{stdout}");
    let dbc = repo().join("scenarios/servo/servo.dbc");
    if let Some(report) = check_recording(&[&dbc, &mcap]) {
        assert!(report.contains("INTERRUPTED true"), "{report}");
    }
}

/// An elbow scenario's text with its calibration named by absolute path, for a copy elsewhere.
fn with_elbow_calibration(text: String) -> String {
    let cal = repo().join("scenarios/elbow/elbow_000.cal.toml");
    assert!(text.contains("calibration = \"elbow_000.cal.toml\""));
    text.replace(
        "calibration = \"elbow_000.cal.toml\"",
        &format!("calibration = {:?}", cal.display().to_string()),
    )
}

/// issue 14: a misspelt `forbid_events` entry would never occur, so the obstacle run would pass
/// while the load cell overloads; a NaN channel limit would never fail. Both are refused, by
/// `validate` as by `run`, naming the file and field.
#[test]
fn misspelt_forbidden_events_and_nan_limits_are_refused() {
    let dir = scratch("forbid");
    let text = with_elbow_calibration(
        std::fs::read_to_string(repo().join("scenarios/elbow/obstacle.toml")).expect("read"),
    );
    assert!(
        text.contains("\"load_overload\""),
        "the obstacle scenario forbids overloads"
    );
    let bad = dir.join("typo.toml");
    std::fs::write(&bad, text.replace("\"load_overload\"", "\"load_overlaod\"")).expect("write");
    for cmd in ["validate", "run"] {
        let o = hilbench(&[cmd, s(&bad)]);
        // `validate` reports each file on stdout, `run` its error on stderr.
        let err =
            String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{cmd}: {err}");
        assert!(
            err.contains("typo.toml")
                && err.contains("forbid_events")
                && err.contains("did you mean \"load_overload\""),
            "{cmd}: {err}"
        );
    }
    let nan = dir.join("nan.toml");
    let t5 = with_elbow_calibration(
        std::fs::read_to_string(repo().join("scenarios/elbow/table5_ps_m90.toml")).expect("read"),
    );
    assert!(t5.contains("max_error_sd = 1.0"));
    std::fs::write(&nan, t5.replace("max_error_sd = 1.0", "max_error_sd = nan")).expect("write");
    let o = hilbench(&["validate", s(&nan)]);
    let err = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("pass.max_error_sd"), "{err}");
}

/// issue 14: `--trace DIR` named its files from the scenario's `name`, so `name = "../../x"`
/// wrote outside DIR. The name is sanitised as `search` sanitises reproducers.
#[test]
fn trace_files_stay_inside_the_trace_directory() {
    let dir = scratch("trace-escape");
    let traces = dir.join("a/b/traces");
    std::fs::create_dir_all(&traces).expect("dirs");
    let text = std::fs::read_to_string(repo().join("scenarios/servo/triangle.toml"))
        .expect("read")
        .replace("name = \"servo-triangle\"", "name = \"../../escaped\"")
        .replace(
            "\"servo_003.cal.toml\"",
            &format!(
                "{:?}",
                repo()
                    .join("scenarios/servo/servo_003.cal.toml")
                    .display()
                    .to_string()
            ),
        )
        .replace(
            "data/003_table10.csv",
            &repo()
                .join("scenarios/servo/data/003_table10.csv")
                .display()
                .to_string(),
        );
    let sc = dir.join("escape.toml");
    std::fs::write(&sc, text).expect("write");
    let o = hilbench(&["run", s(&sc), "--trials", "1", "-q", "--trace", s(&traces)]);
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let inside = std::fs::read_dir(&traces).expect("traces").count();
    assert_eq!(inside, 3, "one trace per case, all inside the directory");
    let outside: Vec<_> = std::fs::read_dir(dir.join("a"))
        .expect("a")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains("escaped"))
        .collect();
    assert!(outside.is_empty(), "{outside:?}");
    assert!(!dir.join("escaped_Kp_1.2_Ki_0.2_trial00.csv").exists());
}

/// issues 14 and 15: `validate` runs every check `run` runs before its first step. Each bad
/// scenario here used to pass `validate` and then be refused by `run` (or grade nothing); now
/// both refuse it, with the same message naming the file and the field.
#[test]
fn validate_refuses_what_run_refuses_before_the_first_step() {
    let dir = scratch("parity");
    let step = std::fs::read_to_string(repo().join("scenarios/servo/step_datasheet.toml"))
        .expect("read")
        .replace(
            "data/003_table8.csv",
            &repo()
                .join("scenarios/servo/data/003_table8.csv")
                .display()
                .to_string(),
        );
    assert!(step.contains("to = 90.0") && step.contains("t_s = 1.0"));
    // A DBC whose feedback signal is not the one the servo sends.
    let dbc = std::fs::read_to_string(repo().join("scenarios/servo/servo.dbc"))
        .expect("read")
        .replace("pot_adc_counts", "pot_counts");
    std::fs::write(dir.join("renamed.dbc"), dbc).expect("write");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "setpoint_450.toml",
            step.replace("to = 90.0", "to = 450.0"),
            vec!["setpoint_450.toml", "reference", "setpoint_deg", "450"],
        ),
        (
            "step_after_end.toml",
            step.replace("t_s = 1.0", "t_s = 20.0"),
            vec!["step_after_end.toml", "reference.t_s", "duration_s"],
        ),
        (
            "unknown_probe.toml",
            format!(
                "{step}\n[[grading.channels]]\nname = \"x\"\nreference = \"setpoint_deg\"\n\
                 probe = \"no_such_probe\"\n"
            ),
            vec!["unknown_probe.toml", "no_such_probe"],
        ),
        (
            "renamed_signal.toml",
            format!(
                "{step}
[bus]
dbc = \"renamed.dbc\"
"
            ),
            // The DBC is the file at fault, and it is named.
            vec!["renamed.dbc", "pot_adc_counts"],
        ),
    ];
    for (name, text, needles) in &cases {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("write");
        let v = hilbench(&["validate", s(&path)]);
        let r = hilbench(&["run", s(&path), "-q"]);
        let (vo, ro) = (
            String::from_utf8_lossy(&v.stdout).to_string() + &String::from_utf8_lossy(&v.stderr),
            String::from_utf8_lossy(&r.stdout).to_string() + &String::from_utf8_lossy(&r.stderr),
        );
        assert_eq!(v.status.code(), Some(1), "validate {name}: {vo}");
        assert_eq!(r.status.code(), Some(1), "run {name}: {ro}");
        for n in needles {
            assert!(
                vo.contains(n) && ro.contains(n),
                "{name}: `{n}` in\n{vo}\n{ro}"
            );
        }
    }
}

/// issue 14: outputs are checked before anything runs. Two flags naming one file, an output
/// that is the scenario itself, and a missing directory are refused with exit 1, and nothing is
/// written (the scenario is left as it was).
#[test]
fn outputs_that_collide_or_cannot_be_written_are_refused_before_the_run() {
    let dir = scratch("outputs");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, STEP).expect("write");
    let same = dir.join("x.out");
    for (args, needle) in [
        (
            vec!["--record", s(&same), "--candump", s(&same)],
            "--record and --candump name the same file",
        ),
        (vec!["--json", s(&sc)], "is the scenario"),
        (
            vec!["--json", "/nonexistent-hilbench-dir/r.json"],
            "does not exist",
        ),
    ] {
        let mut argv = vec!["run", s(&sc), "-q"];
        argv.extend(args);
        let o = hilbench(&argv);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{argv:?}: {err}");
        assert!(err.contains(needle), "{argv:?}: {err}");
    }
    assert!(!same.exists(), "nothing recorded");
    assert_eq!(std::fs::read_to_string(&sc).expect("read"), STEP);
    // The suite's outputs too.
    let o = hilbench(&["suite", s(&sc), "--json", s(&same), "--junit", s(&same)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--json and --junit"));
}

/// `hilbench run --json - | head`: the reader closes the pipe after a few bytes. The harness
/// neither panics ("failed printing to stdout") nor stops early: it exits with the run's own
/// verdict (3: the default scenario has failing cases) and writes its other outputs.
#[test]
fn a_reader_that_closes_stdout_early_does_not_crash_the_run() {
    use std::io::Read;
    let dir = scratch("epipe");
    let csv = dir.join("summary.csv");
    // The JSON of the default run (about 440 kB) is far bigger than a pipe's buffer: its write
    // is still going when the reader closes, so it meets the closed pipe (with `println!` this
    // panicked). A short report would fit the buffer whole and prove nothing.
    let args = ["run", "--json", "-", "--csv", s(&csv)];
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(args)
        .current_dir(repo())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("hilbench runs");
    let mut first = [0u8; 16];
    child
        .stdout
        .take()
        .expect("stdout piped")
        .read_exact(&mut first)
        .expect("some output");
    // The read end is dropped here, as `head -c 16` would close it.
    let out = child.wait_with_output().expect("hilbench ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(out.status.code(), Some(3), "{args:?}: {err}");
    assert!(csv.exists(), "{args:?}: the CSV is still written");
}

/// `-` is standard output for every text output of `run` and `suite`, not a file named `-`:
/// the output then has stdout to itself and the report goes to stderr. Two outputs on stdout,
/// or a recording there, are refused before anything runs.
#[test]
fn a_dash_is_standard_output_for_every_text_output() {
    let stderr = |o: &std::process::Output| String::from_utf8_lossy(&o.stderr).into_owned();
    let o = hilbench(&["run", "--trials", "1", "--markdown", "-"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let md = stdout(&o);
    assert!(md.starts_with("### servo-step"), "{md}");
    assert!(
        !md.contains("Trials passed   "),
        "the terminal table is not mixed in: {md}"
    );
    assert!(
        stderr(&o).contains("Trials passed"),
        "the table went to stderr"
    );
    let o = hilbench(&[
        "suite",
        "scenarios/servo",
        "--trials",
        "1",
        "--junit",
        "-",
        "-q",
    ]);
    let xml = stdout(&o);
    assert!(xml.starts_with("<?xml"), "{xml}");
    assert!(
        stderr(&o).contains("servo-step "),
        "the scenario lines went to stderr"
    );
    let o = hilbench(&[
        "suite",
        "scenarios/servo",
        "--trials",
        "1",
        "--json",
        "-",
        "-q",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("stdout is the JSON");
    assert!(v["runs"].as_array().is_some_and(|r| !r.is_empty()));
    assert!(!repo().join("-").exists(), "no file named -");
    for args in [
        &["run", "--json", "-", "--csv", "-"][..],
        &["run", "--record", "-"],
        &["run", "--candump", "-"],
        &["suite", "scenarios/servo", "--json", "-", "--markdown", "-"],
    ] {
        let o = hilbench(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("standard output"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(stdout(&o).is_empty(), "{args:?}: nothing ran");
    }
}

/// `--latex` on `run`, `suite` and `tables`: booktabs tables holding the Markdown's cells, and
/// an unwritable path refused before the run, naming the flag and the file.
#[test]
fn latex_tables_hold_the_markdown_cells_and_bad_paths_are_refused() {
    let dir = scratch("latex");
    let (md, tex) = (dir.join("r.md"), tex_path(&dir));
    let o = hilbench(&[
        "run",
        "-q",
        "--trials",
        "2",
        "--markdown",
        md.to_str().expect("utf-8"),
        "--latex",
        tex.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let md = std::fs::read_to_string(&md).expect("Markdown written");
    let tex = std::fs::read_to_string(&tex).expect("LaTeX written");
    assert_eq!(
        tex.matches("\\begin{tabular}").count(),
        md.matches("| metric | unit |").count(),
        "one tabular per Markdown table: {tex}"
    );
    assert_eq!(
        tex.matches("\\toprule").count(),
        tex.matches("\\bottomrule").count()
    );
    // The P = 2, I = 0.5 rise time cell, as Markdown prints it, is in the LaTeX too.
    let rise = md
        .lines()
        .find(|l| l.starts_with("| Rise time |"))
        .and_then(|l| l.split(" | ").nth(2))
        .expect("a rise time cell");
    assert!(
        tex.contains(&rise.replace('±', "\\ensuremath{\\pm}")),
        "{rise} in {tex}"
    );

    let suite_tex = dir.join("suite.tex");
    let o = hilbench(&[
        "suite",
        "scenarios/servo/step.toml",
        "-q",
        "--trials",
        "1",
        "--latex",
        suite_tex.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let suite_tex = std::fs::read_to_string(&suite_tex).expect("suite LaTeX");
    assert!(
        suite_tex.contains("scenario & cases passed & worst failing check \\\\"),
        "{suite_tex}"
    );

    let out = dir.join("tables");
    let o = hilbench(&[
        "tables",
        "scenarios/servo/step.toml",
        "-q",
        "--trials",
        "1",
        "--latex",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let card = std::fs::read_to_string(out.join("scorecard.tex")).expect("scorecard.tex");
    assert!(
        card.contains("\\begin{tabular}") && card.contains("\\bottomrule"),
        "{card}"
    );

    let o = hilbench(&["run", "-q", "--latex", "/nonexistent-dir/r.tex"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_clean_error(
        o.status.code(),
        &err,
        &["--latex", "/nonexistent-dir/r.tex"],
    );

    // Round trip through LaTeX itself: each file, `\input` into a document that loads only
    // booktabs, compiles without an error.
    let latex_files = [
        tex_path(&dir),
        dir.join("suite.tex"),
        out.join("scorecard.tex"),
    ];
    pdflatex_compiles(&dir, &latex_files);
}

fn tex_path(dir: &Path) -> PathBuf {
    dir.join("r.tex")
}

/// Compiles each file with pdflatex. Where pdflatex is missing the check is skipped, saying
/// so, unless HILBENCH_REQUIRE_LATEX=1 (`.ci/run` installs TeX Live and sets it).
fn pdflatex_compiles(dir: &Path, files: &[PathBuf]) {
    let found = Command::new("pdflatex").arg("--version").output().is_ok();
    if !found {
        assert!(
            std::env::var_os("HILBENCH_REQUIRE_LATEX").is_none(),
            "HILBENCH_REQUIRE_LATEX is set and pdflatex is not installed"
        );
        eprintln!("skipped: pdflatex not installed (Debian: texlive-latex-recommended)");
        return;
    }
    for (k, file) in files.iter().enumerate() {
        let doc = dir.join(format!("doc{k}.tex"));
        std::fs::write(
            &doc,
            format!(
                "\\documentclass{{article}}\n\\usepackage[T1]{{fontenc}}\n\\usepackage{{booktabs}}\n\\begin{{document}}\n\\input{{{}}}\n\\end{{document}}\n",
                file.display()
            ),
        )
        .expect("write the document");
        let o = Command::new("pdflatex")
            .args([
                "-interaction=nonstopmode",
                "-halt-on-error",
                "-no-shell-escape",
            ])
            .arg(&doc)
            .current_dir(dir)
            .output()
            .expect("pdflatex runs");
        assert!(
            o.status.success(),
            "{} does not compile:\n{}",
            file.display(),
            String::from_utf8_lossy(&o.stdout)
        );
    }
}

/// `--color`: ANSI colour on the verdict words only when asked (a test's pipe is not a
/// terminal, so `auto` is plain), on every subcommand, and a bad value is a usage error.
#[test]
fn color_is_plain_into_a_pipe_and_paints_verdicts_when_asked() {
    const GREEN_PASS: &str = "\x1b[1;32mPASS\x1b[0m";
    const RED_FAIL: &str = "\x1b[1;31mFAIL\x1b[0m";
    let o = hilbench(&["run", "-q", "--trials", "1"]);
    assert!(
        !stdout(&o).contains('\x1b'),
        "auto into a pipe: {}",
        stdout(&o)
    );
    let o = hilbench(&["run", "-q", "--trials", "1", "--color", "always"]);
    let text = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{text}");
    assert!(text.contains(&format!("{RED_FAIL}: ")), "{text:?}");
    // Only the verdict words: the table's own cells are untouched.
    assert_eq!(
        text.matches('\x1b').count(),
        2 * text.matches("FAIL").count()
    );
    let o = hilbench(&[
        "--color",
        "always",
        "run",
        "-q",
        "scenarios/cpm/tuned_750.toml",
    ]);
    assert!(stdout(&o).contains(GREEN_PASS), "{}", stdout(&o));
    let o = hilbench(&["run", "-q", "--trials", "1", "--color", "never"]);
    assert!(!stdout(&o).contains('\x1b'));
    let o = hilbench(&[
        "run",
        "-q",
        "--color",
        "always",
        "--latex",
        "/nonexistent-dir/x.tex",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("\x1b[1;31merror:\x1b[0m "), "{err:?}");
    let o = hilbench(&["run", "--color", "sometimes"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("auto") && err.contains("always") && err.contains("never"),
        "{err}"
    );
}

/// `--case` takes an index or a label on `run`, `search` and `replay` alike, and a miss lists
/// every case with its index.
#[test]
fn case_takes_an_index_or_a_label_on_every_subcommand() {
    let dir = scratch("case-sel");
    let json = |name: &str| dir.join(name);
    let by_index = json("index.json");
    let by_label = json("label.json");
    for (sel, out) in [("8", &by_index), ("Kp=2 Ki=0.2", &by_label)] {
        let o = hilbench(&[
            "run",
            "-q",
            "--trials",
            "1",
            "--case",
            sel,
            "--json",
            out.to_str().expect("utf-8"),
        ]);
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let a: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&by_index).expect("json")).expect("JSON");
    let b: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&by_label).expect("json")).expect("JSON");
    assert_eq!(a["cases"][0]["label"], "Kp=2 Ki=0.2", "case 8 of step.toml");
    assert_eq!(
        a["cases"], b["cases"],
        "the same case by index and by label"
    );

    let o = hilbench(&["run", "-q", "--case", "Kp=9"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_clean_error(
        o.status.code(),
        &err,
        &["--case \"Kp=9\"", "0 \"Kp=2 Ki=0.5\"", "11 \""],
    );
    let o = hilbench(&["run", "-q", "--case", "12"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_clean_error(o.status.code(), &err, &["--case 12", "0..=11"]);

    // search: the index picks the same case as the label.
    for sel in ["1", "Kp=1.5 Ki=0.5"] {
        let o = hilbench(&[
            "search",
            "scenarios/servo/step.toml",
            "--cases",
            "1",
            "--case",
            sel,
            "--out",
            dir.to_str().expect("utf-8"),
        ]);
        let text = format!("{}{}", stdout(&o), String::from_utf8_lossy(&o.stderr));
        assert!(text.contains("Kp=1.5 Ki=0.5"), "--case {sel}: {text}");
    }

    // replay: the recording's cases in recorded order.
    let mcap = dir.join("two.mcap");
    let o = hilbench(&[
        "run",
        "-q",
        "--trials",
        "1",
        "--case",
        "3",
        "--record",
        mcap.to_str().expect("utf-8"),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)));
    let o = hilbench(&["replay", mcap.to_str().expect("utf-8"), "--case", "0"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout(&o).contains("identical"), "{}", stdout(&o));
    let o = hilbench(&["replay", mcap.to_str().expect("utf-8"), "--case", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_clean_error(o.status.code(), &err, &["--case 1", "0 \""]);
}

/// `suite --csv`: every scenario's summary rows under one header, the same rows `run --csv`
/// writes for each.
#[test]
fn suite_csv_holds_each_runs_summary_under_one_header() {
    let dir = scratch("suite-csv");
    let suite_csv = dir.join("suite.csv");
    let o = hilbench(&[
        "suite",
        "scenarios/servo/step.toml",
        "scenarios/servo/triangle.toml",
        "-q",
        "--trials",
        "1",
        "--csv",
        suite_csv.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let suite = std::fs::read_to_string(&suite_csv).expect("suite CSV");
    assert_eq!(
        suite.matches("scenario,case,params,metric").count(),
        1,
        "{suite}"
    );
    let mut expected = String::new();
    for (k, sc) in ["scenarios/servo/step.toml", "scenarios/servo/triangle.toml"]
        .iter()
        .enumerate()
    {
        let one = dir.join(format!("{k}.csv"));
        let o = hilbench(&[
            "run",
            sc,
            "-q",
            "--trials",
            "1",
            "--csv",
            one.to_str().expect("utf-8"),
        ]);
        assert!(matches!(o.status.code(), Some(0 | 3)));
        let text = std::fs::read_to_string(&one).expect("run CSV");
        expected.push_str(if k == 0 {
            &text
        } else {
            text.split_once('\n').map_or("", |(_, rows)| rows)
        });
    }
    assert_eq!(suite, expected);
}

/// `run -v`: every trial on its own line, with the seed the JSON gives it and its failed checks.
#[test]
fn verbose_run_lists_every_trial_with_its_seed_and_failed_checks() {
    let o = hilbench(&[
        "run", "-q", "-v", "--trials", "2", "--case", "4", "--json", "-",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    let report = String::from_utf8_lossy(&o.stderr);
    let trials = report.split("trials:\n").nth(1).expect("a trials section");
    for t in v["cases"][0]["trials"].as_array().expect("trials") {
        let seed = t["seed"].as_str().expect("a seed string");
        let verdict = if t["passed"] == true { "PASS" } else { "FAIL" };
        let head = format!(
            "  Kp=2 Ki=0.8, trial {} (seed {seed}): {verdict}",
            t["trial"]
        );
        assert!(trials.contains(&head), "{head} in {trials}");
        for k in t["checks"].as_array().expect("checks") {
            if k["passed"] == false {
                let metric = k["metric"].as_str().expect("metric");
                assert!(
                    trials.contains(&format!("      {metric} ")),
                    "{metric}: {trials}"
                );
            }
        }
    }
    let o = hilbench(&["run", "-q", "--trials", "1", "--case", "4"]);
    assert!(!stdout(&o).contains("trials:\n"), "only with -v");
}

/// A precision limit with one trial a case: the report says why its check cannot pass, and
/// the check still fails (a run of one trial is not graded more leniently).
#[test]
fn one_trial_runs_say_why_a_precision_limit_cannot_pass() {
    let sc = repo().join("scenarios/elbow/table5_ps_m60.toml");
    let o = hilbench(&["run", s(&sc), "-q", "--trials", "1"]);
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
    let out = stdout(&o);
    assert!(
        out.contains(
            "note: 1 trial per case: the precision across trials needs at least 2, so \
             ps_displacement_deg.precision cannot pass (run with --trials 2 or more)"
        ),
        "{out}"
    );
    assert!(
        out.contains("ps_displacement_deg.precision <= 1 violated: not reached"),
        "{out}"
    );
    // The servo step has no precision limit: no note.
    let o = hilbench(&["run", "-q", "--trials", "1", "--case", "4"]);
    assert!(!stdout(&o).contains("note: "), "{}", stdout(&o));
}
