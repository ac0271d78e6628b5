//! issue 14: controllers cannot take the harness down or hold it.
//!
//! - Ctrl-C during a hung controller (a stdio child that never answers its handshake or a tick,
//!   a C library looping or sleeping in `hb_step`, a socketcand client that never acks) waited
//!   out the whole lockstep timeout, and during a handshake exited 1. Now the run stops at once,
//!   exits 130 and writes its JSON and a finalised recording.
//! - A controller that floods frames without its `done` or `DutSyncAck` was buffered without
//!   limit (750 MB on stdio, 561 MB on socketcand in 15 s). Its trial now ends as
//!   `controller_flood`, naming the limit.
//! - The table-driven fault test: each misbehaving controller (crash, hang, flood, garbage,
//!   early exit, wrong handshake, `exit(0)`) on each transport where it applies ends with its
//!   reason, its exit code and a readable recording.

mod common;

use common::{repo, scratch};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A bound against a hung test, not a timing requirement.
const HANG_GUARD: Duration = Duration::from_secs(10);

/// Compiles `dut-adapters/c/faulty.c` with `-D<define>` into `dir`.
fn faulty_lib(dir: &Path, define: &str) -> PathBuf {
    static BUILDS: AtomicUsize = AtomicUsize::new(0);
    let k = BUILDS.fetch_add(1, Ordering::Relaxed);
    let out = dir.join(format!("libfaulty_{}_{k}.so", define.to_lowercase()));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let c_dir = repo().join("dut-adapters/c");
    let built = Command::new(&cc)
        .args(["-shared", "-fPIC", "-O2", "-std=c99"])
        .arg(format!("-D{define}"))
        .arg("-I")
        .arg(&c_dir)
        .arg("-o")
        .arg(&out)
        .arg(c_dir.join("faulty.c"))
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}` (set CC): {e}"));
    assert!(built.success(), "{cc} failed on faulty.c -D{define}");
    out
}

/// A stdio controller in POSIX sh: `body` runs after the handshake's `hello` is read.
fn sh_dut(body: &str) -> String {
    format!("exec:sh -c '{body}'")
}

/// Answers every tick with `done K` until the `n`th, then runs `then`.
fn sh_answers_then(n: u32, then: &str) -> String {
    sh_dut(&format!(
        "read h; echo ready sh; n=0; while read a b c; do case $a in tick) k=$b;; end) \
         n=$((n+1)); if [ $n -gt {n} ]; then {then}; fi; echo \"done $k\";; esac; done"
    ))
}

/// Waits for `child` at most [`HANG_GUARD`]; kills it and fails the test past that.
fn wait_guarded(child: &mut Child, what: &str) -> ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("try_wait") {
            return s;
        }
        if t0.elapsed() > HANG_GUARD {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {HANG_GUARD:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn wait_for(path: &Path) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The recording reads back whole with the `mcap` crate (its summary is there: the file was
/// finalised) and holds the run's result; returns that result.
fn read_recording(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    mcap::Summary::read(&bytes)
        .expect("summary section reads")
        .expect("a summary section: the file was finalised");
    let mut result = None;
    for m in mcap::MessageStream::new(&bytes).expect("mcap opens") {
        let m = m.expect("every message reads");
        if m.channel.topic == "/run/result" {
            result = Some(serde_json::from_slice(&m.data).expect("JSON"));
        }
    }
    result.expect("the run's result is recorded")
}

/// Every trial's end, as `(kind, the whole end as JSON text)`.
fn ends(result: &serde_json::Value) -> Vec<(String, String)> {
    result["cases"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|c| c["trials"].as_array().into_iter().flatten())
        .map(|t| {
            (
                t["end"]["kind"].as_str().unwrap_or("").to_string(),
                t["end"].to_string(),
            )
        })
        .collect()
}

/// Starts `hilbench run` with `dut`, recording to `dir`, with a lockstep timeout far longer
/// than the test.
fn start(dir: &Path, dut: &str, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "-q", "scenarios/servo/step.toml", "--case", "0"])
        .args([
            "--trials",
            "3",
            "--lockstep-timeout-ms",
            "600000",
            "--dut",
            dut,
        ])
        .args(extra)
        .arg("--record")
        .arg(dir.join("run.mcap"))
        .arg("--json")
        .arg(dir.join("run.json"))
        .current_dir(repo())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts")
}

/// SIGINT once the run is waiting on its hung controller: exit 130, the JSON and a finalised
/// recording, both saying interrupted. Prints the latency from the signal to the exit (not
/// asserted: a figure for the closing note).
fn interrupt(dir: &Path, mut child: Child, what: &str) {
    wait_for(&dir.join("run.mcap"));
    // Into the hang: the controller's wait has begun well before this.
    std::thread::sleep(Duration::from_millis(700));
    let sent_at = Instant::now();
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(ok.success());
    let status = wait_guarded(&mut child, what);
    eprintln!(
        "{what}: exited {:?} {:?} after SIGINT",
        status.code(),
        sent_at.elapsed()
    );
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut stderr);
    }
    assert_eq!(status.code(), Some(130), "{what}: {stderr}");
    let text = std::fs::read_to_string(dir.join("run.json")).expect("the JSON is written");
    let json: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(json["interrupted"], serde_json::Value::Bool(true), "{what}");
    let recorded = read_recording(&dir.join("run.mcap"));
    assert_eq!(
        recorded["interrupted"],
        serde_json::Value::Bool(true),
        "{what}"
    );
    // No trial is blamed on the controller: the one cut short says interrupted.
    for (kind, end) in ends(&json) {
        assert!(kind == "interrupted" || kind == "finished", "{what}: {end}");
    }
}

#[test]
fn ctrl_c_during_a_stdio_handshake_that_never_completes_exits_130() {
    let dir = scratch("int-handshake");
    let child = start(&dir, "exec:sleep 600", &[]);
    interrupt(&dir, child, "stdio handshake hang");
}

#[test]
fn ctrl_c_during_a_stdio_tick_that_is_never_answered_exits_130() {
    let dir = scratch("int-stdio");
    let child = start(&dir, &sh_answers_then(3, "exec sleep 600"), &[]);
    interrupt(&dir, child, "stdio tick hang");
}

#[test]
fn ctrl_c_during_a_c_library_that_loops_or_sleeps_exits_130() {
    let dir = scratch("int-cabi");
    for define in ["FAULT_HANG", "FAULT_SLEEP"] {
        let lib = faulty_lib(&dir, define);
        let run = dir.join(define);
        std::fs::create_dir_all(&run).expect("dir");
        let child = start(&run, &format!("cabi:{}", lib.display()), &[]);
        interrupt(&run, child, define);
    }
}

/// Whether the tests that need `python3` are skipped on purpose (`HILBENCH_SKIP_PYTHON=1`;
/// CI never sets it, and without python3 they fail, saying so).
fn python_skipped() -> bool {
    let skip = std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1");
    if skip {
        eprintln!("SKIP: HILBENCH_SKIP_PYTHON=1: the socketcand fault client is Python");
    }
    skip
}

/// Runs the socketcand fault client in `mode` against a `hilbench run` listening on a port
/// the system picks, read from its stderr. Returns the harness and the client.
fn socketcand_run(dir: &Path, mode: &str, lockstep_ms: &str) -> (Child, Child) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "-q", "scenarios/servo/step.toml", "--case", "0"])
        .args(["--trials", "2", "--lockstep-timeout-ms", lockstep_ms])
        .args([
            "--connect-timeout-s",
            "30",
            "--dut",
            "socketcand:127.0.0.1:0",
        ])
        .arg("--record")
        .arg(dir.join("run.mcap"))
        .arg("--json")
        .arg(dir.join("run.json"))
        .current_dir(repo())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let mut stderr = BufReader::new(child.stderr.take().expect("stderr"));
    let mut line = String::new();
    let addr = loop {
        line.clear();
        assert!(
            stderr.read_line(&mut line).expect("stderr") > 0,
            "no address"
        );
        if let Some(rest) = line.strip_prefix("socketcand server on ") {
            break rest.split_whitespace().next().expect("address").to_string();
        }
    };
    // Keep draining stderr so the harness never blocks on a full pipe.
    std::thread::spawn(move || for _ in stderr.lines() {});
    let (host, port) = addr.rsplit_once(':').expect("host:port");
    let client = Command::new("python3")
        .arg(repo().join("harness/cli/tests/data/socketcand_fault.py"))
        .args([mode, host, port])
        .stdout(Stdio::null())
        .spawn()
        .expect("python3 runs (the socketcand fault client; HILBENCH_SKIP_PYTHON=1 skips)");
    (child, client)
}

#[test]
fn ctrl_c_during_a_socketcand_client_that_never_acks_exits_130() {
    if python_skipped() {
        return;
    }
    let dir = scratch("int-socketcand");
    let (child, mut client) = socketcand_run(&dir, "hang", "600000");
    interrupt(&dir, child, "socketcand hang");
    let _ = client.kill();
    let _ = client.wait();
}

/// What a row of the fault table expects.
struct Expect {
    /// The run's exit code.
    code: i32,
    /// Every trial's end kind (for a graded run), or `None` for a run refused at its start.
    kind: Option<&'static str>,
    /// Text in every trial's end (or in stderr for a refused run).
    text: &'static str,
}

/// One run of a misbehaving controller: the exit code, every trial's reason, and a recording
/// that reads back (also when the run is refused at its first trial).
fn check_fault(transport: &str, fault: &str, dut: &str, want: &Expect, dir: &Path) {
    let what = format!("{transport} {fault}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "-q", "scenarios/servo/step.toml", "--case", "0"])
        .args([
            "--trials",
            "2",
            "--lockstep-timeout-ms",
            "1500",
            "--dut",
            dut,
        ])
        .arg("--record")
        .arg(dir.join("run.mcap"))
        .arg("--json")
        .arg(dir.join("run.json"))
        .current_dir(repo())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let stderr = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut BufReader::new(stderr), &mut s);
        s
    });
    let status = wait_guarded(&mut child, &what);
    let stderr = reader.join().expect("stderr");
    assert_eq!(status.code(), Some(want.code), "{what}: {stderr}");
    match want.kind {
        Some(kind) => {
            let text = std::fs::read_to_string(dir.join("run.json")).expect("JSON");
            let json: serde_json::Value = serde_json::from_str(&text).expect("JSON");
            let ends = ends(&json);
            assert_eq!(ends.len(), 2, "{what}: both trials ran and are reported");
            for (k, end) in &ends {
                assert_eq!(k, kind, "{what}: {end}");
                assert!(
                    end.contains(want.text),
                    "{what}: {end} lacks {:?}",
                    want.text
                );
            }
            let recorded = read_recording(&dir.join("run.mcap"));
            assert_eq!(
                recorded, json,
                "{what}: the recording holds the same result"
            );
        }
        None => {
            assert!(stderr.contains(want.text), "{what}: {stderr}");
            // Refused at its start: the recording is still a whole MCAP file.
            let bytes = std::fs::read(dir.join("run.mcap")).expect("recording");
            mcap::Summary::read(&bytes)
                .expect("summary reads")
                .expect("finalised");
            for m in mcap::MessageStream::new(&bytes).expect("opens") {
                m.expect("every message reads");
            }
        }
    }
}

/// The fault table: every kind of misbehaviour on every transport where it applies.
#[test]
fn every_misbehaving_controller_ends_with_its_reason_exit_code_and_a_readable_recording() {
    let dir = scratch("faults");
    let graded = |kind, text| Expect {
        code: 3,
        kind: Some(kind),
        text,
    };
    let refused = |text| Expect {
        code: 1,
        kind: None,
        text,
    };
    let lib = |define: &str| format!("cabi:{}", faulty_lib(&dir, define).display());
    let rows: Vec<(&str, &str, String, Expect)> = vec![
        // stdio
        (
            "stdio",
            "crash",
            sh_answers_then(3, "kill -SEGV $$"),
            graded("dut_exited", "SIGSEGV"),
        ),
        (
            "stdio",
            "hang",
            sh_answers_then(3, "exec sleep 600"),
            graded("dut_timed_out", "no `done 3`"),
        ),
        (
            "stdio",
            "flood",
            sh_dut("read h; echo ready f; exec yes \"frame 020 30FD\""),
            graded("controller_flood", "4096 frames"),
        ),
        (
            "stdio",
            "garbage",
            sh_answers_then(3, "echo Hello, world"),
            graded("controller_failed", "unknown verb"),
        ),
        (
            "stdio",
            "early exit",
            sh_answers_then(3, "exit 3"),
            graded("dut_exited", "exit status: 3"),
        ),
        (
            "stdio",
            "wrong handshake",
            sh_dut("echo hello there; exec sleep 600"),
            refused("expected `ready NAME [VERSION]`"),
        ),
        (
            "stdio",
            "exit(0)",
            sh_answers_then(3, "exit 0"),
            graded("dut_exited", "exit status: 0"),
        ),
        // C ABI library in its child process
        (
            "cabi",
            "crash",
            lib("FAULT_SEGV"),
            graded("dut_exited", "signal: 11 (SIGSEGV)"),
        ),
        (
            "cabi",
            "abort",
            lib("FAULT_ABORT"),
            graded("dut_exited", "signal: 6 (SIGABRT)"),
        ),
        (
            "cabi",
            "hang",
            lib("FAULT_HANG"),
            graded("dut_timed_out", "no `done 2`"),
        ),
        (
            "cabi",
            "sleep",
            lib("FAULT_SLEEP"),
            graded("dut_timed_out", "no `done 2`"),
        ),
        (
            "cabi",
            "flood (more frames than tx_cap)",
            lib("FAULT_TX_OVERFLOW"),
            graded("controller_failed", "more than tx_cap = 64"),
        ),
        (
            "cabi",
            "garbage (dlc 9)",
            lib("FAULT_BAD_DLC"),
            graded("controller_failed", "dlc 9"),
        ),
        (
            "cabi",
            "early exit",
            lib("FAULT_EXIT3"),
            graded("dut_exited", "exit status: 3"),
        ),
        (
            "cabi",
            "wrong handshake (ABI version)",
            lib("FAULT_ABI"),
            refused("hb_abi_version() = 99"),
        ),
        (
            "cabi",
            "exit(0)",
            lib("FAULT_EXIT0"),
            graded("dut_exited", "exit status: 0"),
        ),
    ];
    for (i, (transport, fault, dut, want)) in rows.iter().enumerate() {
        let run = dir.join(format!("row{i}"));
        std::fs::create_dir_all(&run).expect("dir");
        check_fault(transport, fault, dut, want, &run);
    }
    // socketcand: a client that never acks, floods, sends garbage or disconnects.
    if python_skipped() {
        return;
    }
    for (mode, kind, why) in [
        ("hang", "dut_timed_out", "no DutSyncAck for tick 0"),
        ("flood", "controller_flood", "4096 frames"),
        ("garbage", "controller_failed", "unknown command `nonsense`"),
        ("exit", "controller_failed", "socketcand client"),
    ] {
        let run = dir.join(format!("socketcand-{mode}"));
        std::fs::create_dir_all(&run).expect("dir");
        let (mut child, mut client) = socketcand_run(&run, mode, "1500");
        let status = wait_guarded(&mut child, mode);
        let _ = client.kill();
        let _ = client.wait();
        assert_eq!(status.code(), Some(3), "socketcand {mode}");
        let text = std::fs::read_to_string(run.join("run.json")).expect("JSON");
        let json: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        let ends = ends(&json);
        assert_eq!(ends.len(), 2, "socketcand {mode}: {text}");
        let (k, end) = &ends[0];
        assert_eq!(k, kind, "socketcand {mode}: {end}");
        assert!(end.contains(why), "socketcand {mode}: {end}");
        assert_eq!(
            read_recording(&run.join("run.mcap")),
            json,
            "socketcand {mode}"
        );
    }
}
