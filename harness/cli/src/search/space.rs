//! The searched ranges ([`Space`]), which `[plant_params]` field each dimension edits per rig
//! ([`Knobs`]), and the scenario's unperturbed values of every dimension ([`Baseline`]).

use super::SearchError;
use crate::rigs::Registry;
use hilbench_core::scenario::{Jitter, Scenario};

/// The ranges searched. Every range is widened, if needed, to include the scenario's own value,
/// so "no perturbation" is always reachable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Space {
    /// Largest actuation (transport) delay, s: `actuation_delay_s` in `0..=max`.
    pub max_delay_s: f64,
    /// Largest uniform loop-period jitter, s: `loop_period.jitter.max_s` in `0..=max`.
    pub max_jitter_s: f64,
    /// Largest factor on the sensor noise ([`Knobs::noise`]): × `0..=max`.
    pub max_noise_scale: f64,
    /// Largest spike probability per sample: `spike_probability` in `0..=max`.
    pub max_spike_probability: f64,
    /// Relative spread of the four plant parameters of [`Knobs::spread`]: each ×
    /// `1-spread..=1+spread`.
    pub plant_spread: f64,
    /// Largest probability of a `drop` fault on the controller's command (`0`: no bus fault).
    pub max_drop_probability: f64,
    /// Search the initial angle ([`Knobs::angle`]) over the plant's range
    /// (false: keep the scenario's).
    pub vary_initial_angle: bool,
}

impl Space {
    /// The default space of the issue "Controller contracts under search".
    pub const DEFAULT: Space = Space {
        max_delay_s: 0.150,
        max_jitter_s: 0.010,
        max_noise_scale: 10.0,
        max_spike_probability: 0.05,
        plant_spread: 0.30,
        max_drop_probability: 0.3,
        vary_initial_angle: true,
    };

    /// Checks every bound against what a scenario accepts.
    pub fn validate(&self) -> Result<(), SearchError> {
        let checks = [
            ("--max-delay-s", self.max_delay_s, 0.0, 2.0),
            ("--max-jitter-s", self.max_jitter_s, 0.0, 1.0),
            ("--max-noise-scale", self.max_noise_scale, 0.0, 1000.0),
            (
                "--max-spike-probability",
                self.max_spike_probability,
                0.0,
                1.0,
            ),
            ("--plant-spread", self.plant_spread, 0.0, 0.9),
            (
                "--max-drop-probability",
                self.max_drop_probability,
                0.0,
                1.0,
            ),
        ];
        for (flag, v, lo, hi) in checks {
            if !(lo..=hi).contains(&v) {
                return Err(SearchError::Invalid(format!(
                    "{flag} {v}: allowed {lo}..={hi}"
                )));
            }
        }
        Ok(())
    }
}

impl Default for Space {
    fn default() -> Self {
        Space::DEFAULT
    }
}

/// Which `[plant_params]` field each searched dimension edits, per plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knobs {
    /// The actuation (transport) delay, s (`None`: the plant has none to vary).
    pub delay: Option<&'static str>,
    /// The sensor noise, scaled by the noise factor.
    pub noise: &'static str,
    /// The impulsive-spike probability (`None`: the plant has none).
    pub spikes: Option<&'static str>,
    /// Four plant (specimen) parameters, each scaled by `1 ± spread`.
    pub spread: [&'static str; 4],
    /// The initial angle, deg, searched over `Baseline::angle_range`.
    pub angle: &'static str,
    /// The controller's command message, which the drop fault targets.
    pub command: &'static str,
}

/// A rig's part of a [`Baseline`]: which parameters search varies and their values as the
/// scenario's `[plant_params]` give them ([`crate::rigs::RigKind::search_baseline`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantBaseline {
    /// Which parameter each dimension edits.
    pub knobs: Knobs,
    /// The actuation delay, s (0 where the plant has none).
    pub actuation_delay_s: f64,
    /// The noise parameter's value.
    pub noise_base: f64,
    /// The spike probability (0 where the plant has none).
    pub spike_probability: f64,
    /// The four spread parameters' values.
    pub spread_base: [f64; 4],
    /// The initial angle, deg.
    pub initial_angle_deg: f64,
    /// The initial angle's searched range, deg (the plant's accepted range).
    pub angle_range: (f64, f64),
}

/// The scenario's unperturbed values of every dimension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Baseline {
    /// Which parameter each dimension edits.
    pub knobs: Knobs,
    /// The actuation delay, s (0 where the plant has none).
    pub actuation_delay_s: f64,
    /// The uniform jitter's `max_s` (0 without jitter).
    pub jitter_max_s: f64,
    /// The scenario's jitter is half-normal: the jitter dimension is not searched.
    pub jitter_is_normal: bool,
    /// The noise parameter's value.
    pub noise_base: f64,
    /// The spike probability (0 where the plant has none).
    pub spike_probability: f64,
    /// The four spread parameters' values.
    pub spread_base: [f64; 4],
    /// The initial angle, deg.
    pub initial_angle_deg: f64,
    /// The initial angle's searched range, deg (the plant's accepted range).
    pub angle_range: (f64, f64),
}

impl Baseline {
    /// The values of `scenario` (defaults included), its plant one of the built-in rigs.
    pub fn of(scenario: &Scenario) -> Result<Baseline, SearchError> {
        Baseline::of_in(&Registry::builtin(), scenario)
    }

    /// The values of `scenario` (defaults included), its plant one of `registry`'s rigs.
    pub fn of_in(registry: &Registry, scenario: &Scenario) -> Result<Baseline, SearchError> {
        let err =
            |e: &dyn std::fmt::Display| SearchError::Invalid(format!("{}: {e}", scenario.file));
        let (jitter_max_s, jitter_is_normal) = match scenario.jitter {
            None => (0.0, false),
            Some(Jitter::Uniform { max_s }) => (max_s, false),
            Some(Jitter::Normal { .. }) => (0.0, true),
        };
        let Some(rig) = registry.find(&scenario.plant) else {
            let names: Vec<&str> = registry.names().collect();
            let known = match names.split_last() {
                Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
                _ => names.join(""),
            };
            return Err(SearchError::Invalid(format!(
                "{}: search knows the plants {known}, not `{}`",
                scenario.file, scenario.plant
            )));
        };
        let p = rig
            .search_baseline(&scenario.plant_params)
            .map_err(|e| err(&e))?;
        Ok(Baseline {
            knobs: p.knobs,
            actuation_delay_s: p.actuation_delay_s,
            jitter_max_s,
            jitter_is_normal,
            noise_base: p.noise_base,
            spike_probability: p.spike_probability,
            spread_base: p.spread_base,
            initial_angle_deg: p.initial_angle_deg,
            angle_range: p.angle_range,
        })
    }
}
