//! # hilbench-controllers
//!
//! The reference controllers: faithful translations of the source theses' controllers. Every
//! one implements [`hilbench_core::Controller`] and talks to the rig only through CAN frames,
//! encoded and decoded with the scenario's DBC. They are pure computation: no sockets, threads,
//! processes or libraries (those are the I/O adapters of `hilbench-dut`), and no `unsafe`.
//!
//! - [`servo_pi`]: the discrete PI with output clamping of Accarino 2014 (003).
//! - [`cpm_motion`]: the NI PCI-7340 PID, reference move and PVT contours of the knee CPM of
//!   Parsons 2010 (002), with the potentiometer filters of [`cpm_filters`].
//! - [`elbow_hybrid`], [`elbow_fe`]: the elbow joint motion simulator's controllers of Schimoler
//!   2008 (000): Appendix A's hybrid and section 3.3.2's F/E-only.
//!
//! What every one of them needs from the scenario's DBC is here: looking up its messages and
//! signals (naming the controller when one is missing) and its heartbeat.

#![forbid(unsafe_code)]

use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{ControllerError, Outbox, SimTime};

pub mod cpm_filters;
pub mod cpm_motion;
pub mod elbow_fe;
pub mod elbow_hybrid;
pub mod servo_pi;

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum DutError {
    /// The DBC lacks a message or signal the controller needs.
    #[error("the DBC has no {what} `{name}` (the {controller} controller needs it)")]
    MissingInDbc {
        /// `message` or `signal`.
        what: &'static str,
        /// Its name.
        name: String,
        /// The controller.
        controller: &'static str,
    },
    /// A parameter table does not match the controller's schema.
    #[error("{table}: {message}")]
    Schema {
        /// `dut.gains[0]`, `dut.params`.
        table: String,
        /// What is wrong.
        message: String,
    },
    /// A parameter is out of range.
    #[error("{table}.{field} = {value}: allowed {allowed}")]
    OutOfRange {
        /// The table.
        table: String,
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// The range.
        allowed: &'static str,
    },
}

/// The DBC's message `name`, or the error naming the `controller` that needs it.
pub(crate) fn message<'a>(
    dbc: &'a Dbc,
    name: &str,
    controller: &'static str,
) -> Result<&'a MessageDef, DutError> {
    dbc.message(name).ok_or_else(|| DutError::MissingInDbc {
        what: "message",
        name: name.into(),
        controller,
    })
}

/// The index of signal `name` in `m`, or the error naming the `controller` that needs it.
pub(crate) fn signal(
    m: &MessageDef,
    name: &str,
    controller: &'static str,
) -> Result<usize, DutError> {
    m.signal_index(name).ok_or_else(|| DutError::MissingInDbc {
        what: "signal",
        name: format!("{}.{name}", m.name),
        controller,
    })
}

/// The heartbeat message and its alive counter, as the shipped DBCs name them.
pub const HEARTBEAT: (&str, &str) = ("DutHeartbeat", "dut_alive_counter");

/// The controller's heartbeat, when the DBC has one: sent at its cycle time (100 ms without
/// one), the alive counter stepping by one each frame.
#[derive(Clone, Debug)]
pub(crate) struct Heartbeat {
    message: MessageDef,
    counter: usize,
    period: SimTime,
    next: SimTime,
    count: u32,
    values: Vec<f64>,
}

impl Heartbeat {
    /// The DBC's [`HEARTBEAT`] message, `None` when the DBC has none; an error when it lacks
    /// the counter.
    pub(crate) fn from_dbc(
        dbc: &Dbc,
        controller: &'static str,
    ) -> Result<Option<Heartbeat>, DutError> {
        let Some(m) = dbc.message(HEARTBEAT.0) else {
            return Ok(None);
        };
        Ok(Some(Heartbeat {
            counter: signal(m, HEARTBEAT.1, controller)?,
            period: m
                .cycle_time
                .filter(|t| *t > SimTime::ZERO)
                .unwrap_or(SimTime::from_millis(100)),
            values: vec![0.0; m.signals.len()],
            message: m.clone(),
            next: SimTime::ZERO,
            count: 0,
        }))
    }

    /// Pushes the heartbeat frame onto `tx` when one is due at `now`.
    pub(crate) fn send_due(
        &mut self,
        now: SimTime,
        tx: &mut Outbox,
    ) -> Result<(), ControllerError> {
        if now < self.next {
            return Ok(());
        }
        self.values[self.counter] = f64::from(self.count % 256);
        let frame = self
            .message
            .encode(&self.values)
            .map_err(|e| ControllerError::Protocol(format!("cannot encode the heartbeat: {e}")))?;
        tx.push(frame);
        self.count = self.count.wrapping_add(1);
        self.next += self.period;
        Ok(())
    }
}
