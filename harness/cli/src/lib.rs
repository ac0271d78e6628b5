//! # hilbench-cli
//!
//! The composition root: maps a scenario's `plant = "…"` (through the rig registry, [`rigs`])
//! and `[dut]` to constructors, and holds the `hilbench` command's subcommands. The only crate
//! that names concrete plants and controllers (each rig in its own file under [`rigs`]), and
//! the only user of `anyhow`.
//!
//! ```
//! let composed = hilbench_cli::compose::compose(hilbench_cli::compose::default_scenario().unwrap()).unwrap();
//! assert_eq!(composed.cases.len(), 12); // the twelve gain pairs of 003 Table 8
//! ```

#![forbid(unsafe_code)]

pub mod campaign;
pub mod case;
pub mod compose;
pub mod dut;
pub mod fit;
pub mod outputs;
pub mod plot;
pub mod rigs;
pub mod search;
pub mod shard;
pub mod table_section;
