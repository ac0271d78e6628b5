//! issue 14: scenarios that `validate` accepted aborted `run` on an allocation sized by the input
//! (a 0.001 Hz sweep, 86400 s at `period_s = 1e-5` or at `trace_period_s = 1e-5`: tens of GB
//! pre-allocated from duration ÷ period), `bus.dbc = "/dev/zero"` read until memory ran out, and
//! a `bus.dbc` naming a FIFO blocked `validate` forever. Each is now refused by `validate` and by
//! `run` alike: exit 1, no panic, a message naming the file and the fields.

mod common;

use common::{s, scratch};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `hilbench ARGS` from the repository root, killing it after `limit` so that a regression (a hang on a FIFO, a
/// run of a day of plant time) fails the test instead of holding it; `None` if it was killed.
fn hilbench_bounded(args: &[&str], limit: Duration) -> Option<Output> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(args)
        .current_dir(common::repo())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the hilbench binary runs");
    let t0 = Instant::now();
    loop {
        if child.try_wait().expect("waits").is_some() {
            return Some(child.wait_with_output().expect("output"));
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `validate` and `run` both exit 1 on `scenario` without panicking, and each message contains
/// every one of `needles`.
fn refused_by_validate_and_run(scenario: &Path, needles: &[&str]) {
    for cmd in ["validate", "run"] {
        let out = hilbench_bounded(&[cmd, s(scenario)], Duration::from_secs(60))
            .unwrap_or_else(|| panic!("{cmd} {}: still running after 60 s", scenario.display()));
        // `validate` reports each file on stdout, `run` its error on stderr.
        let text = String::from_utf8_lossy(&out.stdout).to_string()
            + &String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{cmd}: {text}");
        assert!(!text.contains("panicked"), "{cmd}: {text}");
        for n in needles {
            assert!(text.contains(n), "{cmd}: no `{n}` in: {text}");
        }
    }
}

const STEP_HEAD: &str = r#"name = "long-step"
plant = "servo"
trials = 1
"#;

const STEP_REFERENCE: &str = r#"
[reference]
kind = "step"
t_s = 1.0
from = 0.0
to = 90.0
"#;

#[test]
fn a_sweep_at_a_thousandth_of_a_hertz_is_refused_for_memory() {
    let dir = scratch("sweep");
    let p = dir.join("slow_sweep.toml");
    std::fs::write(
        &p,
        r#"name = "slow-sweep"
plant = "servo"
[reference]
kind = "sweep"
offset = 45.0
amplitude = 5.0
frequencies_hz = [0.001, 1.0]
settle_cycles = 10000
measure_cycles = 10000
t0_s = 1.0
[plant_params]
initial_angle_deg = 45.0
[grading]
signal = "truth"
"#,
    )
    .expect("write");
    refused_by_validate_and_run(
        &p,
        &[
            "slow_sweep.toml",
            "memory budget",
            "2.00 GiB",
            "reference.frequencies_hz",
            "reference.settle_cycles",
            "trace_period_s = 0.005",
        ],
    );
}

#[test]
fn a_day_at_a_ten_microsecond_loop_is_refused_for_memory() {
    let dir = scratch("period");
    let p = dir.join("day_loop.toml");
    std::fs::write(
        &p,
        format!(
            "{STEP_HEAD}duration_s = 86400.0\ntrace_period_s = 0.005\n{STEP_REFERENCE}\
             [loop_period]\nperiod_s = 1e-5\n"
        ),
    )
    .expect("write");
    refused_by_validate_and_run(
        &p,
        &[
            "day_loop.toml",
            "memory budget",
            "duration_s = 86400",
            "loop_period.period_s = 0.00001",
            "8640000001 controller wake-ups",
        ],
    );
}

#[test]
fn a_day_at_a_ten_microsecond_trace_is_refused_for_memory() {
    let dir = scratch("trace");
    let p = dir.join("day_trace.toml");
    std::fs::write(
        &p,
        format!("{STEP_HEAD}duration_s = 86400.0\ntrace_period_s = 1e-5\n{STEP_REFERENCE}"),
    )
    .expect("write");
    refused_by_validate_and_run(
        &p,
        &[
            "day_trace.toml",
            "memory budget",
            "duration_s = 86400",
            "trace_period_s = 0.00001",
            "8640000002 samples",
        ],
    );
}

/// The budget's other side: a long run under it is accepted, so the check does not refuse
/// what fits (an hour at the default 5 ms periods: a few MiB).
#[test]
fn an_hour_at_the_default_periods_is_accepted() {
    let dir = scratch("hour");
    let p = dir.join("hour.toml");
    std::fs::write(
        &p,
        format!("{STEP_HEAD}duration_s = 3600.0\n{STEP_REFERENCE}"),
    )
    .expect("write");
    let out = hilbench_bounded(&["validate", s(&p)], Duration::from_secs(60)).expect("ends");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

/// `run --trace` keeps every trial's trace to the end: a run that fits one trial at a time but
/// not all of them is refused before it starts, and without creating its recording.
#[test]
fn kept_traces_count_against_the_budget() {
    let dir = scratch("kept");
    let p = dir.join("many.toml");
    // 4 h at 5 ms: 2.9 M samples × 8 columns ≈ 180 MB a trial; 20 trials kept ≈ 3.7 GB.
    std::fs::write(
        &p,
        format!("{STEP_HEAD}duration_s = 14400.0\n{STEP_REFERENCE}")
            .replace("trials = 1", "trials = 20"),
    )
    .expect("write");
    let out = hilbench_bounded(&["validate", s(&p)], Duration::from_secs(60)).expect("ends");
    assert_eq!(out.status.code(), Some(0), "one trial at a time fits");
    let mcap = dir.join("run.mcap");
    let traces = dir.join("traces");
    let out = hilbench_bounded(
        &["run", s(&p), "--trace", s(&traces), "--record", s(&mcap)],
        Duration::from_secs(60),
    )
    .expect("refused at once");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("many.toml") && err.contains("20 trial traces kept"),
        "{err}"
    );
    assert!(!mcap.exists(), "no recording is started for a refused run");
}

/// A scenario naming `bus.dbc` as `target`, in `dir`.
fn with_dbc(dir: &Path, name: &str, target: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!("{STEP_HEAD}duration_s = 2.0\n[bus]\ndbc = {target:?}\n{STEP_REFERENCE}"),
    )
    .expect("write");
    p
}

#[cfg(unix)]
#[test]
fn a_dbc_that_is_a_device_is_refused_without_reading_it() {
    let dir = scratch("devzero");
    let p = with_dbc(&dir, "zero.toml", "/dev/zero");
    refused_by_validate_and_run(
        &p,
        &[
            "/dev/zero (bus.dbc in ",
            "zero.toml",
            "not a regular file (a character device)",
        ],
    );
}

#[cfg(unix)]
#[test]
fn a_dbc_that_is_a_fifo_is_refused_without_blocking() {
    let dir = scratch("fifo");
    let fifo = dir.join("bus.dbc");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let p = with_dbc(&dir, "fifo.toml", "bus.dbc");
    refused_by_validate_and_run(
        &p,
        &[
            "bus.dbc (bus.dbc in ",
            "fifo.toml",
            "not a regular file (a FIFO)",
        ],
    );
}

#[test]
fn a_dbc_over_the_size_limit_is_refused() {
    let dir = scratch("big");
    let big = dir.join("big.dbc");
    // A sparse file: 257 MiB long, no blocks written.
    let f = std::fs::File::create(&big).expect("create");
    f.set_len((256 << 20) + (1 << 20)).expect("set_len");
    let p = with_dbc(&dir, "big.toml", "big.dbc");
    refused_by_validate_and_run(
        &p,
        &[
            "big.dbc (bus.dbc in ",
            "big.toml",
            "larger than the 256 MiB an input file may have",
        ],
    );
}

/// A baseline that is not a regular file: `suite` refuses it before running, naming it.
#[cfg(unix)]
#[test]
fn a_baseline_that_is_a_device_is_refused() {
    let out = hilbench_bounded(
        &[
            "suite",
            "-q",
            "scenarios/servo/muscle.toml",
            "--baseline",
            "/dev/zero",
        ],
        Duration::from_secs(60),
    )
    .expect("refused at once");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("not a regular file"),
        "{err}"
    );
}
