//! issue 14: SIGTERM and SIGHUP (sent by CI runners and closed terminals) killed a run at once,
//! leaving an unreadable MCAP and no JSON; only SIGINT was handled. Each now ends the run like
//! Ctrl-C: the trial in progress stops, the recording is finalised, the results are written,
//! and the exit code is 128 + the signal.

mod common;

use common::{repo, scratch};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Waits until `path` exists, for at most `limit` (a bound against a hung test, not a timing
/// requirement).
fn wait_for(path: &Path, limit: Duration) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(t0.elapsed() < limit, "{} never appeared", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The recording reads back whole: every message decodes, the summary (written only when the
/// file is finalised) is there, and the run's result says it was interrupted.
fn assert_finalised_recording(mcap_path: &Path) {
    let bytes = std::fs::read(mcap_path).expect("recording exists");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary section reads")
        .expect("a summary section: the file was finalised");
    assert!(
        summary.stats.as_ref().is_some_and(|s| s.message_count > 0),
        "the summary counts the recorded messages"
    );
    let mut run_result = None;
    let mut n = 0usize;
    for m in mcap::MessageStream::new(&bytes).expect("mcap opens") {
        let m = m.expect("every message reads");
        n += 1;
        if m.channel.topic == "/run/result" {
            run_result = Some(serde_json::from_slice::<serde_json::Value>(&m.data).expect("JSON"));
        }
    }
    assert!(n > 0, "messages recorded");
    let result = run_result.expect("the run's result is recorded");
    assert_eq!(
        result["interrupted"],
        serde_json::Value::Bool(true),
        "{result}"
    );
}

/// Starts a run far longer than the test, sends `signal` once it is recording, and checks the
/// exit code, the JSON and the MCAP.
fn signal_mid_run(signal: &str, code: i32) {
    let dir = scratch(signal);
    let (mcap, json) = (dir.join("run.mcap"), dir.join("run.json"));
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
        .arg("--json")
        .arg(&json)
        .current_dir(repo())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    // The handlers are installed before the recording is created; a little more lets the first
    // trial start, so one is cut short.
    wait_for(&mcap, Duration::from_secs(60));
    std::thread::sleep(Duration::from_millis(300));
    let sent = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(sent.success());
    let out = child.wait_with_output().expect("exits");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(code), "{stdout}{stderr}");
    assert!(stdout.contains("INTERRUPTED"), "{stdout}");
    let text = std::fs::read_to_string(&json).expect("the JSON result is written");
    let result: serde_json::Value = serde_json::from_str(&text).expect("the JSON parses");
    assert_eq!(result["interrupted"], serde_json::Value::Bool(true));
    assert!(
        result["cases"].as_array().is_some_and(|c| !c.is_empty()),
        "the trials that ran are reported: {text}"
    );
    assert_finalised_recording(&mcap);
}

#[test]
fn sigterm_finalises_the_run_and_exits_143() {
    signal_mid_run("TERM", 143);
}

#[test]
fn sighup_finalises_the_run_and_exits_129() {
    signal_mid_run("HUP", 129);
}

#[test]
fn sigint_still_exits_130() {
    signal_mid_run("INT", 130);
}

/// A second signal while the first is being honoured exits at once, with the second's code.
/// The process is stopped (SIGSTOP) so both signals are pending when it resumes: whichever is
/// delivered second finds the stop flag set and exits.
#[test]
fn a_second_signal_exits_at_once() {
    let dir = scratch("second");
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
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    wait_for(&mcap, Duration::from_secs(60));
    let pid = child.id().to_string();
    let kill = |sig: &str| {
        let ok = Command::new("kill")
            .args([sig, &pid])
            .status()
            .expect("kill runs");
        assert!(ok.success());
    };
    kill("-STOP");
    kill("-TERM");
    kill("-HUP");
    kill("-CONT");
    let out = child.wait_with_output().expect("exits");
    let stdout = String::from_utf8_lossy(&out.stdout);
    // The second signal's exit: 143 or 129 (the kernel picks the delivery order), and no
    // orderly report (which the first signal alone would have printed).
    assert!(
        matches!(out.status.code(), Some(143 | 129)),
        "{:?} {stdout}",
        out.status
    );
    assert!(!stdout.contains("INTERRUPTED"), "{stdout}");
}

/// `suite --json` wrote nothing when SIGTERM came: now the runs so far are written, each saying
/// it was interrupted, and the JUnit file too.
#[test]
fn sigterm_during_a_suite_writes_its_json() {
    use std::os::unix::process::ExitStatusExt;
    let dir = scratch("suite");
    let (json, junit) = (dir.join("suite.json"), dir.join("suite.xml"));
    // No file appears before the end of a suite, so the signal is sent after a pause; on a
    // loaded machine it may come before the handlers are installed and end the process by the
    // default action, so longer pauses are tried. Before the fix every attempt ended that way.
    let mut ended_by_default_action = 0;
    for pause_ms in [700, 2_000, 5_000] {
        let child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
            .args([
                "suite",
                "-q",
                "scenarios/servo/step.toml",
                "--trials",
                "100000",
                "--json",
            ])
            .arg(&json)
            .arg("--junit")
            .arg(&junit)
            .current_dir(repo())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starts");
        std::thread::sleep(Duration::from_millis(pause_ms));
        let sent = Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(sent.success());
        let out = child.wait_with_output().expect("exits");
        if out.status.signal() == Some(15) {
            ended_by_default_action += 1;
            continue;
        }
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(143), "{stdout}");
        let text = std::fs::read_to_string(&json).expect("the suite JSON is written");
        let suite: serde_json::Value = serde_json::from_str(&text).expect("the JSON parses");
        let runs = suite["runs"].as_array().expect("runs");
        assert_eq!(runs.len(), 1, "{text}");
        assert_eq!(runs[0]["interrupted"], serde_json::Value::Bool(true));
        assert!(junit.is_file(), "the JUnit file is written");
        return;
    }
    panic!("SIGTERM ended the suite unhandled {ended_by_default_action} times");
}
