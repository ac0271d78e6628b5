//! One trial in virtual time: plant, bus and controller under the scheduler.
//!
//! Each event is handled with the plant stepped up to the last step boundary at or before the
//! event's time (the physics is on a fixed grid; events fall anywhere between). In order of
//! precedence at equal times:
//!
//! 1. **Bus completion**: the frame in flight comes off the wire. Frames from the controller are
//!    decoded with the DBC and handed to the plant's inputs; frames from the rig and the harness
//!    go to the controller's inbox.
//! 2. **Publication** of a periodic message: its plant sensors are sampled (the sample time is the
//!    publication time), the reference is evaluated, and the frame is queued on the bus.
//! 3. **Controller wake-up**: the controller gets its inbox and its frames are queued.
//! 4. **Trace sample**: the reference and every plant probe are recorded.
//! 5. **End** of the trial.
//!
//! The controller sees the plant only through frames; frames take their real time on the wire.

use crate::binding::{Bindings, Source, Target, NODES, NODE_DUT, NODE_NAMES};
use crate::bus::{BusError, Delivered, FaultEvent, NodeId, ResolvedFault, SimBus};
use crate::loop_period::LoopPeriod;
use crate::sched::Calendar;
use crate::trace::{Trace, BUS_LOAD_COLUMN};
use hilbench_core::dbc::{Dbc, EncodeError};
use hilbench_core::record::{RecordError, RecordSink};
use hilbench_core::reference::Reference;
use hilbench_core::result::{BusSummary, EndReason, Latency, RealtimeStats};
use hilbench_core::scenario::{Jitter, PassVariation};
use hilbench_core::{
    Actuation, CanFrame, Controller, ControllerError, Frame, Outbox, Plant, PlantEvent, SimTime,
    TimedFrame,
};
use std::sync::atomic::{AtomicBool, Ordering};

/// The most samples a trial's trace columns and latency vectors reserve up front (64 Ki, half a
/// MiB a column): a 15 s trial at 200 Hz needs 3,002; longer ones grow as they go.
const PREALLOCATED_SAMPLES: usize = 1 << 16;

/// Timing of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialConfig {
    /// Length.
    pub duration: SimTime,
    /// Bus bit rate, bit/s.
    pub bitrate: u32,
    /// Controller loop period.
    pub loop_period: SimTime,
    /// First controller wake-up.
    pub loop_phase: SimTime,
    /// Wake-up latency.
    pub jitter: Option<Jitter>,
    /// Variation of each pass's length, accumulating (000 Figure 46; `None`: none).
    pub pass_variation: Option<PassVariation>,
    /// Trace sample period.
    pub trace_period: SimTime,
    /// Seed of the trial (the loop-period draws; the plant and controller own theirs).
    pub seed: u64,
    /// Command watchdog: the longest time without a valid command before the harness stops the
    /// actuators and ends the trial (`None`: off).
    pub watchdog: Option<SimTime>,
    /// Bus faults to inject (drawn from the trial seed).
    pub faults: Vec<ResolvedFault>,
    /// The scenario's named harness signals ([`crate::binding::Source::Harness`] indexes it),
    /// with their names for the record.
    pub harness_signals: Vec<(String, Reference)>,
    /// Virtual time (as fast as the CPU allows) or paced by the wall clock.
    pub pacing: Pacing,
}

impl TrialConfig {
    /// A trial of `duration` with a scenario file's defaults: 500 kbit/s, a 5 ms loop first
    /// waking at 1 ms, no jitter or pass variation, a 5 ms trace, seed 1, the 0.1 s watchdog,
    /// no faults or harness signals, in virtual time. Tests and benches change what they need
    /// with struct update syntax.
    pub fn new(duration: SimTime) -> Self {
        TrialConfig {
            duration,
            bitrate: 500_000,
            loop_period: SimTime::from_millis(5),
            loop_phase: SimTime::from_millis(1),
            jitter: None,
            pass_variation: None,
            trace_period: SimTime::from_millis(5),
            seed: 1,
            watchdog: Some(SimTime::from_millis(100)),
            faults: Vec::new(),
            harness_signals: Vec::new(),
            pacing: Pacing::Virtual,
        }
    }

    /// Trial `seed`'s timing as scenario `sc` gives it, for a trial of `duration` (a sweep's
    /// points differ in length), with the run's resolved faults and pacing.
    pub fn from_scenario(
        sc: &hilbench_core::scenario::Scenario,
        duration: SimTime,
        seed: u64,
        faults: Vec<ResolvedFault>,
        pacing: Pacing,
    ) -> Self {
        TrialConfig {
            duration,
            bitrate: sc.bitrate,
            loop_period: sc.loop_period,
            loop_phase: sc.loop_phase,
            jitter: sc.jitter,
            pass_variation: sc.pass_variation,
            trace_period: sc.trace_period,
            seed,
            watchdog: sc.watchdog,
            faults,
            harness_signals: sc.harness_signals.clone(),
            pacing,
        }
    }
}

/// How the engine relates virtual time to the wall clock.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Pacing {
    /// As fast as the CPU allows; deterministic (the default).
    #[default]
    Virtual,
    /// Each event waits for its wall-clock time (trial start + its virtual time), for firmware
    /// that cannot be stepped. `spin` is the margin before each deadline spent spinning instead
    /// of sleeping (zero: sleep only); the OS's wake-up latency is what a sleep-only pacer
    /// adds, and the spin hides most of it at the cost of a busy core.
    WallClock {
        /// Spin margin.
        spin: std::time::Duration,
        /// The most the harness may reach an event after its wall-clock time before the trial
        /// ends as [`EndReason::HarnessOverrun`] (the scenario's `[realtime]
        /// max_harness_stall_s`).
        max_stall: std::time::Duration,
        /// How the pacing thread is scheduled, in words, for the result (see
        /// [`RealtimeStats::scheduling`]).
        scheduling: String,
    },
}

/// A stall forced on the harness for tests: `HILBENCH_TEST_HARNESS_STALL="T_S,STALL_S"` makes a
/// real-time trial sleep STALL_S seconds of wall time when it reaches virtual time T_S, as a
/// loaded host would stall it. Read only in real time; malformed values are ignored.
const TEST_STALL_VAR: &str = "HILBENCH_TEST_HARNESS_STALL";

fn test_stall() -> Option<(SimTime, std::time::Duration)> {
    let v = std::env::var(TEST_STALL_VAR).ok()?;
    let (t, d) = v.split_once(',')?;
    let t = SimTime::from_secs_f64(t.trim().parse().ok()?)?;
    let d: f64 = d.trim().parse().ok()?;
    (d.is_finite() && (0.0..=60.0).contains(&d)).then(|| (t, std::time::Duration::from_secs_f64(d)))
}

/// Sleeps, then spins, until `deadline`.
fn pace_until(deadline: std::time::Instant, spin: std::time::Duration) {
    let now = std::time::Instant::now();
    if deadline <= now {
        return;
    }
    let left = deadline - now;
    if left > spin {
        std::thread::sleep(left - spin);
    }
    while std::time::Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

/// What a trial produced.
#[derive(Clone, Debug)]
pub struct TrialOutput {
    /// The recorded time series.
    pub trace: Trace,
    /// Why it ended.
    pub end: EndReason,
    /// Bus figures.
    pub bus: BusSummary,
    /// Controller wake-ups.
    pub dut_wakeups: u64,
    /// Plant safety events and the harness's own (watchdog, lost heartbeats), in time order.
    pub events: Vec<PlantEvent>,
    /// Whether the controller's heartbeat was monitored (its DBC has one with a cycle time).
    pub heartbeat_monitored: bool,
    /// Times the controller's heartbeat lapsed (missing for three cycles).
    pub heartbeat_lapses: u64,
    /// How the wall clock kept pace (real-time trials only).
    pub realtime: Option<RealtimeStats>,
}

/// A harness fault that stops a trial (as opposed to a controller fault, which is graded).
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    /// A published value does not fit its DBC signal (e.g. a reference beyond the setpoint's range).
    #[error("cannot encode message `{message}` at t = {t}: {source}")]
    Encode {
        /// Message.
        message: String,
        /// When.
        t: SimTime,
        /// Why.
        #[source]
        source: EncodeError,
    },
    /// The bus refused an operation (an engine bug if it happens).
    #[error("bus: {0}")]
    Bus(#[from] BusError),
    /// The recording could not be written.
    #[error("recording: {0}")]
    Record(#[from] RecordError),
}

/// Commands awaiting their actuation, at most: far more than any actuator chain holds (the
/// servo's 20 ms frame at a 1 kHz loop holds 20, the elbow's 70 ms delay a handful).
const AWAITING_MAX: usize = 4096;

const SLOT_BUS: usize = 0;
const SLOT_PUB: usize = 1;

/// Runs one trial of `plant` under `dut`.
///
/// Every completed frame, published signal set, decoded command, trace sample and event goes to
/// `rec` (pass `&mut ()` for no recording: the calls then compile to nothing). When `stop` is
/// set (Ctrl-C), the trial ends at the next event as [`EndReason::Interrupted`].
#[allow(clippy::too_many_arguments)] // the trial's distinct inputs; bundling them would hide that
pub fn run_trial<P, C, R>(
    plant: &mut P,
    dut: &mut C,
    dbc: &Dbc,
    bindings: &Bindings,
    reference: &Reference,
    cfg: &TrialConfig,
    rec: &mut R,
    stop: &AtomicBool,
) -> Result<TrialOutput, TrialError>
where
    P: Plant + ?Sized,
    C: Controller + ?Sized,
    R: RecordSink + ?Sized,
{
    let n_pub = bindings.publications.len();
    let signal_names: Vec<Vec<&str>> = dbc
        .messages()
        .iter()
        .map(|m| m.signals.iter().map(|s| s.name.as_str()).collect())
        .collect();
    let probe_names: Vec<&str> = plant.probes().iter().map(|s| s.name).collect();
    let slot_dut = SLOT_PUB + n_pub;
    let slot_trace = slot_dut + 1;
    let slot_watchdog = slot_trace + 1;
    let slot_heartbeat = slot_watchdog + 1;
    let slot_end = slot_heartbeat + 1;
    let mut cal = Calendar::new(slot_end + 1);
    for i in 0..n_pub {
        cal.set(SLOT_PUB + i, SimTime::ZERO);
    }
    let mut counters = vec![0u32; n_pub];
    let mut loop_period = LoopPeriod::new(cfg.loop_period, cfg.loop_phase, cfg.jitter, cfg.seed)
        .with_pass_variation(cfg.pass_variation);
    // A controller on its own clock is polled instead of woken on the loop period: one across
    // a link in real time, or an emulated MCU whose clock is the virtual one (the adapters
    // return `None` in the modes where the loop period applies).
    let poll = dut.capabilities().poll_period();
    cal.set(
        slot_dut,
        match poll {
            Some(_) => SimTime::ZERO,
            None => loop_period.next_wake(),
        },
    );
    let wake_period = poll.unwrap_or(cfg.loop_period);
    cal.set(slot_trace, SimTime::ZERO);
    cal.set(slot_end, cfg.duration);
    // The controller has one timeout's grace from the start to send its first command.
    if let Some(timeout) = cfg.watchdog {
        cal.set(slot_watchdog, timeout);
    }
    if let Some(timeout) = bindings.heartbeat_timeout {
        cal.set(slot_heartbeat, timeout);
    }
    let mut last_command = None;
    let mut lapses = 0u64;
    // Controller frames accepted by the bus and not yet delivered, with their send time: the
    // command latency through the bus is each one's delivery minus its send. A handful at most.
    let mut in_transit: Vec<(u32, SimTime)> = Vec::with_capacity(8);
    // Sized for a typical trial and left to grow: a capacity computed from the scenario
    // (duration / period) would be an allocation the input sizes without a bound. What a run
    // may grow to is checked beforehand against `budget::MEMORY_BUDGET_BYTES`.
    let wakeups_expected = cfg.duration.as_nanos() / cfg.loop_period.as_nanos().max(1) + 1;
    let latency_capacity = usize::try_from(wakeups_expected.saturating_mul(2))
        .unwrap_or(usize::MAX)
        .min(PREALLOCATED_SAMPLES);
    let mut latencies_ns: Vec<u64> = Vec::with_capacity(latency_capacity);
    // Commands handed to the plant and not yet acted on, as (handed over, sent): each one's
    // command-to-motion latency is the first actuation at least as new as it minus its send.
    let mut awaiting: std::collections::VecDeque<(SimTime, SimTime)> =
        std::collections::VecDeque::with_capacity(64);
    let mut actuations: Vec<Actuation> = Vec::new();
    let mut motion_ns: Vec<u64> = Vec::with_capacity(latency_capacity);

    let mut bus = SimBus::with_faults(cfg.bitrate, NODES, cfg.faults.clone(), cfg.seed)?;
    let mut delivered: Vec<Delivered> = Vec::new();
    let mut fault_events: Vec<FaultEvent> = Vec::new();
    let dt = plant.step_period();
    // The end of the next physics step.
    let mut next_step = dt;
    let n_probes = plant.probes().len();
    let expected = usize::try_from(cfg.duration.as_nanos() / cfg.trace_period.as_nanos().max(1))
        .unwrap_or(usize::MAX)
        .saturating_add(2)
        .min(PREALLOCATED_SAMPLES);
    let n_harness = cfg.harness_signals.len();
    let n_reports = bindings.reports.len();
    let mut trace =
        Trace::with_capacity(n_probes, expected).with_extra_columns(n_harness, n_reports, expected);
    let harness_names: Vec<&str> = cfg
        .harness_signals
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    let report_names: Vec<&str> = bindings.reports.iter().map(String::as_str).collect();
    let mut harness_now = vec![0.0; n_harness];
    // (time, bus busy time) at the trace samples of the last BUS_LOAD_WINDOW, for the load.
    let mut busy_before: std::collections::VecDeque<(SimTime, SimTime)> =
        std::collections::VecDeque::new();
    let mut reports = vec![f64::NAN; n_reports];
    let widest = dbc.widest_message();
    let mut values = vec![0.0; widest];
    let mut inbox: Vec<TimedFrame> = Vec::new();
    let mut outbox = Outbox::new();
    let mut batch: Vec<(NodeId, CanFrame)> = Vec::new();
    let mut summary = BusSummary::default();
    let mut events = Vec::new();
    let mut wakeups = 0u64;
    let mut end = EndReason::Finished;
    let mut probes = vec![0.0; n_probes];
    let wall_start = std::time::Instant::now();
    let mut lateness_ns: Vec<u64> = Vec::new();
    let mut overruns = 0u64;
    let mut stall = match cfg.pacing {
        Pacing::Virtual => None,
        Pacing::WallClock { .. } => test_stall(),
    };

    while let Some((slot, now)) = cal.peek() {
        if stop.load(Ordering::Relaxed) {
            end = EndReason::Interrupted;
            break;
        }
        if let Pacing::WallClock {
            spin, max_stall, ..
        } = cfg.pacing
        {
            let deadline = wall_start + std::time::Duration::from_nanos(now.as_nanos());
            if let Some((at, d)) = stall {
                if now >= at {
                    std::thread::sleep(d);
                    stall = None;
                }
            }
            pace_until(deadline, spin);
            let late = std::time::Instant::now().saturating_duration_since(deadline);
            // The harness's own lateness, at every event: past the tolerance, whatever happens
            // next (a watchdog that sees no command, a controller answering "late") is the
            // host's doing, and the trial ends before it is graded as the controller's.
            if late > max_stall {
                plant.safe_stop(now);
                events.push(PlantEvent {
                    t: now,
                    kind: "harness_overrun",
                    detail: format!(
                        "the harness reached t = {:.3} s {:.1} ms late (tolerance {:.1} ms): \
                         actuators stopped, the trial ends as the host's fault",
                        now.as_secs_f64(),
                        late.as_secs_f64() * 1e3,
                        max_stall.as_secs_f64() * 1e3
                    ),
                });
                end = EndReason::HarnessOverrun {
                    t_s: now.as_secs_f64(),
                    late_s: late.as_secs_f64(),
                    tolerance_s: max_stall.as_secs_f64(),
                };
                break;
            }
            if slot == slot_dut {
                let late_ns = u64::try_from(late.as_nanos()).unwrap_or(u64::MAX);
                if late_ns >= wake_period.as_nanos() {
                    overruns += 1;
                }
                lateness_ns.push(late_ns);
            }
        }
        // Physics up to the last step boundary at or before `now`.
        while next_step <= now {
            plant.step(next_step);
            next_step += dt;
        }
        match slot {
            SLOT_BUS => {
                bus.advance(now, &mut delivered);
                schedule_bus(&bus, &mut cal);
                for done in delivered.drain(..) {
                    let mut sent_at = None;
                    if done.from == NODE_DUT && !done.duplicate {
                        let id = done.frame.raw_id();
                        if let Some(k) = in_transit.iter().position(|(i, _)| *i == id) {
                            let (_, sent) = in_transit.remove(k);
                            latencies_ns.push((done.t_end - sent).as_nanos());
                            sent_at = Some(sent);
                        }
                    }
                    // On the wire either way; a dropped frame never reaches the receivers.
                    rec.frame(done.t_end, NODE_NAMES[done.from], &done.frame)?;
                    if done.dropped {
                        continue;
                    }
                    if done.from == NODE_DUT {
                        let got = deliver_command(
                            plant,
                            dbc,
                            bindings,
                            &done.frame,
                            now,
                            &mut values,
                            &mut reports,
                            &mut summary,
                        );
                        if let Some(i) = got.decoded {
                            let names = &signal_names[i];
                            rec.values(
                                now,
                                &dbc.messages()[i].name,
                                names,
                                &values[..names.len()],
                            )?;
                        }
                        if got.command {
                            if let Some(sent) = sent_at {
                                // Bounded: a plant that never reports actuations (or a stopped
                                // one) must not grow it with the run.
                                if awaiting.len() == AWAITING_MAX {
                                    awaiting.pop_front();
                                }
                                awaiting.push_back((now, sent));
                            }
                            last_command = Some(now);
                            if let Some(timeout) = cfg.watchdog {
                                cal.set(slot_watchdog, now + timeout);
                            }
                        }
                        if let (true, Some(timeout)) = (got.heartbeat, bindings.heartbeat_timeout) {
                            cal.set(slot_heartbeat, now + timeout);
                        }
                    } else {
                        // The decoded channel holds what the receivers got: the values
                        // decoded from the frame that went on the wire, at its wire time.
                        if rec.records_values() {
                            if let Some(i) = dbc.message_index_by_id(done.frame.id()) {
                                let names = &signal_names[i];
                                let out = &mut values[..names.len()];
                                if dbc.messages()[i].decode(&done.frame, out).is_ok() {
                                    rec.values(done.t_end, &dbc.messages()[i].name, names, out)?;
                                }
                            }
                        }
                        inbox.push(TimedFrame {
                            t: done.t_end,
                            frame: done.frame,
                        });
                    }
                }
            }
            s if s < slot_dut => {
                let p = &bindings.publications[s - SLOT_PUB];
                let m = &dbc.messages()[p.message];
                let now_s = now.as_secs_f64();
                let k = s - SLOT_PUB;
                for (v, src) in values.iter_mut().zip(&p.sources) {
                    *v = match *src {
                        Source::PlantOutput(o) => plant.sample(now, o),
                        Source::Reference => reference.value(now_s),
                        Source::Harness(h) => cfg.harness_signals[h].1.value(now_s),
                        Source::Counter { max } => {
                            f64::from(counters[k] % max.saturating_add(1).max(1))
                        }
                    };
                }
                counters[k] = counters[k].wrapping_add(1);
                let frame =
                    m.encode(&values[..p.sources.len()])
                        .map_err(|source| TrialError::Encode {
                            message: m.name.clone(),
                            t: now,
                            source,
                        })?;
                batch.push((p.node, frame));
                cal.set(s, now + p.period);
                // Publications due at the same instant arbitrate together.
                if !matches!(cal.peek(), Some((next, t)) if t == now && next < slot_dut) {
                    submit(&mut bus, &mut cal, now, &mut batch, &mut summary)?;
                }
            }
            s if s == slot_dut => {
                wakeups += 1;
                outbox.begin(now);
                let result = dut.step(now, &inbox, &mut outbox);
                inbox.clear();
                dut.drain_events(&mut events);
                let step = match result {
                    Ok(step) => step,
                    Err(e) => {
                        let t_s = now.as_secs_f64();
                        end = match e {
                            // A signal came while the harness waited on the controller, or the
                            // controller died of the terminal's Ctrl-C with the harness: the user
                            // stopped the trial, the controller did not fail it.
                            _ if stop.load(Ordering::Relaxed) => EndReason::Interrupted,
                            ControllerError::Interrupted(_) => EndReason::Interrupted,
                            ControllerError::Flood(message) => {
                                EndReason::ControllerFlood { message, t_s }
                            }
                            ControllerError::Exited {
                                status,
                                stderr_tail,
                            } => EndReason::DutExited {
                                status,
                                stderr_tail,
                                t_s,
                            },
                            ControllerError::TimedOut(message) => {
                                EndReason::DutTimedOut { message, t_s }
                            }
                            e => EndReason::ControllerFailed {
                                message: e.to_string(),
                            },
                        };
                        // The controller is gone: the actuators go to their safe state, as the
                        // watchdog would put them.
                        plant.safe_stop(now);
                        break;
                    }
                };
                batch.extend(outbox.sent().iter().map(|(f, _)| (NODE_DUT, *f)));
                let before = in_transit.len();
                in_transit.extend(outbox.sent().iter().map(|(f, sent)| (f.raw_id(), *sent)));
                if !submit(&mut bus, &mut cal, now, &mut batch, &mut summary)? {
                    in_transit.truncate(before);
                }
                match poll {
                    Some(p) => cal.set(slot_dut, now + p),
                    None => {
                        // A slow code path pushes the next wake-ups out (000 Figure 46).
                        loop_period.delay(step.overrun);
                        cal.set(slot_dut, loop_period.next_wake());
                    }
                }
            }
            s if s == slot_trace => {
                for (i, v) in probes.iter_mut().enumerate() {
                    *v = plant.probe(i);
                }
                let r = reference.value(now.as_secs_f64());
                trace.push(now.as_secs_f64(), r, &probes);
                for (v, (_, h)) in harness_now.iter_mut().zip(&cfg.harness_signals) {
                    *v = h.value(now.as_secs_f64());
                }
                trace.push_extra(&harness_now, &reports);
                let busy = bus.stats().busy;
                let load_pct = bus_load_pct(&mut busy_before, now, busy);
                trace.push_bus_load(load_pct);
                rec.values(now, "truth", &probe_names, &probes)?;
                rec.values(now, "reference", &["reference"], &[r])?;
                if n_harness > 0 {
                    rec.values(now, "harness", &harness_names, &harness_now)?;
                }
                if n_reports > 0 {
                    rec.values(now, "reports", &report_names, &reports)?;
                }
                rec.values(now, "bus", &[BUS_LOAD_COLUMN], &[load_pct])?;
                cal.set(slot_trace, now + cfg.trace_period);
            }
            s if s == slot_watchdog => {
                let timeout = cfg.watchdog.unwrap_or(SimTime::ZERO);
                plant.safe_stop(now);
                let last_s = last_command.map_or(0.0, SimTime::as_secs_f64);
                events.push(PlantEvent {
                    t: now,
                    kind: "watchdog",
                    detail: match last_command {
                        Some(t) => format!(
                            "no valid command since {:.3} s (timeout {:.3} s): actuators stopped",
                            t.as_secs_f64(),
                            timeout.as_secs_f64()
                        ),
                        None => format!(
                            "no valid command within the first {:.3} s: actuators stopped",
                            timeout.as_secs_f64()
                        ),
                    },
                });
                end = EndReason::WatchdogExpired {
                    last_command_s: last_s,
                    timeout_s: timeout.as_secs_f64(),
                };
                break;
            }
            s if s == slot_heartbeat => {
                lapses += 1;
                events.push(PlantEvent {
                    t: now,
                    kind: "dut_heartbeat_lost",
                    detail: "the controller's heartbeat is missing for three of its cycles".into(),
                });
                // Re-armed when the next heartbeat arrives.
                cal.clear(slot_heartbeat);
            }
            _ => break, // the end
        }
        plant.drain_events(&mut events);
        plant.drain_actuations(&mut actuations);
        for a in actuations.drain(..) {
            while let Some(&(received, sent)) = awaiting.front() {
                if received > a.received {
                    break;
                }
                awaiting.pop_front();
                motion_ns.push(a.applied.saturating_sub(sent).as_nanos());
            }
        }
        bus.drain_fault_events(&mut fault_events);
        for f in fault_events.drain(..) {
            if f.kind == "bus_off" && f.node == NODE_DUT {
                in_transit.clear(); // flushed: never delivered
            }
            let node = NODE_NAMES.get(f.node).copied().unwrap_or("?");
            events.push(PlantEvent {
                t: f.t,
                kind: "bus_fault",
                detail: format!("{} (id 0x{:X}, node {node}): {}", f.kind, f.id, f.detail),
            });
        }
    }
    let stats = bus.stats();
    summary.frames = stats.frames;
    summary.load = stats.load(cfg.duration);
    summary.dropped = stats.dropped;
    // The bus's own (injected `corrupt` faults), and those of a controller the bus could not
    // carry a frame of (an emulated MCP2515 at another bit rate).
    summary.error_frames = stats.error_frames + dut.error_frames();
    summary.duplicates = stats.duplicates;
    summary.delayed = stats.delayed;
    summary.bus_off = stats.bus_off;
    summary.command_latency = Latency::of(&mut latencies_ns);
    summary.command_to_motion = Latency::of(&mut motion_ns);
    events.sort_by_key(|e| e.t);
    for e in &events {
        rec.event(e.t, e.kind, &e.detail)?;
    }
    let realtime = match cfg.pacing {
        Pacing::Virtual => None,
        Pacing::WallClock {
            spin,
            ref scheduling,
            ..
        } => Some(RealtimeStats {
            period_error: Latency::of(&mut lateness_ns).unwrap_or_default(),
            overruns,
            pacer: if spin.is_zero() {
                "sleep".into()
            } else {
                format!("sleep+spin ({} µs)", spin.as_micros())
            },
            poll_us: poll.map(|p| p.as_nanos() as f64 / 1000.0),
            scheduling: Some(scheduling.clone()),
        }),
    };
    Ok(TrialOutput {
        trace,
        end,
        bus: summary,
        dut_wakeups: wakeups,
        events,
        heartbeat_monitored: bindings.heartbeat_timeout.is_some(),
        heartbeat_lapses: lapses,
        realtime,
    })
}

/// Queues `batch` on the bus at `now` and reschedules the bus. Frames of a node that is bus-off
/// are refused and counted, as are frames that find their node's queue full (a controller's
/// full mailbox): both are bus conditions the trial survives, never harness faults.
///
/// Returns whether every frame of the batch was queued.
fn submit(
    bus: &mut SimBus,
    cal: &mut Calendar,
    now: SimTime,
    batch: &mut Vec<(NodeId, CanFrame)>,
    summary: &mut BusSummary,
) -> Result<bool, TrialError> {
    let before = batch.len();
    batch.retain(|(node, _)| !bus.is_bus_off(*node));
    summary.refused_bus_off += (before - batch.len()) as u64;
    let mut all = batch.len() == before;
    if batch.is_empty() {
        return Ok(all);
    }
    match bus.submit_batch(now, batch) {
        Ok(_) => {}
        Err(BusError::QueueFull { .. }) => {
            summary.queue_overflows += batch.len() as u64;
            all = false;
        }
        Err(BusError::BusOff { .. }) => {
            summary.refused_bus_off += batch.len() as u64;
            all = false;
        }
        Err(e) => return Err(e.into()),
    }
    batch.clear();
    schedule_bus(bus, cal);
    Ok(all)
}

/// Points the bus's calendar slot at the next time the bus needs attention.
fn schedule_bus(bus: &SimBus, cal: &mut Calendar) {
    match bus.next_event() {
        Some(t) => cal.set(SLOT_BUS, t),
        None => cal.clear(SLOT_BUS),
    }
}

/// What a frame from the controller carried.
#[derive(Copy, Clone, Debug, Default)]
struct Got {
    /// The frame decoded: its DBC message index (its values are in the scratch buffer).
    decoded: Option<usize>,
    /// A valid command reached the plant.
    command: bool,
    /// The controller's heartbeat.
    heartbeat: bool,
}

/// Decodes a frame from the controller and hands its commands to the plant. Unknown ids, wrong
/// lengths and values outside their DBC range are counted and not applied (as a drive rejects
/// a bad command frame).
#[allow(clippy::too_many_arguments)] // the frame, its decode scratch and where each kind of signal goes
fn deliver_command<P: Plant + ?Sized>(
    plant: &mut P,
    dbc: &Dbc,
    bindings: &Bindings,
    frame: &CanFrame,
    now: SimTime,
    values: &mut [f64],
    reports: &mut [f64],
    summary: &mut BusSummary,
) -> Got {
    let mut got = Got::default();
    let Some(i) = dbc.message_index_by_id(frame.id()) else {
        summary.unknown_frames += 1;
        return got;
    };
    let Some(Some(targets)) = bindings.commands.get(i) else {
        summary.unknown_frames += 1; // a rig-side id sent by the controller
        return got;
    };
    let m = &dbc.messages()[i];
    let values = &mut values[..m.signals.len()];
    if m.decode(frame, values).is_err() {
        summary.bad_frames += 1;
        return got;
    }
    got.decoded = Some(i);
    let in_range = m
        .signals
        .iter()
        .zip(values.iter())
        .all(|(s, v)| s.min >= s.max || (s.min..=s.max).contains(v));
    if !in_range {
        summary.out_of_range_commands += 1;
        return got;
    }
    for (v, target) in values.iter().zip(targets) {
        match *target {
            Target::PlantInput(input) => {
                plant.command(now, input, *v);
                got.command = true;
            }
            Target::Heartbeat => got.heartbeat = true,
            Target::Report(k) => reports[k] = *v,
            Target::Ignore => {}
        }
    }
    got
}

/// The window of the trace's bus load ([`Trace::bus_load`]): long enough to hold several frames
/// of every periodic message, so the load does not flicker with which frames happened to
/// complete in one trace interval.
pub const BUS_LOAD_WINDOW: SimTime = SimTime::from_millis(100);

/// The bus load over the last [`BUS_LOAD_WINDOW`] (from the latest trace sample at or before
/// its start, or from the first), %, given the busy time `busy` at `now`; `history` holds the
/// earlier samples' (time, busy time) and is updated.
fn bus_load_pct(
    history: &mut std::collections::VecDeque<(SimTime, SimTime)>,
    now: SimTime,
    busy: SimTime,
) -> f64 {
    history.push_back((now, busy));
    let start = now.saturating_sub(BUS_LOAD_WINDOW);
    while history.len() > 1 && history.get(1).is_some_and(|s| s.0 <= start) {
        history.pop_front();
    }
    let Some(&(t0, b0)) = history.front() else {
        return 0.0;
    };
    match now.saturating_sub(t0).as_nanos() {
        0 => 0.0,
        dt => (busy.saturating_sub(b0).as_nanos() as f64 / dt as f64 * 100.0).min(100.0),
    }
}
