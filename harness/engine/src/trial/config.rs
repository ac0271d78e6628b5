//! A trial's timing and pacing: what the scenario and the run decide before it starts.

use crate::bus::ResolvedFault;
use hilbench_core::reference::Reference;
use hilbench_core::scenario::{Jitter, PassVariation};
use hilbench_core::SimTime;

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
        /// ends as
        /// [`EndReason::HarnessOverrun`](hilbench_core::result::EndReason::HarnessOverrun)
        /// (the scenario's `[realtime] max_harness_stall_s`).
        max_stall: std::time::Duration,
        /// How the pacing thread is scheduled, in words, for the result (see
        /// [`RealtimeStats::scheduling`](hilbench_core::result::RealtimeStats::scheduling)).
        scheduling: String,
    },
}
