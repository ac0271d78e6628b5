//! 002's knee CPM machine: per case, the plant parameters and the NI motion controller's
//! gains; the front panel's inputs from the scenario's `[panel]`.

use super::cases::{case_of, case_tables, keep, missing};
use super::{Files, RigKind, RigSetup, RigSpec};
use crate::compose::ComposeError;
use crate::search::{Knobs, PlantBaseline};
use hilbench_controllers::cpm_motion::{CpmMotion, MotionParams, NiGains, UserInputs};
use hilbench_controllers::DutError;
use hilbench_core::dbc::Dbc;
use hilbench_core::reference::Reference;
use hilbench_core::scenario::{valid_signal_name, Scenario, ScenarioError};
use hilbench_core::{Controller, Plant};
use hilbench_engine::CaseSpec;
use hilbench_plants::cpm::{self, CpmParams};
use hilbench_plants::ParamError;

/// The CPM rig.
#[derive(Debug)]
pub struct Cpm;

const SPEC: RigSpec = RigSpec {
    dbc_file: "scenarios/cpm/cpm.dbc",
    dbc_text: include_str!("../../../../scenarios/cpm/cpm.dbc"),
    events: cpm::EVENTS,
    plots: &cpm::PLOTS,
    plant: &cpm::SPEC,
};

/// The leg load, the coupler's stiffness, the leadscrew's inertia and the slider's friction;
/// the initial knee angle.
const KNOBS: Knobs = Knobs {
    delay: None,
    noise: "noise_scale",
    spikes: None,
    spread: [
        "load_scale",
        "coupler_stiffness_nm_per_rad",
        "screw_inertia_kgm2",
        "slider_friction_n",
    ],
    angle: "knee0_deg",
    command: "CpmCommand",
};

/// Per case, the plant parameters and the NI gains; the motion parameters shared.
#[derive(Debug)]
struct Setup {
    plants: Vec<CpmParams>,
    gains: Vec<NiGains>,
    motion: Box<MotionParams>,
}

/// 002's front-panel inputs from the scenario's `[panel]`, checked as the LabVIEW panel checks
/// them, before anything moves.
fn panel(sc: &Scenario) -> Result<UserInputs, DutError> {
    let get = |key: &str| {
        let name = format!("panel_{key}");
        sc.harness_signals
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, r)| r.value(0.0))
            .ok_or_else(|| DutError::Schema {
                table: "panel".into(),
                message: format!(
                    "missing `{key}`: a cpm scenario gives speed_deg_per_min (30..=750), \
                     min_deg and max_deg (0..=120, min < max) and cycles (a positive whole \
                     number)"
                ),
            })
    };
    let inputs = UserInputs {
        speed_deg_per_min: get("speed_deg_per_min")?,
        min_deg: get("min_deg")?,
        max_deg: get("max_deg")?,
        cycles: get("cycles")?,
    };
    inputs.validate()?;
    Ok(inputs)
}

/// `[panel]`: the front-panel inputs the harness publishes as `panel_<key>` signals
/// (constants), e.g. `speed_deg_per_min = 750`; the key `run_s` makes `panel_run` step from 0
/// to 1 at that time (the operator pressing run), otherwise `panel_run` is 1 throughout. The
/// signals follow the scenario's `[references]`, keys in name order, `panel_run` last.
fn panel_signals(sc: &Scenario) -> Result<Vec<(String, Reference)>, ScenarioError> {
    let Some(panel) = sc.sections.get(PANEL) else {
        return Ok(Vec::new());
    };
    let invalid = |field: &str, value: String, allowed: &str| ScenarioError::Invalid {
        file: sc.file.clone(),
        field: field.into(),
        value,
        allowed: allowed.into(),
    };
    let mut signals = Vec::new();
    let mut run_s = None;
    // In name order, whatever order the file gives them in.
    let mut keys: Vec<(&String, &toml::Value)> = panel.iter().collect();
    keys.sort_by(|a, b| a.0.cmp(b.0));
    for (key, value) in keys {
        let field = format!("panel.{key}");
        let value = match value {
            toml::Value::Integer(i) => *i as f64,
            toml::Value::Float(f) => *f,
            other => return Err(invalid(&field, other.to_string(), "a number")),
        };
        if !value.is_finite() {
            return Err(invalid(&field, value.to_string(), "a finite number"));
        }
        if key == "run_s" {
            if !(0.0..=86_400.0).contains(&value) {
                return Err(invalid(&field, value.to_string(), "0..=86400"));
            }
            run_s = Some(value);
        } else if !valid_signal_name(key) || key == "run" {
            return Err(invalid(
                &field,
                "given".into(),
                "a signal name (letters, digits, _), not `run`",
            ));
        } else {
            signals.push((format!("panel_{key}"), Reference::Constant { value }));
        }
    }
    if run_s.is_some() || !signals.is_empty() {
        let r = match run_s {
            Some(t) => Reference::Step {
                t_s: t,
                from: 0.0,
                to: 1.0,
            },
            None => Reference::Constant { value: 1.0 },
        };
        signals.push(("panel_run".into(), r));
    }
    Ok(signals)
}

/// The CPM's own scenario section.
const PANEL: &str = "panel";

impl RigKind for Cpm {
    fn spec(&self) -> &'static RigSpec {
        &SPEC
    }

    fn sections(&self) -> &'static [&'static str] {
        &[PANEL]
    }

    fn apply_sections(&self, scenario: &mut Scenario) -> Result<(), ComposeError> {
        let signals = panel_signals(scenario)?;
        scenario.harness_signals.extend(signals);
        Ok(())
    }

    fn setup(
        &self,
        scenario: &Scenario,
        dbc: &Dbc,
        at: &Files<'_>,
    ) -> Result<(Box<dyn RigSetup>, Vec<CaseSpec>), ComposeError> {
        panel(scenario).map_err(|e| at.dut(e))?;
        let motion = MotionParams::from_table(&scenario.dut_params).map_err(|e| at.dut(e))?;
        let tables = case_tables(scenario).map_err(|e| at.dut(e))?;
        let mut plants = Vec::with_capacity(tables.len());
        let mut gains = Vec::with_capacity(tables.len());
        for (i, c) in tables.iter().enumerate() {
            plants.push(c.plant_params(i, &scenario.plant_params, at, CpmParams::from_table)?);
            let g = NiGains::from_table(&c.controller, &format!("dut.gains[{i}]"))
                .map_err(|e| at.dut(e))?;
            g.validate(&format!("dut.gains[{i}]"))
                .map_err(|e| at.dut(e))?;
            gains.push(g);
        }
        CpmMotion::new(dbc, &motion, &gains[0]).map_err(|e| at.dbc(e))?;
        let cases = tables.iter().map(|c| case_of(&c.written)).collect();
        let motion = Box::new(motion);
        Ok((
            Box::new(Setup {
                plants,
                gains,
                motion,
            }),
            cases,
        ))
    }

    fn search_baseline(&self, plant_params: &toml::Table) -> Result<PlantBaseline, ParamError> {
        let p = CpmParams::from_table(plant_params)?;
        Ok(PlantBaseline {
            knobs: KNOBS,
            actuation_delay_s: 0.0,
            noise_base: p.noise_scale,
            spike_probability: 0.0,
            spread_base: [
                p.load_scale,
                p.coupler_stiffness_nm_per_rad,
                p.screw_inertia_kgm2,
                p.slider_friction_n,
            ],
            initial_angle_deg: p.knee0_deg,
            angle_range: (0.0, 120.0),
        })
    }
}

impl RigSetup for Setup {
    fn plant(&self, case: usize, seed: u64) -> Result<Box<dyn Plant>, String> {
        let p = self
            .plants
            .get(case)
            .ok_or_else(|| missing(case, self.plants.len()))?;
        Ok(Box::new(cpm::Cpm::new(p, seed).map_err(|e| e.to_string())?))
    }

    fn reference(&self, dbc: &Dbc, case: usize) -> Result<Box<dyn Controller>, String> {
        let g = self
            .gains
            .get(case)
            .ok_or_else(|| missing(case, self.gains.len()))?;
        Ok(Box::new(
            CpmMotion::new(dbc, &self.motion, g).map_err(|e| e.to_string())?,
        ))
    }

    fn keep_only_case(&mut self, index: usize) {
        keep(&mut self.plants, index);
        keep(&mut self.gains, index);
    }

    fn rig_name(&self) -> &'static str {
        SPEC.name()
    }
}
