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
//! **Timing.** The engine wakes the controller at the scenario's loop period; each step's
//! overrun ([`Step::overrun`](hilbench_core::Step::overrun)) adds the `DWL 0.02` pause and the taken branch's extra cost (Figure 46: the loop length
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

use crate::DutError;
use crate::{message, signal, Heartbeat};
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{
    Controller, ControllerError, DutInfo, Frame, Outbox, SimTime, Step, TimedFrame,
};
use serde::Deserialize;

/// Axis order of the DBC signals and of Appendix A: X biceps, Y brachialis, Z pronator teres,
/// A triceps.
pub const MUSCLES: [&str; 4] = ["biceps", "brachialis", "pronator_teres", "triceps"];
const BICEPS: usize = 0;
const BRACHIALIS: usize = 1;
const PRONATOR_TERES: usize = 2;
const TRICEPS: usize = 3;

mod io;
mod params;

pub use io::Readings;
pub(crate) use io::{Io, ReportValues};
pub use params::*;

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
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        self.io.read(rx, &mut self.readings);
        let mut overrun = SimTime::ZERO;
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
            overrun = SimTime::from_secs_f64(p.dwell_s + extra).unwrap_or(SimTime::ZERO);
        }
        let report = ReportValues {
            branch: self.law.branch,
            fe_error: self.last_error,
            biceps_ref: self.law.refs[0],
            pt_ref: self.law.refs[1],
        };
        self.io.write(now, &self.law.jogs, report, tx)?;
        if let Some(r) = self.last_reference {
            self.io.write_reference(r, tx)?;
        }
        Ok(Step { overrun })
    }
}

#[cfg(test)]
pub(crate) mod tests;
