//! Run recordings: the file formats behind [`hilbench_core::record::RecordSink`].
//!
//! - [`McapSink`] (`mcap.rs`): everything — bus frames, values, events, results — in a
//!   zstd-compressed MCAP file, with the scenario attached, for Foxglove, the `mcap` CLI and the
//!   `mcap` readers (Rust, Python, …): frames, values and events as protobuf messages with their
//!   schemas embedded (`proto.rs`; or JSON, [`mcap::RecordFormat::Json`]), results as JSON.
//! - [`CandumpSink`] (`candump.rs`): the bus only, as a can-utils `candump -L` log, which
//!   `canplayer`, python-can and `cantools decode` read.
//!
//! Both at once: `(mcap_sink, candump_sink)` is a [`RecordSink`] (see the core module). Both
//! finish on drop if [`RecordSink::finish`] was not called, ignoring errors, so an early return or
//! a panic still leaves files outside tools read; call `finish` to see the errors.
//!
//! ```
//! use hilbench_core::record::RecordSink;
//! use hilbench_core::{CanFrame, SimTime};
//! use hilbench_engine::record::{CandumpSink, McapSink};
//! use std::io::Cursor;
//!
//! # fn main() -> Result<(), hilbench_core::record::RecordError> {
//! let mut mcap_file = Cursor::new(Vec::new());
//! let mut log = Vec::new();
//! {
//!     let mcap = McapSink::new(&mut mcap_file, "step.toml", "seed = 1\n", &[("seed", "1")])?;
//!     let mut sink = (mcap, CandumpSink::new(&mut log, 1));
//!     sink.begin_trial("Kp=2", 0)?;
//!     let f = CanFrame::standard(0x100, &[0x00, 0x02]).expect("valid frame");
//!     sink.frame(SimTime::from_millis(5), "PLANT", &f)?;
//!     sink.finish()?;
//! }
//! assert_eq!(String::from_utf8_lossy(&log), "(0000000000.005000) can0 100#0002\n");
//! assert!(mcap_file.get_ref().ends_with(b"\x89MCAP0\r\n"));
//! # Ok(())
//! # }
//! ```

pub mod candump;
pub mod mcap;
pub mod proto;

pub use self::candump::CandumpSink;
pub use self::mcap::McapSink;
pub use hilbench_core::record::{RecordError, RecordSink};
