//! External controllers through the `hilbench` command: a python-can program over `hilbench
//! serve` in lockstep, a Python child process over stdio, and 003's PI compiled from C behind
//! the C ABI. Each is graded exactly as the in-process reference controller is, and in lockstep
//! they reproduce its results to the bit.

mod common;

use common::{hilbench, repo, s, scratch, stdout};
use std::net::TcpListener;
use std::process::{Command, Stdio};

/// One case of the step test (Kp = 2, Ki = 0.2: case 8 of 003 Table 8), two trials.
const CASE: &str = "8";

/// The graded part of a JSON result: cases, their trials' metrics, checks, ends and buses.
fn graded(json_path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(json_path).expect("result JSON");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    // Who the controller is and how it was reached differ by construction, and so do the
    // case's label and parameters (and the published row matched by them) when the
    // controller is not handed the case's gains.
    let o = v.as_object_mut().expect("object");
    o.remove("dut");
    o.remove("comparison");
    for c in o
        .get_mut("cases")
        .and_then(|c| c.as_array_mut())
        .into_iter()
        .flatten()
    {
        if let Some(c) = c.as_object_mut() {
            c.remove("label");
            c.remove("params");
        }
    }
    v
}

/// Whether the Python these tests need is here: `python3`, and in it `import {module}` of pip
/// package `package` when `need` names one (`Some(("can", "python-can"))`). When it is not, the test fails saying what is missing and how to install
/// it, unless `HILBENCH_SKIP_PYTHON=1` explicitly skips it (CI never sets it); then this prints
/// a SKIP line and returns `false`.
fn python(need: Option<(&str, &str)>, test: &str) -> bool {
    let code = need.map_or(String::new(), |(m, _)| format!("import {m}"));
    let probe = std::process::Command::new("python3")
        .args(["-c", &code])
        .output();
    if probe.as_ref().is_ok_and(|o| o.status.success()) {
        return true;
    }
    let what = need.map_or("python3".to_string(), |(_, p)| {
        format!("the Python package {p}")
    });
    if std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
        println!("SKIP {test}: {what} is missing; HILBENCH_SKIP_PYTHON=1");
        return false;
    }
    let why = match &probe {
        Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
        Err(e) => e.to_string(),
    };
    panic!(
        "{test} needs {what}: install Python 3 (`apt-get install python3 python3-pip`), then \
         `python3 -m pip install -r tests/requirements.txt` from the workspace root, or run \
         `scripts/test.sh`, which does both (or set HILBENCH_SKIP_PYTHON=1 to skip it). \
         `python3 -c \"{code}\"` said: {why}"
    );
}

/// A free loopback port (bound and released: a small race other tests do not share).
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// `hilbench serve` with the Python PI as its socketcand client; returns the JSON path.
fn serve_python(tag: &str) -> std::path::PathBuf {
    let dir = scratch(tag);
    let json = dir.join("serve.json");
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let mut server = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args([
            "serve",
            "scenarios/servo/step.toml",
            "--case",
            CASE,
            "--trials",
            "2",
            "--listen",
            &listen,
            "--connect-timeout-s",
            "60",
            "--json",
            s(&json),
        ])
        .current_dir(repo())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("hilbench serve starts");
    // The server binds before it waits; the client retries until it is up.
    let mut client_ok = false;
    for _ in 0..100 {
        let out = Command::new("python3")
            .args([
                "dut-adapters/python/servo_pi_socketcand.py",
                "2.0",
                "0.2",
                "--port",
                &port.to_string(),
            ])
            .current_dir(repo())
            .output()
            .expect("python3 runs");
        if out.status.success() {
            client_ok = true;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let status = server.wait().expect("serve ends");
    assert!(client_ok, "the Python controller never completed a run");
    // Exit 0: this case passes 003's thresholds.
    assert!(status.success(), "hilbench serve exited {status:?}");
    json
}

#[test]
fn a_python_can_controller_over_serve_gets_the_same_grade_to_the_bit_twice_and_as_the_reference() {
    if !python(Some(("can", "python-can")), "a_python_can_controller_over_serve_gets_the_same_grade_to_the_bit_twice_and_as_the_reference") {
        return;
    }
    let a = graded(&serve_python("serve-a"));
    let b = graded(&serve_python("serve-b"));
    assert_eq!(a, b, "two lockstep runs differ");
    let dir = scratch("serve-ref");
    let reference = dir.join("ref.json");
    let out = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--case",
        CASE,
        "--trials",
        "2",
        "-q",
        "--json",
        s(&reference),
    ]);
    assert!(out.status.success(), "{}", stdout(&out));
    assert_eq!(a, graded(&reference), "the Python PI differs from ServoPi");
}

/// A python-can controller on its own clock: `--dut socketcand --realtime`, no lockstep. The
/// harness polls the link every 250 µs and stamps each command with its arrival, so both
/// latencies are measured from there; the servo's 20 ms PWM frame dominates command to motion.
/// (Wall-clock figures vary with the machine; the bounds here are what the chain allows.)
#[test]
fn a_python_can_controller_in_real_time_gets_its_command_to_motion_latency_measured() {
    if !python(
        Some(("can", "python-can")),
        "a_python_can_controller_in_real_time_gets_its_command_to_motion_latency_measured",
    ) {
        return;
    }
    let dir = scratch("realtime");
    let json = dir.join("rt.json");
    let port = free_port().to_string();
    let addr = format!("socketcand:127.0.0.1:{port}");
    let mut client = Command::new("python3")
        .args([
            "-c",
            // Retry until the server listens, then run the controller in real time.
            "import subprocess, sys, time\n\
             for _ in range(100):\n\
             \x20   r = subprocess.run([sys.executable] + sys.argv[1:])\n\
             \x20   if r.returncode == 0: sys.exit(0)\n\
             \x20   time.sleep(0.1)\n\
             sys.exit(1)",
            "dut-adapters/python/servo_pi_socketcand.py",
            "2.0",
            "0.2",
            "--realtime",
            "--port",
            &port,
        ])
        .current_dir(repo())
        .stderr(Stdio::null())
        .spawn()
        .expect("python3 runs");
    let out = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--case",
        CASE,
        "--trials",
        "1",
        "--dut",
        &addr,
        "--realtime",
        "--connect-timeout-s",
        "60",
        "--json",
        s(&json),
    ]);
    let _ = client.wait();
    let text = std::fs::read_to_string(&json).unwrap_or_else(|e| panic!("{e}: {}", stdout(&out)));
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let trial = &v["cases"][0]["trials"][0];
    assert_eq!(trial["realtime"]["poll_us"], 250.0, "{trial}");
    let bus = &trial["bus"]["command_latency"];
    let motion = &trial["bus"]["command_to_motion"];
    let f = |l: &serde_json::Value, k: &str| l[k].as_f64().unwrap_or(f64::NAN);
    // At least the command frame's wire time at 500 kbit/s (about 130 µs).
    assert!(f(bus, "p50_us") >= 100.0, "{bus}");
    assert!(f(motion, "n") >= 100.0, "{motion}");
    // Responses to feedback every 5 ms, latched at 20 ms boundaries: the median command waits
    // a few ms for its frame, never less than the bus, never a whole frame on average.
    let p50 = f(motion, "p50_us");
    assert!((2_000.0..18_000.0).contains(&p50), "{motion}");
    assert!(
        stdout(&out).contains("link poll (every 250 µs)"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn a_python_child_over_stdio_matches_the_reference() {
    if !python(None, "a_python_child_over_stdio_matches_the_reference") {
        return;
    }
    let dir = scratch("stdio");
    let (ext, reference) = (dir.join("ext.json"), dir.join("ref.json"));
    let run = |json: &std::path::Path, dut: &str| {
        hilbench(&[
            "run",
            "scenarios/servo/step.toml",
            "--case",
            CASE,
            "--trials",
            "2",
            "-q",
            "--json",
            s(json),
            "--dut",
            dut,
        ])
    };
    let out = run(
        &ext,
        "exec:python3 dut-adapters/python/servo_pi_stdio.py 2.0 0.2",
    );
    assert!(out.status.success(), "{}", stdout(&out));
    // The child is not handed the case's gains (it takes them from its own command line): the
    // report claims none, and sets no published row of the case's gains beside it (issue 15).
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ext).expect("json")).expect("JSON");
    assert_eq!(v["cases"][0]["label"], "the controller's own gains", "{v}");
    assert_eq!(v["cases"][0]["params"], serde_json::json!([]));
    let text = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--case",
        CASE,
        "--trials",
        "1",
        "--dut",
        "exec:python3 dut-adapters/python/servo_pi_stdio.py 2.0 0.2",
    ]);
    let text = stdout(&text);
    assert!(
        !text.contains("P gain") && !text.contains("003 Table 8"),
        "{text}"
    );
    let out = run(&reference, "reference");
    assert!(out.status.success(), "{}", stdout(&out));
    assert_eq!(graded(&ext), graded(&reference));
    let text = std::fs::read_to_string(&ext).expect("json");
    assert!(
        text.contains("stdio (lockstep)"),
        "the result names the transport"
    );
}

#[test]
fn the_c_controller_behind_the_c_abi_matches_the_reference_on_every_case() {
    let dir = scratch("cabi");
    let lib = dir.join("libservo_pi.so");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Command::new(&cc)
        .args([
            "-shared",
            "-fPIC",
            "-O2",
            "-ffp-contract=off",
            "-std=c99",
            "-o",
            s(&lib),
            "dut-adapters/c/servo_pi.c",
        ])
        .current_dir(repo())
        .status()
        .expect("a C compiler (set CC)");
    assert!(built.success(), "{cc} failed on dut-adapters/c/servo_pi.c");
    let (ext, reference) = (dir.join("ext.json"), dir.join("ref.json"));
    let dut = format!("cabi:{}", s(&lib));
    // All twelve gain pairs: the library is given each case's gains.
    let out = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--trials",
        "2",
        "-q",
        "--json",
        s(&ext),
        "--dut",
        &dut,
    ]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "the I >= 0.5 pairs overshoot, as in-process"
    );
    let out = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--trials",
        "2",
        "-q",
        "--json",
        s(&reference),
    ]);
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(graded(&ext), graded(&reference));
}

#[test]
fn a_child_that_crashes_ends_its_trial_with_its_status_and_stderr() {
    let out = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--case",
        "0",
        "--trials",
        "1",
        "--dut",
        "exec:sh -c 'read hello; echo ready crasher; read tick; echo boom >&2; exit 3'",
    ]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "a graded failure, not a harness error"
    );
    let text = stdout(&out);
    assert!(
        text.contains("the controller exited") && text.contains("exit status: 3"),
        "{text}"
    );
    assert!(text.contains("boom"), "the stderr tail is shown: {text}");
}

#[test]
fn a_controller_that_cannot_take_gains_needs_a_case_and_modes_are_checked() {
    let out = hilbench(&["run", "--dut", "exec:true"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--case N") && err.contains("12 cases"),
        "{err}"
    );
    let out = hilbench(&["run", "--case", "0", "--dut", "exec:true", "--realtime"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot run in real time"), "{err}");
    // Lockstep and real time are both allowed over SocketCAN: what fails here is the interface
    // (this machine has no CAN) or the build (without the `socketcan` feature), and it says so.
    let out = hilbench(&["run", "--case", "0", "--dut", "socketcan:vcan0"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("SocketCAN") && !err.contains("--realtime"),
        "{err}"
    );
    let out = hilbench(&["run", "--dut", "fpga:1"]);
    assert_eq!(out.status.code(), Some(2), "a usage error");
}

/// issue 14: `cabi:lib.so` without a slash passed the existence check in the working directory
/// and then went to dlopen, which searches the library path instead. It now loads the file in
/// the working directory, as typed.
#[test]
fn a_c_abi_library_named_without_a_slash_is_loaded_from_the_working_directory() {
    let dir = scratch("cabi-cwd");
    let lib = dir.join("libservo_pi_cwd.so");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Command::new(&cc)
        .args([
            "-shared",
            "-fPIC",
            "-O2",
            "-ffp-contract=off",
            "-std=c99",
            "-o",
        ])
        .arg(&lib)
        .arg(repo().join("dut-adapters/c/servo_pi.c"))
        .status()
        .expect("a C compiler (set CC)");
    assert!(built.success(), "{cc} failed on dut-adapters/c/servo_pi.c");
    // In a child process (`cabi:`) and in process (`cabi-inproc:`).
    for kind in ["cabi", "cabi-inproc"] {
        let out = Command::new(env!("CARGO_BIN_EXE_hilbench"))
            .args(["run", "--trials", "1", "-q", "--case", "8", "--dut"])
            .arg(format!("{kind}:libservo_pi_cwd.so"))
            .arg(repo().join("scenarios/servo/step.toml"))
            .current_dir(&dir)
            .output()
            .expect("runs");
        // Graded (not exit 1: the library was found and loaded).
        assert!(
            matches!(out.status.code(), Some(0 | 3)),
            "{kind}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// issue 14: a controller that fails to start in trial 2 of 4 fails that trial, with the
/// reason; the run goes on, and trials 0, 1 and 3 are kept and reported.
#[test]
fn a_controller_that_cannot_start_in_one_trial_fails_that_trial_only() {
    let dir = scratch("start-fail");
    let counter = dir.join("count");
    let wrapper = dir.join("flaky.sh");
    std::fs::write(
        &wrapper,
        format!(
            "n=$(cat '{c}' 2>/dev/null || echo 0)\necho $((n + 1)) > '{c}'\n\
             if [ \"$n\" = 2 ]; then echo 'not today' >&2; exit 4; fi\n\
             exec python3 '{py}' 2.0 0.2\n",
            c = counter.display(),
            py = repo()
                .join("dut-adapters/python/servo_pi_stdio.py")
                .display()
        ),
    )
    .expect("write");
    let json = dir.join("r.json");
    let o = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--case",
        CASE,
        "--trials",
        "4",
        "-q",
        "--json",
        s(&json),
        "--dut",
        &format!("exec:sh {}", wrapper.display()),
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json written")).expect("JSON");
    let trials = v["cases"][0]["trials"].as_array().expect("trials");
    assert_eq!(trials.len(), 4, "every trial reported");
    for (k, t) in trials.iter().enumerate() {
        if k == 2 {
            assert_eq!(t["end"]["kind"], "controller_failed", "{t}");
            let m = t["end"]["message"].as_str().unwrap_or_default();
            assert!(m.contains("could not start"), "{t}");
            assert_eq!(t["passed"], false);
        } else {
            assert_eq!(t["end"]["kind"], "finished", "trial {k}: {t}");
        }
    }
}
