//! 003's servo and its PI controller: one gain set per case, `--kp`/`--ki` replace them.

use super::{Files, RigKind, RigSetup, RigSpec};
use crate::compose::ComposeError;
use crate::search::{Knobs, PlantBaseline};
use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::dbc::Dbc;
use hilbench_core::result::Metric;
use hilbench_core::scenario::{Scenario, ScenarioError};
use hilbench_core::{Controller, Plant};
use hilbench_engine::CaseSpec;
use hilbench_plants::servo::{self, ServoParams};
use hilbench_plants::ParamError;
use std::path::Path;

/// The scenario `hilbench run` runs with no argument: 003's step test (Table 8).
pub const DEFAULT_SCENARIO: &str = include_str!("../../../../scenarios/servo/step.toml");
/// Where the default scenario lives in the repository, for messages.
pub const DEFAULT_SCENARIO_PATH: &str = "scenarios/servo/step.toml";

/// Files the default scenario names, embedded so `hilbench run` works from any directory.
const DEFAULT_FILES: &[(&str, &str)] = &[
    (
        "data/003_table8.csv",
        include_str!("../../../../scenarios/servo/data/003_table8.csv"),
    ),
    (
        "servo_003.cal.toml",
        include_str!("../../../../scenarios/servo/servo_003.cal.toml"),
    ),
];

/// The embedded default scenario; it reads nothing from the filesystem.
pub fn default_scenario() -> Result<Scenario, ScenarioError> {
    let files = |rel: &str| {
        let path = Path::new("scenarios/servo").join(rel);
        let text = DEFAULT_FILES
            .iter()
            .find(|(name, _)| *name == rel)
            .map(|(_, text)| (*text).to_string())
            .ok_or_else(|| {
                std::io::Error::new(std::io::ErrorKind::NotFound, "not embedded in the binary")
            });
        (path, text)
    };
    Scenario::from_toml_with(DEFAULT_SCENARIO, DEFAULT_SCENARIO_PATH, &files)
}

/// The servo rig.
#[derive(Debug)]
pub struct Servo;

const SPEC: RigSpec = RigSpec {
    dbc_file: "scenarios/servo/servo.dbc",
    dbc_text: include_str!("../../../../scenarios/servo/servo.dbc"),
    events: servo::EVENTS,
    plots: &servo::PLOTS,
    plant: &servo::SPEC,
};

/// The dimensions search was first written for.
const KNOBS: Knobs = Knobs {
    delay: Some("actuation_delay_s"),
    noise: "pot_noise_sd_v",
    spikes: Some("spike_probability"),
    spread: [
        "mech_time_constant_s",
        "friction_frac",
        "full_drive_us",
        "backlash_deg",
    ],
    angle: "initial_angle_deg",
    command: "ServoCommand",
};

/// One plant for every case, one gain set per case, the PI's other parameters shared.
#[derive(Debug)]
struct Setup {
    plant: Box<ServoParams>,
    gains: Vec<Gains>,
    dut: Params,
}

impl RigKind for Servo {
    fn spec(&self) -> &'static RigSpec {
        &SPEC
    }

    fn setup(
        &self,
        scenario: &Scenario,
        dbc: &Dbc,
        at: &Files<'_>,
    ) -> Result<(Box<dyn RigSetup>, Vec<CaseSpec>), ComposeError> {
        let plant = ServoParams::from_table(&scenario.plant_params).map_err(|e| at.plant(e))?;
        let dut = Params::from_table(&scenario.dut_params).map_err(|e| at.dut(e))?;
        let gains: Vec<Gains> = if scenario.gains.is_empty() {
            vec![Gains { kp: 2.0, ki: 0.8 }]
        } else {
            scenario
                .gains
                .iter()
                .enumerate()
                .map(|(i, t)| Gains::from_table(t, &format!("dut.gains[{i}]")))
                .collect::<Result<_, _>>()
                .map_err(|e| at.dut(e))?
        };
        // Build one controller now so a DBC that lacks its messages fails before anything
        // runs.
        ServoPi::new(dbc, gains[0], dut).map_err(|e| at.dbc(e))?;
        let cases = gains
            .iter()
            .map(|g| CaseSpec {
                label: format!("Kp={} Ki={}", g.kp, g.ki),
                params: vec![Metric::new("kp", Some(g.kp)), Metric::new("ki", Some(g.ki))],
            })
            .collect();
        let plant = Box::new(plant);
        Ok((Box::new(Setup { plant, gains, dut }), cases))
    }

    fn search_baseline(&self, plant_params: &toml::Table) -> Result<PlantBaseline, ParamError> {
        let p = ServoParams::from_table(plant_params)?;
        Ok(PlantBaseline {
            knobs: KNOBS,
            actuation_delay_s: p.actuation_delay_s,
            noise_base: p.pot_noise_sd_v,
            spike_probability: p.spike_probability,
            spread_base: [
                p.mech_time_constant_s,
                p.friction_frac,
                p.full_drive_us,
                p.backlash_deg,
            ],
            initial_angle_deg: p.initial_angle_deg,
            angle_range: (0.0, p.pot_range_deg),
        })
    }
}

impl Setup {
    fn gains(&self, case: usize) -> Result<Gains, String> {
        self.gains
            .get(case)
            .copied()
            .ok_or_else(|| format!("no case {case}: the scenario has {}", self.gains.len()))
    }
}

impl RigSetup for Setup {
    fn plant(&self, _case: usize, seed: u64) -> Result<Box<dyn Plant>, String> {
        Ok(Box::new(
            servo::Servo::new(&self.plant, seed).map_err(|e| e.to_string())?,
        ))
    }

    fn reference(&self, dbc: &Dbc, case: usize) -> Result<Box<dyn Controller>, String> {
        let g = self.gains(case)?;
        Ok(Box::new(
            ServoPi::new(dbc, g, self.dut).map_err(|e| e.to_string())?,
        ))
    }

    fn with_gains(
        &self,
        dbc: &Dbc,
        case: usize,
        kp: Option<f64>,
        ki: Option<f64>,
    ) -> Result<(Box<dyn Controller>, String), String> {
        let g = self.gains(case)?;
        let g = Gains {
            kp: kp.unwrap_or(g.kp),
            ki: ki.unwrap_or(g.ki),
        };
        let dut = ServoPi::new(dbc, g, self.dut).map_err(|e| e.to_string())?;
        Ok((Box::new(dut), format!("Kp={} Ki={}", g.kp, g.ki)))
    }

    fn keep_only_case(&mut self, index: usize) {
        super::cases::keep(&mut self.gains, index);
    }

    fn rig_name(&self) -> &'static str {
        SPEC.name()
    }
}
