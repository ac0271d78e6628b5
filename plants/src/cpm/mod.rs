//! The knee continuous-passive-motion (CPM) machine of Parsons 2010 (002): a Pittman DC servo
//! motor on a National Instruments MID-7654 current-mode drive turns a 0.2 in/rev leadscrew
//! through a flexible coupler; the slider drives the four-bar linkage whose knee angle follows
//! Appendix A; a 2000-count encoder on the motor, a Bourns potentiometer at the knee and two
//! limit switches at the ends of travel are the rig's sensors.
//!
//! ```text
//! drive_command_v ─▶ MID-7654: 1 A/V, ±10 A peak, ±5 A after 2.7 s, current loop ─▶ K_T
//! drive_enable   ─┘                                                                   │
//!  motor rotor (J_m, friction) ◀──────────────────────────────────────────────────────┘
//!      │ coupler (k, c)        (condition 1: the motor alone)
//!  screw + slider (+ hanging mass, condition 3) ── Appendix A, dθ/ds ──▶ knee (conditions 4-5:
//!                                                      limb and links, gravity, inertia)
//! motor angle ─▶ encoder_counts (floor, 2000/rev)
//! knee angle  ─▶ pot: ±3° linearity + stop-and-go error + noise + 100 Hz hum ─▶ 12-bit ADC
//! slider      ─▶ limit_fwd / limit_rev (closed past the table's ends), hard stops beyond
//! ```
//!
//! **Mechanics.** Two inertias joined by the coupler's spring and damper: the motor rotor, and
//! the load reduced to the screw angle φ, whose inertia M(φ) = J_screw + m·r² + J_knee(θ)·(dθ/dφ)²
//! changes with the linkage's ratio dθ/dφ = (dθ/ds)·r (r = lead/2π). Its equation of motion is
//! Lagrange's, M·φ̈ + ½·M'(φ)·φ̇² = τ_coupler − dV/dφ − friction, with the gravity potential
//! V(θ) = P·sin(θ/2) of the limb and links (see [`CpmParams`]) reduced through the same
//! Jacobian, so velocity and load can never disagree. Coulomb friction is integrated implicitly
//! (a velocity that friction would reverse within a step sticks at zero), the rest with
//! semi-implicit (symplectic) Euler at 10 kHz. With the drive off, friction, damping and the
//! hard stops only remove energy ([`Cpm::mechanical_energy_j`]; a property test checks it).
//!
//! **Drive.** The MID-7654 is a current (torque) amplifier (its user guide; NI's support: the
//! 734x command "represents a torque command for the amplifier"): current demand = gain ×
//! command, clipped at the 10 A peak, and folded back to 5 A once the demand has exceeded 5 A for
//! 2.7 s (section 2.2). The current follows the demand through the drive's current loop and can
//! never exceed what the bus voltage can push against the back-EMF.
//!
//! **Ground truth vs sensors.** The knee angle, slider, current and speeds are truth (probes);
//! the controller sees only the encoder count, the ADC code of the potentiometer and the two
//! switches.

mod linkage;
mod params;
mod plots;

pub use linkage::{Linkage, LinkagePoint, TABLE_KNEE_DEG, TABLE_SLIDER_IN};
pub use params::{CpmParams, Loads, G, KG_PER_LB, M_PER_IN, NM_PER_OZ_IN};
pub use plots::PLOTS;

use crate::params::ParamError;
use hilbench_core::blocks::{Adc, Block, GaussianNoise, MainsHum};
use hilbench_core::rng::ComponentRng;
use hilbench_core::{Actuation, Plant, PlantEvent, PlantSpec, SignalSpec, SimTime};
use std::f64::consts::TAU;

/// Input index of `drive_command_v`.
pub const IN_DRIVE_COMMAND_V: usize = 0;

/// The CPM's ground truth and measured reading, as the primary grade compares
/// them (`Plant::graded_probes`): a fact of the kind, known without an instance.
pub const GRADED_PROBES: (&str, &str) = ("knee_deg", "pot_sensor_deg");

/// The cpm plant's kind: its name and signal tables.
pub static SPEC: PlantSpec = PlantSpec {
    name: "cpm",
    inputs: INPUTS,
    outputs: OUTPUTS,
    probes: PROBES,
    graded_probes: GRADED_PROBES,
};

/// The events the CPM reports (`Plant::drain_events`), by kind: what a scenario's
/// `forbid_events` may name.
pub const EVENTS: &[&str] = &["limit_switch", "hard_stop", "current_limit"];
/// Input index of `drive_enable`.
pub const IN_DRIVE_ENABLE: usize = 1;
/// Output index of `encoder_counts`.
pub const OUT_ENCODER: usize = 0;
/// Output index of `pot_adc_counts`.
pub const OUT_POT_ADC: usize = 1;
/// Output index of `limit_fwd`.
pub const OUT_LIMIT_FWD: usize = 2;
/// Output index of `limit_rev`.
pub const OUT_LIMIT_REV: usize = 3;

const INPUTS: &[SignalSpec] = &[
    SignalSpec {
        name: "drive_command_v",
        unit: "V",
        doc: "the PCI-7340's ±10 V servo command to the MID-7654 (positive: forward, extension)",
    },
    SignalSpec {
        name: "drive_enable",
        unit: "",
        doc: "1: drive enabled; 0: inhibited (the motor is off, as after a following-error trip)",
    },
];

const OUTPUTS: &[SignalSpec] = &[
    SignalSpec {
        name: "encoder_counts",
        unit: "counts",
        doc: "quadrature count of the motor encoder since power-up, 2000 per revolution (002 2.4)",
    },
    SignalSpec {
        name: "pot_adc_counts",
        unit: "counts",
        doc: "12-bit ADC code of the knee potentiometer (0-5 V), as the PCI-7340 reads it",
    },
    SignalSpec {
        name: "limit_fwd",
        unit: "",
        doc: "forward (extension end) limit switch: 1 pressed, 0 not (002 2.6)",
    },
    SignalSpec {
        name: "limit_rev",
        unit: "",
        doc: "reverse (flexion end) limit switch: 1 pressed, 0 not (002 2.6)",
    },
];

/// The CPM's probes (ground truth and diagnostics), by index: what `Plant::probes` returns.
pub const PROBES: &[SignalSpec] = &[
    SignalSpec {
        name: "knee_deg",
        unit: "deg",
        doc: "ground truth: knee flexion angle (Appendix A of the slider position)",
    },
    SignalSpec {
        name: "pot_sensor_deg",
        unit: "deg",
        doc: "the last potentiometer reading, converted with the nominal linear scale",
    },
    SignalSpec {
        name: "slider_in",
        unit: "in",
        doc: "ground truth: slider position from the telescoping joint",
    },
    SignalSpec {
        name: "motor_current_a",
        unit: "A",
        doc: "ground truth: motor current",
    },
    SignalSpec {
        name: "motor_speed_rpm",
        unit: "rpm",
        doc: "ground truth: motor speed (positive: forward)",
    },
    SignalSpec {
        name: "knee_velocity_deg_s",
        unit: "deg/s",
        doc: "ground truth: knee angular velocity (positive: flexion)",
    },
    SignalSpec {
        name: "drive_limited",
        unit: "",
        doc: "1 while the drive has folded back to its continuous current limit",
    },
    SignalSpec {
        name: "drive_demand_a",
        unit: "A",
        doc: "the drive's current demand after its peak clip",
    },
    SignalSpec {
        name: "coupler_twist_deg",
        unit: "deg",
        doc: "ground truth: motor angle minus screw angle across the flexible coupler",
    },
    SignalSpec {
        name: "over_continuous_s",
        unit: "s",
        doc: "the drive's timer of demand above the continuous current",
    },
];

/// Probe indices, in [`Plant::probes`] order.
pub mod probe {
    /// Knee angle, deg.
    pub const KNEE_DEG: usize = 0;
    /// The last pot reading in degrees.
    pub const POT_SENSOR_DEG: usize = 1;
    /// Slider position, in.
    pub const SLIDER_IN: usize = 2;
    /// Motor current, A.
    pub const MOTOR_CURRENT_A: usize = 3;
    /// Motor speed, rpm.
    pub const MOTOR_SPEED_RPM: usize = 4;
    /// Knee velocity, deg/s.
    pub const KNEE_VELOCITY_DEG_S: usize = 5;
    /// 1 while folded back.
    pub const DRIVE_LIMITED: usize = 6;
    /// Current demand, A.
    pub const DRIVE_DEMAND_A: usize = 7;
    /// Coupler twist, deg.
    pub const COUPLER_TWIST_DEG: usize = 8;
    /// Timer of demand above the continuous current, s.
    pub const OVER_CONTINUOUS_S: usize = 9;
}

/// How far the slider must leave a hard stop before touching it again is a new contact, in.
const STOP_REARM_IN: f64 = 0.02;

/// One exact-stiction Coulomb step: the new velocity after `dt` under torque `tau` against
/// friction `fric` on inertia `j`. A velocity friction would reverse sticks at zero.
#[inline]
fn coulomb_step(w: f64, tau: f64, fric: f64, inv_j_dt: f64) -> f64 {
    let trial = w + tau * inv_j_dt;
    let stop = fric * inv_j_dt;
    if trial > stop {
        trial - stop
    } else if trial < -stop {
        trial + stop
    } else {
        0.0
    }
}

/// The CPM plant.
#[derive(Clone, Debug)]
pub struct Cpm {
    dt: SimTime,
    dt_s: f64,
    loads: Loads,
    linkage: Linkage,
    hint: usize,
    /// The linkage at the slider position the last step ended at, with that position: the next
    /// step starts from it, so it is not evaluated twice (`None` until the first step).
    linkage_at_slider: Option<(f64, LinkagePoint)>,
    // Constants.
    kt: f64,
    ke: f64,
    r_ohm: f64,
    vbus: f64,
    gain: f64,
    i_peak: f64,
    i_cont: f64,
    peak_time: f64,
    alpha_i: f64,
    j_m: f64,
    fric_m: f64,
    visc_m: f64,
    k_c: f64,
    c_c: f64,
    j_rot: f64,
    r_m: f64,
    r_in: f64,
    fric_l: f64,
    visc_l: f64,
    counts_per_rad: f64,
    s0_in: f64,
    s_fwd_switch: f64,
    s_rev_switch: f64,
    s_fwd_stop: f64,
    s_rev_stop: f64,
    // State.
    phi_m: f64,
    w_m: f64,
    phi_l: f64,
    w_l: f64,
    current: f64,
    demand: f64,
    over_s: f64,
    folded: bool,
    command_v: f64,
    enabled: bool,
    halted: bool,
    slider_in: f64,
    knee_deg: f64,
    knee_vel: f64,
    fwd_pressed: bool,
    rev_pressed: bool,
    at_stop: bool,
    events: Vec<PlantEvent>,
    /// When the last command was received, until the step that first acts on it.
    unapplied: Option<SimTime>,
    actuations: Vec<Actuation>,
    // Potentiometer chain.
    pot: PotChain,
}

/// The potentiometer and its acquisition (section 2.5, 4.2).
#[derive(Clone, Debug)]
struct PotChain {
    offset_deg: f64,
    range_deg: f64,
    volts_per_deg: f64,
    deg_per_count: f64,
    lin_amp: f64,
    lin_phase: f64,
    stop_amp: f64,
    stop_phase: f64,
    stop_tau: f64,
    go_tau: f64,
    stop_speed: f64,
    stop_err: f64,
    last_t: SimTime,
    noise: GaussianNoise,
    hum: MainsHum,
    adc: Adc,
    reported_deg: f64,
}

impl PotChain {
    fn new(p: &CpmParams, seed: u64) -> Result<Self, ParamError> {
        let volts_per_deg = p.pot_supply_v / p.pot_range_deg;
        let codes = f64::from(1u32 << p.adc_bits);
        let mut phases = ComponentRng::new(seed, "cpm.pot.curves");
        let ns = p.noise_scale;
        Ok(PotChain {
            offset_deg: p.pot_offset_deg,
            range_deg: p.pot_range_deg,
            volts_per_deg,
            // The rig's conversion: code → volts → degrees of travel (nominal linear scale).
            deg_per_count: p.adc_span_v / codes / volts_per_deg,
            lin_amp: p.pot_accuracy_deg,
            lin_phase: phases.uniform_in(0.0, TAU),
            stop_amp: p.stop_error_deg * ns,
            stop_phase: phases.uniform_in(0.0, TAU),
            stop_tau: p.stop_tau_s,
            go_tau: p.go_tau_s,
            stop_speed: p.stop_speed_deg_s,
            stop_err: 0.0,
            last_t: SimTime::ZERO,
            noise: GaussianNoise::new(
                p.pot_noise_sd_deg * ns * volts_per_deg,
                ComponentRng::new(seed, "cpm.pot.noise"),
            )?,
            hum: MainsHum::new(
                p.hum_amplitude_deg * ns * volts_per_deg,
                p.hum_hz,
                ComponentRng::new(seed, "cpm.pot.hum").uniform_in(0.0, TAU),
            )?,
            adc: Adc::new(p.adc_bits, 0.0, p.adc_span_v)?,
            reported_deg: f64::NAN,
        })
    }

    /// Reads the knee at `knee_deg` moving at `vel` deg/s; returns the ADC code.
    fn sample(&mut self, now: SimTime, knee_deg: f64, vel: f64) -> f64 {
        let dt = now.saturating_sub(self.last_t).as_secs_f64();
        self.last_t = now;
        let still = vel.abs() < self.stop_speed;
        let (target, tau) = if still {
            // A fixed pattern over the knee angle: the static readings follow another curve.
            let x = TAU * knee_deg / 90.0 + self.stop_phase;
            (self.stop_amp * x.sin(), self.stop_tau)
        } else {
            (0.0, self.go_tau)
        };
        self.stop_err = target + (self.stop_err - target) * (-dt / tau).exp();
        let travel = self.offset_deg + knee_deg;
        let linearity = self.lin_amp * (TAU * travel / self.range_deg + self.lin_phase).sin();
        let v = (travel + linearity + self.stop_err) * self.volts_per_deg;
        let v = self.noise.step(now, v);
        let v = self.hum.step(now, v);
        let counts = self.adc.step(now, v);
        self.reported_deg = counts * self.deg_per_count - self.offset_deg;
        counts
    }
}

impl Cpm {
    /// A CPM with parameters `p`; `seed` seeds its sensor noise.
    pub fn new(p: &CpmParams, seed: u64) -> Result<Self, ParamError> {
        p.validate()?;
        let dt = SimTime::from_secs_f64(p.step_s).ok_or(ParamError::OutOfRange {
            field: "step_s",
            value: p.step_s,
            allowed: "1e-6..=5e-4 s",
        })?;
        let dt_s = dt.as_secs_f64();
        let linkage = Linkage::appendix_a();
        let loads = p.loads();
        let r_m = p.lead_m_per_rad();
        let s0_in = linkage.slider_in(p.knee0_deg);
        let s_fwd_switch = linkage.slider_at_0deg_in() + p.limit_overtravel_in;
        let s_rev_switch = linkage.slider_at_120deg_in() - p.limit_overtravel_in;
        let mut hint = 0;
        let pt = linkage.eval(s0_in, &mut hint);
        let mut cpm = Cpm {
            dt,
            dt_s,
            loads,
            linkage,
            hint,
            linkage_at_slider: None,
            kt: p.kt_nm_per_a(),
            ke: p.ke_v_s_per_rad(),
            r_ohm: p.resistance_ohm,
            vbus: p.bus_voltage_v,
            gain: p.drive_gain_a_per_v,
            i_peak: p.peak_current_a,
            i_cont: p.continuous_current_a,
            peak_time: p.peak_time_s,
            alpha_i: (-dt_s / p.current_loop_tau_s).exp(),
            j_m: p.rotor_inertia_kgm2,
            fric_m: p.motor_friction_oz_in * NM_PER_OZ_IN,
            visc_m: p.motor_viscous_oz_in_per_krpm * NM_PER_OZ_IN / (1000.0 * TAU / 60.0),
            k_c: p.coupler_stiffness_nm_per_rad,
            c_c: p.coupler_damping_nms_per_rad,
            j_rot: p.screw_inertia_kgm2 + loads.slider_mass_kg * r_m * r_m,
            r_m,
            r_in: p.lead_in_per_rev / TAU,
            fric_l: p.slider_friction_n * r_m,
            visc_l: p.slider_viscous_n_per_m_s * r_m * r_m,
            counts_per_rad: f64::from(p.encoder_counts_per_rev) / TAU,
            s0_in,
            s_fwd_switch,
            s_rev_switch,
            s_fwd_stop: s_fwd_switch + p.hard_stop_overtravel_in,
            s_rev_stop: s_rev_switch - p.hard_stop_overtravel_in,
            phi_m: 0.0,
            w_m: 0.0,
            phi_l: 0.0,
            w_l: 0.0,
            current: 0.0,
            demand: 0.0,
            over_s: 0.0,
            folded: false,
            command_v: 0.0,
            enabled: true,
            halted: false,
            slider_in: s0_in,
            knee_deg: pt.knee_deg,
            knee_vel: 0.0,
            fwd_pressed: false,
            rev_pressed: false,
            at_stop: false,
            events: Vec::new(),
            unapplied: None,
            actuations: Vec::new(),
            pot: PotChain::new(p, seed)?,
        };
        cpm.fwd_pressed = cpm.slider_in >= cpm.s_fwd_switch;
        cpm.rev_pressed = cpm.slider_in <= cpm.s_rev_switch;
        Ok(cpm)
    }

    /// The linkage map the plant uses.
    pub fn linkage(&self) -> &Linkage {
        &self.linkage
    }

    /// Slider positions of the (forward, reverse) limit switches, in.
    pub fn switch_positions_in(&self) -> (f64, f64) {
        (self.s_fwd_switch, self.s_rev_switch)
    }

    /// Slider positions of the (forward, reverse) hard stops, in.
    pub fn hard_stops_in(&self) -> (f64, f64) {
        (self.s_fwd_stop, self.s_rev_stop)
    }

    /// Total mechanical energy, J: kinetic energy of rotor and load, the coupler's spring, and
    /// the gravity potential of the limb, links and hanging mass (zero at 0° and the start).
    pub fn mechanical_energy_j(&self) -> f64 {
        let (k, s, v) = self.energy_parts_j();
        k + s + v
    }

    /// (kinetic, coupler spring, gravity potential) energy, J.
    pub fn energy_parts_j(&self) -> (f64, f64, f64) {
        let mut kinetic = 0.5 * self.j_m * self.w_m * self.w_m;
        let (mut spring, mut potential) = (0.0, 0.0);
        if self.loads.attached {
            let mut hint = self.hint;
            let pt = self.linkage.eval(self.slider_in, &mut hint);
            let dth = pt.deg_per_in.to_radians() * self.r_in;
            let th = pt.knee_deg.to_radians();
            let j_knee = self.loads.knee_inertia_a - self.loads.knee_inertia_b * th.cos();
            let m = self.j_rot + j_knee * dth * dth;
            let twist = self.phi_m - self.phi_l;
            kinetic += 0.5 * m * self.w_l * self.w_l;
            spring = 0.5 * self.k_c * twist * twist;
            potential = self.loads.potential_nm * (0.5 * th).sin()
                - self.loads.slider_force_n * self.r_m * self.phi_l;
        }
        (kinetic, spring, potential)
    }

    /// The linkage at slider position `s_in`, kept for the next call: the same position (bit
    /// for bit) gives the kept point, which `Linkage::eval` would recompute exactly.
    #[inline]
    fn linkage_at(&mut self, s_in: f64) -> LinkagePoint {
        if let Some((s, pt)) = self.linkage_at_slider {
            if s.to_bits() == s_in.to_bits() {
                return pt;
            }
        }
        let pt = self.linkage.eval(s_in, &mut self.hint);
        self.linkage_at_slider = Some((s_in, pt));
        pt
    }

    #[inline]
    fn drive(&mut self, now: SimTime) {
        let on = self.enabled && !self.halted;
        let demand = if on {
            (self.gain * self.command_v).clamp(-self.i_peak, self.i_peak)
        } else {
            0.0
        };
        self.demand = demand;
        if demand.abs() > self.i_cont {
            self.over_s += self.dt_s;
        } else {
            self.over_s = (self.over_s - self.dt_s).max(0.0);
        }
        if !self.folded && self.over_s >= self.peak_time {
            self.folded = true;
            self.events.push(PlantEvent {
                t: now,
                kind: "current_limit",
                detail: format!(
                    "drive folded back to its {:.1} A continuous limit after {:.2} s above it \
                     (demand {:+.2} A, knee {:.1}°)",
                    self.i_cont, self.over_s, demand, self.knee_deg
                ),
            });
        } else if self.folded && self.over_s <= 0.0 {
            self.folded = false;
        }
        if !on {
            self.current = 0.0;
            return;
        }
        let lim = if self.folded {
            self.i_cont
        } else {
            self.i_peak
        };
        let target = demand.clamp(-lim, lim);
        let mut i = target + (self.current - target) * self.alpha_i;
        // The bus can push no more than (V_bus − emf)/R through the winding.
        let emf = self.ke * self.w_m;
        i = i.clamp(
            (-self.vbus - emf) / self.r_ohm,
            (self.vbus - emf) / self.r_ohm,
        );
        self.current = i.clamp(-lim, lim);
    }

    #[inline]
    fn switches(&mut self, now: SimTime) {
        let fwd = self.slider_in >= self.s_fwd_switch;
        let rev = self.slider_in <= self.s_rev_switch;
        for (pressed, was, name) in [
            (fwd, &mut self.fwd_pressed, "forward"),
            (rev, &mut self.rev_pressed, "reverse"),
        ] {
            if pressed && !*was {
                self.events.push(PlantEvent {
                    t: now,
                    kind: "limit_switch",
                    detail: format!(
                        "{name} limit switch pressed at slider {:.3} in (knee {:.1}°)",
                        self.slider_in, self.knee_deg
                    ),
                });
            }
            *was = pressed;
        }
    }

    #[inline]
    fn hard_stop(&mut self, now: SimTime, s_stop: f64) {
        if !self.at_stop {
            self.at_stop = true;
            self.events.push(PlantEvent {
                t: now,
                kind: "hard_stop",
                detail: format!(
                    "slider ran into its hard stop at {s_stop:.3} in (motor {:.0} rpm, {:+.2} A)",
                    self.w_m * 60.0 / TAU,
                    self.current
                ),
            });
        }
    }
}

impl Plant for Cpm {
    fn spec(&self) -> &'static PlantSpec {
        &SPEC
    }

    fn step_period(&self) -> SimTime {
        self.dt
    }

    fn command(&mut self, now: SimTime, input: usize, value: f64) {
        if self.halted {
            return;
        }
        if input == IN_DRIVE_COMMAND_V || input == IN_DRIVE_ENABLE {
            // The drive's analog input and enable act in the next step (the current loop's
            // lag is physics, modelled in `drive`).
            self.unapplied = Some(now);
        }
        match input {
            // A non-finite command is no command: the drive sees 0 V.
            IN_DRIVE_COMMAND_V => {
                self.command_v = if value.is_finite() {
                    value.clamp(-10.0, 10.0)
                } else {
                    0.0
                }
            }
            IN_DRIVE_ENABLE => self.enabled = value >= 0.5,
            _ => {}
        }
    }

    #[inline]
    fn step(&mut self, now: SimTime) {
        if let Some(received) = self.unapplied.take() {
            self.actuations.push(Actuation {
                received,
                applied: now,
            });
        }
        self.drive(now);
        let dt = self.dt_s;
        let tau_m = self.kt * self.current - self.visc_m * self.w_m;
        let s_old = self.slider_in;
        if !self.loads.attached {
            // Condition 1: the motor alone; the slider it would drive is virtual.
            self.w_m = coulomb_step(self.w_m, tau_m, self.fric_m, dt / self.j_m);
            self.phi_m += self.w_m * dt;
            let s = self.s0_in + self.r_in * self.phi_m;
            self.slider_in = s;
            let pt = self
                .linkage
                .eval(s.clamp(self.s_rev_stop, self.s_fwd_stop), &mut self.hint);
            self.knee_deg = pt.knee_deg;
            self.knee_vel = if (self.s_rev_stop..=self.s_fwd_stop).contains(&s) {
                pt.deg_per_in * self.r_in * self.w_m
            } else {
                0.0
            };
        } else {
            let pt = self.linkage_at(s_old);
            let dth = pt.deg_per_in.to_radians() * self.r_in; // dθ/dφ, rad/rad
            let d2th = pt.deg_per_in2.to_radians() * self.r_in * self.r_in;
            let (sh, ch) = (0.5 * pt.knee_deg.to_radians()).sin_cos();
            let cos_th = 1.0 - 2.0 * sh * sh;
            let sin_th = 2.0 * sh * ch;
            let (a, b) = (self.loads.knee_inertia_a, self.loads.knee_inertia_b);
            let j_knee = a - b * cos_th;
            let m = self.j_rot + j_knee * dth * dth;
            let dm = b * sin_th * dth * dth * dth + 2.0 * j_knee * dth * d2th;
            let dv =
                0.5 * self.loads.potential_nm * ch * dth - self.loads.slider_force_n * self.r_m;
            let twist = self.phi_m - self.phi_l;
            let tau_c = self.k_c * twist + self.c_c * (self.w_m - self.w_l);
            let tau_l = tau_c - 0.5 * dm * self.w_l * self.w_l - dv - self.visc_l * self.w_l;
            self.w_m = coulomb_step(self.w_m, tau_m - tau_c, self.fric_m, dt / self.j_m);
            self.w_l = coulomb_step(self.w_l, tau_l, self.fric_l, dt / m);
            self.phi_m += self.w_m * dt;
            self.phi_l += self.w_l * dt;
            let mut s = self.s0_in + self.r_in * self.phi_l;
            if s >= self.s_fwd_stop {
                s = self.s_fwd_stop;
                self.phi_l = (s - self.s0_in) / self.r_in;
                self.w_l = self.w_l.min(0.0);
                self.hard_stop(now, s);
            } else if s <= self.s_rev_stop {
                s = self.s_rev_stop;
                self.phi_l = (s - self.s0_in) / self.r_in;
                self.w_l = self.w_l.max(0.0);
                self.hard_stop(now, s);
            } else if s < self.s_fwd_stop - STOP_REARM_IN && s > self.s_rev_stop + STOP_REARM_IN {
                // A contact ends when the slider has left the stop (the rotor's rebound through
                // the coupler bounces it off and back for a while: one contact, one event).
                self.at_stop = false;
            }
            self.slider_in = s;
            let pt = self.linkage_at(s);
            self.knee_deg = pt.knee_deg;
            self.knee_vel = pt.deg_per_in * self.r_in * self.w_l;
        }
        if self.slider_in >= self.s_fwd_switch
            || self.slider_in <= self.s_rev_switch
            || self.fwd_pressed
            || self.rev_pressed
        {
            self.switches(now);
        }
    }

    #[inline]
    fn sample(&mut self, now: SimTime, output: usize) -> f64 {
        match output {
            OUT_ENCODER => (self.phi_m * self.counts_per_rad).floor(),
            OUT_POT_ADC => self.pot.sample(now, self.knee_deg, self.knee_vel),
            OUT_LIMIT_FWD => f64::from(u8::from(self.fwd_pressed)),
            OUT_LIMIT_REV => f64::from(u8::from(self.rev_pressed)),
            _ => f64::NAN,
        }
    }

    fn probe(&self, probe: usize) -> f64 {
        match probe {
            probe::KNEE_DEG => self.knee_deg,
            probe::POT_SENSOR_DEG => self.pot.reported_deg,
            probe::SLIDER_IN => self.slider_in,
            probe::MOTOR_CURRENT_A => self.current,
            probe::MOTOR_SPEED_RPM => self.w_m * 60.0 / TAU,
            probe::KNEE_VELOCITY_DEG_S => self.knee_vel,
            probe::DRIVE_LIMITED => f64::from(u8::from(self.folded)),
            probe::DRIVE_DEMAND_A => self.demand,
            probe::COUPLER_TWIST_DEG => {
                if self.loads.attached {
                    (self.phi_m - self.phi_l).to_degrees()
                } else {
                    0.0
                }
            }
            probe::OVER_CONTINUOUS_S => self.over_s,
            _ => f64::NAN,
        }
    }

    /// The drive is inhibited for good: no current, the motor and load coast (and, under a
    /// specimen, gravity lets the knee down toward extension against friction).
    fn safe_stop(&mut self, _now: SimTime) {
        self.halted = true;
        self.unapplied = None;
        self.command_v = 0.0;
        self.current = 0.0;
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

#[cfg(test)]
mod tests;
