//! A scenario prepared for searching one of its cases ([`Search`]): the scenario text of one
//! perturbation, validated and composed exactly as `hilbench run` loads the reproducer, and
//! the graded run of that perturbation.

use super::scenario_text::{file_safe, rebase_paths, render, table_at};
use super::{Baseline, Perturbation, SearchError, Space};
use crate::compose::{compose_in, Composed};
use crate::rigs::Registry;
use hilbench_core::result::CaseResult;
use hilbench_core::scenario::{Scenario, ScenarioError};
use hilbench_core::Id;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// What a search asks for.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    /// Perturbations to try.
    pub cases: u32,
    /// Search seed.
    pub seed: u64,
    /// The case (gain set) by label; `None`: the first.
    pub case: Option<crate::case::CaseSel>,
    /// Where the reproducer goes (it must exist: relative paths are rewritten against it).
    pub out_dir: PathBuf,
    /// The ranges.
    pub space: Space,
    /// Trials of a perturbation run at once (the result is the same whatever the number).
    pub jobs: usize,
    /// The rigs the scenario's plant is looked up in (`hilbench search`: the built-in ones).
    pub registry: Registry,
}

/// A scenario prepared for searching one of its cases.
#[derive(Debug)]
pub struct Search {
    pub(super) scenario: Scenario,
    /// The scenario as given (for messages and the header).
    pub(super) shown: String,
    pub(super) base: Baseline,
    pub(super) label: String,
    pub(super) template: toml::Table,
    pub(super) command: (u32, bool),
    pub(super) out_dir: PathBuf,
    pub(super) path: PathBuf,
    pub(super) options: SearchOptions,
}

impl Search {
    /// Prepares `scenario`, loaded from `scenario_path`.
    pub fn new(
        scenario: Scenario,
        scenario_path: &Path,
        options: SearchOptions,
    ) -> Result<Search, SearchError> {
        options.space.validate()?;
        if !(1..=100_000).contains(&options.cases) {
            return Err(SearchError::Invalid(format!(
                "--cases {}: allowed 1..=100000",
                options.cases
            )));
        }
        let shown = scenario_path.display().to_string();
        let composed: Composed = compose_in(&options.registry, scenario.clone())?;
        let index = match &options.case {
            None => 0,
            Some(sel) => {
                let labels: Vec<&str> = composed.cases.iter().map(|c| c.label.as_str()).collect();
                sel.resolve(&labels)
                    .map_err(|e| SearchError::Invalid(format!("{shown}: {e}")))?
            }
        };
        let label = composed.cases[index].label.clone();
        let base = Baseline::of_in(&options.registry, &scenario)?;
        let command = match composed.dbc.message(base.knobs.command) {
            Some(m) => match m.id {
                Id::Standard(s) => (u32::from(s.as_raw()), false),
                Id::Extended(e) => (e.as_raw(), true),
            },
            None => {
                return Err(SearchError::Invalid(format!(
                    "{shown}: the DBC has no {} message to drop",
                    base.knobs.command
                )))
            }
        };
        let mut template: toml::Table =
            toml::from_str(&scenario.source_text).map_err(|e| ScenarioError::Parse {
                file: shown.clone(),
                message: e.to_string().trim_end().to_string(),
            })?;
        // One trial, or two where a channel limits the precision across trials (it needs two).
        let trials = if scenario
            .grading
            .channels
            .iter()
            .any(|c| c.pass.max_precision.is_some())
        {
            2
        } else {
            1
        };
        template.insert("trials".into(), toml::Value::Integer(trials));
        let seed = i64::try_from(scenario.seed).map_err(|_| {
            SearchError::Invalid(format!(
                "{shown}: seed {} does not fit a TOML integer",
                scenario.seed
            ))
        })?;
        template.insert("seed".into(), toml::Value::Integer(seed));
        if let Some(toml::Value::Table(dut)) = template.get_mut("dut") {
            if let Some(toml::Value::Array(gains)) = dut.get_mut("gains") {
                let one = gains[index].clone();
                *gains = vec![one];
            }
        }
        let scenario_dir = scenario_path.parent().unwrap_or(Path::new("."));
        rebase_paths(&mut template, scenario_dir, &options.out_dir);
        let file = format!("{}-repro-{}.toml", file_safe(&scenario.name), options.seed);
        let path = options.out_dir.join(file);
        let search = Search {
            scenario,
            shown,
            base,
            label,
            template,
            command,
            out_dir: options.out_dir.clone(),
            path,
            options,
        };
        // The scenario as written must run as the reproducer would.
        search.prepare(&Perturbation::none(&search.base))?;
        Ok(search)
    }

    /// The scenario's unperturbed values.
    pub fn baseline(&self) -> &Baseline {
        &self.base
    }

    /// The searched case's label.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Where a reproducer would be written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The scenario text for perturbation `p`: the scenario as written, one trial (two where a
    /// channel limits the precision across trials), its seed,
    /// only the searched case's gains, and `p` applied.
    pub fn text(&self, p: &Perturbation) -> Result<String, SearchError> {
        let mut t = self.template.clone();
        let edits = p.plant_edits(&self.base);
        if !edits.is_empty() {
            let pp = table_at(&mut t, "plant_params");
            for (name, v) in edits {
                pp.insert(name.into(), toml::Value::Float(v));
            }
        }
        if p.jitter_max_s != self.base.jitter_max_s {
            let mut j = toml::Table::new();
            j.insert("kind".into(), toml::Value::String("uniform".into()));
            j.insert("max_s".into(), toml::Value::Float(p.jitter_max_s));
            table_at(&mut t, "loop_period").insert("jitter".into(), toml::Value::Table(j));
        }
        if let Some(prob) = p.drop_command_probability {
            let mut f = toml::Table::new();
            f.insert("kind".into(), toml::Value::String("drop".into()));
            f.insert("id".into(), toml::Value::Integer(i64::from(self.command.0)));
            if self.command.1 {
                f.insert("extended".into(), toml::Value::Boolean(true));
            }
            f.insert("probability".into(), toml::Value::Float(prob));
            let bus = table_at(&mut t, "bus");
            let faults = bus
                .entry("faults")
                .or_insert_with(|| toml::Value::Array(Vec::new()));
            if let toml::Value::Array(a) = faults {
                a.push(toml::Value::Table(f));
            }
        }
        render(&t)
    }

    /// Validates and composes the scenario for `p`, exactly as `hilbench run` would load the
    /// reproducer (same text, same file name, relative paths against the output directory).
    pub(super) fn prepare(&self, p: &Perturbation) -> Result<Composed, SearchError> {
        let text = self.text(p)?;
        let sc = Scenario::from_toml(&text, &self.path.display().to_string(), &self.out_dir)?;
        Ok(compose_in(&self.options.registry, sc)?)
    }

    /// Runs the case under `p` and grades it.
    pub fn run(&self, p: &Perturbation) -> Result<CaseResult, SearchError> {
        let composed = self.prepare(p)?;
        let out = composed.run_parallel(
            false,
            self.options.jobs,
            &mut |_, _| {},
            &AtomicBool::new(false),
        )?;
        out.result
            .cases
            .into_iter()
            .next()
            .ok_or_else(|| SearchError::Invalid(format!("{}: the run graded no case", self.shown)))
    }
}
