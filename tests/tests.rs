//! End-to-end tests: whole scenarios through the engine, as `hilbench run` runs them.

#![forbid(unsafe_code)]

mod util;

mod bus_and_frames;
mod channels;
mod cpm_closed_loop;
mod determinism;
mod elbow_closed_loop;
mod faults;
mod fuzz;
mod issue_13_cpm_grading;
mod rig_scenarios;
mod servo_thesis;
