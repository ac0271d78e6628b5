//! python-can's `socketcand` interface against the server: the interop proof of the protocol,
//! and the Python servo PI in lockstep against the in-process one.

use crate::util::{python, repo, server, servo_dbc, servo_step};
use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::result::EndReason;
use hilbench_core::{CanFrame, Controller, ExtendedId, Outbox, SimTime, TimedFrame};
use hilbench_dut::external::{Mode, SyncIds};
use hilbench_engine::metrics::step::{step_metrics, StepSpec};
use hilbench_plants::servo::probe;
use std::process::{Command, Stdio};
use std::time::Duration;

const CLIENT: &str = r#"
import struct, sys, can
bus = can.Bus(interface="socketcand", host="127.0.0.1", port=int(sys.argv[1]), channel="vcan0")
while True:
    m = bus.recv(timeout=10)
    if m is None:
        sys.exit("nothing received")
    print(f"{m.arbitration_id:X} {m.is_extended_id} {bytes(m.data).hex().upper()} {m.timestamp:.6f}")
    if m.arbitration_id == 0x7F0:
        tick = struct.unpack_from("<I", m.data)[0]
        bus.send(can.Message(arbitration_id=0x123, data=bytes.fromhex("DEADBEEF"), is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x1ABCDEF0, data=b"", is_extended_id=True))
        bus.send(can.Message(arbitration_id=0x7F1, data=struct.pack("<I", tick), is_extended_id=False))
        break
bus.shutdown()
"#;

/// python-can connects, receives standard and extended frames with their virtual times, and
/// sends frames that arrive exactly.
#[test]
fn python_can_connects_sends_and_receives() {
    if !python(
        Some(("can", "python-can")),
        "python_can_connects_sends_and_receives",
    ) {
        return;
    }
    let srv = server(|_| {});
    let child = Command::new("python3")
        .args(["-c", CLIENT, &srv.local_addr().port().to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    srv.wait_for_dut(Duration::from_secs(20)).unwrap();
    let mut dut = srv.controller(
        Mode::Lockstep {
            timeout: Duration::from_secs(20),
        },
        0,
        SyncIds::default(),
    );
    let ext = ExtendedId::new(0x0123_4567).unwrap();
    let rx = [
        TimedFrame {
            t: SimTime::from_micros(150),
            frame: CanFrame::standard(0x100, &[1, 2]).unwrap(),
        },
        TimedFrame {
            t: SimTime::from_micros(1_000_200),
            frame: CanFrame::new(ext, &[0xFF]).unwrap(),
        },
    ];
    let mut tx = Outbox::new();
    dut.step(SimTime::from_millis(1_001), &rx, &mut tx).unwrap();
    assert_eq!(
        tx,
        vec![
            CanFrame::standard(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap(),
            CanFrame::new(ExtendedId::new(0x1ABC_DEF0).unwrap(), &[]).unwrap(),
        ]
    );
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        stdout.lines().collect::<Vec<_>>(),
        vec![
            "100 False 0102 0.000150",
            "1234567 True FF 1.000200",
            "7F0 False 00000000000001 1.001000",
        ]
    );
}

fn shaft(out: &hilbench_engine::trial::TrialOutput) -> Vec<u64> {
    out.trace.probes[probe::SHAFT_ANGLE]
        .iter()
        .map(|v| v.to_bits())
        .collect()
}

/// The Python PI over socketcand in lockstep, two trials in one connection: both traces are
/// bit-identical to each other and to the in-process reference controller's, so are the step
/// metrics.
#[test]
fn the_python_pi_in_lockstep_matches_the_in_process_pi_bit_for_bit() {
    if !python(
        Some(("can", "python-can")),
        "the_python_pi_in_lockstep_matches_the_in_process_pi_bit_for_bit",
    ) {
        return;
    }
    let duration = SimTime::from_secs(2);
    let gains = Gains { kp: 2.0, ki: 0.5 };
    let mut reference = ServoPi::new(&servo_dbc(), gains, Params::default()).unwrap();
    let expected = servo_step(&mut reference, duration);
    assert_eq!(expected.end, EndReason::Finished);

    let srv = server(|_| {});
    let script = repo().join("dut-adapters/python/servo_pi_socketcand.py");
    let child = Command::new("python3")
        .arg(&script)
        .args(["2", "0.5", "--port", &srv.local_addr().port().to_string()])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    srv.wait_for_dut(Duration::from_secs(20)).unwrap();
    let sync = SyncIds::from_dbc(&servo_dbc());
    let mode = Mode::Lockstep {
        timeout: Duration::from_secs(10),
    };
    let mut runs = Vec::new();
    for trial in 0..2 {
        let mut dut = srv.controller(mode, trial, sync);
        let out = servo_step(&mut dut, duration);
        assert_eq!(out.end, EndReason::Finished, "trial {trial}");
        runs.push(out);
    }
    drop(srv);
    let status = child.wait_with_output().unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    assert_eq!(shaft(&runs[0]), shaft(&runs[1]), "two runs differ");
    assert_eq!(shaft(&runs[0]), shaft(&expected), "differs from ServoPi");
    assert_eq!(runs[0].dut_wakeups, expected.dut_wakeups);
    assert_eq!(runs[0].heartbeat_lapses, 0);
    let spec = StepSpec {
        t_step_s: 0.5,
        initial: 0.0,
        target: 90.0,
        band_frac: 0.05,
        steady_window_s: 0.5,
    };
    let m = |o: &hilbench_engine::trial::TrialOutput| {
        step_metrics(&o.trace.t_s, &o.trace.probes[probe::SHAFT_ANGLE], &spec).unwrap()
    };
    let (a, b) = (m(&runs[0]), m(&expected));
    assert!((a.overshoot_pct - b.overshoot_pct).abs() < 1e-12);
    assert_eq!(a.rise_time_s, b.rise_time_s);
    assert_eq!(a.settling_time_s, b.settling_time_s);
    // Not a trivial response: the servo did move to the target.
    assert!(b.rise_time_s.is_some() && (b.steady_state_value_deg - 90.0).abs() < 5.0);
}
