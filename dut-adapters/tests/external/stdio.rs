//! The stdio child-process adapter: the protocol byte for byte, the Python PI against the
//! in-process one, and children that crash, print garbage or fall silent.

use crate::util::{python, repo, servo_dbc, servo_step};
use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::result::EndReason;
use hilbench_core::{
    CanFrame, Controller, ControllerError, ExtendedId, Outbox, SimTime, TimedFrame,
};
use hilbench_dut::external::StdioDut;
use hilbench_plants::servo::probe;
use std::time::Duration;

fn sh(script: &str) -> Vec<String> {
    vec!["sh".into(), "-c".into(), script.into()]
}

const T: Duration = Duration::from_secs(10);

fn step0(dut: &mut StdioDut) -> Result<Vec<CanFrame>, ControllerError> {
    let mut tx = Outbox::new();
    dut.step(SimTime::from_millis(1), &[], &mut tx)
        .map(|_| tx.frames().copied().collect())
}

/// The lines the harness writes, and the child's answer parsed exactly.
#[test]
fn the_line_protocol_round_trips() {
    let child = sh(r#"
        read h; [ "$h" = "hello hilbench-stdio 1 trial 4" ] || exit 11
        echo "ready echo-dut 2.0"
        read t; read f1; read f2; read e
        if [ "$t" = "tick 0 1000000" ] && [ "$f1" = "frame 150000 100 0102" ] \
           && [ "$f2" = "frame 200000 01234567" ] && [ "$e" = "end" ]; then
            echo "frame 020 0A0B"; echo ""; echo "frame 1ABCDEF0"; echo "done 0"
        else
            echo "got: $t|$f1|$f2|$e" >&2; exit 12
        fi
        read b; [ "$b" = "bye" ] && exit 0
        exit 13
    "#);
    let mut dut = StdioDut::spawn(&child, 4, T).unwrap();
    let info = dut.info();
    assert_eq!(
        (
            info.name.as_str(),
            info.version.as_deref(),
            info.transport.as_str()
        ),
        ("echo-dut", Some("2.0"), "stdio (lockstep)")
    );
    let rx = [
        TimedFrame {
            t: SimTime::from_micros(150),
            frame: CanFrame::standard(0x100, &[1, 2]).unwrap(),
        },
        TimedFrame {
            t: SimTime::from_micros(200),
            frame: CanFrame::new(ExtendedId::new(0x0123_4567).unwrap(), &[]).unwrap(),
        },
    ];
    let mut tx = Outbox::new();
    dut.step(SimTime::from_millis(1), &rx, &mut tx).unwrap();
    assert_eq!(
        tx,
        vec![
            CanFrame::standard(0x020, &[0x0A, 0x0B]).unwrap(),
            CanFrame::new(ExtendedId::new(0x1ABC_DEF0).unwrap(), &[]).unwrap(),
        ]
    );
}

#[test]
fn a_child_that_crashes_mid_run_reports_its_status_and_stderr() {
    let child = sh("read h; echo ready crashy; read t; echo 'segfault, sort of' >&2; exit 3");
    let mut dut = StdioDut::spawn(&child, 0, T).unwrap();
    match step0(&mut dut) {
        Err(ControllerError::Exited {
            status,
            stderr_tail,
        }) => {
            assert_eq!(status, "exit status: 3");
            assert_eq!(stderr_tail, "segfault, sort of");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_child_killed_by_a_signal_names_it() {
    let child = sh("read h; echo ready doomed; read t; kill -9 $$");
    let mut dut = StdioDut::spawn(&child, 0, T).unwrap();
    match step0(&mut dut) {
        Err(ControllerError::Exited { status, .. }) => {
            assert!(
                status.contains("signal: 9") && status.contains("SIGKILL"),
                "{status}"
            )
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_child_that_prints_garbage_is_a_protocol_error_quoting_the_line() {
    let child = sh("read h; echo ready noisy; while read l; do echo 'Hello, world!'; done");
    let mut dut = StdioDut::spawn(&child, 0, T).unwrap();
    match step0(&mut dut) {
        Err(ControllerError::Protocol(m)) => {
            assert!(
                m.contains("unknown verb") && m.contains("`Hello, world!`"),
                "{m}"
            )
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_frames_wrong_ticks_and_long_lines_are_protocol_errors() {
    let cases = [
        ("echo 'frame 020 ZZ'", "bad frame data"),
        ("echo 'frame 800 00'", "0x800"),
        ("echo 'frame 020 001122334455667788'", "bad frame data"),
        ("echo 'done 7'", "wrong tick"),
        ("echo 'done'", "wrong number of fields"),
        (
            "python3 -c 'print(\"x\" * 10000, flush=True)'; sleep 5",
            "longer than 4096",
        ),
    ];
    for (answer, want) in cases {
        let child = sh(&format!(
            "read h; echo ready bad; read t; read e; {answer}; sleep 5"
        ));
        let mut dut = StdioDut::spawn(&child, 0, T).unwrap();
        match step0(&mut dut) {
            Err(ControllerError::Protocol(m)) => assert!(m.contains(want), "{answer}: {m}"),
            other => panic!("{answer}: {other:?}"),
        }
    }
}

#[test]
fn a_silent_child_times_out_and_is_killed() {
    let child = sh("read h; echo ready mute; exec sleep 30");
    let mut dut = StdioDut::spawn(&child, 0, Duration::from_millis(300)).unwrap();
    match step0(&mut dut) {
        Err(ControllerError::TimedOut(m)) => {
            assert_eq!(m, "no `done 0` from `sh` within 300 ms (killed)")
        }
        other => panic!("{other:?}"),
    }
    // Never ready at all.
    let err = StdioDut::spawn(&sh("exec sleep 30"), 0, Duration::from_millis(300)).unwrap_err();
    assert!(
        matches!(&err, ControllerError::TimedOut(m) if m.contains("`ready NAME [VERSION]`")),
        "{err:?}"
    );
    // Not ready but something else.
    let err = StdioDut::spawn(&sh("echo hi there; sleep 5"), 0, T).unwrap_err();
    assert!(
        matches!(&err, ControllerError::Protocol(m) if m.contains("`hi there`")),
        "{err:?}"
    );
    let err = StdioDut::spawn(&["/nonexistent/dut".to_string()], 0, T).unwrap_err();
    assert!(
        matches!(&err, ControllerError::Crashed(m) if m.starts_with("cannot start `/nonexistent/dut`")),
        "{err:?}"
    );
}

/// The dependency-free Python PI over stdio, one process per trial: bit-identical to the
/// in-process controller, twice.
#[test]
fn the_python_pi_over_stdio_matches_the_in_process_pi_bit_for_bit() {
    // Only python3 is needed (the script uses the standard library alone).
    if !python(
        None,
        "the_python_pi_over_stdio_matches_the_in_process_pi_bit_for_bit",
    ) {
        return;
    }
    let duration = SimTime::from_secs(2);
    let mut reference =
        ServoPi::new(&servo_dbc(), Gains { kp: 2.0, ki: 0.5 }, Params::default()).unwrap();
    let expected = servo_step(&mut reference, duration);
    let script = repo().join("dut-adapters/python/servo_pi_stdio.py");
    let cmd: Vec<String> = vec![
        "python3".into(),
        script.display().to_string(),
        "2".into(),
        "0.5".into(),
    ];
    let bits = |o: &hilbench_engine::trial::TrialOutput| -> Vec<u64> {
        o.trace.probes[probe::SHAFT_ANGLE]
            .iter()
            .map(|v| v.to_bits())
            .collect()
    };
    for trial in 0..2 {
        let mut dut = StdioDut::spawn(&cmd, trial, T).unwrap();
        assert_eq!(dut.info().name, "servo-pi-stdio");
        let out = servo_step(&mut dut, duration);
        assert_eq!(out.end, EndReason::Finished);
        assert_eq!(bits(&out), bits(&expected), "trial {trial}");
        assert_eq!(out.heartbeat_lapses, 0);
    }
}
