//! One trial in virtual time: plant, bus and controller under the scheduler.
//!
//! Each event is handled with the plant stepped up to the last step boundary at or before the
//! event's time (the physics is on a fixed grid; events fall anywhere between). A [`Trial`]
//! holds the trial's state and has one handler per kind of event; in order of precedence at
//! equal times ([`Slot`]):
//!
//! 1. **Bus completion**: the frame in flight comes off the wire. Frames from the controller are
//!    decoded with the DBC and handed to the plant's inputs; frames from the rig and the harness
//!    go to the controller's inbox.
//! 2. **Publication** of a periodic message: its plant sensors are sampled (the sample time is the
//!    publication time), the reference is evaluated, and the frame is queued on the bus.
//! 3. **Controller wake-up**: the controller gets its inbox and its frames are queued; the next
//!    wake-up is the [`WakeSchedule`]'s answer.
//! 4. **Trace sample**: the reference and every plant probe are recorded.
//! 5. **Watchdog**: no valid command for the timeout: the actuators stop and the trial ends.
//! 6. **Heartbeat** lapse: the controller's heartbeat is missing for three of its cycles.
//! 7. **End** of the trial.
//!
//! The controller sees the plant only through frames; frames take their real time on the wire.

mod config;
mod handlers;
mod pacing;
mod slots;
mod wire;

pub use config::{Pacing, TrialConfig};
pub use wire::BUS_LOAD_WINDOW;

use crate::binding::{Bindings, NODES};
use crate::bus::{BusError, Delivered, FaultEvent, NodeId, SimBus};
use crate::loop_period::LoopPeriod;
use crate::sched::WakeSchedule;
use crate::trace::Trace;
use hilbench_core::dbc::{Dbc, EncodeError};
use hilbench_core::record::{RecordError, RecordSink};
use hilbench_core::reference::Reference;
use hilbench_core::result::{BusSummary, EndReason, Latency, RealtimeStats};
use hilbench_core::{
    Actuation, CanFrame, Controller, Outbox, Plant, PlantEvent, SimTime, TimedFrame,
};
use pacing::WallClock;
use slots::{Slot, Slots};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};

/// The most samples a trial's trace columns and latency vectors reserve up front (64 Ki, half a
/// MiB a column): a 15 s trial at 200 Hz needs 3,002; longer ones grow as they go.
const PREALLOCATED_SAMPLES: usize = 1 << 16;

/// Commands awaiting their actuation, at most: far more than any actuator chain holds (the
/// servo's 20 ms frame at a 1 kHz loop holds 20, the elbow's 70 ms delay a handful).
const AWAITING_MAX: usize = 4096;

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
    let mut trial = Trial::new(plant, dut, dbc, bindings, reference, cfg, rec)?;
    while let Some((slot, now)) = trial.slots.peek() {
        if stop.load(Ordering::Relaxed) {
            trial.end = EndReason::Interrupted;
            break;
        }
        if !trial.pace(slot, now) {
            break;
        }
        trial.step_plant_to(now);
        let go_on = match slot {
            Slot::Bus => trial.on_bus(now)?,
            Slot::Publication(k) => trial.on_publication(k, now)?,
            Slot::Wakeup => trial.on_wakeup(now, stop)?,
            Slot::Trace => trial.on_trace(now)?,
            Slot::Watchdog => trial.on_watchdog(now),
            Slot::Heartbeat => trial.on_heartbeat(now),
            Slot::End => false,
        };
        if !go_on {
            break;
        }
        trial.after_event();
    }
    trial.finish()
}

/// One trial's state: what [`run_trial`] builds, and its event handlers
/// (`handlers.rs`) change.
struct Trial<'a, P: ?Sized, C: ?Sized, R: ?Sized> {
    plant: &'a mut P,
    dut: &'a mut C,
    rec: &'a mut R,
    dbc: &'a Dbc,
    bindings: &'a Bindings,
    reference: &'a Reference,
    cfg: &'a TrialConfig,
    /// Per DBC message, its signals' names (for the recording).
    signal_names: Vec<Vec<&'a str>>,
    probe_names: Vec<&'static str>,
    harness_names: Vec<&'a str>,
    report_names: Vec<&'a str>,

    slots: Slots,
    /// Per publication, its counter signal's next value.
    counters: Vec<u32>,
    wakes: WakeSchedule,
    /// The wall clock of a real-time trial (`None`: virtual time).
    wall: Option<WallClock>,

    bus: SimBus,
    delivered: Vec<Delivered>,
    fault_events: Vec<FaultEvent>,
    /// Frames of one instant waiting to arbitrate together.
    batch: Vec<(NodeId, CanFrame)>,
    inbox: Vec<TimedFrame>,
    outbox: Outbox,
    /// DBC decode and encode scratch, as wide as the widest message.
    values: Vec<f64>,

    dt: SimTime,
    /// The end of the next physics step.
    next_step: SimTime,

    /// The last valid command's time.
    last_command: Option<SimTime>,
    lapses: u64,
    /// Controller frames accepted by the bus and not yet delivered, with their send time: the
    /// command latency through the bus is each one's delivery minus its send. A handful at most.
    in_transit: Vec<(u32, SimTime)>,
    latencies_ns: Vec<u64>,
    /// Commands handed to the plant and not yet acted on, as (handed over, sent): each one's
    /// command-to-motion latency is the first actuation at least as new as it minus its send.
    awaiting: VecDeque<(SimTime, SimTime)>,
    actuations: Vec<Actuation>,
    motion_ns: Vec<u64>,

    trace: Trace,
    probes: Vec<f64>,
    harness_now: Vec<f64>,
    /// The controller's `report_*` signals as last received.
    reports: Vec<f64>,
    /// (time, bus busy time) at the trace samples of the last [`BUS_LOAD_WINDOW`], for the load.
    busy_before: VecDeque<(SimTime, SimTime)>,

    summary: BusSummary,
    events: Vec<PlantEvent>,
    wakeups: u64,
    end: EndReason,
}

impl<'a, P, C, R> Trial<'a, P, C, R>
where
    P: Plant + ?Sized,
    C: Controller + ?Sized,
    R: RecordSink + ?Sized,
{
    /// The trial at time zero, every source's first event on the calendar.
    fn new(
        plant: &'a mut P,
        dut: &'a mut C,
        dbc: &'a Dbc,
        bindings: &'a Bindings,
        reference: &'a Reference,
        cfg: &'a TrialConfig,
        rec: &'a mut R,
    ) -> Result<Self, TrialError> {
        let n_pub = bindings.publications.len();
        let signal_names = dbc
            .messages()
            .iter()
            .map(|m| m.signals.iter().map(|s| s.name.as_str()).collect())
            .collect();
        let probe_names: Vec<&'static str> = plant.probes().iter().map(|s| s.name).collect();
        let mut slots = Slots::new(n_pub);
        for k in 0..n_pub {
            slots.set(Slot::Publication(k), SimTime::ZERO);
        }
        // A controller on its own clock is polled instead of woken on the loop period: one
        // across a link in real time, or an emulated MCU whose clock is the virtual one (the
        // adapters say so in the modes where the loop period does not apply).
        let mut wakes = WakeSchedule::new(
            LoopPeriod::new(cfg.loop_period, cfg.loop_phase, cfg.jitter, cfg.seed)
                .with_pass_variation(cfg.pass_variation),
            dut.capabilities().own_clock,
        );
        slots.set(Slot::Wakeup, wakes.first());
        slots.set(Slot::Trace, SimTime::ZERO);
        slots.set(Slot::End, cfg.duration);
        // The controller has one timeout's grace from the start to send its first command.
        if let Some(timeout) = cfg.watchdog {
            slots.set(Slot::Watchdog, timeout);
        }
        if let Some(timeout) = bindings.heartbeat_timeout {
            slots.set(Slot::Heartbeat, timeout);
        }
        // Sized for a typical trial and left to grow: a capacity computed from the scenario
        // (duration / period) would be an allocation the input sizes without a bound. What a run
        // may grow to is checked beforehand against `budget::MEMORY_BUDGET_BYTES`.
        let wakeups_expected = cfg.duration.as_nanos() / cfg.loop_period.as_nanos().max(1) + 1;
        let latency_capacity = usize::try_from(wakeups_expected.saturating_mul(2))
            .unwrap_or(usize::MAX)
            .min(PREALLOCATED_SAMPLES);
        let bus = SimBus::with_faults(cfg.bitrate, NODES, cfg.faults.clone(), cfg.seed)?;
        let dt = plant.step_period();
        let n_probes = plant.probes().len();
        let expected =
            usize::try_from(cfg.duration.as_nanos() / cfg.trace_period.as_nanos().max(1))
                .unwrap_or(usize::MAX)
                .saturating_add(2)
                .min(PREALLOCATED_SAMPLES);
        let n_harness = cfg.harness_signals.len();
        let n_reports = bindings.reports.len();
        let trace = Trace::with_capacity(n_probes, expected)
            .with_extra_columns(n_harness, n_reports, expected);
        Ok(Trial {
            signal_names,
            probe_names,
            harness_names: cfg
                .harness_signals
                .iter()
                .map(|(n, _)| n.as_str())
                .collect(),
            report_names: bindings.reports.iter().map(String::as_str).collect(),
            slots,
            counters: vec![0u32; n_pub],
            wakes,
            wall: WallClock::start(&cfg.pacing),
            bus,
            delivered: Vec::new(),
            fault_events: Vec::new(),
            batch: Vec::new(),
            inbox: Vec::new(),
            outbox: Outbox::new(),
            values: vec![0.0; dbc.widest_message()],
            dt,
            next_step: dt,
            last_command: None,
            lapses: 0,
            in_transit: Vec::with_capacity(8),
            latencies_ns: Vec::with_capacity(latency_capacity),
            awaiting: VecDeque::with_capacity(64),
            actuations: Vec::new(),
            motion_ns: Vec::with_capacity(latency_capacity),
            trace,
            probes: vec![0.0; n_probes],
            harness_now: vec![0.0; n_harness],
            reports: vec![f64::NAN; n_reports],
            busy_before: VecDeque::new(),
            summary: BusSummary::default(),
            events: Vec::new(),
            wakeups: 0,
            end: EndReason::Finished,
            plant,
            dut,
            rec,
            dbc,
            bindings,
            reference,
            cfg,
        })
    }

    /// In real time, waits for the event's wall-clock time; `false` when the harness got there
    /// too late and the trial has ended as the host's fault.
    #[inline]
    fn pace(&mut self, slot: Slot, now: SimTime) -> bool {
        let Some(wall) = &mut self.wall else {
            return true;
        };
        let wake_period = (slot == Slot::Wakeup).then(|| self.wakes.period());
        match wall.wait(now, wake_period) {
            Ok(()) => true,
            Err(stalled) => {
                self.on_harness_overrun(now, stalled);
                false
            }
        }
    }

    /// Physics up to the last step boundary at or before `now`.
    #[inline]
    fn step_plant_to(&mut self, now: SimTime) {
        // In locals: through `self`, each step's time would go back to memory around the call.
        let (mut next, dt) = (self.next_step, self.dt);
        if next > now {
            return;
        }
        let plant = &mut *self.plant;
        while next <= now {
            plant.step(next);
            next += dt;
        }
        self.next_step = next;
    }

    /// The trial's figures, once it has ended; its events go to the recording.
    fn finish(mut self) -> Result<TrialOutput, TrialError> {
        let stats = self.bus.stats();
        let mut summary = self.summary;
        summary.frames = stats.frames;
        summary.load = stats.load(self.cfg.duration);
        summary.dropped = stats.dropped;
        // The bus's own (injected `corrupt` faults), and those of a controller the bus could not
        // carry a frame of (an emulated MCP2515 at another bit rate).
        summary.error_frames = stats.error_frames + self.dut.error_frames();
        summary.duplicates = stats.duplicates;
        summary.delayed = stats.delayed;
        summary.bus_off = stats.bus_off;
        summary.command_latency = Latency::of(&mut self.latencies_ns);
        summary.command_to_motion = Latency::of(&mut self.motion_ns);
        self.events.sort_by_key(|e| e.t);
        for e in &self.events {
            self.rec.event(e.t, e.kind, &e.detail)?;
        }
        let realtime = self
            .wall
            .map(|w| w.stats(&self.cfg.pacing, self.wakes.poll_period()));
        Ok(TrialOutput {
            trace: self.trace,
            end: self.end,
            bus: summary,
            dut_wakeups: self.wakeups,
            events: self.events,
            heartbeat_monitored: self.bindings.heartbeat_timeout.is_some(),
            heartbeat_lapses: self.lapses,
            realtime,
        })
    }
}
