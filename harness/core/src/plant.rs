//! The [`Plant`] trait: a rig and its specimen as a pure step function.
//!
//! # Contract
//!
//! A plant owns its physics state, its sensor chains and its actuator chains, and nothing else:
//! no clocks, threads, sockets or files. The engine drives it:
//!
//! 1. [`Plant::step`] advances the physics by exactly one [`Plant::step_period`]; `now` is the
//!    time at the end of that step. Steps are contiguous from time zero.
//! 2. [`Plant::command`] hands the plant a command value at the time its frame came off the bus.
//!    The plant's actuator chain (transport delay, PWM frame, rate limits…) decides when it takes
//!    effect physically.
//! 3. [`Plant::sample`] reads a sensor through its chain (noise, spikes, ADC…) at `now`. Sampling
//!    may consume the sensor's random stream, so the engine samples each sensor exactly once per
//!    publication.
//! 4. [`Plant::safe_stop`] puts the actuators in their safe state for good (the harness's
//!    command watchdog calls it when the controller falls silent).
//! 5. [`Plant::drain_actuations`] reports when each command took physical effect (left the
//!    actuator chain's delays and holds and acted on the physics), stamped with the time the
//!    command was handed over, so the engine can measure command-to-motion latency.
//! 6. [`Plant::probe`] reads ground truth and diagnostics for grading and traces; it never
//!    consumes randomness and the controller under test never sees it.
//!
//! Signals are addressed by index into the plant's static signal tables, looked up once by name
//! when a scenario is bound, so the per-step path does no string work.

use crate::time::SimTime;

/// A named signal with its unit.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct SignalSpec {
    /// The name a DBC signal or a scenario uses to refer to it, e.g. `pot_adc_counts`.
    pub name: &'static str,
    /// Unit, e.g. `deg`, `counts`, `servo-write` (empty when dimensionless).
    pub unit: &'static str,
    /// One line on what it is.
    pub doc: &'static str,
}

/// Finds a signal's index by name.
pub fn signal_index(table: &[SignalSpec], name: &str) -> Option<usize> {
    table.iter().position(|s| s.name == name)
}

/// A safety-relevant event the plant observed (limit switch, overload, …).
#[derive(Clone, Debug, PartialEq)]
pub struct PlantEvent {
    /// When it happened.
    pub t: SimTime,
    /// A stable machine-readable kind, e.g. `limit_switch`.
    pub kind: &'static str,
    /// What happened, for a person.
    pub detail: String,
}

/// A command that took physical effect: the command handed to [`Plant::command`] at `received`
/// first acted on the physics in the step that ended at `applied`.
///
/// When an actuator chain latches only some commands (a servo takes the value current at each
/// 20 ms PWM frame), the ones it skipped are superseded: they never act. The engine counts a
/// superseded command as taking effect with the first later command that does, which is when
/// the rig first moved on information at least as new as it.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Actuation {
    /// The time the command was handed to the plant (its frame came off the bus).
    pub received: SimTime,
    /// The end of the first physics step it acted in (resolution: one step).
    pub applied: SimTime,
}

/// What a kind of plant is, with no instance: its name and its static signal tables. The engine
/// binds a scenario's DBC and resolves its graded channels against it before any plant is
/// built; every plant of the kind returns it from [`Plant::spec`].
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct PlantSpec {
    /// Short name, as scenarios spell it (`servo`, `cpm`, `elbow`).
    pub name: &'static str,
    /// Command inputs the plant accepts, by index.
    pub inputs: &'static [SignalSpec],
    /// Sensor outputs the plant reports to the controller, by index.
    pub outputs: &'static [SignalSpec],
    /// Ground truth and diagnostics, by index: for grading and traces only.
    pub probes: &'static [SignalSpec],
    /// The probes a scenario grades by default: (ground truth, as measured by the rig's sensor).
    pub graded_probes: (&'static str, &'static str),
}

/// A rig and its specimen: physics, sensor chains and actuator chains.
pub trait Plant {
    /// The plant's kind: its name and signal tables, the same for every instance.
    fn spec(&self) -> &'static PlantSpec;
    /// The fixed physics step.
    fn step_period(&self) -> SimTime;
    /// [`PlantSpec::name`].
    fn name(&self) -> &'static str {
        self.spec().name
    }
    /// [`PlantSpec::inputs`].
    fn inputs(&self) -> &'static [SignalSpec] {
        self.spec().inputs
    }
    /// [`PlantSpec::outputs`].
    fn outputs(&self) -> &'static [SignalSpec] {
        self.spec().outputs
    }
    /// [`PlantSpec::probes`].
    fn probes(&self) -> &'static [SignalSpec] {
        self.spec().probes
    }
    /// [`PlantSpec::graded_probes`].
    fn graded_probes(&self) -> (&'static str, &'static str) {
        self.spec().graded_probes
    }

    /// Command input `input` received `value` at `now`.
    fn command(&mut self, now: SimTime, input: usize, value: f64);
    /// Advance the physics by one step ending at `now`.
    fn step(&mut self, now: SimTime);
    /// Sample sensor output `output` at `now` through its sensor chain.
    fn sample(&mut self, now: SimTime, output: usize) -> f64;
    /// Read probe `probe` (ground truth or a diagnostic) without side effects.
    fn probe(&self, probe: usize) -> f64;
    /// Puts the actuators in their safe state and keeps them there for the rest of the trial,
    /// as a drive does when its command watchdog expires; later commands are ignored.
    fn safe_stop(&mut self, now: SimTime);
    /// Safety events since the last call, oldest first. The default reports none.
    fn drain_events(&mut self, _out: &mut Vec<PlantEvent>) {}
    /// Commands that took physical effect since the last call, oldest first. The default
    /// reports none (the engine then reports no command-to-motion latency).
    fn drain_actuations(&mut self, _out: &mut Vec<Actuation>) {}
}
