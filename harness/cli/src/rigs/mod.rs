//! The rigs this build knows. Each lives in its own file, which holds everything the CLI needs
//! of it (its shipped DBC, events, plots and graded probes, how a scenario's `[plant_params]`
//! and `[dut]` become per-case set-ups, its plant and reference-controller factories and its
//! search knobs), and one line of [`BUILTIN`] makes it known. Nothing outside a rig's file
//! names it: [`crate::compose`], [`crate::search`], replay and the reports look rigs up here.
//!
//! ```
//! let servo = hilbench_cli::rigs::Registry::builtin().find("servo").unwrap();
//! assert_eq!(servo.spec().plant.graded_probes, ("shaft_angle_deg", "measured_angle_deg"));
//! ```

pub mod cases;
pub mod cpm;
pub mod elbow;
pub mod servo;

use crate::compose::ComposeError;
use crate::search::PlantBaseline;
use hilbench_controllers::DutError;
use hilbench_core::dbc::{Dbc, DbcError};
use hilbench_core::plot::RigPlots;
use hilbench_core::scenario::Scenario;
use hilbench_core::{Controller, Plant, PlantSpec};
use hilbench_engine::CaseSpec;
use hilbench_plants::ParamError;

/// The rigs this build knows, one line each, in the order error messages list them.
pub const BUILTIN: &[&dyn RigKind] = &[
    &servo::Servo, // 003's hobby servo and PI
    &elbow::Elbow, // 000's elbow joint rig
    &cpm::Cpm,     // 002's knee CPM machine
];

/// The scenario `hilbench run` runs with no argument, and the files it names, embedded.
pub use servo::{default_scenario, DEFAULT_SCENARIO, DEFAULT_SCENARIO_PATH};

/// What a rig is, with no instance: the facts reports, validation and the engine's binding
/// need before (or without) building a plant.
#[derive(Clone, Copy, Debug)]
pub struct RigSpec {
    /// Where the shipped DBC lives in the repository, for messages
    /// (`scenarios/servo/servo.dbc`).
    pub dbc_file: &'static str,
    /// The shipped DBC's text, embedded: used when the scenario names none.
    pub dbc_text: &'static str,
    /// The events the plant reports (what `[grading.pass] forbid_events` may name, besides the
    /// engine's).
    pub events: &'static [&'static str],
    /// The plots of the rig's HTML page.
    pub plots: &'static RigPlots,
    /// The plant's kind (its signal tables, probes and graded probes), as every plant of the
    /// rig returns it from [`Plant::spec`]: the run binds the DBC to it before building one.
    pub plant: &'static PlantSpec,
}

impl RigSpec {
    /// The scenario's `plant = "…"`: its plant kind's name.
    pub fn name(&self) -> &'static str {
        self.plant.name
    }
}

/// A kind of rig: its static facts, how a scenario of it is set up, and what search varies.
pub trait RigKind: Sync + std::fmt::Debug {
    /// The rig's static facts.
    fn spec(&self) -> &'static RigSpec;

    /// Parses and checks `scenario`'s plant parameters and controller parameters into one
    /// set-up per case, with the cases' labels and parameters; `dbc` is the scenario's bus
    /// (a controller that lacks its messages in it fails here, before anything runs).
    fn setup(
        &self,
        scenario: &Scenario,
        dbc: &Dbc,
        at: &Files<'_>,
    ) -> Result<(Box<dyn RigSetup>, Vec<CaseSpec>), ComposeError>;

    /// The top-level sections of a scenario that this rig owns, beside core's tables (the
    /// CPM's `[panel]`); a scenario may give no other (see [`crate::compose`]). Default none.
    fn sections(&self) -> &'static [&'static str] {
        &[]
    }

    /// Applies the rig's sections ([`Scenario::sections`]) to `scenario` before it is set
    /// up: the signals they add to [`Scenario::harness_signals`], their fields checked. Default:
    /// nothing to apply.
    fn apply_sections(&self, scenario: &mut Scenario) -> Result<(), ComposeError> {
        let _ = scenario;
        Ok(())
    }

    /// The unperturbed values of the dimensions `hilbench search` varies, from the scenario's
    /// `[plant_params]`; the error is the plant's parameter error.
    fn search_baseline(&self, plant_params: &toml::Table) -> Result<PlantBaseline, ParamError>;
}

/// A scenario's rig, parsed: per case, its plant's parameters and its reference controller's.
pub trait RigSetup: std::fmt::Debug + Send + Sync {
    /// A fresh plant of case `case` for a trial seeded `seed`.
    fn plant(&self, case: usize, seed: u64) -> Result<Box<dyn Plant>, String>;

    /// The rig's reference controller with case `case`'s parameters, on bus `dbc`.
    fn reference(&self, dbc: &Dbc, case: usize) -> Result<Box<dyn Controller>, String>;

    /// The reference controller of case `case` with its proportional and/or integral gain
    /// replaced (`--kp`, `--ki`), and the label of the gains it runs with. A rig whose
    /// controller has no such gains says so (the default).
    fn with_gains(
        &self,
        dbc: &Dbc,
        case: usize,
        kp: Option<f64>,
        ki: Option<f64>,
    ) -> Result<(Box<dyn Controller>, String), String> {
        let _ = (dbc, case, kp, ki);
        Err(format!(
            "--kp and --ki replace a PI controller's gains; plant `{}`'s reference controller \
             has none (change its parameters in a scenario and give it with --scenario FILE)",
            self.rig_name()
        ))
    }

    /// Keeps only case `index`'s set-up (`index` is in range).
    fn keep_only_case(&mut self, index: usize);

    /// The rig's name, for messages.
    fn rig_name(&self) -> &'static str;
}

/// Where a scenario's errors point: the scenario file and the DBC file.
#[derive(Clone, Copy, Debug)]
pub struct Files<'a> {
    /// The scenario file.
    pub scenario: &'a str,
    /// The DBC file (the shipped one's name when the scenario names none).
    pub dbc: &'a str,
}

impl Files<'_> {
    /// A plant-parameter error of the scenario.
    pub fn plant(&self, source: ParamError) -> ComposeError {
        ComposeError::Plant {
            file: self.scenario.to_string(),
            source,
        }
    }

    /// A controller-parameter error of the scenario.
    pub fn dut(&self, source: DutError) -> ComposeError {
        ComposeError::Dut {
            file: self.scenario.to_string(),
            source,
        }
    }

    /// A controller that cannot be built on the DBC (it lacks the controller's messages).
    pub fn dbc(&self, source: DutError) -> ComposeError {
        ComposeError::Dut {
            file: self.dbc.to_string(),
            source,
        }
    }

    /// An error of one `[[dut.gains]]` entry, named after it.
    pub fn in_case(&self, message: String) -> ComposeError {
        ComposeError::InCase {
            file: self.scenario.to_string(),
            message,
        }
    }

    /// The DBC does not parse.
    pub fn dbc_text(&self, source: DbcError) -> ComposeError {
        ComposeError::Dbc {
            file: self.dbc.to_string(),
            source,
        }
    }
}

/// The rigs a run may use: [`BUILTIN`], and any a program (a test) adds with
/// [`Registry::with`].
#[derive(Clone)]
pub struct Registry {
    rigs: Vec<&'static dyn RigKind>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

impl Registry {
    /// The rigs of this build.
    pub fn builtin() -> Registry {
        Registry {
            rigs: BUILTIN.to_vec(),
        }
    }

    /// This registry with `rig` added after the others (a rig of the same name as one already
    /// there is never found: the first of a name wins).
    pub fn with(mut self, rig: &'static dyn RigKind) -> Registry {
        self.rigs.push(rig);
        self
    }

    /// The rig named `name`.
    pub fn find(&self, name: &str) -> Option<&'static dyn RigKind> {
        self.rigs.iter().copied().find(|r| r.spec().name() == name)
    }

    /// Every rig's name, in order.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.rigs.iter().map(|r| r.spec().name())
    }

    /// The plots of rig `name`'s HTML page; none for a rig this registry does not know.
    pub fn plots(&self, name: &str) -> &'static RigPlots {
        self.find(name).map_or(&RigPlots::NONE, |r| r.spec().plots)
    }
}

/// The plots of rig `name`'s page among the built-in rigs ([`Registry::plots`]).
pub fn plots(name: &str) -> &'static RigPlots {
    Registry::builtin().plots(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shipped scenario of each rig: what the static facts are checked against.
    fn shipped(rig: &str) -> Scenario {
        let file = match rig {
            "servo" => "servo/step.toml",
            "elbow" => "elbow/table8_fe_90.toml",
            "cpm" => "cpm/limit_switch.toml",
            other => panic!("no shipped scenario for rig {other}"),
        };
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(file);
        Scenario::load(&path).expect("a shipped scenario")
    }

    #[test]
    fn every_rigs_static_spec_is_what_its_plant_says() {
        for rig in BUILTIN {
            let spec = rig.spec();
            let composed = crate::compose::compose(shipped(spec.name())).expect("composes");
            assert_eq!(composed.rig().spec().name(), spec.name());
            let plant = composed.plant(0, 1).expect("a plant");
            assert_eq!(plant.name(), spec.name());
            assert_eq!(plant.spec(), spec.plant, "{}", spec.name());
            assert!(!spec.plant.probes.is_empty(), "{}", spec.name());
        }
    }

    #[test]
    fn the_registry_finds_by_name_and_the_first_of_a_name_wins() {
        let reg = Registry::builtin();
        assert_eq!(reg.names().collect::<Vec<_>>(), ["servo", "elbow", "cpm"]);
        assert!(reg.find("nope").is_none());
        assert_eq!(reg.plots("nope"), &RigPlots::NONE);
        // A second "elbow" added after the built-in one is never the one found.
        let again = reg.clone().with(BUILTIN[1]);
        assert_eq!(
            again.find("elbow").map(|r| r.spec().dbc_file),
            Some("scenarios/elbow/elbow.dbc")
        );
        assert_eq!(again.names().filter(|n| *n == "elbow").count(), 2);
    }
}
