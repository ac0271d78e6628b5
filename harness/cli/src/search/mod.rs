//! `hilbench search`: property-based search for a perturbation of a scenario that breaks its
//! contract, shrunk to a minimal one and written back as a scenario file that reproduces it.
//!
//! The contract is the scenario's own grading of one case: every threshold of `[grading.pass]`,
//! the stability verdict, the bus and heartbeat checks the engine adds, and a trial that runs to
//! its end (no watchdog stop, no controller failure); i.e. [`CaseResult::passed`].
//!
//! Each perturbation ([`Perturbation`]) is applied by editing the scenario as TOML and
//! validating the result again exactly as `hilbench run` would ([`Scenario::from_toml`] and
//! [`compose_in`]), so the reproducer is the very text that was run. Every dimension is drawn on an
//! integer grid of offsets from its unperturbed value (`0` = as written), and proptest's runner
//! shrinks a failure with this module's value tree ([`strategy`]): each dimension back to "as
//! written" where the failure does not need it, the rest bisected to the smallest change that
//! still fails. The grid also keeps the reproducer's numbers short.
//!
//! Determinism: the runner is seeded with a ChaCha generator from the search seed
//! ([`chacha_seed`]), failure persistence and every wall-clock limit are off, and each trial uses
//! the scenario's own seed: the same scenario and seed give the same search and the same
//! reproducer, byte for byte.
//!
//! The parts, one concept a file: [`space`] (the ranges and each rig's knobs and unperturbed
//! values), [`perturbation`] (one point of the space and the edits it makes), [`strategy`] (the
//! integer grid, proptest's strategy and the shrinking value tree, the runner's seed and
//! configuration), [`session`] (a scenario prepared for search: the text and the run of one
//! perturbation), [`explore`] (the search itself and what it found), [`report`] (the space, the
//! failures and the reproducer's header in words) and [`scenario_text`] (the scenario as TOML:
//! writing it back, relative paths, file names).

mod explore;
mod perturbation;
mod report;
mod scenario_text;
mod session;
mod space;
mod strategy;

pub use explore::{Progress, SearchOutcome, Violation};
pub use perturbation::Perturbation;
pub use report::failures;
pub use scenario_text::file_safe;
pub use session::{Search, SearchOptions};
pub use space::{Baseline, Knobs, PlantBaseline, Space};
pub use strategy::{
    chacha_seed, strategy, PerturbationStrategy, PerturbationTree, MAX_SHRINK_ITERS,
};

use crate::compose::ComposeError;
use hilbench_core::scenario::{ReferencePlan, Scenario, ScenarioError};
use hilbench_engine::RunError;

/// Why a search could not be carried out (a found violation is not an error).
#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    /// The scenario, or a perturbed copy of it, is not valid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario cannot be set up.
    #[error(transparent)]
    Compose(#[from] ComposeError),
    /// A trial hit a harness fault.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Bad options, or a scenario search cannot handle.
    #[error("{0}")]
    Invalid(String),
}

/// True when the scenario is a sweep: its "one trial" runs every frequency point.
pub fn is_sweep(s: &Scenario) -> bool {
    matches!(s.reference, ReferencePlan::Sweep { .. })
}
