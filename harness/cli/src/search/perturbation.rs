//! One point of the space ([`Perturbation`]), the `[plant_params]` edits it makes and how it
//! reads.

use super::Baseline;

/// One perturbation of a scenario. [`Perturbation::none`] is the scenario as written; shrinking
/// moves every field towards it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// Actuation (transport) delay, s (absolute).
    pub actuation_delay_s: f64,
    /// Uniform loop-period jitter `max_s`, s (absolute).
    pub jitter_max_s: f64,
    /// Factor on the sensor noise (1: as written).
    pub noise_scale: f64,
    /// Spike probability per ADC sample (absolute).
    pub spike_probability: f64,
    /// Factors on the four spread parameters of [`Knobs::spread`] (1: as written).
    pub spread: [f64; 4],
    /// Angle at the start of the trial, deg (absolute).
    pub initial_angle_deg: f64,
    /// A `drop` fault on the controller's command with this probability per frame (`None`: no
    /// added fault).
    pub drop_command_probability: Option<f64>,
}

impl Perturbation {
    /// No perturbation: the scenario as written.
    pub fn none(b: &Baseline) -> Perturbation {
        Perturbation {
            actuation_delay_s: b.actuation_delay_s,
            jitter_max_s: b.jitter_max_s,
            noise_scale: 1.0,
            spike_probability: b.spike_probability,
            spread: [1.0; 4],
            initial_angle_deg: b.initial_angle_deg,
            drop_command_probability: None,
        }
    }

    /// The `[plant_params]` fields this perturbation sets (those that differ from the scenario),
    /// with their new values.
    pub fn plant_edits(&self, b: &Baseline) -> Vec<(&'static str, f64)> {
        let none = Perturbation::none(b);
        let k = &b.knobs;
        let mut out = Vec::new();
        if let Some(name) = k.delay {
            if self.actuation_delay_s != none.actuation_delay_s {
                out.push((name, self.actuation_delay_s));
            }
        }
        if self.noise_scale != none.noise_scale {
            out.push((k.noise, tidy(b.noise_base * self.noise_scale)));
        }
        if let Some(name) = k.spikes {
            if self.spike_probability != none.spike_probability {
                out.push((name, self.spike_probability));
            }
        }
        for ((name, factor), base) in k.spread.iter().zip(self.spread).zip(b.spread_base) {
            if factor != 1.0 {
                out.push((name, tidy(base * factor)));
            }
        }
        if self.initial_angle_deg != none.initial_angle_deg {
            out.push((k.angle, self.initial_angle_deg));
        }
        out
    }

    /// One line per perturbed dimension, `what: as written -> perturbed`; empty for none.
    pub fn describe(&self, b: &Baseline) -> Vec<String> {
        let mut out = Vec::new();
        let none = Perturbation::none(b);
        if self.jitter_max_s != none.jitter_max_s {
            out.push(format!(
                "loop_period.jitter: uniform max_s {} -> {} s",
                b.jitter_max_s, self.jitter_max_s
            ));
        }
        let k = &b.knobs;
        for (name, value) in self.plant_edits(b) {
            let (was, note) = if Some(name) == k.delay {
                (b.actuation_delay_s, " s".to_string())
            } else if name == k.noise {
                (b.noise_base, format!(" (x{})", self.noise_scale))
            } else if Some(name) == k.spikes {
                (b.spike_probability, String::new())
            } else if let Some(i) = k.spread.iter().position(|n| *n == name) {
                (b.spread_base[i], format!(" (x{})", self.spread[i]))
            } else {
                (b.initial_angle_deg, " deg".to_string())
            };
            out.push(format!("plant_params.{name}: {was} -> {value}{note}"));
        }
        if let Some(p) = self.drop_command_probability {
            out.push(format!(
                "bus.faults: + drop of the command frame, probability {p}"
            ));
        }
        out
    }
}

/// Rounds away binary noise (`0.30000000000000004` → `0.3`) so the reproducer's numbers read as
/// the grid they came from. Deterministic: a fixed decimal format.
pub(super) fn tidy(x: f64) -> f64 {
    format!("{x:.12}").parse().unwrap_or(x)
}
