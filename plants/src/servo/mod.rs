//! The rehabilitation servo of Accarino 2014 (003): a Tower Pro SG-5010 modified for continuous
//! rotation, driving a 10 kΩ potentiometer through a 1:1 gear pair, read by an Arduino Mega's
//! 10-bit ADC.
//!
//! ```text
//! servo_write ─▶ delay ─▶ 20 ms PWM frame ─▶ clamp ±90 ─▶ null (-7.2) + deadband ─▶ amplifier
//!   (command)                                                             duty ─▶ motor + train
//! shaft angle ─▶ gear backlash ─▶ pot 0-280° on 5 V ─▶ wiper noise + spikes ─▶ 10-bit ADC
//!                                                                        ─▶ pot_adc_counts
//! ```
//!
//! **Motor and train.** With the internal feedback removed (003 section 5.3), the servo's
//! amplifier drives the motor at a duty proportional to the pulse-width error from the null, up
//! to full drive. The motor and train follow the linear DC-motor torque-speed law, reduced to
//! the output shaft: normalised torque `duty − ω/ω₀` less Coulomb friction, with
//! `J dω/dt = T_stall · torque`. Torque and no-load speed are Table 3's (see [`ServoParams`]);
//! the winding's electrical time constant (well under a millisecond for small 3-pole motors)
//! is neglected against the 20 ms PWM frame. The linear part is integrated exactly over each
//! step, so the step size affects only the resolution of events, never stability.
//!
//! **Ground truth vs sensor.** The shaft angle is truth; the controller sees only the ADC code,
//! after backlash, wiper noise, the one-sample spikes of section 7.2, quantisation and clipping
//! to the 0-5 V range.

mod params;
mod plots;

pub use params::ServoParams;
pub use plots::PLOTS;

use crate::params::ParamError;
use hilbench_core::blocks::{
    Adc, Backlash, Block, Deadband, DelayLine, GaussianNoise, SampleHold, Saturation, Spikes,
};
use hilbench_core::rng::ComponentRng;
use hilbench_core::{Actuation, Plant, PlantEvent, PlantSpec, SignalSpec, SimTime};

/// Input index of `servo_write`.
pub const IN_SERVO_WRITE: usize = 0;
/// Output index of `pot_adc_counts`.
pub const OUT_POT_ADC: usize = 0;

/// The servo's ground truth and measured reading, as the primary grade compares
/// them (`Plant::graded_probes`): a fact of the kind, known without an instance.
pub const GRADED_PROBES: (&str, &str) = ("shaft_angle_deg", "measured_angle_deg");

/// The servo plant's kind: its name and signal tables.
pub static SPEC: PlantSpec = PlantSpec {
    name: "servo",
    inputs: INPUTS,
    outputs: OUTPUTS,
    probes: PROBES,
    graded_probes: GRADED_PROBES,
};

/// The safety events the servo reports (`Plant::drain_events`), by kind: what a scenario's
/// `forbid_events` may name.
pub const EVENTS: &[&str] = &["end_stop"];

const INPUTS: &[SignalSpec] = &[SignalSpec {
    name: "servo_write",
    unit: "servo-write",
    doc: "command on the Simulink continuous-servo-write scale, -90..90 (003 section 4.2)",
}];

const OUTPUTS: &[SignalSpec] = &[SignalSpec {
    name: "pot_adc_counts",
    unit: "counts",
    doc: "10-bit ADC code of the potentiometer wiper, 0..1023 (003 section 4.2.1)",
}];

/// The servo's probes (ground truth and diagnostics), by index: what `Plant::probes` returns.
pub const PROBES: &[SignalSpec] = &[
    SignalSpec {
        name: "shaft_angle_deg",
        unit: "deg",
        doc: "ground truth: output shaft angle",
    },
    SignalSpec {
        name: "shaft_speed_dps",
        unit: "deg/s",
        doc: "ground truth: output shaft speed",
    },
    SignalSpec {
        name: "pot_angle_deg",
        unit: "deg",
        doc: "ground truth: potentiometer shaft angle (after gear backlash)",
    },
    SignalSpec {
        name: "measured_angle_deg",
        unit: "deg",
        doc: "the last ADC code converted as the controller does (d·a = 5/1023 · 280/5)",
    },
    SignalSpec {
        name: "servo_write",
        unit: "servo-write",
        doc: "the last command received",
    },
    SignalSpec {
        name: "drive",
        unit: "",
        doc: "amplifier duty applied to the motor, -1..1",
    },
];

/// Probe indices, in [`Plant::probes`] order.
pub mod probe {
    /// Ground-truth shaft angle, deg.
    pub const SHAFT_ANGLE: usize = 0;
    /// Ground-truth shaft speed, deg/s.
    pub const SHAFT_SPEED: usize = 1;
    /// Potentiometer shaft angle, deg.
    pub const POT_ANGLE: usize = 2;
    /// The last reading in degrees.
    pub const MEASURED_ANGLE: usize = 3;
    /// The last command.
    pub const SERVO_WRITE: usize = 4;
    /// Motor duty.
    pub const DRIVE: usize = 5;
}

/// The servo plant.
#[derive(Clone, Debug)]
pub struct Servo {
    dt: SimTime,
    dt_s: f64,
    /// e^(−dt/τ) and τ·(1 − e^(−dt/τ)), for the exact step.
    alpha: f64,
    tau_gain: f64,
    omega0_dps: f64,
    friction: f64,
    units_per_full_drive: f64,
    stop_min_deg: f64,
    stop_max_deg: f64,
    // State.
    at_stop: bool,
    halted: bool,
    events: Vec<PlantEvent>,
    angle_deg: f64,
    speed_dps: f64,
    duty: f64,
    command: f64,
    measured_deg: f64,
    // Actuator chain.
    /// The transport delay, absent when zero (it is the default, and a zero delay line would
    /// still cost a queue push and pop every step).
    delay: Option<DelayLine>,
    frame: Option<SampleHold>,
    /// The same chain carrying the time each command was received (ns, as `f64`: exact up to
    /// 104 days; `NO_STAMP` for the initial null), so the plant can tell when a command acts.
    command_stamp: f64,
    delay_stamp: Option<DelayLine>,
    frame_stamp: Option<SampleHold>,
    applied_stamp: f64,
    actuations: Vec<Actuation>,
    write_range: Saturation,
    null: Deadband,
    // Sensor chain.
    backlash: Backlash,
    volts_per_deg: f64,
    deg_per_count: f64,
    noise: GaussianNoise,
    spikes: Spikes,
    adc: Adc,
}

impl Servo {
    /// A servo with parameters `p`; `seed` seeds its sensor noise.
    pub fn new(p: &ServoParams, seed: u64) -> Result<Self, ParamError> {
        p.validate()?;
        let dt = SimTime::from_secs_f64(p.step_s).ok_or(ParamError::OutOfRange {
            field: "step_s",
            value: p.step_s,
            allowed: "1e-6..=0.005 s",
        })?;
        let dt_s = dt.as_secs_f64();
        let tau = p.mech_time_constant_s;
        let alpha = (-dt_s / tau).exp();
        let volts_per_deg = p.pot_supply_v / p.pot_range_deg;
        let deg_per_volt = 1.0 / volts_per_deg;
        let codes_max = f64::from((1u32 << p.adc_bits) - 1);
        let frame = match SimTime::from_secs_f64(p.pwm_frame_s) {
            Some(t) if t > SimTime::ZERO => Some(SampleHold::new(t, SimTime::ZERO, p.null_offset)?),
            _ => None,
        };
        let delay = SimTime::from_secs_f64(p.actuation_delay_s).unwrap_or(SimTime::ZERO);
        let frame_stamp = match &frame {
            Some(f) => Some(SampleHold::new(f.period, f.phase, NO_STAMP)?),
            None => None,
        };
        Ok(Servo {
            dt,
            dt_s,
            alpha,
            tau_gain: tau * (1.0 - alpha),
            omega0_dps: p.no_load_speed_dps(),
            friction: p.friction_frac,
            units_per_full_drive: p.full_drive_us / p.us_per_unit,
            stop_min_deg: -p.pot_stop_margin_deg,
            stop_max_deg: p.pot_range_deg + p.pot_stop_margin_deg,
            at_stop: false,
            halted: false,
            events: Vec::new(),
            angle_deg: p.initial_angle_deg,
            speed_dps: 0.0,
            duty: 0.0,
            command: p.null_offset,
            measured_deg: p.initial_angle_deg,
            delay: if delay > SimTime::ZERO {
                Some(DelayLine::new(delay, p.null_offset)?)
            } else {
                None
            },
            frame,
            command_stamp: NO_STAMP,
            delay_stamp: if delay > SimTime::ZERO {
                Some(DelayLine::new(delay, NO_STAMP)?)
            } else {
                None
            },
            frame_stamp,
            applied_stamp: NO_STAMP,
            actuations: Vec::new(),
            write_range: Saturation::new(-90.0, 90.0)?,
            null: Deadband::new(p.null_offset, p.deadband_half_us / p.us_per_unit)?,
            backlash: Backlash::new(p.backlash_deg, p.initial_angle_deg)?,
            volts_per_deg,
            // The controller's conversion, d·a: the ADC's full code maps to the full voltage.
            deg_per_count: p.adc_ref_v / codes_max * deg_per_volt,
            noise: GaussianNoise::new(
                p.pot_noise_sd_v,
                ComponentRng::new(seed, "servo.pot.noise"),
            )?,
            spikes: Spikes::new(
                p.spike_probability,
                p.spike_min_deg * volts_per_deg,
                p.spike_max_deg * volts_per_deg,
                ComponentRng::new(seed, "servo.pot.spikes"),
            )?,
            adc: Adc::new(p.adc_bits, 0.0, p.adc_ref_v)?,
        })
    }

    /// The motor duty the amplifier produces for a servo-write value already in effect.
    #[inline]
    fn duty_for(&mut self, now: SimTime, write: f64) -> f64 {
        let w = self.write_range.step(now, write);
        let beyond_null = self.null.step(now, w);
        (beyond_null / self.units_per_full_drive).clamp(-1.0, 1.0)
    }

    /// Stops the shaft at the potentiometer's mechanical end stop it has run into; reports each
    /// new contact (a contact lasts while the drive keeps the shaft pressed against the stop).
    #[inline]
    fn end_stop(&mut self, now: SimTime) {
        self.angle_deg = self.angle_deg.clamp(self.stop_min_deg, self.stop_max_deg);
        self.speed_dps = 0.0;
        if !self.at_stop {
            self.at_stop = true;
            self.events.push(PlantEvent {
                t: now,
                kind: "end_stop",
                detail: format!(
                    "shaft ran into the potentiometer's mechanical end stop at {:.1}° (drive {:+.2})",
                    self.angle_deg, self.duty
                ),
            });
        }
    }

    /// One exact step of `dω/dt = (ω₀·(duty − f·s) − ω)/τ` with stiction at zero speed.
    #[inline]
    fn integrate(&mut self) {
        let (w, duty, f) = (self.speed_dps, self.duty, self.friction);
        let dir = if w > 0.0 {
            1.0
        } else if w < 0.0 {
            -1.0
        } else if duty.abs() > f {
            duty.signum()
        } else {
            return; // held by static friction
        };
        let w_target = self.omega0_dps * (duty - f * dir);
        let w_new = w_target + (w - w_target) * self.alpha;
        let mut d_angle = w_target * self.dt_s + (w - w_target) * self.tau_gain;
        if w_new * dir < 0.0 {
            // Friction stopped the shaft within the step: it sticks at zero speed. The travel up
            // to the stop is approximated by the travel over the whole step, clipped to the
            // direction of motion.
            d_angle = if d_angle * dir < 0.0 { 0.0 } else { d_angle };
            self.speed_dps = 0.0;
        } else {
            self.speed_dps = w_new;
        }
        self.angle_deg += d_angle;
    }
}

impl Plant for Servo {
    fn spec(&self) -> &'static PlantSpec {
        &SPEC
    }

    fn step_period(&self) -> SimTime {
        self.dt
    }

    fn command(&mut self, now: SimTime, input: usize, value: f64) {
        if input == IN_SERVO_WRITE && !self.halted {
            self.command_stamp = now.as_nanos() as f64;
            // A non-finite command reaches the servo as "no valid pulse": it holds the null.
            self.command = if value.is_finite() {
                value
            } else {
                self.null.center
            };
        }
    }

    #[inline]
    fn step(&mut self, now: SimTime) {
        let write = through(
            &mut self.frame,
            now,
            through(&mut self.delay, now, self.command),
        );
        let stamp = through(
            &mut self.frame_stamp,
            now,
            through(&mut self.delay_stamp, now, self.command_stamp),
        );
        self.duty = if self.halted {
            0.0
        } else {
            if stamp != self.applied_stamp {
                self.applied_stamp = stamp;
                self.actuations.push(Actuation {
                    received: SimTime::from_nanos(stamp as u64),
                    applied: now,
                });
            }
            self.duty_for(now, write)
        };
        self.integrate();
        if (self.stop_min_deg..=self.stop_max_deg).contains(&self.angle_deg) {
            self.at_stop = false;
        } else {
            self.end_stop(now);
        }
    }

    #[inline]
    fn sample(&mut self, now: SimTime, output: usize) -> f64 {
        if output != OUT_POT_ADC {
            return f64::NAN;
        }
        let pot_deg = self.backlash.step(now, self.angle_deg);
        let v = self.noise.step(now, pot_deg * self.volts_per_deg);
        let v = self.spikes.step(now, v);
        let counts = self.adc.step(now, v);
        self.measured_deg = counts * self.deg_per_count;
        counts
    }

    fn probe(&self, probe: usize) -> f64 {
        match probe {
            probe::SHAFT_ANGLE => self.angle_deg,
            probe::SHAFT_SPEED => self.speed_dps,
            probe::POT_ANGLE => self.backlash.position(),
            probe::MEASURED_ANGLE => self.measured_deg,
            probe::SERVO_WRITE => self.command,
            probe::DRIVE => self.duty,
            _ => f64::NAN,
        }
    }

    /// No more pulses: an analog servo without a pulse does not drive its motor, so the shaft
    /// coasts to a stop against friction and back-EMF.
    fn safe_stop(&mut self, _now: SimTime) {
        self.halted = true;
        self.command = self.null.center;
    }

    #[inline]
    fn drain_events(&mut self, out: &mut Vec<PlantEvent>) {
        // Most calls find none: `append` of an empty vector is not free.
        if !self.events.is_empty() {
            out.append(&mut self.events);
        }
    }

    #[inline]
    fn drain_actuations(&mut self, out: &mut Vec<Actuation>) {
        // Most calls find none: `append` of an empty vector is not free.
        if !self.actuations.is_empty() {
            out.append(&mut self.actuations);
        }
    }
}

/// `x` through `block`, or unchanged when the chain has no such block.
#[inline]
fn through<B: Block>(block: &mut Option<B>, now: SimTime, x: f64) -> f64 {
    match block {
        Some(b) => b.step(now, x),
        None => x,
    }
}

/// The stamp of the initial null command, which no controller sent. It is never reported: the
/// first stamp that differs from it is a real command's.
const NO_STAMP: f64 = -1.0;

#[cfg(test)]
mod tests;
