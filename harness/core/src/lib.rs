//! # hilbench-core
//!
//! The vocabulary every other hilbench crate speaks: virtual time ([`SimTime`]), CAN frames and
//! ids (re-exported from `embedded-can`), the DBC-driven codec ([`dbc`]), the [`Plant`] and
//! [`Controller`] traits, the shared sensor and actuator [`blocks`], per-component seeded
//! generators ([`rng`]), reference signals ([`reference`]), the scenario schema ([`scenario`]),
//! bounded reading of input files ([`files`]), the serialisable result types ([`result`]), what
//! each metric means ([`metric`]) and how a check of one reads ([`phrase`]).
//!
//! ```
//! use hilbench_core::{SimTime, CanFrame};
//! let t = SimTime::from_millis(5);
//! assert_eq!(t.as_nanos(), 5_000_000);
//! let f = CanFrame::standard(0x100, &[0x12, 0x34]).unwrap();
//! assert_eq!(f.raw_id(), 0x100);
//! ```

#![forbid(unsafe_code)]

pub mod blocks;
pub mod can;
pub mod controller;
pub mod dbc;
pub mod faults;
pub mod files;
pub mod metric;
pub mod pchip;
pub mod phrase;
pub mod plant;
pub mod plot;
pub mod record;
pub mod reference;
pub mod result;
pub mod rng;
pub mod scenario;
pub mod suggest;
pub mod time;

pub use can::{CanFrame, ExtendedId, Frame, Id, StandardId, TimedFrame};
pub use controller::{Capabilities, Controller, ControllerError, DutInfo, Outbox, Step};
pub use plant::{Actuation, Plant, PlantEvent, PlantSpec, SignalSpec};
pub use time::SimTime;
