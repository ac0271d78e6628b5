//! The knee CPM's motion controller of Parsons 2010 (002): a National Instruments PCI-7340 running
//! its PID servo loop on the motor encoder, a reference move that finds the reverse limit switch
//! and zeroes the encoder there, and position-velocity-time (PVT) contour moves computed from the
//! LabVIEW front panel's inputs so that the knee turns at a constant angular velocity.
//!
//! # The NI PID, in NI's units (so Tables 4 and 5 mean what they meant)
//!
//! Per PID sample n (period T_s), with the trajectory position r and the encoder position x in
//! counts and e = r − x (NI-Motion help, "PID Loop Descriptions"; NI 7350 user manual, App. A):
//!
//! ```text
//! P  = Kp · e(n)                                    DAC LSB per count of error
//! Σ  = Σ + e(n), clamped to ±256·Ilim               "scaled by dividing by 256 prior to being
//! I  = Ki · Σ / 256                                  multiplied by Ki"; Ilim bounds Σ/256
//! every Td samples: D = Kd · (e(n) − e(n−Td))       "the derivative of position error every
//!                   V = Kv · (x(n) − x(n−Td))        derivative sample period"; Kv: "similar to
//!                   (held in between)                Kd except that it scales the velocity
//!                                                    estimated from encoder resources only"
//! F  = Vff · Δr + Aff · Δ²r                          feedforwards (0 in the thesis's tables)
//! DAC = clamp(P + I + D − V + F, ±32767)             16-bit DAC, ±10 V: 10/32768 V per LSB
//! ```
//!
//! The gains are integers 0..=32767 and Td 0..=63 samples (NI-Motion `flex_load_pid_parameters`
//! and "Load Single PID Parameter": defaults Kp 100, Ki 0, Ilim 1000, Kd 1000, Td 2, Kv 0). The
//! MID-7654 turns the command into current (1 A/V in the plant), so one count of error at Kp = 1
//! is 3.05e-4 A, 8.0e-6 N·m of motor torque. In continuous terms that is a stiffness of
//! 2.55e-3·Kp N·m/rad, a damping of 2.55e-3·(Kd + Kv)·Td·T_s N·m·s/rad and an integral gain of
//! 2.55e-3·Ki/(256·T_s) N·m/(rad·s): Ki and Kd scale with the sample period, Kp does not.
//!
//! **Sample period.** T_s = 250 µs ([`MotionParams::pid_period_s`]), the PCI-7340's four-axis
//! update rate (62.5 µs per axis; the 7350 manual quotes its acceleration limits "at a PID update
//! rate of 250 µs"). The thesis does not give its setting. With 250 µs, the rigid-body stability
//! limit of Table 5's gains (J·Ki_c < D_c·Kp_c for the continuous equivalents) lies at
//! 5.7e-5 kg·m² for condition 1, with its high Kv = 2907, but at 4.3e-5 … 2.5e-5 kg·m² for
//! conditions 2-5, whose Kv of about 1000 halves the damping: the bare rotor (1.1e-5) is inside
//! and the rotor with the leadscrew (plant, 5.7e-5 and more) is outside, which is the pattern of
//! section 4.1.2. Table 4's Ki = 19,725 with Kd ≈ 210 puts the limit at 3e-6 kg·m², below the
//! bare rotor: unstable in every condition, as section 4.1.1 found.
//!
//! **Integration limit.** Tables 4 and 5 do not list Ilim or Td. [`NiGains`] defaults Td to NI's
//! 2 and Ilim to its maximum, 32,767: with NI's default Ilim = 1000 the integral term is capped at
//! Ki·1000 DAC counts and Table 4's oscillation settles into a limit cycle of about ±13,000 counts
//! in condition 1 instead of running away to the 32,767-count trip within 5 s that section 4.1.1
//! reports. A scenario can set `il` per gain set.
//!
//! **A gain set that works.** `kp = 800, ki = 400, kd = 2500, kv = 500` (Td 2, T_s 250 µs),
//! tuned on the plant: the rigid-body margin is about 4 for the heaviest configuration
//! (condition 5 near 0°, about 1e-4 kg·m² at the motor), and Kd + Kv stays at 3000 so as not to
//! excite the rotor's ~250 Hz resonance against the leadscrew through the flexible coupler (Kd =
//! 6000 drives it into ±10 A bursts). It tracks 750 °/min over 0-120° within 0.03° under every
//! loading condition (`tests/cpm_closed_loop.rs`).
//!
//! # Wake-up period
//!
//! The engine should wake the controller every `pid_period_s` (250 µs), and the plant's
//! `CpmFeedback` frame (encoder and switches) has the same cycle time; at 1 Mbit/s the feedback
//! and command frames take about 70 % of the bus. If the controller is woken less often, it runs
//! `round(elapsed / pid_period_s)` PID samples per wake-up on the latest feedback (the trajectory
//! and the integrator keep time) and sends the last command: the loop then acts on stale
//! feedback, so the tables' gains no longer mean what they meant on the NI board.
//!
//! # Motion
//!
//! 1. **Idle**: the servo loop holds the power-up position until the panel's run button is
//!    pressed. The panel's inputs are then validated as the LabVIEW front panel validates them
//!    ([`UserInputs::validate`]); bad input is refused before anything moves (state `refused`).
//! 2. **Reference move** (section 3.2): reverse (flexion) at `homing_speed_counts_s` until the
//!    reverse limit switch closes, stop, then forward at `homing_final_counts_s` until it opens;
//!    the encoder count there is the zero. The reverse switch marks maximum flexion (section 2.6;
//!    the thesis's 120° reference, section 3.2), `home_offset_in` beyond the 120° row of
//!    Appendix A (the plant's switch placement; a lab measures it once).
//! 3. **Contour moves**: an approach from the reference to the range's maximum angle, then the
//!    cycles, extension first (section 3.3: "if the user specifies two cycles, the device will
//!    drive extension and then flexion back to the original starting position"). Each move is a
//!    PVT contour: points every `pvt_interval_s` of a knee-angle profile with constant angular
//!    velocity (the panel's speed) and short acceleration ramps, each point's position the
//!    encoder count of its angle through Appendix A and its velocity the profile's angular
//!    velocity times dcounts/dθ; positions between points are cubic Hermite in time, as NI's
//!    PVT contouring interpolates.
//!    With `motion = "static_steps"` ([`MotionMode::StaticSteps`]) each cycle is the static
//!    trial of section 4.2 instead: increments of `static_step_deg` (15°) at the panel's speed,
//!    resting `static_hold_s` (5 s; the thesis: "4 to 6 seconds") at the start angle and after
//!    each increment, the servo holding the increment's count; `report_commanded_deg` follows
//!    the steps. A [`MotionParams`] setting, not a panel input: the DBC's panel frame is full and
//!    every CPM scenario would have to publish new panel signals (see the scenario docs).
//!    With `motion = "test_move"` ([`MotionMode::TestMove`]) there is no reference move and no
//!    contour: the run button starts section 4.1.1's actuator test, a straight-line move of the
//!    slider by `test_move_in` (1 in) at `test_move_speed_in_s` (0.04 in/s) from where the axis
//!    stands, forward and then back (each leg counts as a cycle: odd legs forward, even legs
//!    back; the panel's speed and range are validated and not used). No knee angle is
//!    commanded, so none is reported.
//!
//!    The knee angle commanded is reported (`report_commanded_deg`, in its own message
//!    `CpmCommandReport`) only from the first contour move on: while idle, refused or in the
//!    reference move the encoder has no zero and no knee angle is commanded, so nothing is sent
//!    and the harness grades the knee against nothing until the first report arrives.
//! 4. **Trips**: a following error beyond `following_error_limit` (32,767 counts, section 4.1.1)
//!    turns the motor off and ends the move ("Motion Assistant forces the motor off and
//!    terminates the move"); so does a limit switch pressed in the direction of motion. The
//!    report says so (`report_following_error_trip`, `report_fault_code`), whatever the sign of
//!    the error: the error itself (`report_following_error_counts`, 32 bits) is the value at
//!    the trip, so a grader never has to infer a trip from a number at the limit.

use crate::{message, signal, Heartbeat};

use crate::DutError;
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{
    Controller, ControllerError, DutInfo, Frame, Outbox, SimTime, Step, TimedFrame,
};
use serde::Deserialize;

pub use crate::cpm_filters::{PotFilter, PotFilterKind};

mod codes;
mod params;
mod pid;
mod pvt;
mod table;

pub use codes::{fault, state};
pub use params::*;
pub use pid::*;
pub use pvt::*;
pub use table::*;

// ---------------------------------------------------------------------------------------------
// The controller
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Debug, PartialEq)]
enum Phase {
    Idle,
    Refused,
    HomeSeek(Jog),
    HomeStop(Jog),
    HomeFinal(Jog),
    /// A contour move of cycle `cycle` (0: the approach), toward the cycle's end `to_deg`.
    Move {
        pvt: Pvt,
        start: f64,
        cycle: u32,
        to_deg: f64,
    },
    /// Leg `leg` (1-based) of the actuator test move (counts from power-up: no zero).
    Line {
        pvt: Pvt,
        start: f64,
        leg: u32,
    },
    /// A static trial's rest at `deg` (encoder target `counts`) until `until` s.
    Hold {
        counts: f64,
        deg: f64,
        until: f64,
        cycle: u32,
        to_deg: f64,
    },
    Done {
        counts: f64,
    },
    Tripped,
}

#[derive(Clone, Debug)]
struct Wiring {
    feedback: MessageDef,
    f_counts: usize,
    f_fwd: usize,
    f_rev: usize,
    pot: Option<(MessageDef, usize)>,
    panel: MessageDef,
    p_speed: usize,
    p_min: usize,
    p_max: usize,
    p_cycles: usize,
    p_run: usize,
    command: MessageDef,
    c_volts: usize,
    c_enable: usize,
    report: MessageDef,
    r_ferr: usize,
    r_cycles: usize,
    r_state: usize,
    r_fault: Option<usize>,
    r_fe_trip: Option<usize>,
    cmd_report: MessageDef,
    r_cmd: usize,
    pot_report: Option<(MessageDef, usize)>,
}

/// The CPM motion controller as a controller under test, speaking the CPM DBC.
#[derive(Clone, Debug)]
pub struct CpmMotion {
    params: MotionParams,
    pid: NiPid,
    table: KneeTable,
    wiring: Wiring,
    heartbeat: Option<Heartbeat>,
    filter: Option<PotFilter>,
    scratch: Vec<f64>,
    // Inputs.
    encoder: Option<f64>,
    limit_fwd: bool,
    limit_rev: bool,
    panel: Option<(UserInputs, bool)>,
    pot_deg: f64,
    // State.
    phase: Phase,
    fault: u8,
    target: f64,
    zero: Option<f64>,
    home_start: f64,
    inputs: Option<UserInputs>,
    cycles_done: u32,
    /// The knee angle the contour commands; `None` until the first contour move (idle, refused
    /// and homing command no knee angle: the encoder has no zero yet).
    commanded_deg: Option<f64>,
    following_error: f64,
    dac: f64,
    enabled: bool,
    last_wake: Option<SimTime>,
    next_report: SimTime,
}

/// How errors name this controller.
const WHO: &str = "CPM motion";

impl CpmMotion {
    /// Plant feedback message (encoder and switches).
    pub const FEEDBACK: &'static str = "CpmFeedback";
    /// Potentiometer message (optional in the DBC).
    pub const POT: &'static str = "CpmPot";
    /// Front panel message.
    pub const PANEL: &'static str = "CpmPanel";
    /// Drive command message.
    pub const COMMAND: &'static str = "CpmCommand";
    /// Report message.
    pub const REPORT: &'static str = "CpmReport";
    /// Commanded-angle report message: sent only once a contour commands a knee angle.
    pub const COMMAND_REPORT: &'static str = "CpmCommandReport";
    /// Potentiometer report message (optional in the DBC).
    pub const POT_REPORT: &'static str = "CpmPotReport";
    /// Heartbeat message and counter (optional).
    pub const HEARTBEAT: (&'static str, &'static str) = super::HEARTBEAT;

    /// A controller speaking `dbc` with parameters `params` and gain set `gains`.
    pub fn new(dbc: &Dbc, params: &MotionParams, gains: &NiGains) -> Result<Self, DutError> {
        params.validate()?;
        gains.validate("dut.gains")?;
        let feedback = message(dbc, Self::FEEDBACK, WHO)?.clone();
        let panel = message(dbc, Self::PANEL, WHO)?.clone();
        let command = message(dbc, Self::COMMAND, WHO)?.clone();
        let report = message(dbc, Self::REPORT, WHO)?.clone();
        let cmd_report = message(dbc, Self::COMMAND_REPORT, WHO)?.clone();
        let pot = match dbc.message(Self::POT) {
            Some(m) => Some((m.clone(), signal(m, "pot_adc_counts", WHO)?)),
            None => None,
        };
        let wiring = Wiring {
            f_counts: signal(&feedback, "encoder_counts", WHO)?,
            f_fwd: signal(&feedback, "limit_fwd", WHO)?,
            f_rev: signal(&feedback, "limit_rev", WHO)?,
            p_speed: signal(&panel, "panel_speed_deg_per_min", WHO)?,
            p_min: signal(&panel, "panel_min_deg", WHO)?,
            p_max: signal(&panel, "panel_max_deg", WHO)?,
            p_cycles: signal(&panel, "panel_cycles", WHO)?,
            p_run: signal(&panel, "panel_run", WHO)?,
            c_volts: signal(&command, "drive_command_v", WHO)?,
            c_enable: signal(&command, "drive_enable", WHO)?,
            r_ferr: signal(&report, "report_following_error_counts", WHO)?,
            r_cycles: signal(&report, "report_cycles_done", WHO)?,
            r_state: signal(&report, "report_state", WHO)?,
            r_fault: report.signal_index("report_fault_code"),
            r_fe_trip: report.signal_index("report_following_error_trip"),
            r_cmd: signal(&cmd_report, "report_commanded_deg", WHO)?,
            pot_report: match dbc.message(Self::POT_REPORT) {
                Some(m) => Some((m.clone(), signal(m, "report_pot_deg", WHO)?)),
                None => None,
            },
            feedback,
            pot,
            panel,
            command,
            report,
            cmd_report,
        };
        let width = dbc.widest_message();
        let heartbeat = Heartbeat::from_dbc(dbc, WHO)?;
        let filter = PotFilter::design(
            params.pot_filter,
            params.pot_filter_cutoff_hz,
            params.pot_sample_hz,
        );
        Ok(CpmMotion {
            params: *params,
            pid: NiPid::new(*gains),
            table: KneeTable::appendix_a(),
            wiring,
            heartbeat,
            filter,
            scratch: vec![0.0; width.max(1)],
            encoder: None,
            limit_fwd: false,
            limit_rev: false,
            panel: None,
            pot_deg: f64::NAN,
            phase: Phase::Idle,
            fault: fault::NONE,
            target: 0.0,
            zero: None,
            home_start: 0.0,
            inputs: None,
            cycles_done: 0,
            commanded_deg: None,
            following_error: 0.0,
            dac: 0.0,
            enabled: true,
            last_wake: None,
            next_report: SimTime::ZERO,
        })
    }

    /// The `report_state` code now.
    pub fn state(&self) -> u8 {
        match self.phase {
            Phase::Idle => state::IDLE,
            Phase::Refused => state::REFUSED,
            Phase::HomeSeek(_) | Phase::HomeStop(_) | Phase::HomeFinal(_) => state::HOMING,
            Phase::Move { .. } | Phase::Hold { .. } | Phase::Line { .. } => state::MOVING,
            Phase::Done { .. } => state::DONE,
            Phase::Tripped => state::TRIPPED,
        }
    }

    /// The `report_fault_code` now.
    pub fn fault(&self) -> u8 {
        self.fault
    }

    /// Cycles completed.
    pub fn cycles_done(&self) -> u32 {
        self.cycles_done
    }

    /// The knee angle the contour commands now, deg; `None` before the first contour move
    /// (while idle, refused or in the reference move there is no commanded knee angle). After a
    /// trip, the angle at which the move was terminated.
    pub fn commanded_deg(&self) -> Option<f64> {
        self.commanded_deg
    }

    /// The last following error, counts (after a trip, the error at the trip).
    pub fn following_error(&self) -> f64 {
        self.following_error
    }

    /// Whether the controller has tripped on its following-error limit (either sign).
    pub fn following_error_tripped(&self) -> bool {
        self.phase == Phase::Tripped && self.fault == fault::FOLLOWING_ERROR
    }

    /// The encoder count of the reference (the zero), once found.
    pub fn zero(&self) -> Option<f64> {
        self.zero
    }

    /// The last (filtered) potentiometer angle, deg.
    pub fn pot_deg(&self) -> f64 {
        self.pot_deg
    }

    /// Encoder counts from the zero at knee angle `deg`, and dcounts/ddeg.
    fn counts_of(table: &KneeTable, p: &MotionParams, deg: f64) -> (f64, f64) {
        let s_zero = KneeTable::SLIDER_IN[8] - p.home_offset_in;
        let s = table.slider(deg);
        let (_, slope) = table.knee(s);
        let cpi = p.counts_per_in();
        ((s - s_zero) * cpi, cpi / slope)
    }

    /// Knee angle of `counts` from the zero.
    fn knee_of(&self, counts: f64) -> f64 {
        let s_zero = KneeTable::SLIDER_IN[8] - self.params.home_offset_in;
        self.table
            .knee(s_zero + counts / self.params.counts_per_in())
            .0
    }

    fn trip(&mut self, code: u8) {
        self.phase = Phase::Tripped;
        self.fault = code;
        self.enabled = false;
        self.dac = 0.0;
    }

    /// The contour from `from_deg` to `to_deg`, part of cycle `cycle` whose end is `cycle_to`.
    fn plan_move(
        &self,
        from_deg: f64,
        to_deg: f64,
        now_s: f64,
        cycle: u32,
        cycle_to: f64,
    ) -> Phase {
        let Some(inputs) = self.inputs else {
            return Phase::Idle;
        };
        let (table, p) = (&self.table, &self.params);
        let pvt = Pvt::knee_move(
            from_deg,
            to_deg,
            inputs.speed_deg_per_min / 60.0,
            p.knee_accel_deg_s2,
            p.pvt_interval_s,
            |deg| Self::counts_of(table, p, deg),
        );
        Phase::Move {
            pvt,
            start: now_s,
            cycle,
            to_deg: cycle_to,
        }
    }

    /// Where the next move from `from_deg` toward `to_deg` ends: `to_deg` itself, or one
    /// increment of a static trial (the last one shorter when the range is no multiple).
    fn next_stop(&self, from_deg: f64, to_deg: f64) -> f64 {
        let d = to_deg - from_deg;
        let step = self.params.static_step_deg;
        if self.params.motion == MotionMode::Cycles || d.abs() <= step + 1e-9 {
            to_deg
        } else {
            from_deg + step.copysign(d)
        }
    }

    /// After a move (or a rest) of cycle `cycle` ended at `deg` (`counts`) at `t`: the next
    /// increment toward `to_deg`, else the next cycle, else done.
    fn after_segment(&self, cycle: u32, to_deg: f64, deg: f64, counts: f64, t: f64) -> Phase {
        if (deg - to_deg).abs() > 1e-9 {
            return self.plan_move(deg, self.next_stop(deg, to_deg), t, cycle, to_deg);
        }
        match self.inputs {
            Some(i) if f64::from(cycle) < i.cycles => {
                let (from, to) = Self::cycle_span(&i, cycle + 1);
                self.plan_move(from, self.next_stop(from, to), t, cycle + 1, to)
            }
            _ => Phase::Done { counts },
        }
    }

    /// Start angle and end angle of cycle `k` (1-based): odd cycles extend (max → min).
    fn cycle_span(inputs: &UserInputs, k: u32) -> (f64, f64) {
        if k % 2 == 1 {
            (inputs.max_deg, inputs.min_deg)
        } else {
            (inputs.min_deg, inputs.max_deg)
        }
    }

    /// Leg `leg` (1-based) of the actuator test move, from `from` counts at `now_s`: odd legs
    /// forward (extension), even legs back.
    fn plan_leg(&self, from: f64, now_s: f64, leg: u32) -> Phase {
        let p = &self.params;
        let dist = p.test_move_in * p.counts_per_in();
        let to = if leg % 2 == 1 {
            from + dist
        } else {
            from - dist
        };
        Phase::Line {
            pvt: Pvt::line(
                from,
                to,
                p.test_move_speed_in_s * p.counts_per_in(),
                p.accel_counts_s2,
                p.pvt_interval_s,
            ),
            start: now_s,
            leg,
        }
    }

    /// One PID sample at time `t` (s) with raw encoder feedback `x`.
    fn sample(&mut self, t: f64, x: f64) {
        let dt = self.params.pid_period_s;
        match &mut self.phase {
            Phase::Idle | Phase::Refused | Phase::Tripped => {}
            Phase::HomeSeek(jog) => {
                jog.step(dt);
                self.target = jog.pos;
                if self.limit_rev {
                    let mut stop = jog.clone();
                    stop.target_vel = 0.0;
                    self.phase = Phase::HomeStop(stop);
                } else if (self.home_start - jog.pos).abs() > self.params.homing_max_travel_counts {
                    self.trip(fault::HOMING_FAILED);
                }
            }
            Phase::HomeStop(jog) => {
                jog.step(dt);
                self.target = jog.pos;
                if jog.vel == 0.0 {
                    let mut back = jog.clone();
                    back.target_vel = self.params.homing_final_counts_s;
                    self.phase = Phase::HomeFinal(back);
                }
            }
            Phase::HomeFinal(jog) => {
                jog.step(dt);
                self.target = jog.pos;
                if !self.limit_rev {
                    // The switch's edge is the zero: the encoder is reset there (section 3.2).
                    self.zero = Some(x);
                    self.target -= x;
                    self.pid.rezero(x);
                    // Approach the range's maximum angle from where the axis is.
                    let here = self.knee_of(self.target);
                    let to = self.inputs.map_or(here, |i| i.max_deg);
                    self.phase = self.plan_move(here, to, t, 0, to);
                    // From here on a knee angle is commanded: the approach starts where the
                    // axis is.
                    self.commanded_deg = Some(here);
                    return self.sample_pid(t, x);
                }
            }
            Phase::Move {
                pvt,
                start,
                cycle,
                to_deg,
            } => {
                let (c, deg) = pvt.at(t - *start);
                self.target = c;
                self.commanded_deg = Some(deg);
                if let Some(code) = limit_hit(pvt.direction(), self.limit_fwd, self.limit_rev) {
                    self.trip(code);
                } else if t - *start >= pvt.duration() {
                    let (cycle, to_deg) = (*cycle, *to_deg);
                    self.phase = if self.params.motion == MotionMode::StaticSteps {
                        Phase::Hold {
                            counts: c,
                            deg,
                            until: t + self.params.static_hold_s,
                            cycle,
                            to_deg,
                        }
                    } else {
                        self.after_segment(cycle, to_deg, deg, c, t)
                    };
                    if cycle > 0 && (deg - to_deg).abs() <= 1e-9 {
                        // The cycle's last contour has arrived (a static trial's last rest
                        // still follows it).
                        self.cycles_done = cycle;
                    }
                }
            }
            Phase::Line { pvt, start, leg } => {
                let (c, _) = pvt.at(t - *start);
                self.target = c;
                if let Some(code) = limit_hit(pvt.direction(), self.limit_fwd, self.limit_rev) {
                    self.trip(code);
                } else if t - *start >= pvt.duration() {
                    let leg = *leg;
                    self.cycles_done = leg;
                    self.phase = match self.inputs {
                        Some(i) if f64::from(leg) < i.cycles => self.plan_leg(c, t, leg + 1),
                        _ => Phase::Done { counts: c },
                    };
                }
            }
            Phase::Hold {
                counts,
                deg,
                until,
                cycle,
                to_deg,
            } => {
                // The servo holds the increment's encoder count; no move, so no switch check
                // (a switch pressed while holding stops the next move that heads into it).
                self.target = *counts;
                self.commanded_deg = Some(*deg);
                if t >= *until {
                    let (cycle, to_deg, deg, counts) = (*cycle, *to_deg, *deg, *counts);
                    self.phase = self.after_segment(cycle, to_deg, deg, counts, t);
                }
            }
            Phase::Done { counts } => self.target = *counts,
        }
        self.sample_pid(t, x);
    }

    /// The PID part of a sample: following-error check, then the loop.
    fn sample_pid(&mut self, _t: f64, x: f64) {
        if self.phase == Phase::Tripped {
            self.enabled = false;
            self.dac = 0.0;
            return;
        }
        let xr = x - self.zero.unwrap_or(0.0);
        let e = self.target - xr;
        self.following_error = e;
        if e.abs() > self.params.following_error_limit {
            self.trip(fault::FOLLOWING_ERROR);
            return;
        }
        self.dac = self.pid.update(self.target, xr);
    }

    /// The front panel's inputs and run button, read before the samples of a wake-up whose first
    /// sample is at `t_s`.
    fn on_panel(&mut self, inputs: UserInputs, run: bool, t_s: f64) {
        if !run || self.phase != Phase::Idle || self.zero.is_some() {
            return;
        }
        if let Err(e) = inputs.validate() {
            self.phase = Phase::Refused;
            self.fault = match e {
                DutError::OutOfRange {
                    field: "speed_deg_per_min",
                    ..
                } => fault::BAD_SPEED,
                DutError::OutOfRange {
                    field: "cycles", ..
                } => fault::BAD_CYCLES,
                _ => fault::BAD_RANGE,
            };
            return;
        }
        self.inputs = Some(inputs);
        if self.params.motion == MotionMode::TestMove {
            // A straight-line move needs no reference: it is relative to where the axis stands.
            self.phase = self.plan_leg(self.target, t_s, 1);
            return;
        }
        self.home_start = self.target;
        self.phase = Phase::HomeSeek(Jog {
            pos: self.target,
            vel: 0.0,
            target_vel: -self.params.homing_speed_counts_s,
            accel: self.params.accel_counts_s2,
        });
    }

    fn decode(&mut self, rx: &[TimedFrame]) {
        let w = &self.wiring;
        for f in rx {
            let id = f.frame.id();
            // Frames that fail to decode are dropped, as firmware drops a bad frame.
            if id == w.feedback.id {
                if w.feedback
                    .decode(&f.frame, &mut self.scratch[..w.feedback.signals.len()])
                    .is_ok()
                {
                    self.encoder = Some(self.scratch[w.f_counts]);
                    self.limit_fwd = self.scratch[w.f_fwd] >= 0.5;
                    self.limit_rev = self.scratch[w.f_rev] >= 0.5;
                }
            } else if id == w.panel.id {
                if w.panel
                    .decode(&f.frame, &mut self.scratch[..w.panel.signals.len()])
                    .is_ok()
                {
                    let s = &self.scratch;
                    self.panel = Some((
                        UserInputs {
                            speed_deg_per_min: s[w.p_speed],
                            min_deg: s[w.p_min],
                            max_deg: s[w.p_max],
                            cycles: s[w.p_cycles],
                        },
                        s[w.p_run] >= 0.5,
                    ));
                }
            } else if let Some((m, i)) = &w.pot {
                if id == m.id
                    && m.decode(&f.frame, &mut self.scratch[..m.signals.len()])
                        .is_ok()
                {
                    let deg = self.scratch[*i] * self.params.pot_deg_per_count
                        - self.params.pot_offset_deg;
                    self.pot_deg = match &mut self.filter {
                        Some(flt) => flt.step(deg),
                        None => deg,
                    };
                }
            }
        }
    }

    fn encode(&mut self, now: SimTime, tx: &mut Outbox) -> Result<(), ControllerError> {
        let w = &self.wiring;
        let n = w.command.signals.len();
        self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
        self.scratch[w.c_volts] = self.dac * VOLTS_PER_LSB;
        self.scratch[w.c_enable] = f64::from(u8::from(self.enabled));
        tx.push(
            w.command.encode(&self.scratch[..n]).map_err(|e| {
                ControllerError::Protocol(format!("cannot encode the command: {e}"))
            })?,
        );
        if now >= self.next_report {
            let clamp = |x: f64, m: &MessageDef, i: usize| {
                let (lo, hi) = m.signals[i].physical_range();
                if x.is_nan() {
                    0.0
                } else {
                    x.clamp(lo, hi)
                }
            };
            // The commanded angle only once one exists (see `CpmCommandReport` in the DBC):
            // before the first contour there is nothing to grade the knee against.
            if let Some(deg) = self.commanded_deg {
                let n = w.cmd_report.signals.len();
                self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
                self.scratch[w.r_cmd] = clamp(deg, &w.cmd_report, w.r_cmd);
                tx.push(w.cmd_report.encode(&self.scratch[..n]).map_err(|e| {
                    ControllerError::Protocol(format!("cannot encode the command report: {e}"))
                })?);
            }
            let n = w.report.signals.len();
            self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
            self.scratch[w.r_ferr] = clamp(self.following_error.round(), &w.report, w.r_ferr);
            self.scratch[w.r_cycles] = clamp(f64::from(self.cycles_done), &w.report, w.r_cycles);
            self.scratch[w.r_state] = f64::from(self.state());
            if let Some(i) = w.r_fault {
                self.scratch[i] = f64::from(self.fault);
            }
            if let Some(i) = w.r_fe_trip {
                self.scratch[i] = f64::from(u8::from(self.following_error_tripped()));
            }
            tx.push(w.report.encode(&self.scratch[..n]).map_err(|e| {
                ControllerError::Protocol(format!("cannot encode the report: {e}"))
            })?);
            if let Some((m, i)) = &w.pot_report {
                let n = m.signals.len();
                self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
                self.scratch[*i] = clamp(self.pot_deg, m, *i);
                tx.push(m.encode(&self.scratch[..n]).map_err(|e| {
                    ControllerError::Protocol(format!("cannot encode the pot report: {e}"))
                })?);
            }
            let period = SimTime::from_secs_f64(self.params.report_period_s)
                .unwrap_or(SimTime::from_millis(10));
            while self.next_report <= now {
                self.next_report += period;
            }
        }
        if let Some(hb) = &mut self.heartbeat {
            hb.send_due(now, tx)?;
        }
        Ok(())
    }
}

/// The fault code of the limit switch a contour moving in direction `dir` (its sign) runs into,
/// when that switch is made (`fwd`, `rev`): the contour trips on it.
fn limit_hit(dir: f64, fwd: bool, rev: bool) -> Option<u8> {
    if dir > 0.0 && fwd {
        Some(fault::LIMIT_FWD)
    } else if dir < 0.0 && rev {
        Some(fault::LIMIT_REV)
    } else {
        None
    }
}

impl Controller for CpmMotion {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "cpm-motion (002 reference: NI PCI-7340 PID + PVT contours)".into(),
            transport: "in-process".into(),
            version: Some(env!("CARGO_PKG_VERSION").into()),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        self.decode(rx);
        let ts = self.params.pid_period_s;
        let samples = match self.last_wake {
            None => 1,
            Some(prev) => {
                let el = now.saturating_sub(prev).as_secs_f64();
                ((el / ts).round() as u64).clamp(1, 1000)
            }
        };
        self.last_wake = Some(now);
        if let Some(x) = self.encoder {
            if self.pid.n == 0 && self.phase == Phase::Idle && self.zero.is_none() {
                // The board enables the loop where the axis stands.
                self.pid.reset_at(x);
                self.target = x;
            }
            let t_end = now.as_secs_f64();
            if let Some((inputs, run)) = self.panel {
                self.on_panel(inputs, run, t_end - (samples - 1) as f64 * ts);
            }
            for k in (0..samples).rev() {
                self.sample(t_end - k as f64 * ts, x);
            }
        }
        self.encode(now, tx)?;
        Ok(Step::ON_TIME)
    }
}

#[cfg(test)]
mod tests;
