//! The C ABI adapter: the C servo controller (`dut-adapters/c/servo_pi.c`) through
//! [`CabiDut`] grades exactly as the in-process reference [`ServoPi`], and broken libraries
//! become clear errors.
//!
//! The C files are compiled at test time with the system C compiler (`$CC`, default `cc`) into
//! cargo's per-test scratch directory (`CARGO_TARGET_TMPDIR`), so the test needs only gcc or
//! clang, as any Debian machine with `build-essential` (or just `gcc`) has.

use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::dbc::Dbc;
use hilbench_core::scenario::{DbcSource, Scenario};
use hilbench_core::{CanFrame, Controller, ControllerError, Outbox, SimTime, TimedFrame};
use hilbench_dut::external::cabi::{params_string, CabiDut, CabiError};
use hilbench_dut::external::cabi_host::{CabiChild, CabiChildError};
use hilbench_engine::run::{run_scenario, CaseSpec, Rig, RunOutput};
use hilbench_engine::trial::Pacing;
use hilbench_plants::servo::{Servo, ServoParams};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The lockstep timeout of the child-process tests: long against a loaded machine.
const T: Duration = Duration::from_secs(10);

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Compiles `dut-adapters/c/<src>` with `defines` into `lib<name>.so` and returns its path.
fn build_c(name: &str, src: &str, defines: &[&str]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cabi");
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let out = dir.join(format!("lib{name}.so"));
    // Each test builds under its own temporary name and renames, so tests running in parallel
    // never load a half-written library.
    static BUILDS: AtomicUsize = AtomicUsize::new(0);
    let k = BUILDS.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!("lib{name}.{}.{k}.tmp.so", std::process::id()));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let c_dir = repo().join("dut-adapters/c");
    let output = Command::new(&cc)
        .args(["-shared", "-fPIC", "-O2", "-ffp-contract=off", "-std=c99"])
        .args(["-Wall", "-Wextra", "-pedantic"])
        .args(defines.iter().map(|d| format!("-D{d}")))
        .arg("-I")
        .arg(&c_dir)
        .arg("-o")
        .arg(&tmp)
        .arg(c_dir.join(src))
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}` (set CC): {e}"));
    assert!(
        output.status.success(),
        "{cc} {src} failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    std::fs::rename(&tmp, &out).expect("rename");
    out
}

fn servo_lib() -> PathBuf {
    build_c("servo_pi", "servo_pi.c", &[])
}

fn shipped_dbc() -> Dbc {
    Dbc::parse(include_str!("../../scenarios/servo/servo.dbc")).expect("shipped DBC")
}

/// Which controller [`run_with`] runs.
#[derive(Copy, Clone, Debug, PartialEq)]
enum Via {
    /// The in-process reference ServoPi.
    Rust,
    /// `servo_pi.c` loaded into this process.
    InProcess,
    /// `servo_pi.c` in a child process, through the `hilbench-cabi-host` binary.
    Child,
}

/// The host binary this crate builds.
fn host() -> Vec<String> {
    vec![env!("CARGO_BIN_EXE_hilbench-cabi-host").to_string()]
}

/// Runs `scenario` with the C controller (`c = true`) or the reference ServoPi.
fn run(scenario: &str, trials: Option<u32>, c: bool) -> RunOutput {
    run_with(scenario, trials, if c { Via::InProcess } else { Via::Rust })
}

/// Runs `scenario` with the controller `via` gives.
fn run_with(scenario: &str, trials: Option<u32>, via: Via) -> RunOutput {
    let mut sc =
        Scenario::load(&repo().join("scenarios/servo").join(scenario)).expect("scenario loads");
    if let Some(t) = trials {
        sc.trials = t;
    }
    let dbc = match &sc.dbc {
        DbcSource::Default => shipped_dbc(),
        DbcSource::File { text, .. } => Dbc::parse(text).expect("dbc"),
    };
    let plant = ServoParams::from_table(&sc.plant_params).expect("plant params");
    let params = Params::from_table(&sc.dut_params).expect("dut params");
    let gains: Vec<toml::Table> = if sc.gains.is_empty() {
        vec![toml::from_str("kp = 2.0\nki = 0.8").expect("toml")]
    } else {
        sc.gains.clone()
    };
    let cases: Vec<CaseSpec> = gains
        .iter()
        .map(|g| CaseSpec {
            label: format!("{g:?}"),
            params: Vec::new(),
        })
        .collect();
    let lib = servo_lib();
    let dut_params = sc.dut_params.clone();
    let mut build = |case: usize, seed: u64| -> Result<Rig, String> {
        let servo = Servo::new(&plant, seed).map_err(|e| e.to_string())?;
        let kv = params_string(&[("dut.gains", &gains[case]), ("dut.params", &dut_params)])
            .map_err(|e| e.to_string())?;
        let dut: Box<dyn Controller> = if via == Via::InProcess {
            Box::new(CabiDut::load(&lib, &kv, seed).map_err(|e| e.to_string())?)
        } else if via == Via::Child {
            Box::new(
                CabiChild::spawn(&host(), &lib, &kv, seed, case as u32, T, Arc::default())
                    .map_err(|e| e.to_string())?,
            )
        } else {
            let g = Gains::from_table(&gains[case], "dut.gains").map_err(|e| e.to_string())?;
            Box::new(ServoPi::new(&dbc, g, params).map_err(|e| e.to_string())?)
        };
        Ok((Box::new(servo), dut))
    };
    run_scenario(
        &sc,
        &dbc,
        &hilbench_plants::servo::SPEC,
        &cases,
        &mut build,
        &Pacing::Virtual,
        true,
        &mut |_, _| {},
        &mut (),
        &AtomicBool::new(false),
    )
    .expect("runs")
}

/// Every column of every trace, bit for bit.
fn assert_traces_identical(a: &RunOutput, b: &RunOutput, scenario: &str) {
    assert_eq!(a.traces.len(), b.traces.len());
    for ((ca, ka, ta), (cb, kb, tb)) in a.traces.iter().zip(&b.traces) {
        assert_eq!((ca, ka), (cb, kb));
        let columns = |t: &hilbench_engine::trace::Trace| {
            let mut c = vec![t.t_s.clone(), t.reference.clone()];
            c.extend(t.probes.iter().cloned());
            c.extend(t.harness.iter().cloned());
            c.extend(t.reports.iter().cloned());
            c
        };
        for (i, (x, y)) in columns(ta).iter().zip(&columns(tb)).enumerate() {
            assert_eq!(x.len(), y.len());
            for (j, (p, q)) in x.iter().zip(y).enumerate() {
                assert_eq!(
                    p.to_bits(),
                    q.to_bits(),
                    "{scenario} case {ca} trial {ka}: column {i} sample {j}: {p} vs {q}"
                );
            }
        }
    }
}

/// The C controller and ServoPi give bit-identical traces and metrics on every shipped servo
/// scenario: the step test's twelve Table 8 gain pairs, the triangle and muscle traces, the
/// sweep, the unstable Kp = 6 and the deliberately unclamped PI (`anti_windup = false` crosses
/// the params string).
#[test]
fn c_servo_pi_matches_the_reference_bit_for_bit() {
    for (scenario, trials) in [
        ("step.toml", Some(2)),
        ("triangle.toml", Some(1)),
        ("muscle.toml", Some(1)),
        ("sweep.toml", None),
        ("unstable_kp6.toml", Some(1)),
        ("broken_no_clamp.toml", Some(1)),
    ] {
        let rust = run(scenario, trials, false);
        let c = run(scenario, trials, true);
        assert_eq!(c.result.dut.name, "servo-pi (003, C)");
        assert!(
            c.result.dut.transport.starts_with("C ABI ("),
            "{:?}",
            c.result.dut
        );
        assert_eq!(rust.result.dut.transport, "in-process");
        assert_traces_identical(&rust, &c, scenario);
        // Debug prints every f64 in its shortest round-trip form, so equal text is equal bits.
        assert_eq!(
            format!("{:?}", rust.result.cases),
            format!("{:?}", c.result.cases),
            "{scenario}"
        );
        // Not vacuous: the controller moved the servo, and graded metrics exist.
        let t = &c.result.cases[0].trials[0];
        assert!(
            t.dut_wakeups > 100,
            "{scenario}: {} wake-ups",
            t.dut_wakeups
        );
        assert!(t.metrics.iter().any(|m| m.value.is_some()), "{scenario}");
        let shaft_moved = c.traces[0].2.probes.iter().any(|col| {
            let (lo, hi) = col
                .iter()
                .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
            hi - lo > 10.0
        });
        assert!(shaft_moved, "{scenario}: nothing moved");
    }
}

/// Frame for frame: the same received stream (arbitrary readings and setpoints, including
/// setpoints that saturate the PI and cross zero) gives byte-identical commands and heartbeats,
/// with and without anti-windup, over 20,000 steps.
#[test]
fn the_c_controller_sends_the_same_frames_as_servo_pi() {
    let dbc = shipped_dbc();
    let lib = servo_lib();
    for (kp, ki, anti_windup) in [(2.0, 0.5, true), (6.0, 0.8, true), (1.2, 0.8, false)] {
        let params = Params {
            anti_windup,
            ..Params::default()
        };
        let mut rust = ServoPi::new(&dbc, Gains { kp, ki }, params).expect("servo pi");
        let kv = format!("kp={kp:?} ki={ki:?} anti_windup={anti_windup}");
        let mut c = CabiDut::load(&lib, &kv, 1).expect("loads");
        // A fixed LCG: arbitrary but reproducible inputs.
        let mut state: u64 = 0x2014_0003;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) as u32
        };
        let (mut ta, mut tb) = (Outbox::new(), Outbox::new());
        for k in 0..20_000u64 {
            let counts = (next() % 1024) as u16;
            let setpoint = ((next() % 40_000) as i32 - 20_000) as i16; // -200..200 deg
            let rx = [
                frame(0x100, &counts.to_le_bytes(), k * 5),
                frame(0x110, &setpoint.to_le_bytes(), k * 5),
            ];
            let now = SimTime::from_millis(k * 5 + 1);
            ta.clear();
            tb.clear();
            rust.step(now, &rx[..(k % 3) as usize], &mut ta)
                .expect("rust");
            c.step(now, &rx[..(k % 3) as usize], &mut tb).expect("c");
            assert_eq!(
                ta, tb,
                "Kp={kp} Ki={ki} anti_windup={anti_windup}, step {k}"
            );
        }
    }
}

fn frame(id: u16, data: &[u8], t_ms: u64) -> TimedFrame {
    TimedFrame {
        t: SimTime::from_millis(t_ms),
        frame: CanFrame::standard(id, data).expect("frame"),
    }
}

/// Closed form through the hand packing: reading 0 counts and setpoint 28° give
/// e = 90/280 · 28 = 9, u = Kp·e = 18 and servo_write = 18 − 7.2 = 10.8 → raw 1080 = 0x0438;
/// the heartbeat goes out at t = 0 and then every 100 ms; malformed frames are ignored.
#[test]
fn the_c_controller_packs_servo_dbc_by_hand() {
    let mut dut = CabiDut::load(&servo_lib(), "kp=2 ki=0", 1).expect("loads");
    let mut tx = Outbox::new();
    // Nothing received yet: the null, -7.2 → raw -720 = 0xFD30, and the first heartbeat.
    dut.step(SimTime::ZERO, &[], &mut tx).expect("step");
    let bytes: Vec<(u32, Vec<u8>)> = tx
        .frames()
        .map(|f| (f.raw_id(), f.bytes().to_vec()))
        .collect();
    assert_eq!(bytes, [(0x20, vec![0x30, 0xfd]), (0x701, vec![0])]);
    tx.clear();
    let rx = [
        frame(0x100, &[0, 0], 1),
        frame(0x110, &[0xf0, 0x0a], 2),    // 2800 · 0.01 = 28°
        frame(0x110, &[0x10, 0x27, 0], 3), // wrong length: dropped
        frame(0x111, &[0x10, 0x27], 3),    // another id: dropped
    ];
    dut.step(SimTime::from_millis(5), &rx, &mut tx)
        .expect("step");
    let bytes: Vec<(u32, Vec<u8>)> = tx
        .frames()
        .map(|f| (f.raw_id(), f.bytes().to_vec()))
        .collect();
    assert_eq!(bytes, [(0x20, vec![0x38, 0x04])]);
    tx.clear();
    dut.step(SimTime::from_millis(100), &[], &mut tx)
        .expect("step");
    assert_eq!(tx.len(), 2);
    assert_eq!((tx[1].raw_id(), tx[1].bytes()), (0x701, &[1u8][..]));
}

#[test]
fn bad_params_fail_init_with_the_library_text() {
    let lib = servo_lib();
    for params in [
        "kp=2 kd=1",
        "ki=0.5",
        "kp=nan",
        "kp=2 anti_windup=maybe",
        "kp",
    ] {
        match CabiDut::load(&lib, params, 1) {
            Err(e @ CabiError::Init { code: 1, .. }) => {
                let s = e.to_string();
                assert!(s.contains("bad params") && s.contains(params), "{s}");
            }
            other => panic!("{params}: {other:?}"),
        }
    }
    match CabiDut::load(&lib, "kp=2\0", 1) {
        Err(CabiError::Params { message, .. }) => assert!(message.contains("NUL")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_step_error_code_ends_the_trial_as_a_crash() {
    let lib = build_c("faulty_step", "faulty.c", &["FAULT_STEP_ERROR"]);
    let mut dut = CabiDut::load(&lib, "", 1).expect("loads");
    let mut tx = Outbox::new();
    for k in 0..2 {
        dut.step(SimTime::from_millis(k), &[], &mut tx)
            .expect("first two steps");
    }
    match dut.step(SimTime::from_millis(2), &[], &mut tx) {
        Err(ControllerError::Crashed(m)) => {
            assert!(
                m.contains("returned 7") && m.contains("simulated sensor fault"),
                "{m}"
            )
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn invalid_output_is_a_protocol_error() {
    for (name, define, why) in [
        (
            "faulty_overflow",
            "FAULT_TX_OVERFLOW",
            "more than tx_cap = 64",
        ),
        ("faulty_dlc", "FAULT_BAD_DLC", "dlc 9"),
        (
            "faulty_id",
            "FAULT_BAD_ID",
            "standard id 0x800 exceeds 11 bits",
        ),
    ] {
        let lib = build_c(name, "faulty.c", &[define]);
        let mut dut = CabiDut::load(&lib, "", 1).expect("loads");
        let mut tx = Outbox::new();
        match dut.step(SimTime::ZERO, &[], &mut tx) {
            Err(ControllerError::Protocol(m)) => assert!(m.contains(why), "{define}: {m}"),
            other => panic!("{define}: {other:?}"),
        }
        assert!(
            tx.is_empty(),
            "{define}: nothing of an invalid step is sent"
        );
    }
}

#[test]
fn load_errors_name_what_is_wrong() {
    let no_step = build_c("faulty_no_step", "faulty.c", &["FAULT_NO_STEP"]);
    match CabiDut::load(&no_step, "", 1) {
        Err(CabiError::MissingSymbol { symbol, .. }) => assert_eq!(symbol, "hb_step"),
        other => panic!("{other:?}"),
    }
    let abi = build_c("faulty_abi", "faulty.c", &["FAULT_ABI"]);
    match CabiDut::load(&abi, "", 1) {
        Err(e @ CabiError::AbiVersion { found: 99, .. }) => {
            assert!(e.to_string().contains("rebuild"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let missing = Path::new(env!("CARGO_TARGET_TMPDIR")).join("no/such/libcontroller.so");
    match CabiDut::load(&missing, "kp=2", 1) {
        Err(e @ CabiError::Open { .. }) => {
            assert!(e.to_string().contains("no/such/libcontroller.so"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let init = build_c("faulty_init", "faulty.c", &["FAULT_INIT_ERROR"]);
    match CabiDut::load(&init, "", 1) {
        Err(CabiError::Init { code: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
}

/// hb_shutdown runs exactly once per context, on drop, also after the controller failed.
#[test]
fn every_context_is_shut_down_once() {
    let lib = build_c("faulty_log", "faulty.c", &["FAULT_STEP_ERROR"]);
    let log = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cabi/shutdown.log");
    let _ = std::fs::remove_file(&log);
    let params = format!("log={}", log.display());
    {
        let _a = CabiDut::load(&lib, &params, 1).expect("loads");
        let mut b = CabiDut::load(&lib, &params, 2).expect("loads");
        let mut tx = Outbox::new();
        while b.step(SimTime::ZERO, &[], &mut tx).is_ok() {}
        let text = std::fs::read_to_string(&log).expect("log");
        assert_eq!(text, "init\ninit\n", "nothing shut down while alive");
    }
    let text = std::fs::read_to_string(&log).expect("log");
    assert_eq!(text, "init\ninit\nshutdown\nshutdown\n");
}

/// issue 14: the same library in a child process (`--dut cabi:`) grades bit for bit as loaded
/// into the harness (`cabi-inproc:`): every trace column, every metric, the name and version.
#[test]
fn a_library_in_a_child_process_matches_it_in_process_bit_for_bit() {
    for (scenario, trials) in [
        ("step.toml", Some(2)),
        ("triangle.toml", Some(1)),
        ("broken_no_clamp.toml", Some(1)),
    ] {
        let inproc = run_with(scenario, trials, Via::InProcess);
        let child = run_with(scenario, trials, Via::Child);
        assert_eq!(
            (&child.result.dut.name, &child.result.dut.version),
            (&inproc.result.dut.name, &inproc.result.dut.version),
            "a name with spaces and parentheses crosses the ready line"
        );
        assert!(
            child
                .result
                .dut
                .transport
                .starts_with("C ABI in a child process ("),
            "{:?}",
            child.result.dut
        );
        assert_traces_identical(&inproc, &child, scenario);
        assert_eq!(
            format!("{:?}", inproc.result.cases),
            format!("{:?}", child.result.cases),
            "{scenario}"
        );
        assert!(
            child.result.cases[0].trials[0].dut_wakeups > 100,
            "{scenario}"
        );
    }
}

fn child(lib: &Path, params: &str) -> Result<CabiChild, CabiChildError> {
    CabiChild::spawn(&host(), lib, params, 1, 0, T, Arc::default())
}

/// Steps until the controller fails (at most 10 steps), returning the error.
fn step_until_error(dut: &mut dyn Controller) -> ControllerError {
    let mut tx = Outbox::new();
    for k in 0..10 {
        if let Err(e) = dut.step(SimTime::from_millis(k), &[], &mut tx) {
            return e;
        }
    }
    panic!("no error in 10 steps");
}

/// issue 14: what would take the harness down in process ends the trial with the child's status.
#[test]
fn a_crash_an_abort_or_an_exit_in_the_child_is_reported_with_its_status() {
    for (name, define, status) in [
        ("child_segv", "FAULT_SEGV", "signal: 11 (SIGSEGV)"),
        ("child_abort", "FAULT_ABORT", "signal: 6 (SIGABRT)"),
        ("child_exit0", "FAULT_EXIT0", "exit status: 0"),
        ("child_exit3", "FAULT_EXIT3", "exit status: 3"),
    ] {
        let lib = build_c(name, "faulty.c", &[define]);
        let mut dut = child(&lib, "").expect("starts");
        match step_until_error(&mut dut) {
            ControllerError::Exited { status: s, .. } => {
                assert!(s.starts_with(status), "{define}: {s}");
                assert!(s.contains(&lib.display().to_string()), "{define}: {s}");
            }
            other => panic!("{define}: {other:?}"),
        }
    }
}

/// issue 14: a loop or a `sleep` in hb_step times out like any controller, and the child is
/// killed; the stop flag ends the wait at once.
#[test]
fn a_hang_in_the_child_times_out_and_a_stop_ends_the_wait() {
    for (name, define) in [("child_hang", "FAULT_HANG"), ("child_sleep", "FAULT_SLEEP")] {
        let lib = build_c(name, "faulty.c", &[define]);
        let mut dut = CabiChild::spawn(
            &host(),
            &lib,
            "",
            1,
            0,
            Duration::from_millis(300),
            Arc::default(),
        )
        .expect("starts");
        match step_until_error(&mut dut) {
            ControllerError::TimedOut(m) => {
                assert!(m.contains("no `done 2`") && m.contains("killed"), "{m}");
                assert!(m.contains(&lib.display().to_string()), "{m}");
            }
            other => panic!("{define}: {other:?}"),
        }
        let stop = Arc::new(AtomicBool::new(false));
        let mut dut =
            CabiChild::spawn(&host(), &lib, "", 1, 0, T, Arc::clone(&stop)).expect("starts");
        let setter = {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(200));
                stop.store(true, Ordering::SeqCst);
            })
        };
        let t0 = Instant::now();
        match step_until_error(&mut dut) {
            ControllerError::Interrupted(m) => assert!(m.contains("done 2"), "{m}"),
            other => panic!("{define}: {other:?}"),
        }
        // A hang guard only (the timeout is 10 s): the stop, not the timeout, ended it.
        assert!(t0.elapsed() < T, "{define}: {:?}", t0.elapsed());
        setter.join().expect("setter");
    }
}

/// The child reports a nonzero return code, an invalid frame and a load error exactly as the
/// in-process adapter does, and a library that prints to stdout cannot corrupt the protocol.
#[test]
fn errors_from_the_child_are_the_in_process_errors() {
    let step_err = build_c("faulty_step", "faulty.c", &["FAULT_STEP_ERROR"]);
    let bad_dlc = build_c("faulty_dlc", "faulty.c", &["FAULT_BAD_DLC"]);
    for lib in [&step_err, &bad_dlc] {
        let mut inproc = CabiDut::load(lib, "", 1).expect("loads");
        let mut dut = child(lib, "").expect("starts");
        let (a, b) = (step_until_error(&mut inproc), step_until_error(&mut dut));
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "{}", lib.display());
    }
    for (name, define) in [
        ("faulty_init", "FAULT_INIT_ERROR"),
        ("faulty_abi", "FAULT_ABI"),
    ] {
        let lib = build_c(name, "faulty.c", &[define]);
        let inproc = CabiDut::load(&lib, "", 1).expect_err("refused").to_string();
        match child(&lib, "") {
            Err(CabiChildError::Load(m)) => assert_eq!(m, inproc, "{define}"),
            other => panic!("{define}: {other:?}"),
        }
    }
    let printf = build_c("faulty_printf", "faulty.c", &["FAULT_PRINTF"]);
    let none = build_c("faulty_none", "faulty.c", &["FAULT_NONE"]);
    let mut a = child(&printf, "").expect("starts");
    let mut b = CabiDut::load(&none, "", 1).expect("loads");
    let (mut ta, mut tb) = (Outbox::new(), Outbox::new());
    for k in 0..50 {
        a.step(SimTime::from_millis(k), &[], &mut ta)
            .expect("printing child");
        b.step(SimTime::from_millis(k), &[], &mut tb)
            .expect("in process");
    }
    assert_eq!(ta, tb);
    assert_eq!(ta.len(), 50);
}
