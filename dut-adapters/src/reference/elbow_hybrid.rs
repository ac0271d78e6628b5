//! The final controller of Schimoler 2008 (000 section 3.3.3, Appendix A "Code for Final
//! controller"), translated line by line: hybrid displacement/load control of F/E with the
//! brachialis and triceps, and P/S displacement control through the biceps and pronator teres
//! loads.
//!
//! Every PID is the velocity form of Appendix A (with the `−(Kp + 2·Kd)` term; section 3.2.1
//! prints `−(Kp + Kd)`, which is not the velocity form — the code is followed):
//!
//! ```text
//! u(k) = u(k−1) + (Kp + Ki + Kd)·e(k) − (Kp + 2·Kd)·e(k−1) + Kd·e(k−2)
//! ```
//!
//! Errors are `measured − reference` (Appendix A `SV3 = SV2 − SV1`). One iteration:
//!
//! ```text
//! F/E:  e = fe − fe_ref;  u_fe = PID_fe(e)                       (SV3, SV5; SV7-SV9)
//!   u_fe > 0 (extend) and brachialis load < its minimum:          branch 1
//!       triceps jogs back at |u_fe|; brachialis load PID on (L_br − L_br,min), jog back at |u|
//!       triceps load PID reset
//!   u_fe > 0 and brachialis load ≥ its minimum:                   branch 2
//!       brachialis jogs forward at |u_fe|; triceps load PID on (L_t − L_t,ref): fwd if u > 0
//!       else back, at |u|; brachialis load PID reset
//!   u_fe ≤ 0 (flex):                                              branch 3
//!       brachialis jogs back at |u_fe|; triceps load PID as in branch 2; brachialis PID reset
//! P/S:  e = ps − ps_ref;  u_ps = PID_ps(e)                       (SV30, SV32; SV34-SV36)
//!   u_ps ≥ 0: biceps ref = min_b + u_ps, PT ref = min_pt          (half-wave rectified)
//!   u_ps < 0: biceps ref = min_b,        PT ref = min_pt − u_ps
//!   PT load PID on (L_pt − ref): back if u < 0 else forward, at |u|   (SV48, SV50)
//!   biceps load PID on (L_b − ref): back if u < 0 else forward, at |u| (SV39, SV41)
//! DWL 0.02
//! ```
//!
//! Branches 2 and 3 set a direction bit whatever the sign of the load PID's output (`If (SV14 >
//! 0) Set 892 Else Set 893`), and branch 1 always jogs the brachialis back: both as in the code.
//! Setting one direction bit clears the other (section 3.1.3), so each iteration's bits are the
//! axis's state after the code's `Set`s.
//!
//! **Timing.** The engine wakes the controller at the scenario's loop period; [`Controller::overrun`]
//! adds the `DWL 0.02` pause and the taken branch's extra cost (Figure 46: the loop length
//! depends on the code path), so one iteration lasts `loop_period_s + dwell_s + branch cost`.
//! With a 0.04 s loop period and the default costs an iteration lasts 66.7 ms, the length at
//! which the code's reference denominator of 150 samples makes the 10 s period of section 4.3
//! and its 499 samples (`While (SV0 < 500)`) fill the 650-sample arrays logged every 50 ms
//! (`P6915 = 50`, 32.5 s).
//!
//! **References** come from the harness (`ElbowSetpoint`) unless `[dut.params]` gives the code's
//! own generators, `fe_sine` (`SV1 = 45*SIN(360*(SV0-100)/150)`) and `ps_sine` (`SV28 =
//! 60*(COS(360*(SV0-100)/150-180)+1)`): sines indexed by the sample counter `SV0`, not by time.
//! Those are what 000 measured against. With a variable loop length (Figure 46) the sample
//! counter drifts from the clock differently in every trial, so a reference that follows it
//! is time-warped trial by trial; section 4.4 names this as the limit on repeatability, and
//! 000's precision (the spread across trials at each sample, section 4.1) sees it. A
//! reference from the harness would follow the clock instead and hide it. Either way the
//! controller reports the references its iteration used (`ElbowDutReference`, as Appendix A
//! samples `SV1` on channel A), so a scenario can grade against what the controller tracked.
//! After `samples` iterations the controller does what the code does after its loop: every jog
//! velocity zero and every direction bit cleared.

use super::{message, signal, Heartbeat};
use crate::DutError;
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{CanFrame, Controller, ControllerError, DutInfo, Frame, SimTime, TimedFrame};
use serde::Deserialize;

/// Axis order of the DBC signals and of Appendix A: X biceps, Y brachialis, Z pronator teres,
/// A triceps.
pub const MUSCLES: [&str; 4] = ["biceps", "brachialis", "pronator_teres", "triceps"];
const BICEPS: usize = 0;
const BRACHIALIS: usize = 1;
const PRONATOR_TERES: usize = 2;
const TRICEPS: usize = 3;

/// Controller parameters (`[dut.params]`); every field optional, every default Appendix A's
/// final controller (`SVn` names the code's variable).
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HybridParams {
    /// F/E displacement Kp, in/s per degree. Default 0.04 (SV7).
    pub fe_kp: f64,
    /// F/E displacement Ki. Default 0 (SV8).
    pub fe_ki: f64,
    /// F/E displacement Kd. Default 0.01 (SV9).
    pub fe_kd: f64,
    /// Triceps reference load, lbf. Default 8 (SV10); Appendix B varies it over 8/12/16.
    pub triceps_load_lbf: f64,
    /// Triceps load Kp, in/s per lbf. Default 0.8 (SV16).
    pub triceps_kp: f64,
    /// Triceps load Ki. Default 0.07 (SV17).
    pub triceps_ki: f64,
    /// Triceps load Kd. Default 0 (SV18).
    pub triceps_kd: f64,
    /// Brachialis minimum load, lbf: below it the F/E roles switch. Default 1.5 (SV19).
    pub brachialis_min_lbf: f64,
    /// Brachialis load Kp. Default 0.1 (SV25).
    pub brachialis_kp: f64,
    /// Brachialis load Ki. Default 0.0005 (SV26).
    pub brachialis_ki: f64,
    /// Brachialis load Kd. Default 0 (SV27).
    pub brachialis_kd: f64,
    /// P/S displacement Kp, lbf per degree. Default 0.4 (SV34).
    pub ps_kp: f64,
    /// P/S displacement Ki. Default 0.008 (SV35).
    pub ps_ki: f64,
    /// P/S displacement Kd. Default 0.006 (SV36).
    pub ps_kd: f64,
    /// Biceps minimum load, lbf. Default 0.75 (SV37); Appendix B varies 0.75/1/1.25.
    pub biceps_min_lbf: f64,
    /// Biceps load Kp. Default 0.3 (SV43).
    pub biceps_kp: f64,
    /// Biceps load Ki. Default 0.06 (SV44).
    pub biceps_ki: f64,
    /// Biceps load Kd. Default 0.002 (SV45).
    pub biceps_kd: f64,
    /// Pronator teres minimum load, lbf. Default 0.75 (SV46).
    pub pronator_teres_min_lbf: f64,
    /// Pronator teres load Kp. Default 0.3 (SV52).
    pub pronator_teres_kp: f64,
    /// Pronator teres load Ki. Default 0.06 (SV53).
    pub pronator_teres_ki: f64,
    /// Pronator teres load Kd. Default 0.002 (SV54).
    pub pronator_teres_kd: f64,
    /// Iterations before the code leaves its loop and stops every axis. Default 499
    /// (`While (SV0 < 500)` from `SV0 = 1`).
    pub samples: u32,
    /// The pause at the end of each iteration, s. Default 0.02 (`DWL 0.02`).
    pub dwell_s: f64,
    /// Extra time of branch 1 (triceps displacement, brachialis load) beyond the loop period,
    /// s. Default 0.0067: design value making an iteration 66.7 ms with a 0.04 s loop period
    /// (see the module docs); Figure 46 shows the length varies but gives no per-branch figures.
    pub branch1_extra_s: f64,
    /// Extra time of branches 2 and 3 (brachialis displacement, triceps load), s. Default
    /// 0.0067: design value, as `branch1_extra_s`.
    pub branch23_extra_s: f64,
    /// The code's own F/E reference generator (`SV1`), indexed by the sample counter; `None`
    /// (the default): `fe_setpoint_deg` from the bus.
    pub fe_sine: Option<SampleSine>,
    /// The code's own P/S reference generator (`SV28`); `None`: `ps_setpoint_deg`.
    pub ps_sine: Option<SampleSine>,
}

/// A reference indexed by the loop's sample counter `SV0` (Appendix A's `SV1` and `SV28`):
/// `offset + amplitude·sin(360°·(SV0 − start)/period + phase)` for `start < SV0 ≤ start +
/// cycles·period`, and its value at the start before and after. Appendix A's F/E reference is
/// `{ offset_deg = 90, amplitude_deg = 45, start_sample = 100, period_samples = 150, cycles = 2 }`
/// in anatomical degrees (its `45*SIN(360*(SV0-100)/150)` about 90°); its P/S one, `-90 +
/// 60*(1 - cos)`, is `{ offset_deg = -30, amplitude_deg = 60, phase_deg = -90, ... }`.
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSine {
    /// Middle value, deg.
    pub offset_deg: f64,
    /// Amplitude, deg.
    pub amplitude_deg: f64,
    /// Phase at the start, deg (default 0).
    #[serde(default)]
    pub phase_deg: f64,
    /// The value of `SV0` at which the sine starts.
    pub start_sample: u32,
    /// Samples per cycle.
    pub period_samples: u32,
    /// Whole cycles.
    pub cycles: u32,
}

impl SampleSine {
    /// The reference at sample counter `sv0`.
    pub fn at(&self, sv0: u32) -> f64 {
        let end =
            u64::from(self.start_sample) + u64::from(self.period_samples) * u64::from(self.cycles);
        let turns = if sv0 <= self.start_sample || u64::from(sv0) > end {
            0.0
        } else {
            f64::from(sv0 - self.start_sample) / f64::from(self.period_samples)
        };
        self.offset_deg
            + self.amplitude_deg
                * (std::f64::consts::TAU * turns + self.phase_deg.to_radians()).sin()
    }

    /// Checks the fields; `names` are their full names under `dut.params` (offset, amplitude,
    /// phase, period).
    fn validate(&self, names: [&'static str; 4]) -> Result<(), DutError> {
        check(names[0], self.offset_deg, -360.0..=360.0, "-360..=360 deg")?;
        check(
            names[1],
            self.amplitude_deg,
            -360.0..=360.0,
            "-360..=360 deg",
        )?;
        check(names[2], self.phase_deg, -360.0..=360.0, "-360..=360 deg")?;
        check(
            names[3],
            f64::from(self.period_samples),
            1.0..=1e7,
            "1..=10000000",
        )
    }
}

impl Default for HybridParams {
    fn default() -> Self {
        HybridParams {
            fe_kp: 0.04,
            fe_ki: 0.0,
            fe_kd: 0.01,
            triceps_load_lbf: 8.0,
            triceps_kp: 0.8,
            triceps_ki: 0.07,
            triceps_kd: 0.0,
            brachialis_min_lbf: 1.5,
            brachialis_kp: 0.1,
            brachialis_ki: 0.0005,
            brachialis_kd: 0.0,
            ps_kp: 0.4,
            ps_ki: 0.008,
            ps_kd: 0.006,
            biceps_min_lbf: 0.75,
            biceps_kp: 0.3,
            biceps_ki: 0.06,
            biceps_kd: 0.002,
            pronator_teres_min_lbf: 0.75,
            pronator_teres_kp: 0.3,
            pronator_teres_ki: 0.06,
            pronator_teres_kd: 0.002,
            samples: 499,
            dwell_s: 0.02,
            branch1_extra_s: 0.0067,
            branch23_extra_s: 0.0067,
            fe_sine: None,
            ps_sine: None,
        }
    }
}

/// Parses `[dut.params]` into `T` over its defaults.
pub(crate) fn parse_table<T: serde::de::DeserializeOwned>(
    table: &toml::Table,
) -> Result<T, DutError> {
    T::deserialize(toml::Value::Table(table.clone())).map_err(|e| DutError::Schema {
        table: "dut.params".into(),
        message: e.to_string().trim_end().into(),
    })
}

/// `Ok` when `range` contains `v` (NaN fails), else the error naming `dut.params.<field>`.
pub(crate) fn check(
    field: &'static str,
    v: f64,
    range: std::ops::RangeInclusive<f64>,
    allowed: &'static str,
) -> Result<(), DutError> {
    if range.contains(&v) {
        Ok(())
    } else {
        Err(DutError::OutOfRange {
            table: "dut.params".into(),
            field,
            value: v,
            allowed,
        })
    }
}

impl HybridParams {
    /// Parses and checks `[dut.params]`.
    pub fn from_table(table: &toml::Table) -> Result<Self, DutError> {
        let p: HybridParams = parse_table(table)?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), DutError> {
        let gains = [
            ("fe_kp", self.fe_kp),
            ("fe_ki", self.fe_ki),
            ("fe_kd", self.fe_kd),
            ("triceps_kp", self.triceps_kp),
            ("triceps_ki", self.triceps_ki),
            ("triceps_kd", self.triceps_kd),
            ("brachialis_kp", self.brachialis_kp),
            ("brachialis_ki", self.brachialis_ki),
            ("brachialis_kd", self.brachialis_kd),
            ("ps_kp", self.ps_kp),
            ("ps_ki", self.ps_ki),
            ("ps_kd", self.ps_kd),
            ("biceps_kp", self.biceps_kp),
            ("biceps_ki", self.biceps_ki),
            ("biceps_kd", self.biceps_kd),
            ("pronator_teres_kp", self.pronator_teres_kp),
            ("pronator_teres_ki", self.pronator_teres_ki),
            ("pronator_teres_kd", self.pronator_teres_kd),
        ];
        for (f, v) in gains {
            check(f, v, 0.0..=100.0, "0..=100")?;
        }
        for (f, v) in [
            ("triceps_load_lbf", self.triceps_load_lbf),
            ("brachialis_min_lbf", self.brachialis_min_lbf),
            ("biceps_min_lbf", self.biceps_min_lbf),
            ("pronator_teres_min_lbf", self.pronator_teres_min_lbf),
        ] {
            check(f, v, 0.0..=50.0, "0..=50 lbf")?;
        }
        check(
            "samples",
            f64::from(self.samples),
            1.0..=1e7,
            "1..=10000000",
        )?;
        for (f, v) in [
            ("dwell_s", self.dwell_s),
            ("branch1_extra_s", self.branch1_extra_s),
            ("branch23_extra_s", self.branch23_extra_s),
        ] {
            check(f, v, 0.0..=10.0, "0..=10 s")?;
        }
        if let Some(g) = &self.fe_sine {
            g.validate([
                "fe_sine.offset_deg",
                "fe_sine.amplitude_deg",
                "fe_sine.phase_deg",
                "fe_sine.period_samples",
            ])?;
        }
        if let Some(g) = &self.ps_sine {
            g.validate([
                "ps_sine.offset_deg",
                "ps_sine.amplitude_deg",
                "ps_sine.phase_deg",
                "ps_sine.period_samples",
            ])?;
        }
        Ok(())
    }
}

/// The velocity-form PID of Appendix A: `u += (Kp+Ki+Kd)·e − (Kp+2Kd)·e1 + Kd·e2`, then
/// `e2 ← e1`, `e1 ← e`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct VelocityPid {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (per sample).
    pub ki: f64,
    /// Derivative gain (per sample).
    pub kd: f64,
    /// Previous error.
    pub e1: f64,
    /// Error two samples back.
    pub e2: f64,
    /// Previous output.
    pub u: f64,
}

impl VelocityPid {
    /// A PID at rest.
    pub fn new(kp: f64, ki: f64, kd: f64) -> Self {
        VelocityPid {
            kp,
            ki,
            kd,
            e1: 0.0,
            e2: 0.0,
            u: 0.0,
        }
    }

    /// One sample with error `e`; returns the new output.
    pub fn update(&mut self, e: f64) -> f64 {
        let (kp, ki, kd) = (self.kp, self.ki, self.kd);
        self.u += (kp + ki + kd) * e - (kp + 2.0 * kd) * self.e1 + kd * self.e2;
        self.e2 = self.e1;
        self.e1 = e;
        self.u
    }

    /// History cleared (`SV56 = 0; SV13 = 0; SV15 = 0` in Appendix A).
    pub fn reset(&mut self) {
        self.e1 = 0.0;
        self.e2 = 0.0;
        self.u = 0.0;
    }
}

/// One axis's jog command: the ACR's direction bits and velocity parameter.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Jog {
    /// Jog-forward bit.
    pub fwd: bool,
    /// Jog-backward bit.
    pub back: bool,
    /// Velocity parameter, in/s (the code writes `Absf(...)`).
    pub velocity: f64,
}

impl Jog {
    /// At rest, no bits.
    pub const STOP: Jog = Jog {
        fwd: false,
        back: false,
        velocity: 0.0,
    };

    /// `Set` of the forward bit: the backward bit is cleared (000 section 3.1.3).
    pub fn set_fwd(&mut self) {
        self.fwd = true;
        self.back = false;
    }

    /// `Set` of the backward bit.
    pub fn set_back(&mut self) {
        self.back = true;
        self.fwd = false;
    }

    /// `Clr` of both bits.
    pub fn clear(&mut self) {
        self.fwd = false;
        self.back = false;
    }
}

/// What the controller read last from the rig and the harness.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Readings {
    /// Inclinometer, deg (P6456).
    pub fe: Option<f64>,
    /// Potentiometer, deg (P6424).
    pub ps: Option<f64>,
    /// Loads, lbf, in axis order (P6472, P6488, P6504, P6520).
    pub load: [Option<f64>; 4],
    /// F/E reference, deg.
    pub fe_ref: Option<f64>,
    /// P/S reference, deg.
    pub ps_ref: Option<f64>,
}

impl Readings {
    /// Everything an iteration needs, once all of it has arrived.
    pub fn complete(&self) -> Option<([f64; 2], [f64; 4], [f64; 2])> {
        let l = self.load;
        Some((
            [self.fe?, self.ps?],
            [l[0]?, l[1]?, l[2]?, l[3]?],
            [self.fe_ref?, self.ps_ref?],
        ))
    }
}

/// Message and signal indices resolved once from the DBC, and the encoders.
#[derive(Clone, Debug)]
pub(crate) struct Io {
    angles: MessageDef,
    fe: usize,
    ps: usize,
    loads: MessageDef,
    load: [usize; 4],
    setpoint: MessageDef,
    fe_ref: usize,
    ps_ref: usize,
    bits: MessageDef,
    fwd: [usize; 4],
    back: [usize; 4],
    plc_reset: Option<usize>,
    velocity: MessageDef,
    vel: [usize; 4],
    vel_max: [f64; 4],
    report: Option<Report>,
    /// `ElbowDutReference` and its F/E and P/S signals, when the DBC has them.
    reference_report: Option<(MessageDef, Option<usize>, Option<usize>)>,
    heartbeat: Option<Heartbeat>,
    scratch: Vec<f64>,
}

#[derive(Clone, Debug)]
struct Report {
    message: MessageDef,
    /// (signal index, which value) for each signal the controller knows.
    fields: Vec<(usize, ReportField)>,
}

#[derive(Copy, Clone, Debug)]
enum ReportField {
    Branch,
    FeError,
    BicepsRef,
    PtRef,
}

/// Values for the optional `ElbowDutReport` message.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub(crate) struct ReportValues {
    pub branch: u8,
    pub fe_error: f64,
    pub biceps_ref: f64,
    pub pt_ref: f64,
}

/// Clamps `v` into the signal's DBC range (when it has one) so the frame always encodes: the
/// ACR's parameters are floats, the bus's are not.
fn fit(m: &MessageDef, i: usize, v: f64) -> f64 {
    let s = &m.signals[i];
    if s.min < s.max {
        v.clamp(s.min, s.max)
    } else {
        v
    }
}

impl Io {
    pub(crate) fn new(dbc: &Dbc, who: &'static str) -> Result<Self, DutError> {
        let angles = message(dbc, "ElbowAngles", who)?.clone();
        let loads = message(dbc, "ElbowLoads", who)?.clone();
        let setpoint = message(dbc, "ElbowSetpoint", who)?.clone();
        let bits = message(dbc, "ElbowJogBits", who)?.clone();
        let velocity = message(dbc, "ElbowJogVelocity", who)?.clone();
        let per = |m: &MessageDef, pre: &str, post: &str| -> Result<[usize; 4], DutError> {
            let mut out = [0; 4];
            for (k, name) in MUSCLES.iter().enumerate() {
                out[k] = signal(m, &format!("{pre}{name}{post}"), who)?;
            }
            Ok(out)
        };
        let vel = per(&velocity, "jog_velocity_", "")?;
        let vel_max = vel.map(|i| {
            let s = &velocity.signals[i];
            if s.min < s.max {
                s.max
            } else {
                f64::INFINITY
            }
        });
        let report = match dbc.message("ElbowDutReport") {
            None => None,
            Some(m) => {
                let mut fields = Vec::new();
                for (name, f) in [
                    ("report_branch", ReportField::Branch),
                    ("report_fe_error_deg", ReportField::FeError),
                    ("report_biceps_ref_lbf", ReportField::BicepsRef),
                    ("report_pronator_teres_ref_lbf", ReportField::PtRef),
                ] {
                    if let Some(i) = m.signal_index(name) {
                        fields.push((i, f));
                    }
                }
                Some(Report {
                    message: m.clone(),
                    fields,
                })
            }
        };
        let reference_report = dbc.message("ElbowDutReference").map(|m| {
            (
                m.clone(),
                m.signal_index("report_fe_ref_deg"),
                m.signal_index("report_ps_ref_deg"),
            )
        });
        let heartbeat = Heartbeat::from_dbc(dbc, who)?;
        let width = dbc.widest_message();
        Ok(Io {
            fe: signal(&angles, "fe_inclinometer_deg", who)?,
            ps: signal(&angles, "ps_pot_deg", who)?,
            load: per(&loads, "load_", "_lbf")?,
            fe_ref: signal(&setpoint, "fe_setpoint_deg", who)?,
            ps_ref: signal(&setpoint, "ps_setpoint_deg", who)?,
            fwd: per(&bits, "jog_fwd_", "")?,
            back: per(&bits, "jog_back_", "")?,
            plc_reset: bits.signal_index("plc_reset"),
            vel,
            vel_max,
            angles,
            loads,
            setpoint,
            bits,
            velocity,
            report,
            reference_report,
            heartbeat,
            scratch: vec![0.0; width],
        })
    }

    /// Decodes every frame it knows into `r`; frames that fail to decode are dropped, as
    /// firmware drops a bad frame.
    pub(crate) fn read(&mut self, rx: &[TimedFrame], r: &mut Readings) {
        for f in rx {
            let id = f.frame.id();
            let s = &mut self.scratch;
            if id == self.angles.id {
                if self
                    .angles
                    .decode(&f.frame, &mut s[..self.angles.signals.len()])
                    .is_ok()
                {
                    r.fe = Some(s[self.fe]);
                    r.ps = Some(s[self.ps]);
                }
            } else if id == self.loads.id {
                if self
                    .loads
                    .decode(&f.frame, &mut s[..self.loads.signals.len()])
                    .is_ok()
                {
                    for (k, &i) in self.load.iter().enumerate() {
                        r.load[k] = Some(s[i]);
                    }
                }
            } else if id == self.setpoint.id
                && self
                    .setpoint
                    .decode(&f.frame, &mut s[..self.setpoint.signals.len()])
                    .is_ok()
            {
                r.fe_ref = Some(s[self.fe_ref]);
                r.ps_ref = Some(s[self.ps_ref]);
            }
        }
    }

    /// Encodes `ElbowDutReference` with the references `[fe, ps]` an iteration used (nothing when
    /// the DBC lacks the message).
    pub(crate) fn write_reference(
        &mut self,
        reference: [f64; 2],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        let Some((m, fe, ps)) = &self.reference_report else {
            return Ok(());
        };
        let s = &mut self.scratch[..m.signals.len()];
        s.iter_mut().for_each(|v| *v = 0.0);
        for (i, v) in [(*fe, reference[0]), (*ps, reference[1])] {
            if let Some(i) = i {
                s[i] = if v.is_finite() { fit(m, i, v) } else { 0.0 };
            }
        }
        let frame = m
            .encode(s)
            .map_err(|e| ControllerError::Protocol(format!("cannot encode `{}`: {e}", m.name)))?;
        tx.push(frame);
        Ok(())
    }

    /// Encodes the jog commands (bits, then velocities, as the code sets a bit before its
    /// velocity), the report and the heartbeat.
    pub(crate) fn write(
        &mut self,
        now: SimTime,
        jogs: &[Jog; 4],
        report: ReportValues,
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        let enc = |m: &MessageDef, values: &[f64]| {
            m.encode(values)
                .map_err(|e| ControllerError::Protocol(format!("cannot encode `{}`: {e}", m.name)))
        };
        let n = self.bits.signals.len();
        let s = &mut self.scratch[..n];
        s.iter_mut().for_each(|v| *v = 0.0);
        for (k, j) in jogs.iter().enumerate() {
            s[self.fwd[k]] = f64::from(u8::from(j.fwd));
            s[self.back[k]] = f64::from(u8::from(j.back));
        }
        if let Some(i) = self.plc_reset {
            s[i] = 0.0;
        }
        tx.push(enc(&self.bits, s)?);
        let n = self.velocity.signals.len();
        let s = &mut self.scratch[..n];
        s.iter_mut().for_each(|v| *v = 0.0);
        for (k, j) in jogs.iter().enumerate() {
            let v = if j.velocity.is_finite() {
                j.velocity
            } else {
                0.0
            };
            s[self.vel[k]] = v.clamp(0.0, self.vel_max[k]);
        }
        tx.push(enc(&self.velocity, s)?);
        if let Some(rep) = &self.report {
            let n = rep.message.signals.len();
            let s = &mut self.scratch[..n];
            s.iter_mut().for_each(|v| *v = 0.0);
            for &(i, f) in &rep.fields {
                let v = match f {
                    ReportField::Branch => f64::from(report.branch),
                    ReportField::FeError => report.fe_error,
                    ReportField::BicepsRef => report.biceps_ref,
                    ReportField::PtRef => report.pt_ref,
                };
                s[i] = if v.is_finite() {
                    fit(&rep.message, i, v)
                } else {
                    0.0
                };
            }
            tx.push(enc(&rep.message, s)?);
        }
        if let Some(hb) = &mut self.heartbeat {
            hb.send_due(now, tx)?;
        }
        Ok(())
    }
}

/// The Appendix A arithmetic, without I/O: one iteration from the readings to the four jogs.
#[derive(Clone, Debug, PartialEq)]
pub struct HybridLaw {
    /// Parameters.
    pub params: HybridParams,
    /// F/E displacement PID (SV3-SV9, SV55).
    pub fe: VelocityPid,
    /// Triceps load PID (SV12-SV18, SV56).
    pub triceps: VelocityPid,
    /// Brachialis load PID (SV21-SV27, SV57).
    pub brachialis: VelocityPid,
    /// P/S displacement PID (SV30-SV36, SV58).
    pub ps: VelocityPid,
    /// Biceps load PID (SV39-SV45, SV65).
    pub biceps: VelocityPid,
    /// Pronator teres load PID (SV48-SV54, SV66).
    pub pronator_teres: VelocityPid,
    /// The axes' commands after the last iteration.
    pub jogs: [Jog; 4],
    /// Biceps and pronator teres reference loads (SV60, SV61).
    pub refs: [f64; 2],
    /// The F/E branch taken last (1-3).
    pub branch: u8,
}

impl HybridLaw {
    /// At rest (Appendix A's initial values).
    pub fn new(p: &HybridParams) -> Self {
        HybridLaw {
            params: *p,
            fe: VelocityPid::new(p.fe_kp, p.fe_ki, p.fe_kd),
            triceps: VelocityPid::new(p.triceps_kp, p.triceps_ki, p.triceps_kd),
            brachialis: VelocityPid::new(p.brachialis_kp, p.brachialis_ki, p.brachialis_kd),
            ps: VelocityPid::new(p.ps_kp, p.ps_ki, p.ps_kd),
            biceps: VelocityPid::new(p.biceps_kp, p.biceps_ki, p.biceps_kd),
            pronator_teres: VelocityPid::new(
                p.pronator_teres_kp,
                p.pronator_teres_ki,
                p.pronator_teres_kd,
            ),
            jogs: [Jog::STOP; 4],
            refs: [p.biceps_min_lbf, p.pronator_teres_min_lbf],
            branch: 0,
        }
    }

    /// One iteration: angles `[fe, ps]`, loads in axis order, references `[fe, ps]`.
    pub fn iterate(&mut self, angle: [f64; 2], load: [f64; 4], reference: [f64; 2]) {
        let p = self.params;
        // F/E displacement (outer loop).
        let e_fe = angle[0] - reference[0]; // SV3
        let u_fe = self.fe.update(e_fe); // SV5
        let e_br = load[BRACHIALIS] - p.brachialis_min_lbf; // SV21
        let e_t = load[TRICEPS] - p.triceps_load_lbf; // SV12
        if u_fe > 0.0 {
            if e_br < 0.0 {
                self.branch = 1;
                self.jogs[TRICEPS].set_back(); // Set 893
                self.jogs[TRICEPS].velocity = u_fe.abs();
                let u = self.brachialis.update(e_br); // SV23
                self.jogs[BRACHIALIS].set_back(); // Set 829
                self.jogs[BRACHIALIS].velocity = u.abs();
                self.triceps.reset();
            } else {
                self.branch = 2;
                self.jogs[BRACHIALIS].set_fwd(); // Set 828
                self.jogs[BRACHIALIS].velocity = u_fe.abs();
                self.triceps_load(e_t);
                self.brachialis.reset();
            }
        } else {
            self.branch = 3;
            self.jogs[BRACHIALIS].set_back(); // Set 829
            self.jogs[BRACHIALIS].velocity = u_fe.abs();
            self.triceps_load(e_t);
            self.brachialis.reset();
        }
        // P/S displacement, half-wave rectified onto the two minimum loads.
        let e_ps = angle[1] - reference[1]; // SV30
        let u_ps = self.ps.update(e_ps); // SV32
        self.refs = if u_ps >= 0.0 {
            [p.biceps_min_lbf + u_ps, p.pronator_teres_min_lbf]
        } else {
            [p.biceps_min_lbf, p.pronator_teres_min_lbf - u_ps]
        };
        // Pronator teres, then biceps, load control.
        let u = self
            .pronator_teres
            .update(load[PRONATOR_TERES] - self.refs[1]); // SV50
        if u < 0.0 {
            self.jogs[PRONATOR_TERES].set_back(); // Set 861
        } else {
            self.jogs[PRONATOR_TERES].set_fwd(); // Set 860
        }
        self.jogs[PRONATOR_TERES].velocity = u.abs();
        let u = self.biceps.update(load[BICEPS] - self.refs[0]); // SV41
        if u < 0.0 {
            self.jogs[BICEPS].set_back(); // Set 797
        } else {
            self.jogs[BICEPS].set_fwd(); // Set 796
        }
        self.jogs[BICEPS].velocity = u.abs();
    }

    fn triceps_load(&mut self, e_t: f64) {
        let u = self.triceps.update(e_t); // SV14
        if u > 0.0 {
            self.jogs[TRICEPS].set_fwd(); // Set 892
        } else {
            self.jogs[TRICEPS].set_back(); // Set 893
        }
        self.jogs[TRICEPS].velocity = u.abs();
    }

    /// After the loop: every velocity zero and every bit cleared (Appendix A "Stop Movement").
    pub fn stop(&mut self) {
        for j in &mut self.jogs {
            *j = Jog::STOP;
        }
    }
}

/// The 000 final controller as a controller under test, speaking the elbow DBC.
#[derive(Clone, Debug)]
pub struct ElbowHybrid {
    law: HybridLaw,
    io: Io,
    readings: Readings,
    /// Iterations done (SV0 − 1).
    done: u32,
    overrun: SimTime,
    last_error: f64,
    /// The references `[fe, ps]` of the last iteration.
    last_reference: Option<[f64; 2]>,
}

impl ElbowHybrid {
    /// A controller speaking `dbc`.
    pub fn new(dbc: &Dbc, params: &HybridParams) -> Result<Self, DutError> {
        params.validate()?;
        Ok(ElbowHybrid {
            law: HybridLaw::new(params),
            io: Io::new(dbc, "elbow hybrid")?,
            readings: Readings::default(),
            done: 0,
            overrun: SimTime::ZERO,
            last_error: 0.0,
            last_reference: None,
        })
    }

    /// Angles, loads and references for the next iteration, once all have arrived: each
    /// reference from the code's generator at this iteration's `SV0` where it has one, else
    /// from the bus.
    fn inputs(&self) -> Option<([f64; 2], [f64; 4], [f64; 2])> {
        let r = &self.readings;
        let l = r.load;
        let sv0 = self.done + 1;
        let p = &self.law.params;
        let fe_ref = match &p.fe_sine {
            Some(g) => g.at(sv0),
            None => r.fe_ref?,
        };
        let ps_ref = match &p.ps_sine {
            Some(g) => g.at(sv0),
            None => r.ps_ref?,
        };
        Some((
            [r.fe?, r.ps?],
            [l[0]?, l[1]?, l[2]?, l[3]?],
            [fe_ref, ps_ref],
        ))
    }

    /// The control law's state.
    pub fn law(&self) -> &HybridLaw {
        &self.law
    }

    /// Iterations run so far.
    pub fn iterations(&self) -> u32 {
        self.done
    }
}

impl Controller for ElbowHybrid {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "elbow-hybrid (000 Appendix A final controller, reference)".into(),
            transport: "in-process".into(),
            version: Some(env!("CARGO_PKG_VERSION").into()),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        self.io.read(rx, &mut self.readings);
        self.overrun = SimTime::ZERO;
        if self.done >= self.law.params.samples {
            self.law.stop();
        } else if let Some((angle, load, reference)) = self.inputs() {
            self.law.iterate(angle, load, reference);
            self.last_reference = Some(reference);
            self.done += 1;
            self.last_error = angle[0] - reference[0];
            let p = &self.law.params;
            let extra = if self.law.branch == 1 {
                p.branch1_extra_s
            } else {
                p.branch23_extra_s
            };
            self.overrun = SimTime::from_secs_f64(p.dwell_s + extra).unwrap_or(SimTime::ZERO);
        }
        let report = ReportValues {
            branch: self.law.branch,
            fe_error: self.last_error,
            biceps_ref: self.law.refs[0],
            pt_ref: self.law.refs[1],
        };
        self.io.write(now, &self.law.jogs, report, tx)?;
        match self.last_reference {
            Some(r) => self.io.write_reference(r, tx),
            None => Ok(()),
        }
    }

    fn overrun(&self) -> SimTime {
        self.overrun
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn velocity_pid_is_appendix_a_with_the_corrected_term() {
        // A constant error e: u(1) = (Kp+Ki+Kd)e, u(2) = u(1) + (Kp+Ki+Kd)e − (Kp+2Kd)e
        // = u(1) + (Ki − Kd)e, u(3) = u(2) + (Ki − Kd)e + Kd·e = u(2) + Ki·e.
        let mut pid = VelocityPid::new(0.4, 0.008, 0.006);
        let e = 2.0;
        let u1 = pid.update(e);
        assert!((u1 - (0.4 + 0.008 + 0.006) * e).abs() < 1e-15);
        let u2 = pid.update(e);
        assert!((u2 - u1 - (0.008 - 0.006) * e).abs() < 1e-15);
        let u3 = pid.update(e);
        assert!((u3 - u2 - 0.008 * e).abs() < 1e-15);
        // On a ramp e(k) = k the corrected form's increments are Kp + Ki·k (the derivative of a
        // ramp is constant, so Kd adds nothing to the increments); section 3.2.1's printed
        // −(Kp + Kd) would add Kd·(k − ... ) and grow without bound.
        let mut pid = VelocityPid::new(0.4, 0.008, 0.006);
        let mut prev = 0.0;
        let mut inc = 0.0;
        for k in 1..=10 {
            let u = pid.update(f64::from(k));
            inc = u - prev;
            prev = u;
        }
        assert!((inc - (0.4 + 0.008 * 10.0)).abs() < 1e-12, "{inc}");
    }

    fn law() -> HybridLaw {
        HybridLaw::new(&HybridParams::default())
    }

    #[test]
    fn flexion_needed_pulls_the_brachialis_and_loads_the_triceps() {
        let mut l = law();
        // Arm 10° below its reference, triceps 1 lbf over its 8 lbf reference.
        l.iterate([80.0, -90.0], [0.75, 10.0, 0.75, 9.0], [90.0, -90.0]);
        assert_eq!(l.branch, 3);
        let u_fe: f64 = (0.04 + 0.01) * -10.0;
        assert!(l.jogs[BRACHIALIS].back && !l.jogs[BRACHIALIS].fwd);
        assert!((l.jogs[BRACHIALIS].velocity - u_fe.abs()).abs() < 1e-12);
        // Triceps load above reference: jog forward at (0.8 + 0.07)·1.
        assert!(l.jogs[TRICEPS].fwd);
        assert!((l.jogs[TRICEPS].velocity - 0.87).abs() < 1e-12);
    }

    #[test]
    fn extension_with_a_slack_brachialis_switches_to_the_triceps() {
        let mut l = law();
        // Arm 5° above its reference; brachialis at 1 lbf, under its 1.5 lbf minimum.
        l.iterate([95.0, -90.0], [0.75, 1.0, 0.75, 8.0], [90.0, -90.0]);
        assert_eq!(l.branch, 1);
        assert!(l.jogs[TRICEPS].back, "triceps pulls to extend");
        assert!((l.jogs[TRICEPS].velocity - 0.05 * 5.0).abs() < 1e-12);
        assert!(
            l.jogs[BRACHIALIS].back,
            "brachialis winds in to its minimum"
        );
        assert!((l.jogs[BRACHIALIS].velocity - (0.1 + 0.0005) * 0.5).abs() < 1e-12);
        // With the brachialis back above its minimum: the brachialis pays out instead.
        l.iterate([95.0, -90.0], [0.75, 2.0, 0.75, 8.0], [90.0, -90.0]);
        assert_eq!(l.branch, 2);
        assert!(l.jogs[BRACHIALIS].fwd);
        assert_eq!(
            l.brachialis,
            VelocityPid::new(0.1, 0.0005, 0.0),
            "its PID was reset"
        );
    }

    #[test]
    fn ps_output_is_half_wave_rectified_onto_the_minimum_loads() {
        let mut l = law();
        // Too pronated by 2°: u_ps = 0.414·2 > 0 goes to the biceps (supinator).
        l.iterate([90.0, -88.0], [0.75, 10.0, 0.75, 8.0], [90.0, -90.0]);
        let u = (0.4 + 0.008 + 0.006) * 2.0;
        assert!((l.refs[0] - (0.75 + u)).abs() < 1e-12);
        assert_eq!(l.refs[1], 0.75);
        // Biceps below its new reference: winds in (Set 797).
        assert!(l.jogs[BICEPS].back);
        // Too supinated: the pronator teres gets it.
        let mut l = law();
        l.iterate([90.0, -93.0], [0.75, 10.0, 0.75, 8.0], [90.0, -90.0]);
        assert_eq!(l.refs[0], 0.75);
        assert!((l.refs[1] - (0.75 + 0.414 * 3.0)).abs() < 1e-12);
        assert!(l.jogs[PRONATOR_TERES].back);
    }

    #[test]
    fn params_table_is_checked() {
        let t: toml::Table = toml::from_str("fe_kp = -1.0").expect("toml");
        let e = HybridParams::from_table(&t).expect_err("negative");
        assert!(e.to_string().contains("dut.params.fe_kp"), "{e}");
        let t: toml::Table = toml::from_str("fe_kq = 1.0").expect("toml");
        let e = HybridParams::from_table(&t).expect_err("unknown");
        assert!(e.to_string().contains("fe_kq"), "{e}");
        let t: toml::Table = toml::from_str("triceps_load_lbf = 16.0\nsamples = 20").expect("toml");
        let p = HybridParams::from_table(&t).expect("valid");
        assert_eq!((p.triceps_load_lbf, p.samples), (16.0, 20));
    }

    #[test]
    fn sample_sines_are_appendix_a_generators() {
        // SV1 = 45*SIN(360*(SV0-100)/150) about 90 deg, zero outside 100 < SV0 <= 400.
        let fe = SampleSine {
            offset_deg: 90.0,
            amplitude_deg: 45.0,
            phase_deg: 0.0,
            start_sample: 100,
            period_samples: 150,
            cycles: 2,
        };
        // SV28 = 60*(COS(360*(SV0-100)/150-180)+1) above -90 deg.
        let ps = SampleSine {
            offset_deg: -30.0,
            amplitude_deg: 60.0,
            phase_deg: -90.0,
            ..fe
        };
        for sv0 in 0..520_u32 {
            let inside = sv0 > 100 && sv0 <= 400;
            let th = 360.0 * (f64::from(sv0) - 100.0) / 150.0;
            let sv1 = if inside {
                45.0 * th.to_radians().sin()
            } else {
                0.0
            };
            let sv28 = if inside {
                60.0 * ((th - 180.0).to_radians().cos() + 1.0)
            } else {
                0.0
            };
            assert!((fe.at(sv0) - (90.0 + sv1)).abs() < 1e-9, "SV0 {sv0}");
            assert!((ps.at(sv0) - (-90.0 + sv28)).abs() < 1e-9, "SV0 {sv0}");
        }
        // A quarter period in: the peak.
        assert!((fe.at(137) - (90.0 + 45.0 * (TAU * 37.0 / 150.0).sin())).abs() < 1e-12);
        assert!((ps.at(175) - 30.0).abs() < 1e-9);
        let t: toml::Table = toml::from_str(
            "fe_sine = { offset_deg = 90.0, amplitude_deg = 45.0, start_sample = 100, \
             period_samples = 0, cycles = 2 }",
        )
        .expect("toml");
        let e = HybridParams::from_table(&t).expect_err("no period");
        assert!(
            e.to_string().contains("dut.params.fe_sine.period_samples"),
            "{e}"
        );
        let t: toml::Table =
            toml::from_str("ps_sine = { offset_deg = 0.0, amplitude_deg = 1.0 }").expect("toml");
        let e = HybridParams::from_table(&t).expect_err("incomplete");
        assert!(e.to_string().contains("start_sample"), "{e}");
    }

    /// One step of `c` with every input on the bus, the setpoint at `setpoint`; the reported
    /// references, if sent.
    fn step_reporting(
        c: &mut ElbowHybrid,
        dbc: &Dbc,
        k: u64,
        setpoint: [f64; 2],
    ) -> Option<[f64; 2]> {
        let frame = |name: &str, v: &[f64]| TimedFrame {
            t: SimTime::from_millis(k),
            frame: dbc.message(name).expect(name).encode(v).expect("encodes"),
        };
        let rx = [
            frame("ElbowAngles", &[90.0, -90.0]),
            frame("ElbowLoads", &[1.0, 5.0, 1.0, 8.0]),
            frame("ElbowSetpoint", &setpoint),
        ];
        let mut tx = Vec::new();
        c.step(SimTime::from_millis(67 * k), &rx, &mut tx)
            .expect("steps");
        let m = dbc.message("ElbowDutReference").expect("in the DBC");
        tx.iter().find(|f| f.id() == m.id).map(|f| {
            let mut out = [0.0; 2];
            m.decode(f, &mut out).expect("decodes");
            out
        })
    }

    #[test]
    fn the_reference_tracked_is_the_generators_or_the_bus_and_is_reported() {
        let dbc = Dbc::parse(include_str!("../../../scenarios/elbow/elbow.dbc")).expect("dbc");
        // From the bus: reported as received, from the first iteration on.
        let mut bus = ElbowHybrid::new(&dbc, &HybridParams::default()).expect("controller");
        let mut none_yet = Vec::new();
        bus.step(SimTime::ZERO, &[], &mut none_yet).expect("steps");
        let m = dbc.message("ElbowDutReference").expect("in the DBC");
        assert!(
            none_yet.iter().all(|f| f.id() != m.id),
            "no iteration, no reference"
        );
        assert_eq!(
            step_reporting(&mut bus, &dbc, 1, [100.0, -60.0]),
            Some([100.0, -60.0])
        );
        // From the generator: the bus's F/E setpoint is ignored, the sample counter drives it.
        let p = HybridParams {
            fe_sine: Some(SampleSine {
                offset_deg: 90.0,
                amplitude_deg: 45.0,
                phase_deg: 0.0,
                start_sample: 2,
                period_samples: 8,
                cycles: 1,
            }),
            ..HybridParams::default()
        };
        let mut own = ElbowHybrid::new(&dbc, &p).expect("controller");
        let got: Vec<f64> = (1..=12)
            .map(|k| step_reporting(&mut own, &dbc, k, [10.0, -60.0]).expect("reported")[0])
            .collect();
        // SV0 = 1..12: 90 through SV0 = 2, one cycle of 8 samples, 90 after SV0 = 10.
        let want = [
            90.0, 90.0, 121.82, 135.0, 121.82, 90.0, 58.18, 45.0, 58.18, 90.0, 90.0, 90.0,
        ];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 0.006, "{got:?}");
        }
        assert_eq!(own.iterations(), 12);
    }
}
