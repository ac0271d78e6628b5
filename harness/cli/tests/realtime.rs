//! Honest real time (issue 16): a stall of the harness itself, forced by the test hook
//! `HILBENCH_TEST_HARNESS_STALL`, ends the trial as a harness overrun (an environment error,
//! exit 1, `<error>` in JUnit), never as a controller failure; a stall within the scenario's
//! `[realtime] max_harness_stall_s` does not end it.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Output;

/// The servo step test, one 2 s trial, with `extra` appended (a `[realtime]` section).
fn short_step(dir: &Path, extra: &str) -> PathBuf {
    let servo = repo().join("scenarios/servo");
    let text = std::fs::read_to_string(servo.join("step.toml")).expect("read step.toml");
    let mut text = text;
    for (from, to) in [
        ("\nduration_s = 15.0\n", "\nduration_s = 2.0\n".to_string()),
        ("\ntrials = 10\n", "\ntrials = 1\n".to_string()),
        (
            "\"servo_003.cal.toml\"",
            format!("{:?}", s(&servo.join("servo_003.cal.toml"))),
        ),
        (
            "\"data/003_table8.csv\"",
            format!("{:?}", s(&servo.join("data/003_table8.csv"))),
        ),
    ] {
        assert_eq!(text.matches(from).count(), 1, "step.toml has {from:?} once");
        text = text.replace(from, &to);
    }
    text.push_str(extra);
    let path = dir.join("short.toml");
    std::fs::write(&path, text).expect("write the scenario");
    path
}

fn realtime_run(scenario: &Path, dir: &Path, stall: &str) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", s(scenario), "--realtime", "--case", "0", "-q"])
        .args(["--json", s(&dir.join("run.json"))])
        .args(["--junit", s(&dir.join("run.xml"))])
        .env("HILBENCH_TEST_HARNESS_STALL", stall)
        .current_dir(repo())
        .output()
        .expect("the hilbench binary runs")
}

fn report(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        stdout(o),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn a_harness_stall_beyond_the_tolerance_is_a_harness_overrun_not_a_controller_failure() {
    let dir = scratch("stall");
    let sc = short_step(&dir, "");
    // 150 ms at t = 1 s: beyond the default 50 ms (half the 0.1 s watchdog), and longer than
    // the watchdog itself.
    let o = realtime_run(&sc, &dir, "1.0,0.15");
    assert_eq!(o.status.code(), Some(1), "{}", report(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("harness overrun in 1 trial(s)"), "{err}");
    assert!(err.contains("environment error"), "{err}");
    // Every output is still written, and says why the trial ended.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).expect("JSON"))
            .expect("JSON parses");
    let trial = &json["cases"][0]["trials"][0];
    assert_eq!(trial["end"]["kind"], "harness_overrun", "{trial}");
    let t_s = trial["end"]["t_s"].as_f64().expect("t_s");
    let late_s = trial["end"]["late_s"].as_f64().expect("late_s");
    assert!((1.0..1.01).contains(&t_s), "{t_s}");
    // The sleep was 150 ms; the event it delayed was due at most one trace period after 1 s.
    assert!((0.13..1.0).contains(&late_s), "{late_s}");
    assert_eq!(trial["end"]["tolerance_s"].as_f64(), Some(0.05));
    let kinds: Vec<&str> = trial["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter_map(|e| e["kind"].as_str())
        .collect();
    assert_eq!(
        kinds,
        ["harness_overrun"],
        "no watchdog, no controller event"
    );
    let xml = std::fs::read_to_string(dir.join("run.xml")).expect("JUnit");
    assert!(xml.contains("failures=\"0\" errors=\"1\""), "{xml}");
    assert!(xml.contains("<error message=\"harness overrun:"), "{xml}");
    assert!(!xml.contains("<failure"), "{xml}");
}

#[test]
fn a_stall_within_the_tolerance_leaves_the_trial_to_run_and_be_graded() {
    let dir = scratch("within");
    // 100 ms within a 0.5 s tolerance: the trial runs on (the in-process controller keeps its
    // virtual-time schedule through the stall, so the watchdog sees its commands).
    let sc = short_step(&dir, "\n[realtime]\nmax_harness_stall_s = 0.5\n");
    let o = realtime_run(&sc, &dir, "1.0,0.1");
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", report(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).expect("JSON"))
            .expect("JSON parses");
    assert_eq!(json["cases"][0]["trials"][0]["end"]["kind"], "finished");
}

#[test]
fn the_tolerance_is_range_checked_naming_the_field() {
    let dir = scratch("range");
    for bad in ["0.0", "-1.0", "11.0"] {
        let sc = short_step(
            &dir,
            &format!("\n[realtime]\nmax_harness_stall_s = {bad}\n"),
        );
        let o = hilbench(&["validate", s(&sc)]);
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", report(&o));
        let text = format!("{}{}", stdout(&o), String::from_utf8_lossy(&o.stderr));
        assert!(
            text.contains("realtime.max_harness_stall_s"),
            "{bad}: {text}"
        );
    }
}

/// `--rt-priority N` gets SCHED_FIFO and locked memory where the kernel permits them, and the
/// result says so; where it does not (here: the same run as user `nobody`), the run is refused
/// before it starts, naming what is missing, and writes nothing.
#[test]
fn rt_priority_is_granted_and_reported_or_refused_clearly() {
    let dir = scratch("rt-priority");
    let sc = short_step(&dir, "");
    let permitted = std::process::Command::new("chrt")
        .args(["-f", "10", "true"])
        .status()
        .is_ok_and(|s| s.success());
    let json = dir.join("fifo.json");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args([
            "run",
            s(&sc),
            "--realtime",
            "--case",
            "0",
            "-q",
            "--rt-priority",
            "10",
        ])
        .args(["--json", s(&json)])
        .current_dir(repo())
        .output()
        .expect("the hilbench binary runs");
    if permitted {
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}", report(&o));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("JSON")).expect("JSON");
        assert_eq!(
            v["cases"][0]["trials"][0]["realtime"]["scheduling"],
            "SCHED_FIFO priority 10, memory locked"
        );
        assert!(
            stdout(&o).contains("SCHED_FIFO priority 10, memory locked"),
            "{}",
            report(&o)
        );
    } else {
        assert_eq!(o.status.code(), Some(1), "{}", report(&o));
        assert!(String::from_utf8_lossy(&o.stderr).contains("SCHED_FIFO refused"));
    }
    // Refused as an unprivileged user (root can drop to `nobody` with setpriv).
    let is_root = std::process::Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout.trim_ascii() == b"0");
    // `nobody` must reach the binary and the files (a clone under a private home cannot be).
    let nobody_reaches = |args: &[&str]| {
        std::process::Command::new("setpriv")
            .args(["--reuid=65534", "--regid=65534", "--clear-groups", "test"])
            .args(args)
            .status()
            .is_ok_and(|s| s.success())
    };
    let calibration = repo().join("scenarios/servo/servo_003.cal.toml");
    let reachable = nobody_reaches(&["-x", env!("CARGO_BIN_EXE_hilbench")])
        && nobody_reaches(&["-r", s(&sc)])
        && nobody_reaches(&["-r", s(&calibration)]);
    if is_root && permitted && reachable {
        let out = std::env::temp_dir().join(format!("hilbench-nobody-{}.json", std::process::id()));
        let o = std::process::Command::new("setpriv")
            .args(["--reuid=65534", "--regid=65534", "--clear-groups"])
            .arg(env!("CARGO_BIN_EXE_hilbench"))
            .args([
                "run",
                s(&sc),
                "--realtime",
                "--case",
                "0",
                "--rt-priority",
                "10",
            ])
            .args(["--json", s(&out)])
            .current_dir(repo())
            .output()
            .expect("setpriv runs");
        assert_eq!(o.status.code(), Some(1), "{}", report(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--rt-priority 10: SCHED_FIFO refused (Operation not permitted"),
            "{err}"
        );
        assert!(err.contains("CAP_SYS_NICE"), "{err}");
        assert!(!out.exists(), "nothing is written");
    }
}
