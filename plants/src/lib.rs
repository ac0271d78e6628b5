//! # hilbench-plants
//!
//! Plant models: pure step functions over explicit state, each parameter documented with its
//! source. They depend on `hilbench-core` only, and implement [`hilbench_core::Plant`].
//!
//! - [`servo`]: the Tower Pro SG-5010 modified for continuous rotation of Accarino 2014 (003).
//! - [`elbow`]: the four-cable elbow joint motion simulator of Schimoler 2008 (000).
//! - [`cpm`]: the knee continuous-passive-motion machine of Parsons 2010 (002).
//!
//! ```
//! use hilbench_core::{Plant, SimTime};
//! use hilbench_plants::servo::{Servo, ServoParams};
//! let mut servo = Servo::new(&ServoParams::default(), 1).unwrap();
//! let dt = servo.step_period();
//! servo.command(SimTime::ZERO, 0, 30.0); // servo-write 30: forward, past the -7.2 null
//! let mut t = SimTime::ZERO;
//! for _ in 0..2000 { t += dt; servo.step(t); }
//! assert!(servo.probe(0) > 10.0); // the shaft turned
//! ```

#![forbid(unsafe_code)]

pub mod cpm;
pub mod elbow;
pub mod params;
pub mod servo;

pub use params::ParamError;
