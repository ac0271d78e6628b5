//! The elbow joint motion simulator of Schimoler 2008 (000): a cadaveric forearm flexed and
//! rotated by four cables — biceps, brachialis, pronator teres, triceps — each pulled by a
//! ballscrew positioner through a series spring and a load cell.
//!
//! ```text
//! jog_velocity_<m>, jog_fwd_<m>, jog_back_<m> ─▶ 70 ms delay ─▶ jog profile (Jog Acc/Dec 3000)
//!        ─▶ ballscrew position p ─▶ spring + cable path in series: stretch δ = L(fe, ps) − p + c
//!        ─▶ tension k_eff·max(δ, 0), 1/k_eff = 1/k_spring + 1/k_cable
//!        ─▶ moments T·r(fe), T·r(ps) ─▶ forearm: F/E and P/S, gravity, passive ligaments,
//!                         damping, P/S Coulomb friction, optional obstacle
//! limit switches (2 per positioner) ─▶ PLC (1.5 ms scan, bit 128 latch) ─▶ kills every jog
//! fe ─▶ inclinometer (noise, resolution) ─▶ fe_inclinometer_deg
//! ps ─▶ potentiometer (noise) ─▶ ps_pot_deg
//! T  ─▶ load cell (noise ∝ full scale, clipped) ─▶ load_<m>_lbf
//! ```
//!
//! **Dynamics.** Two rigid degrees of freedom, `I_fe·fë = Σ T·r_fe − m·g·d·sin(fe) + M_fe(fe) −
//! b·fė` and `I_ps·pṡ̇ = Σ T·r_ps + M_ps(ps) − b·pṡ − T_c·sign(pṡ)`, integrated with
//! semi-implicit Euler at 10 kHz; the P/S damping and Coulomb friction act implicitly (the P/S
//! joint sticks while the net torque on it is within `T_c`, and starts from rest only past the
//! break-away level `T_s ≥ T_c`, see [`ps_velocity_update`]). A cable
//! pulls but never pushes: its tension is `k_eff·max(δ, 0)`, zero when slack, where the spring
//! and the cable path (cable, load cell, tendon attachment) share the stretch in inverse
//! proportion to their rates. The positioners are kinematic (a servo drive follows its jog
//! profile whatever the cable load). The obstacle of 000 section 3.3.2 is a rigid, inelastic
//! stop to flexion.
//!
//! **Start.** The forearm starts at rest at `fe0_deg`, `ps0_deg` in static equilibrium: the
//! triceps at `triceps_tension0_lbf`, biceps and pronator teres at `min_tension0_lbf`, the
//! brachialis at whatever balances the F/E axis (gravity, triceps and the small cables' flexion
//! moments). P/S: where gravity and the minimum loads push the forearm into a passive stop that
//! balances them within 3° of `ps0_deg` (the supination stop at −90°) it starts resting there;
//! otherwise one of the small cables is raised to hold `ps0_deg`.
//!
//! See [`ElbowParams`] for every value and its source, and the decisions where 000 is silent.

mod anatomy;
mod params;
mod plots;
mod positioner;
mod signals;

pub use anatomy::{MomentArm, Pwl};
pub use params::ElbowParams;
pub use plots::PLOTS;
pub use positioner::{Dir, Drive, Plc, Positioner};
pub use signals::{input, output, probe};
use signals::{INPUTS_ARR, OUTPUTS_ARR, PROBES_ARR};

use crate::params::ParamError;
use anatomy::fits;
use hilbench_core::blocks::{Block, GaussianNoise};
use hilbench_core::rng::ComponentRng;
use hilbench_core::{Actuation, Plant, PlantEvent, PlantSpec, SignalSpec, SimTime};
use std::collections::VecDeque;

/// The four muscles, in axis order (000 Appendix A: X biceps, Y brachialis, Z pronator teres,
/// A triceps).
pub const MUSCLES: [&str; 4] = ["biceps", "brachialis", "pronator_teres", "triceps"];

/// The elbow's ground truth and measured reading, as the primary grade compares
/// them (`Plant::graded_probes`): a fact of the kind, known without an instance.
pub const GRADED_PROBES: (&str, &str) = ("fe_deg", "fe_sensor_deg");

/// The elbow plant's kind: its name and signal tables.
pub static SPEC: PlantSpec = PlantSpec {
    name: "elbow",
    inputs: &INPUTS_ARR,
    outputs: &OUTPUTS_ARR,
    probes: &PROBES_ARR,
    graded_probes: GRADED_PROBES,
};

/// The elbow's probes (ground truth and diagnostics), by index: what `Plant::probes` returns.
pub static PROBES: &[SignalSpec] = &PROBES_ARR;

/// The events the elbow reports (`Plant::drain_events`), by kind: what a scenario's
/// `forbid_events` may name.
pub const EVENTS: &[&str] = &[
    "cable_slack",
    "load_overload",
    "load_cell_damage",
    "limit_switch",
    "plc_latch",
    "plc_reset",
    "obstacle_contact",
];
/// Index of the biceps in [`MUSCLES`].
pub const BICEPS: usize = 0;
/// Index of the brachialis.
pub const BRACHIALIS: usize = 1;
/// Index of the pronator teres.
pub const PRONATOR_TERES: usize = 2;
/// Index of the triceps.
pub const TRICEPS: usize = 3;

/// lbf to N.
pub const N_PER_LBF: f64 = 4.448_221_615_260_5;
/// Inches to metres.
pub const M_PER_IN: f64 = 0.0254;

/// Tension below which a cable counts as having gone slack for events, lbf (a cable chattering
/// around zero reports once, until it has been taut again above [`TAUT_LBF`]).
const SLACK_EVENT_REARM_LBF: f64 = 0.1;
/// A cable is taut when its tension exceeds this, lbf.
const TAUT_LBF: f64 = 0.0;

/// How far from `ps0_deg` the start-up solver lets the forearm settle into a passive stop, deg.
const PS_SETTLE_MAX_DEG: f64 = 3.0;

/// A load event re-arms once the load has fallen below this fraction of its threshold (the
/// forearm's light damping makes loads ring around a threshold they cross).
const REARM_FRAC: f64 = 0.8;

/// One cable: geometry, stiffness and event state.
#[derive(Clone, Debug)]
struct Cable {
    attached: bool,
    fe_arm: MomentArm,
    ps_arm: MomentArm,
    /// Constant of the stretch `δ = L(q) − p + c`, m.
    c: f64,
    /// Series stiffness of the whole cable (spring and cable path), N/m.
    k: f64,
    /// The spring's rate, N/m.
    k_spring: f64,
    /// Tension, N (cached from the last step).
    tension_n: f64,
    full_scale_lbf: f64,
    armed_slack: bool,
    over_fs: bool,
    over_damage: bool,
}

/// One step of the P/S velocity with viscous damping `b` (N·m·s/rad), Coulomb friction `tc`
/// (N·m) and break-away (static) friction `ts` (N·m) taken implicitly: `i·(w' − w)/dt = tau −
/// b·w' − tc·s`, with `s = sign(w')`, or any value in [−1, 1] when `w' = 0`. With `p = i·w/dt +
/// tau` (the torque that would stop or keep the joint in one step): a moving joint (`w ≠ 0`)
/// sticks (`w' = 0`) when `|p| ≤ tc`; a joint at rest (`w = 0`) stays at rest while `|p| ≤
/// max(ts, tc)`; otherwise `w' = (p − tc·sign(p)) / (i/dt + b)`, of the sign of `p`. So a
/// joint at rest starts only when the applied torque exceeds the break-away level, then slides
/// against the (lower or equal) Coulomb level (stick-slip when `ts > tc`); friction never
/// reverses the motion by itself and its work over the step, `−tc·|w'|·dt`, is never positive;
/// the damping is stable at any step.
#[inline]
pub fn ps_velocity_update(w: f64, tau: f64, i: f64, b: f64, tc: f64, ts: f64, dt: f64) -> f64 {
    let p = i * w / dt + tau;
    let hold = if w == 0.0 { ts.max(tc) } else { tc };
    if p.abs() <= hold {
        0.0
    } else {
        (p - tc.copysign(p)) / (i / dt + b)
    }
}

/// The elbow plant.
#[derive(Clone, Debug)]
pub struct Elbow {
    dt: SimTime,
    dt_s: f64,
    // Specimen.
    i_fe: f64,
    i_ps: f64,
    mgd: f64,
    /// `(m/2)·g·e` for P/S gravity.
    mge_ps: f64,
    b_fe: f64,
    b_ps: f64,
    /// P/S Coulomb friction, N·m.
    tc_ps: f64,
    /// P/S break-away (static) friction, N·m.
    ts_ps: f64,
    fe_passive: Pwl,
    ps_passive: Pwl,
    obstacle_rad: Option<f64>,
    // State.
    fe: f64,
    ps: f64,
    w_fe: f64,
    w_ps: f64,
    in_contact: bool,
    cables: [Cable; 4],
    positioners: [Positioner; 4],
    drive: Drive,
    plc: Plc,
    plc_every: u64,
    step_count: u64,
    halted: bool,
    delay: SimTime,
    pending: VecDeque<(SimTime, u8, f64, SimTime)>,
    events: Vec<PlantEvent>,
    /// Commands applied since the last drain (for command-to-motion latency).
    actuations: Vec<Actuation>,
    // Sensors.
    damage_frac: f64,
    incl_noise: GaussianNoise,
    incl_res: f64,
    pot_noise: GaussianNoise,
    load_noise: [GaussianNoise; 4],
    fe_sensor: f64,
    ps_sensor: f64,
    load_sensor: [f64; 4],
}

impl Elbow {
    /// An elbow with parameters `p`; `seed` seeds its sensor noise.
    pub fn new(p: &ElbowParams, seed: u64) -> Result<Self, ParamError> {
        p.validate()?;
        let step_err = ParamError::OutOfRange {
            field: "step_s",
            value: p.step_s,
            allowed: "1e-6..=1e-3 s",
        };
        let dt = SimTime::from_secs_f64(p.step_s).ok_or(step_err)?;
        let dt_s = dt.as_secs_f64();
        let ms = p.forearm_mass_scale;
        let (fe_lo, fe_hi) = fits::FE_RANGE_DEG;
        let (ps_lo, ps_hi) = fits::PS_RANGE_DEG;
        let s = p.moment_arm_scale;
        let fe_arm = |cm| MomentArm::new(cm, fe_lo.to_radians(), fe_hi.to_radians(), s);
        let ps_arm = |cm| MomentArm::new(cm, ps_lo.to_radians(), ps_hi.to_radians(), s);
        let stiff = p.stiffness_lbf_per_in().map(|k| k * N_PER_LBF / M_PER_IN);
        let spring = p.spring_lbf_per_in().map(|k| k * N_PER_LBF / M_PER_IN);
        let cable = |attached, fe: MomentArm, ps: MomentArm, fs, m: usize| Cable {
            attached,
            fe_arm: fe,
            ps_arm: ps,
            c: 0.0,
            k: stiff[m],
            k_spring: spring[m],
            tension_n: 0.0,
            full_scale_lbf: fs,
            armed_slack: true,
            over_fs: false,
            over_damage: false,
        };
        let cables = [
            cable(
                p.biceps_attached,
                fe_arm(fits::BICEPS_FE),
                ps_arm(fits::BICEPS_PS),
                p.small_cell_fs_lbf,
                BICEPS,
            ),
            cable(
                true,
                fe_arm(fits::BRACHIALIS_FE),
                MomentArm::ZERO,
                p.large_cell_fs_lbf,
                BRACHIALIS,
            ),
            cable(
                p.pronator_teres_attached,
                fe_arm(fits::PRONATOR_TERES_FE),
                ps_arm(fits::PRONATOR_TERES_PS),
                p.small_cell_fs_lbf,
                PRONATOR_TERES,
            ),
            cable(
                true,
                fe_arm(fits::TRICEPS_FE),
                MomentArm::ZERO,
                p.large_cell_fs_lbf,
                TRICEPS,
            ),
        ];
        let p0 = p.positioner0();
        let plc_every = ((p.plc_scan_s / dt_s).round() as u64).max(1);
        let noise = |sd: f64, name: &str| {
            GaussianNoise::new(sd * p.noise_scale, ComponentRng::new(seed, name))
        };
        let load_noise = |m: usize, name: &str| {
            let fs = if m == BICEPS || m == PRONATOR_TERES {
                p.small_cell_fs_lbf
            } else {
                p.large_cell_fs_lbf
            };
            noise(p.load_noise_frac_fs * fs, name)
        };
        let mut e = Elbow {
            dt,
            dt_s,
            i_fe: p.fe_inertia_kgm2 * ms,
            i_ps: p.ps_inertia_kgm2 * ms,
            mgd: p.forearm_mass_kg * ms * p.gravity_m_s2 * p.forearm_com_m,
            mge_ps: 0.5 * p.forearm_mass_kg * ms * p.gravity_m_s2 * p.ps_com_offset_m,
            b_fe: p.fe_damping_nms,
            b_ps: p.ps_damping_nms,
            tc_ps: p.ps_coulomb_friction_nm,
            ts_ps: p.ps_static_friction_nm,
            fe_passive: Pwl::from_deg(anatomy::FE_PASSIVE, p.passive_stiffness_scale),
            ps_passive: Pwl::from_deg(&anatomy::ps_passive_points(), p.passive_stiffness_scale),
            obstacle_rad: p.obstacle_fe_deg.map(f64::to_radians),
            fe: p.fe0_deg.to_radians(),
            ps: p.ps0_deg.to_radians(),
            w_fe: 0.0,
            w_ps: 0.0,
            in_contact: false,
            cables,
            positioners: std::array::from_fn(|_| Positioner::new(p0)),
            drive: Drive {
                acc: p.jog_acc_in_s2,
                dec: p.jog_dec_in_s2,
                vmax: p.max_jog_velocity_in_s,
                travel: p.travel_in,
                half_band: p.limit_band_in / 2.0,
                overtravel: p.overtravel_in,
            },
            plc: Plc::new(),
            plc_every,
            step_count: 0,
            halted: false,
            delay: SimTime::from_secs_f64(p.actuation_delay_s).unwrap_or(SimTime::ZERO),
            pending: VecDeque::with_capacity(256),
            events: Vec::new(),
            actuations: Vec::new(),
            damage_frac: p.damage_frac_fs,
            incl_noise: noise(p.inclinometer_noise_deg, "elbow.inclinometer.noise")?,
            incl_res: p.inclinometer_resolution_deg,
            pot_noise: noise(p.pot_noise_deg, "elbow.pot.noise")?,
            load_noise: [
                load_noise(BICEPS, "elbow.load.biceps.noise")?,
                load_noise(BRACHIALIS, "elbow.load.brachialis.noise")?,
                load_noise(PRONATOR_TERES, "elbow.load.pronator_teres.noise")?,
                load_noise(TRICEPS, "elbow.load.triceps.noise")?,
            ],
            fe_sensor: p.fe0_deg,
            ps_sensor: p.ps0_deg,
            load_sensor: [0.0; 4],
        };
        e.pretension(p);
        Ok(e)
    }

    /// Sets the cable constants so the forearm starts at rest in static equilibrium.
    fn pretension(&mut self, p: &ElbowParams) {
        let (fe, ps) = (self.fe, self.ps);
        let min = p.min_tension0_lbf * N_PER_LBF;
        let mut t = [0.0; 4];
        t[TRICEPS] = p.triceps_tension0_lbf * N_PER_LBF;
        for m in [BICEPS, PRONATOR_TERES] {
            if self.cables[m].attached {
                t[m] = min;
            }
        }
        // P/S balance. With both cables at their minimum, a forearm pushed into a passive stop
        // rests where the stop balances it, if that is within `PS_SETTLE_MAX_DEG` of `ps0`
        // (the supination stop at −90°, see `anatomy`); otherwise the biceps (supinator) or
        // the pronator teres is raised to hold `ps0`.
        let residual_at = |e: &Self, q: f64| {
            let arm = |c: &Cable| if c.attached { c.ps_arm.arm(q) } else { 0.0 };
            arm(&e.cables[BICEPS]) * t[BICEPS]
                + arm(&e.cables[PRONATOR_TERES]) * t[PRONATOR_TERES]
                + e.ps_other_moment(fe, q)
        };
        let r0 = residual_at(self, ps);
        let step = PS_SETTLE_MAX_DEG.to_radians() / 200.0 * r0.signum();
        let mut settled = None;
        if r0 != 0.0 {
            let mut a = ps;
            for _ in 0..200 {
                let b = a + step;
                if residual_at(self, b) * r0 <= 0.0 {
                    // Bisect the sign change between a and b.
                    let (mut lo, mut hi) = (a, b);
                    for _ in 0..60 {
                        let mid = 0.5 * (lo + hi);
                        if residual_at(self, mid) * r0 > 0.0 {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    settled = Some(0.5 * (lo + hi));
                    break;
                }
                a = b;
            }
        }
        let ps = settled.unwrap_or(ps);
        self.ps = ps;
        self.ps_sensor = ps.to_degrees();
        let arm = |c: &Cable| if c.attached { c.ps_arm.arm(ps) } else { 0.0 };
        let (rb, rpt) = (arm(&self.cables[BICEPS]), arm(&self.cables[PRONATOR_TERES]));
        let residual = rb * t[BICEPS] + rpt * t[PRONATOR_TERES] + self.ps_other_moment(fe, ps);
        if settled.is_some() {
            // Balanced by the stop.
        } else if residual > 0.0 && rb < 0.0 {
            t[BICEPS] += residual / -rb;
        } else if residual < 0.0 && rpt > 0.0 {
            t[PRONATOR_TERES] += -residual / rpt;
        }
        // F/E balance with the brachialis.
        let mut tau = self.fe_other_moment(fe, ps);
        for m in [BICEPS, PRONATOR_TERES, TRICEPS] {
            tau += t[m] * self.cables[m].fe_arm.arm(fe);
        }
        let r_br = self.cables[BRACHIALIS].fe_arm.arm(fe);
        t[BRACHIALIS] = if r_br > 0.0 {
            (-tau / r_br).max(0.0)
        } else {
            0.0
        };
        for ((c, pos), tm) in self.cables.iter_mut().zip(&self.positioners).zip(t) {
            c.c = tm / c.k - Self::path(c, fe, ps) + pos.pos_in * M_PER_IN;
            c.tension_n = if c.attached { tm } else { 0.0 };
            c.armed_slack = c.tension_n > 0.0;
        }
    }

    /// Path length of a cable's muscle, m (relative to fe = ps = 0).
    #[inline]
    fn path(c: &Cable, fe: f64, ps: f64) -> f64 {
        -(c.fe_arm.integral(fe) + c.ps_arm.integral(ps))
    }

    /// Gravity and passive moment on F/E, N·m.
    #[inline]
    fn fe_other_moment(&self, fe: f64, ps: f64) -> f64 {
        let mut tau = -self.mgd * fe.sin() + self.fe_passive.eval(fe);
        if self.mge_ps != 0.0 {
            tau -= self.mge_ps * fe.cos() * ps.cos();
        }
        tau
    }

    /// Gravity and passive moment on P/S, N·m.
    #[inline]
    fn ps_other_moment(&self, fe: f64, ps: f64) -> f64 {
        let mut tau = self.ps_passive.eval(ps);
        if self.mge_ps != 0.0 {
            tau += self.mge_ps * fe.sin() * ps.sin();
        }
        tau
    }

    /// Mechanical energy, J: kinetic, cable springs, passive ligaments and gravity (for tests
    /// and diagnostics; zero of gravity at the hanging forearm).
    pub fn mechanical_energy_j(&self) -> f64 {
        let kinetic = 0.5 * (self.i_fe * self.w_fe * self.w_fe + self.i_ps * self.w_ps * self.w_ps);
        let mut springs = 0.0;
        for (c, pos) in self.cables.iter().zip(&self.positioners) {
            if c.attached {
                let d = self.stretch(c, pos);
                if d > 0.0 {
                    springs += 0.5 * c.k * d * d;
                }
            }
        }
        let passive = -(self.fe_passive.integral(self.fe) + self.ps_passive.integral(self.ps));
        let gravity =
            self.mgd * (1.0 - self.fe.cos()) + self.mge_ps * self.fe.sin() * self.ps.cos();
        kinetic + springs + passive + gravity
    }

    /// Recomputes every cable's tension from the current state.
    #[inline]
    fn update_tensions(&mut self) {
        let (fe, ps) = (self.fe, self.ps);
        for (c, pos) in self.cables.iter_mut().zip(&self.positioners) {
            if c.attached {
                let delta = Self::path(c, fe, ps) - pos.pos_in * M_PER_IN + c.c;
                c.tension_n = if delta > 0.0 { c.k * delta } else { 0.0 };
            }
        }
    }

    #[inline]
    fn stretch(&self, c: &Cable, pos: &Positioner) -> f64 {
        Self::path(c, self.fe, self.ps) - pos.pos_in * M_PER_IN + c.c
    }

    fn apply(&mut self, now: SimTime, input: usize, value: f64) {
        let m = input % 4;
        match input {
            i if i < input::JOG_FWD => self.positioners[m].set_velocity(value, &self.drive),
            i if i < input::JOG_BACK => self.positioners[m].set_fwd(value >= 0.5),
            i if i < input::PLC_RESET => self.positioners[m].set_back(value >= 0.5),
            _ => {
                if self.plc.set_reset(value >= 0.5) {
                    self.positioners.iter_mut().for_each(Positioner::reset);
                    self.events.push(PlantEvent {
                        t: now,
                        kind: "plc_reset",
                        detail: "PLC halted, bits 128 and 522 cleared, axes reset".into(),
                    });
                }
            }
        }
    }

    fn cable_events(&mut self, now: SimTime, m: usize) {
        let damage = self.damage_frac;
        let c = &mut self.cables[m];
        let lbf = c.tension_n / N_PER_LBF;
        if c.armed_slack && lbf <= TAUT_LBF {
            c.armed_slack = false;
            self.events.push(PlantEvent {
                t: now,
                kind: "cable_slack",
                detail: format!("{} cable went slack", MUSCLES[m]),
            });
        } else if !c.armed_slack && lbf > SLACK_EVENT_REARM_LBF {
            c.armed_slack = true;
        }
        let fs = c.full_scale_lbf;
        if !c.over_fs && lbf > fs {
            c.over_fs = true;
            self.events.push(PlantEvent {
                t: now,
                kind: "load_overload",
                detail: format!(
                    "{} load {lbf:.2} lbf above the {fs} lbf full scale",
                    MUSCLES[m]
                ),
            });
        } else if c.over_fs && lbf < REARM_FRAC * fs {
            c.over_fs = false;
        }
        if !c.over_damage && lbf > damage * fs {
            c.over_damage = true;
            self.events.push(PlantEvent {
                t: now,
                kind: "load_cell_damage",
                detail: format!(
                    "{} load {lbf:.2} lbf above {:.0} % of the {fs} lbf full scale: the cell is damaged",
                    MUSCLES[m],
                    damage * 100.0
                ),
            });
        } else if c.over_damage && lbf < REARM_FRAC * damage * fs {
            c.over_damage = false;
        }
    }

    fn switch_events(&mut self, now: SimTime, m: usize) {
        let (fwd, back) = self.positioners[m].switches(&self.drive);
        let (was_fwd, was_back) = self.positioners[m].was_active;
        for (on, was, which) in [(fwd, was_fwd, "forward"), (back, was_back, "backward")] {
            if on && !was {
                self.events.push(PlantEvent {
                    t: now,
                    kind: "limit_switch",
                    detail: format!(
                        "{} positioner reached its {which} limit switch at {:.3} in",
                        MUSCLES[m], self.positioners[m].pos_in
                    ),
                });
            }
        }
        self.positioners[m].was_active = (fwd, back);
    }
}

impl Plant for Elbow {
    fn spec(&self) -> &'static PlantSpec {
        &SPEC
    }

    fn step_period(&self) -> SimTime {
        self.dt
    }

    fn command(&mut self, now: SimTime, input: usize, value: f64) {
        if self.halted || input > input::PLC_RESET {
            return;
        }
        if input == input::PLC_RESET {
            // The reset procedure runs on the controller card itself: no drive delay.
            // It moves nothing, so it is no actuation: the jog bits that share its frame
            // time that frame's command-to-motion latency.
            self.apply(now, input, value);
        } else {
            // `input` is at most 12, so it fits a u8.
            self.pending
                .push_back((now + self.delay, input as u8, value, now));
        }
    }

    #[inline]
    fn step(&mut self, now: SimTime) {
        while let Some(&(due, input, value, received)) = self.pending.front() {
            // A command due at `due` acts from `due` on: first in the step that starts there.
            if due >= now {
                break;
            }
            self.pending.pop_front();
            self.apply(now, usize::from(input), value);
            self.actuations.push(Actuation {
                received,
                applied: now,
            });
        }
        let dt = self.dt_s;
        // Forces from the current state: the cached tensions belong to it.
        let (fe, ps) = (self.fe, self.ps);
        let mut tau_fe = self.fe_other_moment(fe, ps) - self.b_fe * self.w_fe;
        // P/S damping and friction act in `ps_velocity_update`.
        let mut tau_ps = self.ps_other_moment(fe, ps);
        for c in &self.cables {
            if c.attached && c.tension_n > 0.0 {
                tau_fe += c.tension_n * c.fe_arm.arm(fe);
                tau_ps += c.tension_n * c.ps_arm.arm(ps);
            }
        }
        // Semi-implicit Euler.
        self.w_fe += dt * tau_fe / self.i_fe;
        self.w_ps = ps_velocity_update(
            self.w_ps, tau_ps, self.i_ps, self.b_ps, self.tc_ps, self.ts_ps, dt,
        );
        self.fe += dt * self.w_fe;
        self.ps += dt * self.w_ps;
        if let Some(obs) = self.obstacle_rad {
            if self.fe >= obs {
                self.fe = obs;
                self.w_fe = self.w_fe.min(0.0);
                if !self.in_contact {
                    self.in_contact = true;
                    self.events.push(PlantEvent {
                        t: now,
                        kind: "obstacle_contact",
                        detail: format!("the forearm hit the obstacle at {:.1}°", obs.to_degrees()),
                    });
                }
            } else if self.in_contact && self.fe < obs - 1e-3 {
                self.in_contact = false;
            }
        }
        // Positioners and the PLC.
        self.step_count += 1;
        if self.step_count % self.plc_every == 0 {
            let d = self.drive;
            let any = self.positioners.iter().any(|p| {
                let (f, b) = p.switches(&d);
                f || b
            });
            if self.plc.scan(any) {
                self.events.push(PlantEvent {
                    t: now,
                    kind: "plc_latch",
                    detail: "a limit switch set PLC bit 128: every jog killed until reset".into(),
                });
            }
        }
        let killed = self.plc.kills_jogs() || self.halted;
        let d = self.drive;
        for p in &mut self.positioners {
            p.step(dt, killed, &d);
        }
        // Tensions of the new state.
        self.update_tensions();
        for m in 0..4 {
            if self.cables[m].attached {
                self.cable_events(now, m);
            }
            self.switch_events(now, m);
        }
    }

    #[inline]
    fn sample(&mut self, now: SimTime, out: usize) -> f64 {
        match out {
            output::FE_INCLINOMETER => {
                let x = self.incl_noise.step(now, self.fe.to_degrees());
                let x = if self.incl_res > 0.0 {
                    (x / self.incl_res).round() * self.incl_res
                } else {
                    x
                };
                self.fe_sensor = x;
                x
            }
            output::PS_POT => {
                let x = self.pot_noise.step(now, self.ps.to_degrees());
                self.ps_sensor = x;
                x
            }
            o if (output::LOAD..output::LIMIT_FWD).contains(&o) => {
                let m = o - output::LOAD;
                let c = &self.cables[m];
                let fs = c.full_scale_lbf;
                let x = self.load_noise[m].step(now, c.tension_n / N_PER_LBF);
                // The strain-gauge conditioner's output range (design value: -1..3 × full scale).
                let x = x.clamp(-fs, 3.0 * fs);
                self.load_sensor[m] = x;
                x
            }
            o if (output::LIMIT_FWD..output::LIMIT_BACK).contains(&o) => {
                let p = &self.positioners[o - output::LIMIT_FWD];
                f64::from(u8::from(p.switches(&self.drive).0))
            }
            o if (output::LIMIT_BACK..output::PLC_LATCHED).contains(&o) => {
                let p = &self.positioners[o - output::LIMIT_BACK];
                f64::from(u8::from(p.switches(&self.drive).1))
            }
            output::PLC_LATCHED => f64::from(u8::from(self.plc.latched)),
            _ => f64::NAN,
        }
    }

    fn probe(&self, i: usize) -> f64 {
        let m = i % 4;
        match i {
            probe::FE => self.fe.to_degrees(),
            probe::PS => self.ps.to_degrees(),
            probe::FE_VELOCITY => self.w_fe.to_degrees(),
            probe::PS_VELOCITY => self.w_ps.to_degrees(),
            i if (probe::TENSION..probe::SLACK).contains(&i) => {
                self.cables[m].tension_n / N_PER_LBF
            }
            i if (probe::SLACK..probe::POSITIONER).contains(&i) => {
                f64::from(u8::from(self.cables[m].tension_n <= 0.0))
            }
            i if (probe::POSITIONER..probe::POSITIONER_VELOCITY).contains(&i) => {
                self.positioners[m].pos_in
            }
            i if (probe::POSITIONER_VELOCITY..probe::LATCHED).contains(&i) => {
                self.positioners[m].vel_in_s
            }
            probe::LATCHED => f64::from(u8::from(self.plc.latched)),
            probe::FE_SENSOR => self.fe_sensor,
            probe::PS_SENSOR => self.ps_sensor,
            i if (probe::LOAD_SENSOR..probe::OBSTACLE_CONTACT).contains(&i) => {
                self.load_sensor[i - probe::LOAD_SENSOR]
            }
            probe::OBSTACLE_CONTACT => f64::from(u8::from(self.in_contact)),
            i if (probe::SPRING..probe::SPRING + 4).contains(&i) => {
                let c = &self.cables[m];
                c.tension_n / c.k_spring / M_PER_IN
            }
            _ => f64::NAN,
        }
    }

    /// The drives stop: every jog velocity and bit cleared, pending commands dropped, the
    /// positioners decelerate at `Jog Dec` and hold; later commands are ignored. The cables keep
    /// whatever tension the held positioners give them.
    fn safe_stop(&mut self, _now: SimTime) {
        self.halted = true;
        self.pending.clear();
        self.positioners.iter_mut().for_each(Positioner::reset);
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
