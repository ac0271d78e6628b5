//! The [`Controller`] trait: the controller under test (the DUT), seen only through CAN frames.
//!
//! # Contract
//!
//! The engine wakes the controller at the times its loop-period model gives. At each wake-up the
//! controller receives, in arrival order, every frame that completed on the bus since its previous
//! wake-up (each with the time it came off the wire), and pushes the frames it wants to send into
//! `tx`; the engine queues them on the bus at the wake-up time. In-process controllers decode and
//! encode through the same DBC codec a firmware would, so they see exactly what firmware sees.
//!
//! A controller that fails (an external process that crashed, garbage on its link) returns an
//! error; the engine ends the run with that reason instead of panicking.

use crate::can::{CanFrame, TimedFrame};
use crate::time::SimTime;
use serde::{Deserialize, Serialize};

/// What the run result says about the DUT.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DutInfo {
    /// Name, e.g. `servo-pi (reference)`.
    pub name: String,
    /// How it was reached, e.g. `in-process`.
    pub transport: String,
    /// Version or hash, when known.
    pub version: Option<String>,
}

/// Why a controller could not take its step.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The controller's process or library failed.
    #[error("controller crashed: {0}")]
    Crashed(String),
    /// The controller sent something the harness cannot accept.
    #[error("controller protocol error: {0}")]
    Protocol(String),
}

/// The controller under test.
pub trait Controller {
    /// Who this is, for the run result.
    fn info(&self) -> DutInfo;
    /// One wake-up at `now` with the frames `rx` received since the previous one.
    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError>;
}
