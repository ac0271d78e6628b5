//! # hilbench-engine
//!
//! Runs plants and controllers together in virtual time and grades the result:
//!
//! - [`sched`]: the discrete-event calendar;
//! - [`bus`]: the simulated CAN bus (exact frame lengths with stuffing, arbitration by id);
//! - [`binding`]: a DBC bound to a plant's signals (the DBC is a scenario input);
//! - [`loop_period`]: the controller's wake-up models (fixed, jittered);
//! - [`trial`]: one trial — plant steps, sensor publications, bus frames, controller wake-ups;
//! - [`metrics`]: the source theses' metric definitions;
//! - [`graders`]: one grading model, every graded channel graded per trial and per case: the
//!   primary grade ([`grade`]: step, tracking, sweep point, stability, `[grading.pass]`) and
//!   the tracking channels ([`channels`]: 000 section 4.1's measures);
//! - [`run`]: every case and trial of a scenario;
//! - [`budget`]: the memory a run will need, checked against a stated budget before it starts.
//!
//! The engine works through the core traits only and never names a concrete plant.
//!
//! ```
//! use hilbench_engine::sched::Calendar;
//! use hilbench_core::SimTime;
//! let mut cal = Calendar::new(2);
//! cal.set(1, SimTime::from_millis(1));
//! assert_eq!(cal.peek(), Some((1, SimTime::from_millis(1))));
//! ```

#![forbid(unsafe_code)]

pub mod binding;
pub mod budget;
pub mod bus;
pub mod channels;
pub mod grade;
pub mod graders;
pub mod loop_period;
pub mod metrics;
pub mod record;
pub mod replay;
pub mod run;
pub mod sched;
pub mod trace;
pub mod trial;

pub use run::{run_scenario, run_scenario_parallel, CaseSpec, Rig, RunError, RunOutput};

/// The events the engine itself reports in a trial, by kind (beside each plant's own): what a
/// scenario's `forbid_events` may name whatever the plant.
pub const EVENTS: &[&str] = &[
    "watchdog",
    "dut_heartbeat_lost",
    "bus_fault",
    "harness_overrun",
];
