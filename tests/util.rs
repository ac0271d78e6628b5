//! Helpers shared by the end-to-end tests.

use hilbench_cli::compose::{compose, Composed};
use hilbench_core::result::{metric, CaseResult, RunResult};
use hilbench_core::scenario::Scenario;
use hilbench_engine::RunOutput;
use std::path::{Path, PathBuf};

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Loads and composes `scenarios/<rel>`, optionally overriding the trial count.
pub fn load(rel: &str, trials: Option<u32>) -> Composed {
    let mut s =
        Scenario::load(&repo().join("scenarios").join(rel)).expect("shipped scenario loads");
    if let Some(t) = trials {
        s.trials = t;
    }
    compose(s).expect("shipped scenario composes")
}

/// Composes scenario text whose relative paths resolve against `scenarios/servo`.
pub fn load_text(text: &str) -> Composed {
    let s = Scenario::from_toml(text, "test.toml", &repo().join("scenarios/servo"))
        .expect("valid scenario");
    compose(s).expect("composes")
}

/// Runs a composed scenario without progress output.
pub fn run(c: &Composed, traces: bool) -> RunOutput {
    c.run(traces, &mut |_, _| {}).expect("run succeeds")
}

/// The case labelled `label`.
pub fn case<'a>(r: &'a RunResult, label: &str) -> &'a CaseResult {
    r.cases
        .iter()
        .find(|c| c.label == label)
        .unwrap_or_else(|| panic!("no case {label}"))
}

/// The mean of metric `name` over a case's trials.
pub fn mean(c: &CaseResult, name: &str) -> f64 {
    c.summary
        .iter()
        .find(|s| s.name == name)
        .and_then(|s| s.mean)
        .unwrap_or_else(|| panic!("{}: no mean for {name}", c.label))
}

/// The value of `name` in every trial of a case.
pub fn per_trial(c: &CaseResult, name: &str) -> Vec<Option<f64>> {
    c.trials.iter().map(|t| metric(&t.metrics, name)).collect()
}
