//! The socketcand server against a Rust fake client: the handshake byte for byte, lockstep
//! ticks, and every kind of bad client.

use crate::util::{server, Client};
use hilbench_core::{CanFrame, Controller, ControllerError, Outbox, SimTime, TimedFrame};
use hilbench_dut::external::socketcand::{format_send, parse_frame};
use hilbench_dut::external::{ack_frame, ack_tick, Mode, SyncIds, FLAG_TRIAL_OVER};
use std::io::Read;
use std::net::{SocketAddr, TcpStream};
use std::thread::{self, JoinHandle};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(5);

fn lockstep(ms: u64) -> Mode {
    Mode::Lockstep {
        timeout: Duration::from_millis(ms),
    }
}

fn frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::standard(id, data).unwrap()
}

fn send_line(f: &CanFrame) -> String {
    let mut s = String::new();
    format_send(f, &mut s);
    s
}

/// A DUT client on its own thread: answers every HarnessSync (except trial-over) with
/// `reply(tick)` and then the ack, and returns every element it received once the server
/// closes.
fn responder(
    addr: SocketAddr,
    reply: impl Fn(u32) -> Vec<String> + Send + 'static,
) -> JoinHandle<Vec<String>> {
    let mut c = Client::raw(addr);
    thread::spawn(move || {
        let mut seen = Vec::new();
        while let Some(e) = c.next(Duration::from_secs(10)) {
            seen.push(e.clone());
            let Ok((f, _)) = parse_frame(&e) else {
                continue;
            };
            if f.raw_id() == 0x7F0 && f.bytes()[6] & FLAG_TRIAL_OVER == 0 {
                let k = ack_tick(&f).unwrap();
                let mut out: String = reply(k).concat();
                out.push_str(&send_line(&ack_frame(SyncIds::default().ack, k)));
                c.send(&out);
            }
        }
        seen
    })
}

fn timed(t_us: u64, f: CanFrame) -> TimedFrame {
    TimedFrame {
        t: SimTime::from_micros(t_us),
        frame: f,
    }
}

/// python-can compares each handshake read with the expected text exactly: nothing more may
/// arrive with it.
#[test]
fn handshake_replies_are_alone_and_exact() {
    let srv = server(|_| {});
    let mut s = TcpStream::connect(srv.local_addr()).unwrap();
    let read = |s: &mut TcpStream| {
        thread::sleep(Duration::from_millis(50));
        let mut buf = [0u8; 256];
        let n = s.read(&mut buf).unwrap();
        String::from_utf8(buf[..n].to_vec()).unwrap()
    };
    assert_eq!(read(&mut s), "< hi >");
    std::io::Write::write_all(&mut s, b"< open vcan0 >").unwrap();
    assert_eq!(read(&mut s), "< ok >");
    std::io::Write::write_all(&mut s, b"< rawmode >").unwrap();
    assert_eq!(read(&mut s), "< ok >");
    srv.wait_for_dut(LONG).unwrap();
    assert!(srv.stats().dut_connected);
}

/// Tick k: the rig's frames with their virtual times, then HarnessSync; the DUT's frames up to
/// its ack come back in order; a stale ack is ignored; the trial-over sync follows the drop.
#[test]
fn lockstep_ticks_carry_frames_and_collect_commands_in_order() {
    let srv = server(|_| {});
    let dut_client = responder(srv.local_addr(), |k| {
        let mut v = vec![
            send_line(&frame(0x020, &[k as u8, 0xAB])),
            send_line(&frame(0x701, &[k as u8])),
        ];
        if k == 1 {
            // A late ack for tick 0 in the middle of tick 1's answer: ignored.
            v.insert(1, send_line(&ack_frame(SyncIds::default().ack, 0)));
        }
        v
    });
    srv.wait_for_dut(LONG).unwrap();
    let mut dut = srv.controller(lockstep(5_000), 3, SyncIds::default());
    assert_eq!(dut.info().transport, "socketcand (lockstep)");
    assert!(dut.info().name.starts_with("socketcand client 127.0.0.1:"));
    let mut tx = Outbox::new();
    let rx = [
        timed(150, frame(0x100, &[1, 2])),
        timed(300, frame(0x110, &[])),
    ];
    dut.step(SimTime::from_millis(1), &rx, &mut tx).unwrap();
    assert_eq!(tx, vec![frame(0x020, &[0, 0xAB]), frame(0x701, &[0])]);
    tx.clear();
    dut.step(SimTime::from_millis(6), &[], &mut tx).unwrap();
    assert_eq!(tx, vec![frame(0x020, &[1, 0xAB]), frame(0x701, &[1])]);
    drop(dut);
    drop(srv);
    let seen = dut_client.join().unwrap();
    assert_eq!(
        seen,
        vec![
            "< frame 100 0.000150 0102 >",
            "< frame 110 0.000300  >",
            // tick 0, trial 3, first tick
            "< frame 7F0 0.001000 00000000030001 >",
            "< frame 7F0 0.006000 01000000030000 >",
            // trial over after two ticks
            "< frame 7F0 0.006000 02000000030002 >",
        ]
    );
}

#[test]
fn lockstep_without_an_answer_is_timed_out() {
    let srv = server(|_| {});
    let _silent = Client::raw(srv.local_addr());
    srv.wait_for_dut(LONG).unwrap();
    let mut dut = srv.controller(lockstep(200), 2, SyncIds::default());
    let err = dut.step(SimTime::from_millis(1), &[], &mut Outbox::new());
    match err {
        Err(ControllerError::TimedOut(m)) => {
            assert_eq!(m, "no DutSyncAck for tick 0 of trial 2 within 200 ms")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_disconnected_dut_is_crashed_and_a_new_client_takes_its_place() {
    let srv = server(|_| {});
    let c = Client::raw(srv.local_addr());
    srv.wait_for_dut(LONG).unwrap();
    drop(c);
    let mut dut = srv.controller(lockstep(2_000), 0, SyncIds::default());
    match dut.step(SimTime::from_millis(1), &[], &mut Outbox::new()) {
        Err(ControllerError::Crashed(m)) => assert_eq!(m, "socketcand client disconnected"),
        other => panic!("{other:?}"),
    }
    // The next client to reach raw mode is the DUT.
    let _next = responder(srv.local_addr(), |_| vec![]);
    srv.wait_for_dut(LONG).unwrap();
    let mut dut = srv.controller(lockstep(2_000), 1, SyncIds::default());
    dut.step(SimTime::from_millis(1), &[], &mut Outbox::new())
        .unwrap();
}

#[test]
fn malformed_lines_get_error_replies_and_the_server_stays_up() {
    let srv = server(|c| c.max_line = 64);
    let mut c = Client::connect(srv.local_addr());
    assert_eq!(c.next(LONG).as_deref(), Some("< hi >"));
    let bad: &[&str] = &[
        "hello there\n",
        "< send 123 0  >", // before raw mode
        "< rawmode >",     // before open
        "< bcmmode >",
        "< frobnicate >",
        "< open >",
        "<\u{1}\u{2}>",
        "< send 123 0 ", // unclosed: reported at the next `<` …
        "< ok >",        // … which is itself an unknown command
    ];
    for b in bad {
        c.send(b);
    }
    c.send(&format!("< {} >", "x".repeat(100)));
    for _ in 0..bad.len() + 1 {
        let e = c.next(LONG).unwrap();
        assert!(e.starts_with("< error ") && e.ends_with(" >"), "{e}");
    }
    // Still serving: the same client completes its handshake.
    c.send("< echo >< open vcan0 >");
    assert_eq!(c.next(LONG).as_deref(), Some("< echo >"));
    assert_eq!(c.next(LONG).as_deref(), Some("< ok >"));
    c.send("< rawmode >");
    assert_eq!(c.next(LONG).as_deref(), Some("< ok >"));
    // In raw mode, a bad id, DLC or byte is answered too.
    for b in [
        "< send 800 0  >",
        "< send 20000000 0  >",
        "< send 123 9 1 2 3 4 5 6 7 8 9 >",
        "< send 123 2 1 >",
        "< send 123 1 1ff >",
    ] {
        c.send(b);
        let e = c.next(LONG).unwrap();
        assert!(e.starts_with("< error "), "{b}: {e}");
    }
    assert!(srv.stats().errors_sent >= 15, "{:?}", srv.stats());
    // The DUT's bad lines also end the run, naming the line.
    let mut dut = srv.controller(lockstep(2_000), 0, SyncIds::default());
    match dut.step(SimTime::from_millis(1), &[], &mut Outbox::new()) {
        Err(ControllerError::Protocol(m)) => {
            assert!(m.contains("0x800") && m.contains("< send 800 0  >"), "{m}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_wrong_channel_is_refused_and_closed() {
    let srv = server(|_| {});
    let mut c = Client::connect(srv.local_addr());
    assert_eq!(c.next(LONG).as_deref(), Some("< hi >"));
    c.send("< open can7 >");
    let e = c.next(LONG).unwrap();
    assert!(e.starts_with("< error could not open bus `can7`"), "{e}");
    assert!(c.closed_within(LONG));
}

/// A hundred connections at once: `max_clients` are served (the DUT among them), the rest are
/// told why and closed, and the DUT's ticks go on.
#[test]
fn a_hundred_clients_at_once_are_bounded() {
    let srv = server(|c| c.max_clients = 16);
    let answers = responder(srv.local_addr(), |k| {
        vec![send_line(&frame(0x020, &[k as u8]))]
    });
    srv.wait_for_dut(LONG).unwrap();
    let mut crowd: Vec<Client> = (0..100)
        .map(|_| Client::connect(srv.local_addr()))
        .collect();
    let mut hi = 0;
    let mut refused = 0;
    for c in &mut crowd {
        match c.next(LONG).as_deref() {
            Some("< hi >") => hi += 1,
            Some(e) if e.starts_with("< error too many clients") => refused += 1,
            other => panic!("{other:?}"),
        }
    }
    assert_eq!((hi, refused), (15, 85));
    assert_eq!(srv.stats().refused, 85);
    let mut dut = srv.controller(lockstep(5_000), 0, SyncIds::default());
    let mut tx = Outbox::new();
    for k in 0..10u64 {
        tx.clear();
        dut.step(SimTime::from_millis(1 + 5 * k), &[], &mut tx)
            .unwrap();
        assert_eq!(tx, vec![frame(0x020, &[k as u8])]);
    }
    // The slots free up when the crowd leaves.
    drop(crowd);
    let mut later = None;
    for _ in 0..100 {
        if srv.stats().clients == 1 {
            later = Some(Client::raw(srv.local_addr()));
            break;
        }
        thread::sleep(Duration::from_millis(20));
    }
    assert!(later.is_some(), "{:?}", srv.stats());
    drop(dut);
    drop(srv);
    answers.join().unwrap();
}

/// A client that connects and never speaks is dropped after the handshake timeout; others are
/// served meanwhile.
#[test]
fn a_silent_client_is_dropped_after_the_handshake_timeout() {
    let srv = server(|c| c.handshake_timeout = Duration::from_millis(300));
    let mut silent = Client::connect(srv.local_addr());
    assert_eq!(silent.next(LONG).as_deref(), Some("< hi >"));
    let _dut = responder(srv.local_addr(), |_| vec![]);
    srv.wait_for_dut(LONG).unwrap();
    let mut dut = srv.controller(lockstep(5_000), 0, SyncIds::default());
    dut.step(SimTime::from_millis(1), &[], &mut Outbox::new())
        .unwrap();
    let e = silent.next(LONG).unwrap();
    assert!(e.starts_with("< error handshake timeout"), "{e}");
    assert!(silent.closed_within(LONG));
    assert_eq!(srv.stats().handshake_timeouts, 1);
    dut.step(SimTime::from_millis(6), &[], &mut Outbox::new())
        .unwrap();
}

/// Observers receive both directions and may not send.
#[test]
fn observers_see_both_directions_and_are_read_only() {
    let srv = server(|_| {});
    let _dut_client = responder(srv.local_addr(), |_| vec![send_line(&frame(0x020, &[7]))]);
    srv.wait_for_dut(LONG).unwrap();
    let mut obs = Client::raw(srv.local_addr());
    for _ in 0..100 {
        if srv.stats().observers == 1 {
            break;
        }
        thread::sleep(Duration::from_millis(10));
    }
    let mut dut = srv.controller(lockstep(5_000), 0, SyncIds::default());
    let rx = [timed(200, frame(0x100, &[9, 9]))];
    dut.step(SimTime::from_millis(1), &rx, &mut Outbox::new())
        .unwrap();
    let got: Vec<String> = (0..4).map(|_| obs.next(LONG).unwrap()).collect();
    assert_eq!(
        got,
        vec![
            "< frame 100 0.000200 0909 >",
            "< frame 7F0 0.001000 00000000000001 >",
            "< frame 020 0.001000 07 >",
            "< frame 7F1 0.001000 00000000 >",
        ]
    );
    obs.send("< send 020 1 5 >");
    let e = obs.next(LONG).unwrap();
    assert!(e.starts_with("< error read-only observer"), "{e}");
    let mut tx = Outbox::new();
    dut.step(SimTime::from_millis(6), &[], &mut tx).unwrap();
    assert_eq!(
        tx,
        vec![frame(0x020, &[7])],
        "the observer's frame is not sent"
    );
}

/// A frame from the DUT whose id is not a CAN id ends the run with a protocol error.
#[test]
fn a_bad_id_from_the_dut_is_a_protocol_error() {
    let srv = server(|_| {});
    let _c = responder(srv.local_addr(), |_| vec!["< send 20000000 0  >".into()]);
    srv.wait_for_dut(LONG).unwrap();
    let mut dut = srv.controller(lockstep(5_000), 0, SyncIds::default());
    match dut.step(SimTime::from_millis(1), &[], &mut Outbox::new()) {
        Err(ControllerError::Protocol(m)) => assert!(m.contains("0x20000000"), "{m}"),
        other => panic!("{other:?}"),
    }
}

/// Real time: steps never wait; what the DUT sent arrives at a later step.
#[test]
fn realtime_steps_do_not_wait() {
    let srv = server(|_| {});
    let mut c = Client::raw(srv.local_addr());
    srv.wait_for_dut(LONG).unwrap();
    let mut dut = srv.controller(Mode::Realtime, 0, SyncIds::default());
    assert_eq!(dut.info().transport, "socketcand (real time)");
    let mut tx = Outbox::new();
    dut.step(SimTime::ZERO, &[timed(0, frame(0x100, &[1]))], &mut tx)
        .unwrap();
    assert!(tx.is_empty());
    let e = c.next(LONG).unwrap();
    assert!(e.starts_with("< frame 100 ") && e.ends_with(" 01 >"), "{e}");
    c.send("< send 020 1 2 >");
    for _ in 0..500 {
        dut.step(SimTime::ZERO, &[], &mut tx).unwrap();
        if !tx.is_empty() {
            break;
        }
        thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(tx, vec![frame(0x020, &[2])]);
}

/// An observer that never reads loses its oldest frames; the engine is never held up.
#[test]
fn a_slow_observer_loses_frames_instead_of_stalling_the_plant() {
    let srv = server(|c| c.queue_frames = 256);
    let _dut_client = Client::raw(srv.local_addr());
    srv.wait_for_dut(LONG).unwrap();
    let _sleeper = Client::raw(srv.local_addr());
    for _ in 0..100 {
        if srv.stats().observers == 1 {
            break;
        }
        thread::sleep(Duration::from_millis(10));
    }
    let mut dut = srv.controller(Mode::Realtime, 0, SyncIds::default());
    let rx: Vec<TimedFrame> = (0..1000)
        .map(|i| timed(i, frame(0x100, &[0xAA; 8])))
        .collect();
    let mut tx = Outbox::new();
    // Far more than the socket buffers hold: 500 k frames of ~40 bytes.
    for _ in 0..500 {
        dut.step(SimTime::ZERO, &rx, &mut tx).unwrap();
        if srv.stats().observer_drops > 0 && srv.stats().dut_drops > 0 {
            break;
        }
    }
    let s = srv.stats();
    assert!(s.observer_drops > 0 && s.dut_drops > 0, "{s:?}");
}
