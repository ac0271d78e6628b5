//! 000's elbow rig: per case, the specimen's parameters and the controller's (Appendix A's
//! hybrid controller, or section 3.3.2's F/E-only one, chosen by `[dut.params] controller`).

use super::cases::{case_of, case_tables, entry_error, keep, merged, missing};
use super::{Files, RigKind, RigSetup, RigSpec};
use crate::compose::ComposeError;
use crate::search::{Knobs, PlantBaseline};
use hilbench_controllers::elbow_fe::{ElbowFe, FeParams};
use hilbench_controllers::elbow_hybrid::{ElbowHybrid, HybridParams};
use hilbench_controllers::DutError;
use hilbench_core::dbc::Dbc;
use hilbench_core::scenario::Scenario;
use hilbench_core::{Controller, Plant};
use hilbench_engine::CaseSpec;
use hilbench_plants::elbow::{self, ElbowParams};
use hilbench_plants::ParamError;

/// The elbow rig.
#[derive(Debug)]
pub struct Elbow;

const SPEC: RigSpec = RigSpec {
    dbc_file: "scenarios/elbow/elbow.dbc",
    dbc_text: include_str!("../../../../scenarios/elbow/elbow.dbc"),
    events: elbow::EVENTS,
    plots: &elbow::PLOTS,
    plant: &elbow::SPEC,
};

/// The specimen's mass and moment arms, its passive stiffness and F/E damping; the forearm's
/// initial F/E angle.
const KNOBS: Knobs = Knobs {
    delay: Some("actuation_delay_s"),
    noise: "noise_scale",
    spikes: None,
    spread: [
        "forearm_mass_scale",
        "moment_arm_scale",
        "passive_stiffness_scale",
        "fe_damping_nms",
    ],
    angle: "fe0_deg",
    command: "ElbowJogVelocity",
};

/// Which of 000's controllers, with each case's parameters.
#[derive(Debug)]
enum Controllers {
    /// Appendix A's final hybrid controller.
    Hybrid(Vec<HybridParams>),
    /// Section 3.3.2's F/E-only controller.
    FeOnly(Vec<FeParams>),
}

/// Per case, the plant parameters and the controller's.
#[derive(Debug)]
struct Setup {
    plants: Vec<ElbowParams>,
    controller: Controllers,
}

impl RigKind for Elbow {
    fn spec(&self) -> &'static RigSpec {
        &SPEC
    }

    fn setup(
        &self,
        scenario: &Scenario,
        dbc: &Dbc,
        at: &Files<'_>,
    ) -> Result<(Box<dyn RigSetup>, Vec<CaseSpec>), ComposeError> {
        // Each `[[dut.gains]]` table is a case: its keys override `[dut.params]`, and its
        // `plant` sub-table overrides `[plant_params]`.
        let mut dut_params = scenario.dut_params.clone();
        let which = match dut_params.remove("controller") {
            None => "hybrid".to_string(),
            Some(toml::Value::String(s)) => s,
            Some(other) => other.to_string(),
        };
        let tables = case_tables(scenario).map_err(|e| at.dut(e))?;
        let mut plants = Vec::with_capacity(tables.len());
        let mut dut_tables = Vec::with_capacity(tables.len());
        for (i, c) in tables.iter().enumerate() {
            plants.push(c.plant_params(i, &scenario.plant_params, at, ElbowParams::from_table)?);
            dut_tables.push(merged(&dut_params, &c.controller));
        }
        // A controller table that fails only with a case's keys over `[dut.params]` is that
        // case's error.
        let case_err = |i: usize, e: DutError, base_ok: bool| match entry_error(
            &e.to_string(),
            &tables[i].controller,
            base_ok,
            "dut.params",
            &format!("dut.gains[{i}]"),
        ) {
            Some(message) => at.in_case(message),
            None => at.dut(e),
        };
        let controller = match which.as_str() {
            "hybrid" => {
                let base_ok = HybridParams::from_table(&dut_params).is_ok();
                let ps = dut_tables
                    .iter()
                    .enumerate()
                    .map(|(i, t)| HybridParams::from_table(t).map_err(|e| case_err(i, e, base_ok)))
                    .collect::<Result<Vec<_>, _>>()?;
                ElbowHybrid::new(dbc, &ps[0]).map_err(|e| at.dbc(e))?;
                Controllers::Hybrid(ps)
            }
            "fe_only" => {
                let base_ok = FeParams::from_table(&dut_params).is_ok();
                let ps = dut_tables
                    .iter()
                    .enumerate()
                    .map(|(i, t)| FeParams::from_table(t).map_err(|e| case_err(i, e, base_ok)))
                    .collect::<Result<Vec<_>, _>>()?;
                ElbowFe::new(dbc, &ps[0]).map_err(|e| at.dbc(e))?;
                Controllers::FeOnly(ps)
            }
            other => {
                return Err(at.dut(DutError::Schema {
                    table: "dut.params.controller".into(),
                    message: format!(
                        "\"{other}\": allowed \"hybrid\" (Appendix A) or \"fe_only\" \
                         (section 3.3.2)"
                    ),
                }))
            }
        };
        let cases = tables.iter().map(|c| case_of(&c.written)).collect();
        Ok((Box::new(Setup { plants, controller }), cases))
    }

    fn search_baseline(&self, plant_params: &toml::Table) -> Result<PlantBaseline, ParamError> {
        let p = ElbowParams::from_table(plant_params)?;
        Ok(PlantBaseline {
            knobs: KNOBS,
            actuation_delay_s: p.actuation_delay_s,
            noise_base: p.noise_scale,
            spike_probability: 0.0,
            spread_base: [
                p.forearm_mass_scale,
                p.moment_arm_scale,
                p.passive_stiffness_scale,
                p.fe_damping_nms,
            ],
            initial_angle_deg: p.fe0_deg,
            // ElbowParams accepts 0..=140; an obstacle must stay beyond the start.
            angle_range: (0.0, p.obstacle_fe_deg.map_or(140.0, |o| o.min(140.0))),
        })
    }
}

impl RigSetup for Setup {
    fn plant(&self, case: usize, seed: u64) -> Result<Box<dyn Plant>, String> {
        let p = self
            .plants
            .get(case)
            .ok_or_else(|| missing(case, self.plants.len()))?;
        Ok(Box::new(
            elbow::Elbow::new(p, seed).map_err(|e| e.to_string())?,
        ))
    }

    fn reference(&self, dbc: &Dbc, case: usize) -> Result<Box<dyn Controller>, String> {
        let e = |e: DutError| e.to_string();
        Ok(match &self.controller {
            Controllers::Hybrid(ps) => {
                let p = ps.get(case).ok_or_else(|| missing(case, ps.len()))?;
                Box::new(ElbowHybrid::new(dbc, p).map_err(e)?)
            }
            Controllers::FeOnly(ps) => {
                let p = ps.get(case).ok_or_else(|| missing(case, ps.len()))?;
                Box::new(ElbowFe::new(dbc, p).map_err(e)?)
            }
        })
    }

    fn keep_only_case(&mut self, index: usize) {
        keep(&mut self.plants, index);
        match &mut self.controller {
            Controllers::Hybrid(p) => keep(p, index),
            Controllers::FeOnly(p) => keep(p, index),
        }
    }

    fn rig_name(&self) -> &'static str {
        SPEC.name()
    }
}
