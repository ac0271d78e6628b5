//! # hilbench-dut
//!
//! The I/O adapters for controllers outside this process. Each implements
//! [`hilbench_core::Controller`], so the engine runs an external controller exactly as it runs a
//! reference one (`hilbench-controllers`):
//!
//! - [`external`]: a socketcand client (python-can), a child process over stdio, a C ABI shared
//!   library (in a child process, or loaded in process), SocketCAN with the `socketcan` feature,
//!   AVR firmware on simavr with the `avr` feature.
//!
//! These hold sockets, threads and child processes, and the modules that load libraries or call
//! C (`external::cabi`, `external::cabi_host`, `external::avr::sim`) are the only ones in the
//! workspace allowed `unsafe`.

pub mod external;
