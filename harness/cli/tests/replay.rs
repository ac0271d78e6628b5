//! `hilbench replay` as a user meets it: a run recorded with `hilbench run --record`, replayed
//! against the same controller (identical, on every rig), against changed gains or controller
//! parameters (a divergence), against an external controller (`--dut`), on the wrong wake-up
//! schedule (a divergence), and against files that are not recordings.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Output;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A 3 s step at t = 1 s, two gain sets. The controller wakes at a phase of 0 with up to 2 ms
/// of latency, so about one wake-up in ten comes before that period's feedback frame has
/// completed: which frames a wake-up gets depends on the jittered schedule. No sensor spikes, so
/// before the step the controller's error is exactly zero and its P gain does not matter.
const SCENARIO: &str = r#"
name = "replay-check"
plant = "servo"
duration_s = 3.0
trials = 4
seed = 11
[reference]
kind = "step"
t_s = 1.0
from = 0.0
to = 90.0
[[dut.gains]]
kp = 2.0
ki = 0.5
[[dut.gains]]
kp = 1.0
ki = 0.2
[loop_period]
phase_s = 0.0
jitter = { kind = "uniform", max_s = 0.002 }
[plant_params]
spike_probability = 0.0
"#;

const CASES: [&str; 2] = ["Kp=2 Ki=0.5", "Kp=1 Ki=0.2"];

/// `hilbench run -q SCENARIO --trials 1 --record MCAP EXTRA…`: the run may fail its grading
/// (exit 3), which is still a recording, but nothing else.
fn run_recorded(scenario: &Path, mcap: &Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        "-q",
        s(scenario),
        "--trials",
        "1",
        "--record",
        s(mcap),
    ];
    args.extend_from_slice(extra);
    let out = hilbench(&args);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "run failed: {}",
        text(&out.stderr)
    );
}

/// Records SCENARIO (one trial per gain set) as MCAP and candump; returns (scenario, mcap, log).
fn record(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = scratch(name);
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, SCENARIO).expect("write scenario");
    let mcap = dir.join("run.mcap");
    let log = dir.join("run.log");
    run_recorded(&scenario, &mcap, &["--candump", s(&log)]);
    assert!(mcap.is_file() && log.is_file(), "recordings written");
    (scenario, mcap, log)
}

/// ServoCommand frames (id 0x020, sent only by the controller) per candump interface, in the
/// order the interfaces appear (`c0t0` is the first case's trial 0, `c1t0` the second's).
fn recorded_commands(log: &Path) -> Vec<(String, usize)> {
    let mut counts: Vec<(String, usize)> = Vec::new();
    for line in std::fs::read_to_string(log).expect("read log").lines() {
        let mut parts = line.split_whitespace();
        let (_, iface, frame) = (parts.next(), parts.next(), parts.next());
        let (Some(iface), Some(frame)) = (iface, frame) else {
            panic!("candump line {line:?}");
        };
        let i = match counts.iter().position(|(n, _)| n == iface) {
            Some(i) => i,
            None => {
                counts.push((iface.to_string(), 0));
                counts.len() - 1
            }
        };
        if frame.starts_with("020#") {
            counts[i].1 += 1;
        }
    }
    counts
}

/// The line of stdout for case `case` trial `k`.
fn line_of<'a>(stdout: &'a str, case: &str, k: u32) -> &'a str {
    let prefix = format!("{case} trial {k}");
    stdout
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no line for {prefix}: {stdout}"))
}

/// `N` of `…: N commands compared…`.
fn compared(line: &str) -> usize {
    let after = line.split(": ").nth(1).expect("a colon");
    after
        .split(' ')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {line:?}"))
}

/// `X` of `first divergence at X s`.
fn divergence_time(line: &str) -> f64 {
    let (_, rest) = line
        .split_once("first divergence at ")
        .unwrap_or_else(|| panic!("no divergence in {line:?}"));
    rest.split(' ')
        .next()
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no time in {line:?}"))
}

#[test]
fn the_recorded_controller_replays_identically() {
    let (_, mcap, log) = record("identical");
    let out = hilbench(&["replay", s(&mcap)]);
    let stdout = text(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stdout: {stdout}\nstderr: {}",
        text(&out.stderr)
    );
    let counts = recorded_commands(&log);
    assert_eq!(counts.len(), 2, "two trials on the bus: {counts:?}");
    assert_eq!(stdout.lines().count(), 2, "one line per trial: {stdout}");
    for (case, (iface, n)) in CASES.iter().zip(&counts) {
        let line = line_of(&stdout, case, 0);
        assert!(line.ends_with("identical"), "{line}");
        assert!(*n > 500, "{iface}: {n} commands on the bus");
        assert_eq!(
            compared(line),
            *n,
            "{line} vs {n} ServoCommand frames on {iface}"
        );
    }

    // One case and trial.
    let out = hilbench(&["replay", s(&mcap), "--case", CASES[1], "--trial", "0"]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    assert!(line_of(&stdout, CASES[1], 0).ends_with("identical"));
}

#[test]
fn a_changed_gain_diverges_at_the_step() {
    let (_, mcap, _) = record("kp3");
    let out = hilbench(&["replay", s(&mcap), "--kp", "3"]);
    let stdout = text(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(3),
        "stdout: {stdout}\nstderr: {}",
        text(&out.stderr)
    );
    for case in CASES {
        let line = line_of(&stdout, case, 0);
        assert!(line.contains("ServoCommand.servo_write"), "{line}");
        assert!(line.contains("max |difference|"), "{line}");
        let t = divergence_time(line);
        // Before the step the error is zero, so P does not matter; at the step it does.
        assert!((1.0..=1.1).contains(&t), "diverged at {t} s: {line}");
    }
    // A gain change within the tolerance is not a divergence.
    let out = hilbench(&[
        "replay",
        s(&mcap),
        "--case",
        CASES[0],
        "--kp",
        "2",
        "--tolerance",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stdout));
}

#[test]
fn the_wrong_schedule_diverges() {
    // The same scenario without the jitter: the controller wakes on the nominal grid, before
    // each period's feedback, so it runs one sample late and the replay must notice.
    let (scenario, mcap, _) = record("schedule");
    let steady = scenario.with_file_name("steady.toml");
    let no_jitter: String = SCENARIO
        .lines()
        .filter(|l| !l.starts_with("jitter"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&steady, no_jitter).expect("write scenario");
    let out = hilbench(&["replay", s(&mcap), "--scenario", s(&steady)]);
    let stdout = text(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(3),
        "stdout: {stdout}\nstderr: {}",
        text(&out.stderr)
    );
    assert!(stdout.contains("first divergence at"), "{stdout}");
    // With the scenario as recorded it is identical again.
    let out = hilbench(&["replay", s(&mcap), "--scenario", s(&scenario)]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stdout));
}

fn assert_clean_error(out: &Output, needles: &[&str]) {
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "exit code; stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks `{n}`: {stderr}");
    }
}

#[test]
fn files_that_are_not_recordings_and_unknown_cases_are_errors() {
    let (scenario, mcap, _) = record("errors");
    let missing = mcap.with_file_name("nothing-here.mcap");
    assert_clean_error(
        &hilbench(&["replay", s(&missing)]),
        &[s(&missing), "cannot read"],
    );
    assert_clean_error(
        &hilbench(&["replay", s(&scenario)]),
        &[s(&scenario), "not an MCAP file"],
    );
    assert_clean_error(
        &hilbench(&["replay", s(&mcap), "--case", "nosuch"]),
        &[
            s(&mcap),
            "nosuch",
            "\"Kp=2 Ki=0.5\" (trial 0)",
            "\"Kp=1 Ki=0.2\" (trial 0)",
        ],
    );
    assert_clean_error(
        &hilbench(&["replay", s(&mcap), "--trial", "7"]),
        &["trial 7", "\"Kp=2 Ki=0.5\" (trial 0)"],
    );
    assert_clean_error(
        &hilbench(&["replay", s(&mcap), "--kp", "2000"]),
        &["--kp 2000", "0..=1000"],
    );
}

/// A recording made with `--record-format json`, and one made before recordings were protobuf
/// (the fuzz corpus's JSON seed, `tests/fuzz_corpus/mcap/short_step.mcap`), replay as the
/// protobuf recording does: every frame read, the same commands compared.
#[test]
fn json_recordings_replay_too() {
    let (scenario, mcap, _) = record("json-proto");
    let json = mcap.with_file_name("run_json.mcap");
    let out = hilbench(&[
        "run",
        "-q",
        s(&scenario),
        "--trials",
        "1",
        "--record",
        s(&json),
        "--record-format",
        "json",
    ]);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "{}",
        text(&out.stderr)
    );
    let bytes = std::fs::read(&json).expect("json recording");
    let has = |needle: &[u8]| bytes.windows(needle.len()).any(|w| w == needle);
    assert!(
        has(b"jsonschema") && !has(b"FileDescriptor"),
        "a JSON recording"
    );
    let proto = hilbench(&["replay", s(&mcap)]);
    let from_json = hilbench(&["replay", s(&json)]);
    assert_eq!(
        from_json.status.code(),
        Some(0),
        "{}",
        text(&from_json.stderr)
    );
    assert_eq!(
        text(&from_json.stdout),
        text(&proto.stdout),
        "the same lines, counts included"
    );

    let old = repo().join("tests/fuzz_corpus/mcap/short_step.mcap");
    let bytes = std::fs::read(&old).expect("the JSON fixture");
    assert!(
        bytes.windows(10).any(|w| w == b"jsonschema"),
        "the fixture is a JSON recording"
    );
    let out = hilbench(&["replay", s(&old)]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    let line = line_of(&stdout, "Kp=2 Ki=0.5", 0);
    assert!(line.ends_with("identical"), "{line}");
    assert!(compared(line) > 40, "0.25 s of 200 Hz commands: {line}");
}

/// `--record-format` needs `--record`, and takes protobuf or json only.
#[test]
fn record_format_needs_record() {
    let out = hilbench(&["run", "-q", "--record-format", "json"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("--record"),
        "{}",
        text(&out.stderr)
    );
    let out = hilbench(&["run", "-q", "--record", "x.mcap", "--record-format", "cbor"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
}

/// 000's elbow under Appendix A's hybrid controller, whose slow passes push its next wake-ups
/// out (`Controller::overrun`, 000 Figure 46): replay must apply them as the run did. A 5 s
/// F/E step at 1 s, P/S held.
const ELBOW: &str = r#"
name = "elbow-replay"
plant = "elbow"
duration_s = 5.0
trials = 2
seed = 5
reference_signal = "fe_setpoint_deg"
[reference]
kind = "step"
t_s = 1.0
from = 90.0
to = 100.0
[references.ps_setpoint_deg]
kind = "constant"
value = 0.0
[loop_period]
period_s = 0.04
phase_s = 0.001
"#;

/// 002's CPM limit-switch scenario cut to its first 3 s (12 000 controller wake-ups a trial).
fn cpm_scenario() -> String {
    let text = std::fs::read_to_string(repo().join("scenarios/cpm/limit_switch.toml"))
        .expect("read the CPM scenario");
    let short = text.replace("duration_s = 40.0\n", "duration_s = 3.0\n");
    assert_ne!(short, text, "the CPM scenario's duration was cut");
    short
}

/// Records `scenario` (one trial per case) into a fresh directory; returns (scenario, mcap).
fn record_text(name: &str, scenario: &str, extra: &[&str]) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let file = dir.join("scenario.toml");
    std::fs::write(&file, scenario).expect("write scenario");
    let mcap = dir.join("run.mcap");
    run_recorded(&file, &mcap, extra);
    (file, mcap)
}

/// `hilbench replay ARGS…`, asserting its exit code; returns stdout.
fn replay_expecting(args: &[&str], code: i32) -> String {
    let out = hilbench(&[&["replay"], args].concat());
    let stdout = text(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(code),
        "replay {args:?}\nstdout: {stdout}\nstderr: {}",
        text(&out.stderr)
    );
    stdout
}

#[test]
fn every_rig_replays_its_own_recording_identically() {
    let (_, elbow) = record_text("rig-elbow", ELBOW, &[]);
    let (_, cpm) = record_text("rig-cpm", &cpm_scenario(), &[]);
    let (_, servo, _) = record("rig-servo");
    // (recording, cases recorded, fewest commands a trial must have compared)
    for (mcap, cases, least) in [(&elbow, 1, 100), (&cpm, 2, 10_000), (&servo, 2, 500)] {
        let stdout = replay_expecting(&[s(mcap)], 0);
        assert_eq!(stdout.lines().count(), cases, "{stdout}");
        for line in stdout.lines() {
            assert!(line.ends_with("identical"), "{}: {line}", mcap.display());
            assert!(compared(line) >= least, "{line}");
        }
    }
}

/// A shipped scenario recorded from the repository and replayed from elsewhere: the files its
/// attached text names (the calibration core reads, the `[table]`'s published figures the
/// tables report reads) are found next to the scenario the run was given.
#[test]
fn a_shipped_table_scenario_replays_from_another_directory() {
    let dir = scratch("shipped-table");
    let mcap = dir.join("run.mcap");
    let scenario = repo().join("scenarios/elbow/table8_fe_90.toml");
    run_recorded(&scenario, &mcap, &[]);
    let stdout = replay_expecting(&[s(&mcap)], 0);
    assert!(stdout.trim_end().ends_with("identical"), "{stdout}");
}

#[test]
fn a_changed_controller_parameter_diverges_on_the_elbow_and_the_cpm() {
    // The elbow's F/E gain doubled (Appendix A: 0.04), the CPM's reference move homing at
    // 8000 counts/s instead of its design 10 000.
    let cpm = cpm_scenario();
    for (name, scenario, from, to) in [
        (
            "elbow",
            ELBOW.to_string(),
            "[loop_period]",
            "[dut.params]\nfe_kp = 0.08\n[loop_period]",
        ),
        (
            "cpm",
            cpm,
            "home_offset_in = 0.30\n",
            "home_offset_in = 0.30\nhoming_speed_counts_s = 8000.0\n",
        ),
    ] {
        let (file, mcap) = record_text(&format!("changed-{name}"), &scenario, &[]);
        let changed = scenario.replacen(from, to, 1);
        assert_ne!(changed, scenario, "{name}: the parameter was changed");
        let other = file.with_file_name("changed.toml");
        std::fs::write(&other, changed).expect("write scenario");
        let stdout = replay_expecting(&[s(&mcap), "--scenario", s(&other)], 3);
        assert!(stdout.contains("first divergence at"), "{name}: {stdout}");
        // The scenario as recorded still replays identically.
        let stdout = replay_expecting(&[s(&mcap), "--scenario", s(&file)], 0);
        assert!(stdout.lines().all(|l| l.ends_with("identical")), "{stdout}");
    }
    // The elbow's controller has no Kp/Ki to replace: refused, saying so.
    let (_, elbow) = record_text("kp-elbow", ELBOW, &[]);
    let out = hilbench(&["replay", s(&elbow), "--kp", "3"]);
    assert_clean_error(&out, &["plant `elbow`", "has none"]);
}

/// Whether python3 runs; when it does not, fails saying so, unless `HILBENCH_SKIP_PYTHON=1`
/// explicitly skips the test (CI never sets it).
fn python3(test: &str) -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", ""])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok && std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
        println!("SKIP {test}: python3 is missing; HILBENCH_SKIP_PYTHON=1");
        return false;
    }
    assert!(
        ok,
        "{test} needs python3 (`apt-get install python3`, or set HILBENCH_SKIP_PYTHON=1 to skip it)"
    );
    true
}

#[test]
fn an_external_controller_replays_against_a_servo_recording() {
    if !python3("an_external_controller_replays_against_a_servo_recording") {
        return;
    }
    let (_, mcap, _) = record("dut");
    let pi = |kp: &str, ki: &str| {
        format!("exec:python3 dut-adapters/python/servo_pi_stdio.py {kp} {ki}")
    };
    // The Python PI with the first case's gains reproduces the reference's commands.
    let same = pi("2.0", "0.5");
    let stdout = replay_expecting(&[s(&mcap), "--case", "0", "--dut", &same], 0);
    let line = line_of(&stdout, CASES[0], 0);
    assert!(line.contains("(replayed with --dut exec:python3"), "{line}");
    assert!(line.ends_with("identical"), "{line}");
    assert!(compared(line) > 500, "{line}");
    // Another proportional gain diverges at the step.
    let stdout = replay_expecting(&[s(&mcap), "--case", "0", "--dut", &pi("3.0", "0.5")], 3);
    let t = divergence_time(line_of(&stdout, CASES[0], 0));
    assert!((1.0..=1.1).contains(&t), "diverged at {t} s: {stdout}");
    // It cannot be handed a case's gains, so it replays one case, and gains are its own.
    let out = hilbench(&["replay", s(&mcap), "--dut", &same]);
    assert_clean_error(&out, &["2 cases", "--case", "0 \"Kp=2 Ki=0.5\""]);
    let out = hilbench(&[
        "replay",
        s(&mcap),
        "--case",
        "0",
        "--dut",
        &same,
        "--kp",
        "2",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    // A recording of the external controller itself (its case labelled as running its own
    // gains) replays against it too.
    let (_, own) = record_text("dut-own", SCENARIO, &["--case", "0", "--dut", &same]);
    let stdout = replay_expecting(&[s(&own), "--dut", &same], 0);
    let line = line_of(&stdout, "the controller's own gains", 0);
    assert!(line.ends_with("identical"), "{line}");
}
