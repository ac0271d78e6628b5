//! Unit tests of the replay: hand-built frame lists and recordings written by McapSink.

use super::*;
use crate::loop_period::LoopPeriod;
use crate::record::{McapSink, RecordSink};
use hilbench_core::dbc::Dbc;
use hilbench_core::result::EndReason;
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Outbox, SimTime, Step, TimedFrame,
};
use std::io::Cursor;
use std::path::Path;

const DBC: &str = r#"
VERSION ""
BU_: PLANT HARNESS DUT
BO_ 32 Cmd: 2 DUT
 SG_ write : 0|16@1- (0.01,0) [-90|90] "" PLANT
BO_ 256 Fb: 2 PLANT
 SG_ counts : 0|16@1+ (1,0) [0|1023] "" DUT
"#;

fn dbc() -> Dbc {
    Dbc::parse(DBC).expect("test DBC parses")
}

fn ms(n: u64) -> SimTime {
    SimTime::from_millis(n)
}

fn fb(dbc: &Dbc, counts: f64) -> CanFrame {
    dbc.message("Fb")
        .expect("Fb")
        .encode(&[counts])
        .expect("encodes")
}

fn cmd(dbc: &Dbc, write: f64) -> CanFrame {
    dbc.message("Cmd")
        .expect("Cmd")
        .encode(&[write])
        .expect("encodes")
}

/// Sends `gain · counts` of the latest feedback at every wake-up after the first feedback;
/// `skip` drops the command at that wake-up index, `double` sends it twice there.
struct Echo {
    dbc: Dbc,
    gain: f64,
    counts: Option<f64>,
    wake: usize,
    skip: Option<usize>,
    double: Option<usize>,
    wakes: Vec<(SimTime, Vec<SimTime>)>,
    /// Its poll period when it runs on its own clock.
    own_clock: Option<SimTime>,
    /// How long before each wake-up it stamps its frames as sent.
    early: SimTime,
    /// The overrun every step reports.
    overrun: SimTime,
}

impl Echo {
    fn new(gain: f64) -> Self {
        Echo {
            dbc: dbc(),
            gain,
            counts: None,
            wake: 0,
            skip: None,
            double: None,
            wakes: Vec::new(),
            own_clock: None,
            early: SimTime::ZERO,
            overrun: SimTime::ZERO,
        }
    }
}

impl Controller for Echo {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "echo".into(),
            transport: "test".into(),
            version: None,
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        self.wakes.push((now, rx.iter().map(|f| f.t).collect()));
        let m = self.dbc.message("Fb").expect("Fb");
        let mut v = [0.0];
        for f in rx {
            if m.decode(&f.frame, &mut v).is_ok() {
                self.counts = Some(v[0]);
            }
        }
        let k = self.wake;
        self.wake += 1;
        if let Some(c) = self.counts {
            let f = cmd(&self.dbc, self.gain * c);
            let sent = now.saturating_sub(self.early);
            if self.skip != Some(k) {
                tx.push_sent(f, sent);
            }
            if self.double == Some(k) {
                tx.push_sent(f, sent);
            }
        }
        Ok(Step {
            overrun: self.overrun,
        })
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            own_clock: self.own_clock,
            ..Capabilities::ALL
        }
    }
}

/// A 50 ms recording of `Echo::new(0.1)` on a 5 ms loop (phase 1 ms): feedback completes
/// at 0.2 ms past every 5 ms, the command 0.3 ms after each wake-up.
fn recording() -> Vec<RecordedFrame> {
    let d = dbc();
    let mut frames = Vec::new();
    for k in 0..10u64 {
        let t_fb = SimTime::from_micros(5_000 * k + 200);
        let counts = (100 + 10 * k) as f64;
        frames.push((t_fb, Sender::Plant, fb(&d, counts)));
        let wake = SimTime::from_micros(5_000 * k + 1_000);
        frames.push((
            wake + SimTime::from_micros(300),
            Sender::Dut,
            cmd(&d, 0.1 * counts),
        ));
    }
    frames
}

fn schedule() -> LoopPeriod {
    LoopPeriod::new(ms(5), ms(1), None, 0)
}

fn replay(dut: &mut Echo, frames: &[RecordedFrame], tol: Option<f64>) -> ReplayReport {
    replay_trial(frames, dut, &dbc(), schedule(), ms(50), 500_000, tol).expect("replays")
}

#[test]
fn the_same_controller_is_identical() {
    let frames = recording();
    let r = replay(&mut Echo::new(0.1), &frames, None);
    assert!(r.identical(), "{r:?}");
    assert_eq!(
        r.compared,
        [Compared {
            message: "Cmd".into(),
            frames: 10,
            heartbeat: false
        }]
    );
    assert_eq!(r.commands_compared(), 10);
    assert_eq!(r.max_abs_diff, [("Cmd.write".to_string(), 0.0)]);
    assert_eq!((r.missing, r.extra, r.in_flight, r.wakeups), (0, 0, 0, 10));
}

#[test]
fn frames_are_delivered_up_to_and_including_the_wake_time() {
    let d = dbc();
    // One feedback exactly at the first wake-up, one just after it.
    let frames = vec![
        (ms(1), Sender::Plant, fb(&d, 1.0)),
        (ms(1) + SimTime::from_nanos(1), Sender::Harness, fb(&d, 2.0)),
    ];
    let mut dut = Echo::new(0.0);
    let r = replay_trial(&frames, &mut dut, &d, schedule(), ms(7), 500_000, None).expect("replays");
    assert_eq!(r.wakeups, 2);
    assert_eq!(
        dut.wakes,
        [
            (ms(1), vec![ms(1)]),
            (ms(6), vec![ms(1) + SimTime::from_nanos(1)])
        ]
    );
}

#[test]
fn one_changed_value_is_the_first_divergence() {
    let d = dbc();
    let mut frames = recording();
    // The 4th command (k = 3, counts 130 → 13.0) recorded as 13.5.
    let i = frames
        .iter()
        .enumerate()
        .filter(|(_, f)| f.1 == Sender::Dut)
        .nth(3)
        .map(|(i, _)| i)
        .expect("a 4th command");
    frames[i].2 = cmd(&d, 13.5);
    let t = frames[i].0;
    let r = replay(&mut Echo::new(0.1), &frames, None);
    assert!(!r.identical());
    let div = r.first_divergence.clone().expect("a divergence");
    assert_eq!(div.t, t);
    assert_eq!(t, SimTime::from_micros(16_300));
    assert_eq!(
        (div.message.as_str(), div.signal.as_str()),
        ("Cmd", "write")
    );
    assert!((div.recorded - 13.5).abs() < 1e-9 && (div.replayed - 13.0).abs() < 1e-9);
    let (name, max) = r.max_difference().expect("a maximum");
    assert_eq!(name, "Cmd.write");
    assert!((max - 0.5).abs() < 1e-9, "{max}");
    assert_eq!((r.missing, r.extra), (0, 0));
    // Within an explicit tolerance it is not a divergence.
    assert!(replay(&mut Echo::new(0.1), &frames, Some(0.6)).identical());
    // One raw step (0.01) beyond the default tolerance of 0.005 is.
    frames[i].2 = cmd(&d, 13.01);
    let r = replay(&mut Echo::new(0.1), &frames, None);
    assert_eq!(r.first_divergence.map(|d| d.t), Some(t));
}

#[test]
fn the_earliest_divergence_is_reported() {
    // Gain 0.2 instead of 0.1: every command differs; the first is at the first command.
    let frames = recording();
    let r = replay(&mut Echo::new(0.2), &frames, None);
    let div = r.first_divergence.clone().expect("diverges");
    assert_eq!(div.t, SimTime::from_micros(1_300));
    assert!((div.recorded - 10.0).abs() < 1e-9 && (div.replayed - 20.0).abs() < 1e-9);
    let (_, max) = r.max_difference().expect("max");
    assert!((max - 19.0).abs() < 1e-9, "{max}");
}

#[test]
fn a_missing_command_is_counted() {
    let frames = recording();
    let mut dut = Echo::new(0.1);
    dut.skip = Some(9); // the last wake-up sends nothing
    let r = replay(&mut dut, &frames, None);
    assert_eq!((r.missing, r.extra), (1, 0));
    assert!(r.first_divergence.is_none());
    assert!(!r.identical());
    assert_eq!(r.commands_compared(), 9);
}

#[test]
fn an_extra_command_is_counted() {
    let frames = recording();
    let mut dut = Echo::new(0.1);
    dut.double = Some(9); // the last wake-up sends its command twice
    let r = replay(&mut dut, &frames, None);
    assert_eq!((r.missing, r.extra, r.in_flight), (0, 1, 0));
    assert!(r.first_divergence.is_none());
    assert!(!r.identical());
}

#[test]
fn a_command_sent_just_before_the_end_is_in_flight_not_extra() {
    let d = dbc();
    let mut frames = recording();
    // The run ended 0.1 ms after the last wake-up: its command never completed.
    frames.pop();
    let end = SimTime::from_micros(46_100);
    let r = replay_trial(
        &frames,
        &mut Echo::new(0.1),
        &d,
        schedule(),
        end,
        500_000,
        None,
    )
    .expect("replays");
    assert_eq!((r.missing, r.extra, r.in_flight), (0, 0, 1), "{r:?}");
    assert!(r.identical());
}

#[test]
fn an_unknown_recorded_dut_frame_is_an_error() {
    let mut frames = recording();
    let odd = CanFrame::standard(0x555, &[1]).expect("frame");
    frames.push((ms(49), Sender::Dut, odd));
    let e = replay_trial(
        &frames,
        &mut Echo::new(0.1),
        &dbc(),
        schedule(),
        ms(50),
        500_000,
        None,
    )
    .expect_err("an error");
    assert!(matches!(e, ReplayError::Decode { .. }), "{e}");
    assert!(e.to_string().contains("0x555"), "{e}");
    // A wrong length is refused too.
    let mut frames = recording();
    frames.push((
        ms(49),
        Sender::Dut,
        CanFrame::standard(32, &[1]).expect("frame"),
    ));
    let e = replay_trial(
        &frames,
        &mut Echo::new(0.1),
        &dbc(),
        schedule(),
        ms(50),
        500_000,
        None,
    )
    .expect_err("an error");
    assert!(e.to_string().contains("0x020"), "{e}");
}

#[test]
fn an_undecodable_replayed_frame_diverges() {
    struct Short;
    impl Controller for Short {
        fn info(&self) -> DutInfo {
            DutInfo {
                name: "short".into(),
                transport: "test".into(),
                version: None,
            }
        }
        fn step(
            &mut self,
            _: SimTime,
            rx: &[TimedFrame],
            tx: &mut Outbox,
        ) -> Result<Step, ControllerError> {
            if !rx.is_empty() {
                tx.push(CanFrame::standard(32, &[0]).expect("frame"));
            }
            Ok(Step::ON_TIME)
        }
    }
    let frames = recording();
    let r = replay_trial(
        &frames,
        &mut Short,
        &dbc(),
        schedule(),
        ms(50),
        500_000,
        None,
    )
    .expect("replays");
    let div = r.first_divergence.clone().expect("diverges");
    assert_eq!(div.t, SimTime::from_micros(1_300));
    assert!(div.replayed.is_nan());
    assert_eq!(r.max_difference().map(|m| m.1), Some(f64::INFINITY));
}

#[test]
fn a_recording_reads_back() {
    let d = dbc();
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink =
            McapSink::new(&mut file, "s.toml", "name = \"s\"\n", &[("seed", "9")]).expect("sink");
        for (case, k) in [("Kp=2 Ki=0.5", 0), ("Kp=2 Ki=0.5", 1), ("Kp=4", 0)] {
            sink.begin_trial(case, k).expect("begin");
            sink.frame(ms(1), "PLANT", &fb(&d, 1.0)).expect("frame");
            sink.frame(ms(2), "DUT", &cmd(&d, 2.0)).expect("frame");
            sink.frame(ms(3), "HARNESS", &fb(&d, 3.0)).expect("frame");
            sink.values(ms(3), "truth", &["x"], &[1.0]).expect("values");
            let result = format!(r#"{{"seed":{},"end":{{"kind":"finished"}}}}"#, 40 + k);
            sink.trial_result(ms(10), &result).expect("result");
        }
        sink.run_result("{}").expect("run result");
        sink.finish().expect("finish");
    }
    let rec = parse_recording(file.get_ref(), Path::new("r.mcap")).expect("reads");
    assert_eq!(
        rec.scenario,
        Some(AttachedScenario {
            name: "s.toml".into(),
            text: "name = \"s\"\n".into()
        })
    );
    assert_eq!(rec.metadata.get("seed").map(String::as_str), Some("9"));
    assert_eq!(rec.cases(), ["Kp=2 Ki=0.5", "Kp=4"]);
    assert_eq!(rec.trials.len(), 3);
    let t = &rec.trials[1];
    assert_eq!(
        (t.case.as_str(), t.trial, t.seed, t.end),
        ("Kp=2 Ki=0.5", 1, Some(41), ms(10))
    );
    assert_eq!(t.end_reason, Some(EndReason::Finished));
    assert_eq!(
        t.frames,
        [
            (ms(1), Sender::Plant, fb(&d, 1.0)),
            (ms(2), Sender::Dut, cmd(&d, 2.0)),
            (ms(3), Sender::Harness, fb(&d, 3.0)),
        ]
    );
    assert_eq!(rec.select(Some("Kp=4"), None).expect("found").len(), 1);
    assert_eq!(rec.select(None, Some(0)).expect("found").len(), 2);
    let e = rec.select(Some("nosuch"), None).expect_err("not found");
    let msg = e.to_string();
    assert!(
        msg.contains("r.mcap")
            && msg.contains("case \"nosuch\"")
            && msg.contains("\"Kp=2 Ki=0.5\" (trials 0, 1), \"Kp=4\" (trial 0)"),
        "{msg}"
    );
    let e = rec.select(Some("Kp=4"), Some(1)).expect_err("not found");
    assert!(e.to_string().contains("trial 1 of case \"Kp=4\""), "{e}");
}

#[test]
fn files_that_are_not_recordings_are_refused() {
    let p = Path::new("x.mcap");
    let e = parse_recording(b"name = 1\n", p).expect_err("not mcap");
    assert!(matches!(e, ReplayError::NotMcap { .. }), "{e}");
    assert!(e.to_string().starts_with("x.mcap: not an MCAP file"), "{e}");
    let e = read_recording(Path::new("/nonexistent/x.mcap")).expect_err("no file");
    assert!(matches!(e, ReplayError::Read { .. }), "{e}");
    // A valid MCAP without hilbench trials.
    let sink = McapSink::new(Cursor::new(Vec::new()), "s.toml", "", &[]).expect("sink");
    let bytes = sink.into_inner().expect("finish").into_inner();
    let e = parse_recording(&bytes, p).expect_err("no channels");
    assert!(matches!(e, ReplayError::NoChannels { .. }), "{e}");
    // A truncated one.
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink = McapSink::new(&mut file, "s.toml", "", &[]).expect("sink");
        sink.begin_trial("a", 0).expect("begin");
        sink.frame(ms(1), "PLANT", &fb(&dbc(), 1.0)).expect("frame");
        sink.finish().expect("finish");
    }
    let bytes = file.into_inner();
    let e = parse_recording(&bytes[..bytes.len() / 2], p).expect_err("truncated");
    assert!(matches!(e, ReplayError::Malformed { .. }), "{e}");
}

/// A short real recording's bytes, as `McapSink` writes them.
fn small_recording() -> Vec<u8> {
    let d = dbc();
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink = McapSink::new(&mut file, "s.toml", "name = \"s\"\n", &[]).expect("sink");
        for k in 0..2 {
            sink.begin_trial("a", k).expect("begin");
            for n in 0..50 {
                sink.frame(ms(n), "PLANT", &fb(&d, n as f64))
                    .expect("frame");
                sink.frame(ms(n), "DUT", &cmd(&d, 1.0)).expect("frame");
            }
            sink.trial_result(ms(60), r#"{"seed":1,"end":{"kind":"finished"}}"#)
                .expect("result");
        }
        sink.run_result("{}").expect("run result");
        sink.finish().expect("finish");
    }
    file.into_inner()
}

/// The byte offsets of every chunk record's `uncompressed_size` field: after the opcode (1),
/// the record length (8) and the message start and end times (8 + 8).
fn chunk_size_fields(bytes: &[u8]) -> Vec<usize> {
    let mut at = ::mcap::MAGIC.len();
    let mut out = Vec::new();
    while at + 9 <= bytes.len() {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().expect("8 bytes")) as usize;
        if op == 0x06 {
            out.push(at + 9 + 16);
        }
        if op == 0x02 {
            break; // the footer
        }
        at += 9 + len;
    }
    out
}

#[test]
fn a_chunk_claiming_an_absurd_size_is_refused_before_it_is_decompressed() {
    let bytes = small_recording();
    assert!(parse_recording(&bytes, Path::new("r.mcap")).is_ok());
    let fields = chunk_size_fields(&bytes);
    assert!(!fields.is_empty(), "the recording has chunks");
    for claim in [u64::MAX / 5, 1 << 62, MAX_DECOMPRESSED_BYTES + 1] {
        let mut bad = bytes.clone();
        bad[fields[0]..fields[0] + 8].copy_from_slice(&claim.to_le_bytes());
        let e = parse_recording(&bad, Path::new("r.mcap")).expect_err("refused");
        assert!(matches!(e, ReplayError::Malformed { .. }), "{e}");
        assert!(e.to_string().contains("decompress to more than"), "{e}");
    }
}

/// 300 seeded mutants of one to eight bytes each: every one reads or is refused with an
/// error; none panics, aborts on an allocation, or takes unbounded memory.
#[test]
fn corrupted_recordings_are_errors_not_crashes() {
    let bytes = small_recording();
    let mut state = 0x2014_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let (mut refused, mut read) = (0, 0);
    for _ in 0..300 {
        let mut m = bytes.clone();
        for _ in 0..1 + next() % 8 {
            let i = (next() % m.len() as u64) as usize;
            m[i] = next() as u8;
        }
        match parse_recording(&m, Path::new("m.mcap")) {
            Ok(_) => read += 1,
            Err(_) => refused += 1,
        }
    }
    assert_eq!(read + refused, 300);
    // Not vacuous: most mutants hit a checksum, a length or a magic and are refused.
    assert!(refused > 150, "{refused} refused, {read} read");
}

/// A controller on its own clock is replayed on its poll period from time zero, as the trial
/// loop polls it: the loop period and its overruns do not apply, and each poll's inbox holds the
/// frames completed since the previous poll.
#[test]
fn a_polled_controller_is_replayed_on_its_own_clock() {
    let frames = recording();
    let mut dut = Echo::new(0.1);
    dut.own_clock = Some(ms(2));
    dut.overrun = ms(1);
    let r = replay_trial(&frames, &mut dut, &dbc(), schedule(), ms(50), 500_000, None)
        .expect("replays");
    assert_eq!(r.wakeups, 26, "polls at 0, 2, …, 50 ms");
    let times: Vec<SimTime> = dut.wakes.iter().map(|w| w.0).collect();
    assert_eq!(times, (0..=25).map(|k| ms(2 * k)).collect::<Vec<_>>());
    // The feedback of 5k + 0.2 ms reaches the first poll at or after it.
    for (t, inbox) in &dut.wakes {
        for &fb in inbox {
            assert!(
                fb <= *t && *t - fb < ms(2),
                "frame of {fb} at the poll of {t}"
            );
        }
    }
    let delivered: usize = dut.wakes.iter().map(|w| w.1.len()).sum();
    assert_eq!(delivered, 10);
    // On the loop period instead, the overruns of 1 ms push every wake-up out.
    let mut looped = Echo::new(0.1);
    looped.overrun = ms(1);
    let r = replay_trial(
        &frames,
        &mut looped,
        &dbc(),
        schedule(),
        ms(50),
        500_000,
        None,
    )
    .expect("replays");
    let times: Vec<SimTime> = looped.wakes.iter().map(|w| w.0).collect();
    assert_eq!(times, (0..9).map(|k| ms(1 + 6 * k)).collect::<Vec<_>>());
    assert_eq!(r.wakeups, 9);
}

/// What is in flight at the recording's end is judged from each replayed frame's send stamp,
/// not from the poll that collected it: frames of the last polls could still be on the wire,
/// but not if they were sent 10 ms earlier.
#[test]
fn the_in_flight_check_uses_the_send_stamps() {
    let frames = recording();
    let run = |early: SimTime| {
        let mut dut = Echo::new(0.1);
        dut.own_clock = Some(ms(1));
        dut.early = early;
        replay_trial(&frames, &mut dut, &dbc(), schedule(), ms(50), 500_000, None).expect("replays")
    };
    let (on_time, early) = (run(SimTime::ZERO), run(ms(10)));
    assert!(on_time.in_flight >= 1, "{on_time:?}");
    assert_eq!(early.in_flight, 0, "{early:?}");
    assert_eq!(
        on_time.in_flight + on_time.extra,
        early.in_flight + early.extra
    );
}
