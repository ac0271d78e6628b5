//! The controller sees the plant only through frames: bus accounting, a scenario's own DBC, and
//! frames the harness must count rather than trust.

use crate::util::{load_text, repo, run};
use hilbench_core::dbc::Dbc;
use hilbench_core::reference::Reference;
use hilbench_core::{
    CanFrame, Controller, ControllerError, DutInfo, Outbox, Plant, SimTime, Step, TimedFrame,
};
use hilbench_engine::binding::bind;
use hilbench_engine::trial::{run_trial, Pacing, TrialConfig};
use hilbench_plants::servo::{probe, Servo, ServoParams};
use std::sync::atomic::AtomicBool;

const STEP: &str = "name = \"s\"\nplant = \"servo\"\nduration_s = 3.0\n[reference]\nkind = \"step\"\nt_s = 1.0\nfrom = 0.0\nto = 90.0\n";

/// 200 Hz feedback and setpoint from the rig, 200 Hz commands from the controller: 3 × 200 × 3 s
/// frames, and a bus load equal to their wire time over the run.
#[test]
fn frame_count_and_load_match_the_schedule() {
    let out = run(&load_text(STEP), false);
    let t = &out.result.cases[0].trials[0];
    // Publications at 0, 5, …, 2995 ms complete within the run (those queued at exactly 3 s are
    // still on the wire when it ends): 600 each; wake-ups at 1, 6, …, 2996 ms: 600 commands.
    // Heartbeats at 10 Hz each way: the harness's at 0, 100, …, 2900 ms, the controller's at
    // its first wake-up on or after each 100 ms: 30 each.
    assert_eq!(t.bus.frames, 600 * 3 + 30 * 2);
    assert_eq!(t.dut_wakeups, 600);
    assert_eq!(
        (
            t.bus.unknown_frames,
            t.bus.bad_frames,
            t.bus.queue_overflows
        ),
        (0, 0, 0)
    );
    // Every frame has a 2-byte payload: 44 + 16 = 60 bits before stuffing, up to 73 after,
    // plus 3 bits of interframe space, at 2 µs a bit.
    // 1-byte heartbeats: 52 bits before stuffing, up to 63 after.
    let (lo, hi) = (
        (1800.0 * 63.0 + 60.0 * 55.0) * 2e-6 / 3.0,
        (1800.0 * 76.0 + 60.0 * 66.0) * 2e-6 / 3.0,
    );
    assert!(
        (lo..=hi).contains(&t.bus.load),
        "load {} not in {lo}..{hi}",
        t.bus.load
    );
}

/// The DBC is a scenario input: the same messages laid out Motorola-first on extended ids give
/// the same control, because every value still crosses the bus exactly.
#[test]
fn a_scenarios_own_dbc_drives_the_same_loop() {
    let alt = repo().join("tests/data/servo_motorola_extended.dbc");
    let default = run(&load_text(STEP), true);
    let own = run(
        &load_text(&format!("{STEP}[bus]\ndbc = \"{}\"\n", alt.display())),
        true,
    );
    let t = &own.result.cases[0].trials[0];
    assert_eq!((t.bus.unknown_frames, t.bus.bad_frames), (0, 0));
    let shaft = |o: &hilbench_engine::RunOutput| o.traces[0].2.probes[probe::SHAFT_ANGLE].clone();
    let (a, b) = (shaft(&default), shaft(&own));
    // Longer frames shift arrival by microseconds; the motion agrees to a small fraction of a
    // degree, never exactly (ids and stuffing differ).
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.5, "worst difference {worst}°");
}

/// The shipped servo, its DBC bound, and a 1 s trial at the default timing.
fn one_second_servo() -> (Dbc, Servo, hilbench_engine::binding::Bindings, TrialConfig) {
    let dbc = Dbc::parse(include_str!("../scenarios/servo/servo.dbc")).expect("dbc");
    let plant = Servo::new(&ServoParams::default(), 1).expect("plant");
    let bindings = bind(&dbc, plant.inputs(), plant.outputs()).expect("binds");
    let cfg = TrialConfig {
        watchdog: None,
        ..TrialConfig::new(SimTime::from_secs(1))
    };
    (dbc, plant, bindings, cfg)
}

/// Runs one trial of the servo under `dut`, holding the reference at `value`, unrecorded.
fn constant_trial(
    plant: &mut Servo,
    dut: &mut dyn Controller,
    dbc: &Dbc,
    bindings: &hilbench_engine::binding::Bindings,
    cfg: &TrialConfig,
    value: f64,
) -> hilbench_engine::trial::TrialOutput {
    let reference = Reference::Constant { value };
    run_trial(
        plant,
        dut,
        dbc,
        bindings,
        &reference,
        cfg,
        &mut (),
        &AtomicBool::new(false),
    )
    .expect("runs")
}

/// Sends a valid command (null, then 30) every wake-up until `until`, a heartbeat only if
/// `heartbeat`, and remembers the harness heartbeat counters it receives.
struct Scripted {
    until: SimTime,
    heartbeat: bool,
    command_value: f64,
    counters: Vec<f64>,
    dbc: Dbc,
}

impl Scripted {
    fn new(dbc: &Dbc, until: SimTime, heartbeat: bool, command_value: f64) -> Self {
        Scripted {
            until,
            heartbeat,
            command_value,
            counters: Vec::new(),
            dbc: dbc.clone(),
        }
    }
}

impl Controller for Scripted {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "scripted".into(),
            transport: "in-process".into(),
            version: None,
        }
    }
    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        let hb_in = self
            .dbc
            .message("HarnessHeartbeat")
            .ok_or_else(|| ControllerError::Protocol("dbc".into()))?;
        for f in rx {
            let mut v = [0.0];
            if hb_in.decode(&f.frame, &mut v).is_ok() {
                self.counters.push(v[0]);
            }
        }
        if now > self.until {
            return Ok(Step::ON_TIME);
        }
        let cmd = self
            .dbc
            .message("ServoCommand")
            .ok_or_else(|| ControllerError::Protocol("dbc".into()))?;
        match cmd.encode(&[self.command_value]) {
            Ok(f) => tx.push(f),
            // Out of the DBC range: send the raw maximum, as a firmware with a scaling bug would.
            Err(_) => tx.push(
                CanFrame::standard(0x20, &[0xFF, 0x7F])
                    .ok_or_else(|| ControllerError::Protocol("id".into()))?,
            ),
        }
        if self.heartbeat && now.as_nanos() % 100_000_000 < 5_000_000 {
            let hb = self
                .dbc
                .message("DutHeartbeat")
                .ok_or_else(|| ControllerError::Protocol("dbc".into()))?;
            tx.push(
                hb.encode(&[0.0])
                    .map_err(|e| ControllerError::Protocol(e.to_string()))?,
            );
        }
        Ok(Step::ON_TIME)
    }
}

/// A controller that falls silent: the watchdog stops the actuators one timeout after its last
/// valid command and ends the trial with that reason.
#[test]
fn the_watchdog_stops_the_rig_when_the_controller_falls_silent() {
    let (dbc, mut plant, bindings, mut cfg) = one_second_servo();
    cfg.watchdog = Some(SimTime::from_millis(100));
    let mut dut = Scripted::new(&dbc, SimTime::from_millis(400), true, 30.0);
    let out = constant_trial(&mut plant, &mut dut, &dbc, &bindings, &cfg, 0.0);
    match out.end {
        hilbench_core::result::EndReason::WatchdogExpired {
            last_command_s,
            timeout_s,
        } => {
            // Last wake-up with a command at 396 ms; its frame completes about 0.14 ms later.
            assert!((0.396..0.397).contains(&last_command_s), "{last_command_s}");
            assert_eq!(timeout_s, 0.1);
        }
        other => panic!("ended {other:?}"),
    }
    let last_t = out.trace.t_s.last().copied().unwrap_or(0.0);
    assert!((0.495..0.5).contains(&last_t), "trace ends at {last_t}");
    assert!(out.events.iter().any(|e| e.kind == "watchdog"));
    // The drive is cut from the next physics step on, and later commands are ignored.
    let next = SimTime::from_secs_f64(last_t).expect("time") + plant.step_period();
    plant.command(next, 0, 60.0);
    plant.step(next);
    assert_eq!(plant.probe(probe::DRIVE), 0.0);
}

/// The same controller without its heartbeat: every command still arrives, the heartbeat lapses
/// are counted; and the harness's own heartbeat counts up by one per frame.
#[test]
fn heartbeats_each_way() {
    let (dbc, mut plant, bindings, cfg) = one_second_servo();
    assert_eq!(bindings.heartbeat_timeout, Some(SimTime::from_millis(300)));
    let mut quiet = Scripted::new(&dbc, SimTime::MAX, false, -7.2);
    let out = constant_trial(&mut plant, &mut quiet, &dbc, &bindings, &cfg, 0.0);
    assert_eq!(out.end, hilbench_core::result::EndReason::Finished);
    // Missing at 300 ms; re-armed only by a heartbeat, so one lapse.
    assert_eq!(out.heartbeat_lapses, 1);
    assert!(out.events.iter().any(|e| e.kind == "dut_heartbeat_lost"));
    assert_eq!(quiet.counters, (0..10).map(f64::from).collect::<Vec<_>>());
    let (_, mut plant, _, _) = one_second_servo();
    let mut talking = Scripted::new(&dbc, SimTime::MAX, true, -7.2);
    let out = constant_trial(&mut plant, &mut talking, &dbc, &bindings, &cfg, 0.0);
    assert_eq!(out.heartbeat_lapses, 0);
}

/// A command beyond its DBC range is counted and not applied; it does not feed the watchdog.
#[test]
fn out_of_range_commands_are_refused_and_counted() {
    let (dbc, mut plant, bindings, mut cfg) = one_second_servo();
    cfg.watchdog = Some(SimTime::from_millis(200));
    let mut dut = Scripted::new(&dbc, SimTime::MAX, true, 500.0);
    let out = constant_trial(&mut plant, &mut dut, &dbc, &bindings, &cfg, 0.0);
    assert!(out.bus.out_of_range_commands >= 39, "{:?}", out.bus);
    assert!(matches!(
        out.end,
        hilbench_core::result::EndReason::WatchdogExpired { .. }
    ));
    assert_eq!(plant.probe(probe::SHAFT_ANGLE), 0.0);
}

/// A controller that sends junk: unknown ids and wrong lengths are counted, never applied, and
/// the plant holds its null (the servo does not move).
struct Junk;

impl Controller for Junk {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "junk".into(),
            transport: "in-process".into(),
            version: None,
        }
    }
    fn step(
        &mut self,
        _now: SimTime,
        _rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        tx.push(
            CanFrame::standard(0x7FF, &[1, 2, 3])
                .ok_or_else(|| ControllerError::Protocol("id".into()))?,
        );
        // ServoCommand's id with 1 byte instead of 2.
        tx.push(
            CanFrame::standard(0x20, &[0x7F])
                .ok_or_else(|| ControllerError::Protocol("id".into()))?,
        );
        Ok(Step::ON_TIME)
    }
}

#[test]
fn junk_frames_are_counted_and_never_move_the_plant() {
    let (dbc, mut plant, bindings, cfg) = one_second_servo();
    let out = constant_trial(&mut plant, &mut Junk, &dbc, &bindings, &cfg, 45.0);
    assert_eq!(out.bus.unknown_frames, 200);
    assert_eq!(out.bus.bad_frames, 200);
    assert!(out.trace.probes[probe::SHAFT_ANGLE]
        .iter()
        .all(|&a| a == 0.0));
}

/// A controller that fails ends the trial with its reason; nothing panics.
struct Crashes;

impl Controller for Crashes {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "crashes".into(),
            transport: "in-process".into(),
            version: None,
        }
    }
    fn step(
        &mut self,
        now: SimTime,
        _rx: &[TimedFrame],
        _tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        if now > SimTime::from_millis(100) {
            Err(ControllerError::Crashed("segfault in step()".into()))
        } else {
            Ok(Step::ON_TIME)
        }
    }
}

#[test]
fn a_failing_controller_ends_the_trial_with_its_reason() {
    let (dbc, mut plant, bindings, cfg) = one_second_servo();
    let out = constant_trial(&mut plant, &mut Crashes, &dbc, &bindings, &cfg, 0.0);
    match out.end {
        hilbench_core::result::EndReason::ControllerFailed { message } => {
            assert!(message.contains("segfault"))
        }
        other => panic!("ended {other:?}"),
    }
    assert!(out.trace.t_s.last().copied().unwrap_or(1.0) < 0.2);
}

/// Graded, not just counted: a controller that sends junk fails its trial, and the checks name
/// what it sent.
#[test]
fn junk_from_the_controller_fails_the_trial_by_name() {
    let composed = load_text(STEP);
    let mut build = |_: usize, seed: u64| -> Result<hilbench_engine::Rig, String> {
        let plant = Servo::new(&ServoParams::default(), seed).map_err(|e| e.to_string())?;
        Ok((Box::new(plant), Box::new(Junk)))
    };
    let out = hilbench_engine::run_scenario(
        &composed.scenario,
        &composed.dbc,
        composed.rig().spec().plant,
        &composed.cases,
        &mut build,
        &Pacing::Virtual,
        false,
        &mut |_, _| {},
        &mut (),
        &AtomicBool::new(false),
    )
    .expect("runs");
    let t = &out.result.cases[0].trials[0];
    assert!(!t.passed);
    let failed: Vec<&str> = t
        .checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.metric.as_str())
        .collect();
    assert!(
        failed.contains(&"unknown_frames_from_dut") && failed.contains(&"bad_frames_from_dut"),
        "{failed:?}"
    );
    // It never sent a valid command, so the watchdog stopped the rig after 0.1 s.
    assert!(
        matches!(t.end, hilbench_core::result::EndReason::WatchdogExpired { last_command_s, .. } if last_command_s == 0.0)
    );
    let verdict = hilbench_reports::text::verdict(&out.result);
    assert!(
        verdict.contains("watchdog: no valid command") && verdict.contains("bad_frames_from_dut"),
        "{verdict}"
    );
}

/// Command latency through the in-process bus, in closed form: a controller sending one
/// constant command per wake-up onto an idle bus sees exactly that frame's wire time (its
/// stuffed bits at 2 µs each), every time.
#[test]
fn command_latency_on_an_idle_bus_is_the_frames_wire_time() {
    let (dbc, mut plant, bindings, cfg) = one_second_servo();
    let mut dut = Scripted::new(&dbc, SimTime::MAX, false, -7.2);
    let out = constant_trial(&mut plant, &mut dut, &dbc, &bindings, &cfg, 0.0);
    let command = dbc
        .message("ServoCommand")
        .expect("message")
        .encode(&[-7.2])
        .expect("in range");
    let wire_us =
        hilbench_engine::bus::frame_duration(&command, 500_000).as_nanos() as f64 / 1000.0;
    let l = out.bus.command_latency.expect("commands were sent");
    assert_eq!(l.n, 200);
    assert_eq!(
        (l.p50_us, l.p99_us, l.max_us),
        (wire_us, wire_us, wire_us),
        "{l:?}"
    );
}

/// Command-to-motion latency in closed form, through the servo's actuator chain. The scripted
/// controller sends at 1, 6, 11, 16 ms (mod 20); each frame is delivered 0.13 ms later (its
/// wire time), and the 0.5 ms physics grid first acts on it in the step ending at 1.5, 6.5, …
/// - with no PWM frame and no delay: every command acts 0.5 ms after its send;
/// - with a 70 ms transport delay: 70.5 ms;
/// - with the 20 ms PWM frame: the value current at each boundary 20k is latched, so the four
///   commands of a frame act at its end, 19, 14, 9 and 4 ms after their sends (the three
///   superseded ones count as acting with the one latched).
#[test]
fn command_to_motion_latency_through_the_servo_chain_in_closed_form() {
    let (dbc, _, bindings, cfg) = one_second_servo();
    let run_with = |frame_s: f64, delay_s: f64| {
        let params = ServoParams {
            pwm_frame_s: frame_s,
            actuation_delay_s: delay_s,
            ..ServoParams::default()
        };
        let mut plant = Servo::new(&params, 1).expect("plant");
        let mut dut = Scripted::new(&dbc, SimTime::MAX, false, -7.2);
        let out = constant_trial(&mut plant, &mut dut, &dbc, &bindings, &cfg, 0.0);
        let bus = out.bus.command_latency.expect("commands were sent");
        let motion = out.bus.command_to_motion.expect("commands acted");
        (bus, motion)
    };
    let (bus, direct) = run_with(0.0, 0.0);
    assert!(bus.max_us < 500.0, "{bus:?}");
    // The last command, sent at 996 ms, would act at 996.5 ms: inside the trial.
    assert_eq!(direct.n, 200, "{direct:?}");
    assert_eq!((direct.p50_us, direct.max_us), (500.0, 500.0), "{direct:?}");

    let (_, delayed) = run_with(0.0, 0.070);
    // Commands sent after 929.5 ms act after the end of the 1 s trial: 186 acted.
    assert_eq!(delayed.n, 186, "{delayed:?}");
    assert_eq!(
        (delayed.p50_us, delayed.max_us),
        (70_500.0, 70_500.0),
        "{delayed:?}"
    );

    let (_, framed) = run_with(0.020, 0.0);
    // The boundary at 1000 ms is still simulated (the last trace sample is there).
    assert_eq!(framed.n, 200, "{framed:?}");
    // Sorted: 50 each of 4, 9, 14 and 19 ms; nearest ranks 100, 190 and 198 of 200.
    assert_eq!(
        (framed.p50_us, framed.p95_us, framed.p99_us, framed.max_us),
        (9_000.0, 19_000.0, 19_000.0, 19_000.0),
        "{framed:?}"
    );
}

/// Re-stamps every frame of `inner` as sent `early` before its wake-up, as a polled adapter
/// stamps a frame that reached the harness before the poll.
struct SentEarly<C> {
    inner: C,
    early: SimTime,
    own: Outbox,
}

impl<C: Controller> Controller for SentEarly<C> {
    fn info(&self) -> DutInfo {
        self.inner.info()
    }
    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        self.own.begin(now);
        let step = self.inner.step(now, rx, &mut self.own)?;
        for &(f, sent) in self.own.sent() {
            tx.push_sent(f, sent.saturating_sub(self.early));
        }
        Ok(step)
    }
}

/// The command latency runs from each frame's send stamp in the outbox, not from the wake-up:
/// the same trial with every frame stamped 300 µs earlier reports latencies 300 µs longer, and
/// nothing else changes.
#[test]
fn command_latency_is_measured_from_the_outboxs_send_stamp() {
    let trial = |early: SimTime| {
        let (dbc, mut plant, bindings, cfg) = one_second_servo();
        let pi = hilbench_controllers::servo_pi::ServoPi::new(
            &dbc,
            hilbench_controllers::servo_pi::Gains { kp: 2.0, ki: 0.5 },
            hilbench_controllers::servo_pi::Params::default(),
        )
        .expect("controller");
        let mut dut = SentEarly {
            inner: pi,
            early,
            own: Outbox::new(),
        };
        constant_trial(&mut plant, &mut dut, &dbc, &bindings, &cfg, 30.0)
    };
    let on_time = trial(SimTime::ZERO);
    let early = trial(SimTime::from_micros(300));
    let (a, b) = (
        on_time.bus.command_latency.expect("commands timed"),
        early.bus.command_latency.expect("commands timed"),
    );
    assert_eq!(a.n, b.n);
    assert!(a.n > 100, "{} commands", a.n);
    for (x, y) in [
        (a.p50_us, b.p50_us),
        (a.p95_us, b.p95_us),
        (a.max_us, b.max_us),
    ] {
        assert!((y - x - 300.0).abs() < 1e-6, "{x} µs → {y} µs");
    }
    assert_eq!(on_time.trace.probes, early.trace.probes, "the same motion");
}
