//! The flexion/extension controller of Schimoler 2008 (000 section 3.3.2, Appendix A "Flexion /
//! Extension Controller Code"): brachialis and triceps only, one under displacement control and
//! the other under load control, switching on the brachialis load (Figures 6-7).
//!
//! One iteration, translated line by line (`SVn` are the code's variables; error = measured −
//! reference):
//!
//! ```text
//! e = fe − fe_ref                                                   SV3
//! u = u + (Kp+Ki+Kd)·e − (Kp+2Kd)·e1 + Kd·e2                        SV5 (SV7-SV9)
//! if brachialis load ≥ its minimum (P6488 ≥ SV19):
//!     brachialis: fwd if u > 0, back if u < 0, else both bits cleared; velocity Kp·|u|
//!     triceps load: e_t = L_t − L_t,ref; v = v + (Kp_t + Ki_t)·e_t − Kp_t·e_t1     SV14
//!               fwd if v > 0, back if v < 0, else cleared; velocity Kp_t·|v|
//! else:
//!     triceps: back if u > 0, fwd if u < 0, else cleared; velocity Kp·|u|
//!     brachialis load: e_b = L_br − L_br,min; w = w + (Kp_b + Ki_b)·e_b − Kp_b·e_b1  SV23
//!               fwd if w > 0, back if w < 0, else cleared; velocity Kp_b·|w|
//! e2 ← e1 … as the code: SV4 = SV3; SV6 = SV5; SV28 = SV4
//! ```
//!
//! As printed, this code multiplies the PID output by its proportional gain once more when it
//! sets a velocity (`P12604 = SV7 * Absf(SV5)`), and its "two samples previous" error `SV28` is
//! assigned after `SV4 = SV3`, so it holds the current error; with `Kd = 0` (SV9) the latter
//! has no effect. Both are kept. The load PIDs never reset (unlike the final controller's).
//!
//! **Timing.** The printed code has no `DWL`; its reference `30·SIN(360·(SV0−100)/510)` over
//! 1219 iterations, logged in 500-sample arrays every 50 ms (25 s), fits a 10 s period at
//! ≈ 19.6 ms per iteration (a loop period of 0.0196 s, no overrun by default).
//!
//! **Reference.** That reference is the code's own generator, indexed by the sample counter
//! `SV0` (0 for `SV0 ≤ 100`, the sine up to `SV0 = 1120`, then 0 again): `fe_sine`, as the final
//! controller's (`{ offset_deg = 90, amplitude_deg = 30, start_sample = 100, period_samples =
//! 510, cycles = 2 }` in anatomical degrees). A pass that runs long or short moves the
//! reference with the counter, not with the clock, so the loop's varying length (000 Figure
//! 46) shows in the precision across trials. Without `fe_sine` the reference is
//! `fe_setpoint_deg` from the bus. Either way the controller reports the reference each
//! iteration used (`ElbowDutReference`).

use super::elbow_hybrid::{
    check, parse_table, Io, Jog, Readings, ReportValues, SampleSine, FE_SINE_FIELDS, MUSCLES,
};
use crate::DutError;
use hilbench_core::dbc::Dbc;
use hilbench_core::{Controller, ControllerError, DutInfo, Outbox, SimTime, Step, TimedFrame};
use serde::Deserialize;

const BRACHIALIS: usize = 1;
const TRICEPS: usize = 3;

/// Controller parameters (`[dut.params]`); every field optional, every default Appendix A's
/// F/E controller.
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeParams {
    /// F/E displacement Kp. Default 0.175 (SV7).
    pub fe_kp: f64,
    /// F/E displacement Ki. Default 0 (SV8).
    pub fe_ki: f64,
    /// F/E displacement Kd. Default 0 (SV9).
    pub fe_kd: f64,
    /// Triceps reference load, lbf. Default 8 (SV10); Appendix B Tables 1-2 vary it 4..16.
    pub triceps_load_lbf: f64,
    /// Triceps load Kp. Default 0.3 (SV16).
    pub triceps_kp: f64,
    /// Triceps load Ki. Default 0 (SV17).
    pub triceps_ki: f64,
    /// Brachialis minimum load, lbf. Default 1.5 (SV19).
    pub brachialis_min_lbf: f64,
    /// Brachialis load Kp. Default 0.1 (SV25).
    pub brachialis_kp: f64,
    /// Brachialis load Ki. Default 0.0015 (SV26).
    pub brachialis_ki: f64,
    /// Iterations before the code stops every axis. Default 1219 (`While (SV0 < 1220)`).
    pub samples: u32,
    /// Time each iteration takes beyond the loop period, s. Default 0 (no `DWL` in this code).
    pub extra_s: f64,
    /// The code's own F/E reference generator (`SV1`), indexed by the sample counter; `None`
    /// (the default): `fe_setpoint_deg` from the bus.
    pub fe_sine: Option<SampleSine>,
}

impl Default for FeParams {
    fn default() -> Self {
        FeParams {
            fe_kp: 0.175,
            fe_ki: 0.0,
            fe_kd: 0.0,
            triceps_load_lbf: 8.0,
            triceps_kp: 0.3,
            triceps_ki: 0.0,
            brachialis_min_lbf: 1.5,
            brachialis_kp: 0.1,
            brachialis_ki: 0.0015,
            samples: 1219,
            extra_s: 0.0,
            fe_sine: None,
        }
    }
}

impl FeParams {
    /// Parses and checks `[dut.params]`.
    pub fn from_table(table: &toml::Table) -> Result<Self, DutError> {
        let p: FeParams = parse_table(table)?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), DutError> {
        for (f, v) in [
            ("fe_kp", self.fe_kp),
            ("fe_ki", self.fe_ki),
            ("fe_kd", self.fe_kd),
            ("triceps_kp", self.triceps_kp),
            ("triceps_ki", self.triceps_ki),
            ("brachialis_kp", self.brachialis_kp),
            ("brachialis_ki", self.brachialis_ki),
        ] {
            check(f, v, 0.0..=100.0, "0..=100")?;
        }
        check(
            "triceps_load_lbf",
            self.triceps_load_lbf,
            0.0..=50.0,
            "0..=50 lbf",
        )?;
        check(
            "brachialis_min_lbf",
            self.brachialis_min_lbf,
            0.0..=50.0,
            "0..=50 lbf",
        )?;
        check(
            "samples",
            f64::from(self.samples),
            1.0..=1e7,
            "1..=10000000",
        )?;
        check("extra_s", self.extra_s, 0.0..=10.0, "0..=10 s")?;
        if let Some(g) = &self.fe_sine {
            g.validate(FE_SINE_FIELDS)?;
        }
        Ok(())
    }
}

/// Sets a jog's bit from the sign of `u` the way the F/E code does: positive → `fwd_if_pos`
/// direction, negative → the other, zero → both bits cleared.
fn direct(j: &mut Jog, u: f64, fwd_if_pos: bool) {
    if u > 0.0 {
        if fwd_if_pos {
            j.set_fwd()
        } else {
            j.set_back()
        }
    } else if u < 0.0 {
        if fwd_if_pos {
            j.set_back()
        } else {
            j.set_fwd()
        }
    } else {
        j.clear();
    }
}

/// The F/E controller's arithmetic, without I/O.
#[derive(Clone, Debug, PartialEq)]
pub struct FeLaw {
    /// Parameters.
    pub params: FeParams,
    /// SV4: previous F/E error.
    pub e1: f64,
    /// SV28: as the code leaves it (the current error after each iteration).
    pub e2: f64,
    /// SV6 / SV5: the F/E PID output.
    pub u: f64,
    /// SV13: previous triceps load error.
    pub t_e1: f64,
    /// SV15 / SV14: the triceps load PI output.
    pub t_u: f64,
    /// SV22: previous brachialis load error.
    pub b_e1: f64,
    /// SV24 / SV23: the brachialis load PI output.
    pub b_u: f64,
    /// The axes' commands after the last iteration (biceps and pronator teres stay at rest).
    pub jogs: [Jog; 4],
    /// 2 when the brachialis controlled displacement last, 1 when the triceps did.
    pub branch: u8,
}

impl FeLaw {
    /// At rest.
    pub fn new(p: &FeParams) -> Self {
        FeLaw {
            params: *p,
            e1: 0.0,
            e2: 0.0,
            u: 0.0,
            t_e1: 0.0,
            t_u: 0.0,
            b_e1: 0.0,
            b_u: 0.0,
            jogs: [Jog::STOP; 4],
            branch: 0,
        }
    }

    /// One iteration: inclinometer `fe`, brachialis and triceps loads, reference `fe_ref`.
    pub fn iterate(&mut self, fe: f64, brachialis: f64, triceps: f64, fe_ref: f64) {
        let p = self.params;
        let e = fe - fe_ref; // SV3
        self.u += (p.fe_kp + p.fe_ki + p.fe_kd) * e - (p.fe_kp + 2.0 * p.fe_kd) * self.e1
            + p.fe_kd * self.e2; // SV5
        if brachialis >= p.brachialis_min_lbf {
            self.branch = 2;
            direct(&mut self.jogs[BRACHIALIS], self.u, true); // 828 / 829
            self.jogs[BRACHIALIS].velocity = p.fe_kp * self.u.abs();
            let et = triceps - p.triceps_load_lbf; // SV12
            self.t_u += (p.triceps_kp + p.triceps_ki) * et - p.triceps_kp * self.t_e1; // SV14
            direct(&mut self.jogs[TRICEPS], self.t_u, true); // 892 / 893
            self.jogs[TRICEPS].velocity = p.triceps_kp * self.t_u.abs();
            self.t_e1 = et;
        } else {
            self.branch = 1;
            direct(&mut self.jogs[TRICEPS], self.u, false); // 893 / 892
            self.jogs[TRICEPS].velocity = p.fe_kp * self.u.abs();
            let eb = brachialis - p.brachialis_min_lbf; // SV21
            self.b_u += (p.brachialis_kp + p.brachialis_ki) * eb - p.brachialis_kp * self.b_e1;
            direct(&mut self.jogs[BRACHIALIS], self.b_u, true); // 828 / 829
            self.jogs[BRACHIALIS].velocity = p.brachialis_kp * self.b_u.abs();
            self.b_e1 = eb;
        }
        // SV4 = SV3; SV6 = SV5; SV28 = SV4.
        self.e1 = e;
        self.e2 = self.e1;
    }
}

/// The 000 F/E controller as a controller under test, speaking the elbow DBC. It needs the
/// `ElbowSetpoint` F/E reference; the P/S reference and angle are read but unused.
#[derive(Clone, Debug)]
pub struct ElbowFe {
    law: FeLaw,
    io: Io,
    readings: Readings,
    done: u32,
    last_error: f64,
    /// The F/E reference of the last iteration.
    last_reference: Option<f64>,
}

impl ElbowFe {
    /// A controller speaking `dbc`.
    pub fn new(dbc: &Dbc, params: &FeParams) -> Result<Self, DutError> {
        params.validate()?;
        Ok(ElbowFe {
            law: FeLaw::new(params),
            io: Io::new(dbc, "elbow F/E")?,
            readings: Readings::default(),
            done: 0,
            last_error: 0.0,
            last_reference: None,
        })
    }

    /// The control law's state.
    pub fn law(&self) -> &FeLaw {
        &self.law
    }
}

impl Controller for ElbowFe {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "elbow-fe (000 Appendix A F/E controller, reference)".into(),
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
        let r = self.readings;
        // SV1: the code's generator at this iteration's SV0 (= iterations done + 1), else the
        // bus's reference.
        let fe_ref = match &self.law.params.fe_sine {
            Some(g) => Some(g.at(self.done + 1)),
            None => r.fe_ref,
        };
        if self.done >= self.law.params.samples {
            self.law.jogs = [Jog::STOP; MUSCLES.len()];
        } else if let (Some(fe), Some(br), Some(t), Some(fe_ref)) =
            (r.fe, r.load[BRACHIALIS], r.load[TRICEPS], fe_ref)
        {
            self.law.iterate(fe, br, t, fe_ref);
            self.done += 1;
            self.last_error = fe - fe_ref;
            self.last_reference = Some(fe_ref);
            overrun = SimTime::from_secs_f64(self.law.params.extra_s).unwrap_or(SimTime::ZERO);
        }
        let report = ReportValues {
            branch: self.law.branch,
            fe_error: self.last_error,
            biceps_ref: 0.0,
            pt_ref: 0.0,
        };
        self.io.write(now, &self.law.jogs, report, tx)?;
        if let Some(fe_ref) = self.last_reference {
            // This code has no P/S reference: the report carries the bus's
            // `ps_setpoint_deg`, or 0 without one.
            self.io
                .write_reference([fe_ref, r.ps_ref.unwrap_or(0.0)], tx)?;
        }
        Ok(Step { overrun })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elbow_hybrid::tests::step_reporting;

    #[test]
    fn brachialis_displacement_with_the_doubled_gain() {
        let mut l = FeLaw::new(&FeParams::default());
        // Arm 4° above its reference (flexed too far): u = 0.175·4 = 0.7; the brachialis pays
        // out at Kp·|u| = 0.1225 in/s.
        l.iterate(94.0, 10.0, 8.0, 90.0);
        assert_eq!(l.branch, 2);
        assert!(l.jogs[BRACHIALIS].fwd);
        assert!((l.jogs[BRACHIALIS].velocity - 0.175 * 0.7).abs() < 1e-12);
        // Triceps at its reference: zero output clears both bits.
        assert!(!l.jogs[TRICEPS].fwd && !l.jogs[TRICEPS].back);
        // A second sample at the same error: P-only velocity form holds u.
        l.iterate(94.0, 10.0, 8.0, 90.0);
        assert!((l.u - 0.7).abs() < 1e-12);
    }

    #[test]
    fn slack_brachialis_hands_displacement_to_the_triceps() {
        let mut l = FeLaw::new(&FeParams::default());
        l.iterate(94.0, 1.0, 8.0, 90.0);
        assert_eq!(l.branch, 1);
        assert!(l.jogs[TRICEPS].back, "triceps pulls the arm down");
        assert!((l.jogs[TRICEPS].velocity - 0.175 * 0.7).abs() < 1e-12);
        // Brachialis 0.5 lbf under its minimum: (0.1 + 0.0015)·(−0.5) < 0 → wind in.
        assert!(l.jogs[BRACHIALIS].back);
        assert!((l.jogs[BRACHIALIS].velocity - 0.1 * 0.1015 * 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_reference_is_the_codes_generator_or_the_bus_and_is_reported() {
        let dbc = Dbc::parse(include_str!("../../scenarios/elbow/elbow.dbc")).expect("dbc");
        // From the bus: reported as received; the P/S reference is the bus's too.
        let mut bus = ElbowFe::new(&dbc, &FeParams::default()).expect("controller");
        assert_eq!(
            step_reporting(&mut bus, &dbc, 1, [100.0, -90.0]),
            Some([100.0, -90.0])
        );
        // Appendix A's F/E code: SV1 = 30*SIN(360*(SV0-100)/510) for 100 < SV0 <= 1120, else
        // 0 (about 90 deg), with SV0 = 1 at the first iteration, whatever the bus says.
        let p = FeParams {
            fe_sine: Some(SampleSine {
                offset_deg: 90.0,
                amplitude_deg: 30.0,
                phase_deg: 0.0,
                start_sample: 100,
                period_samples: 510,
                cycles: 2,
            }),
            ..FeParams::default()
        };
        let mut own = ElbowFe::new(&dbc, &p).expect("controller");
        for sv0 in 1..=1219_u32 {
            let got =
                step_reporting(&mut own, &dbc, u64::from(sv0), [10.0, -90.0]).expect("reported");
            let sv1 = if sv0 > 100 && sv0 <= 1120 {
                30.0 * (360.0 * (f64::from(sv0) - 100.0) / 510.0)
                    .to_radians()
                    .sin()
            } else {
                0.0
            };
            // The report's resolution is 0.01 deg.
            assert!((got[0] - (90.0 + sv1)).abs() <= 0.006, "SV0 {sv0}: {got:?}");
        }
        assert_eq!(
            own.law().e1,
            0.0,
            "the last iteration tracked SV1 = 0 at 90 deg"
        );
    }

    #[test]
    fn params_table_is_checked() {
        let t: toml::Table = toml::from_str("samples = 0").expect("toml");
        let e = FeParams::from_table(&t).expect_err("zero samples");
        assert!(e.to_string().contains("dut.params.samples"), "{e}");
        let t: toml::Table = toml::from_str("triceps_load_lbf = 4.0").expect("toml");
        assert_eq!(
            FeParams::from_table(&t).expect("valid").triceps_load_lbf,
            4.0
        );
        let t: toml::Table = toml::from_str(
            "fe_sine = { offset_deg = 90.0, amplitude_deg = 30.0, start_sample = 100, \
             period_samples = 0, cycles = 2 }",
        )
        .expect("toml");
        let e = FeParams::from_table(&t).expect_err("zero period");
        assert!(
            e.to_string().contains("dut.params.fe_sine.period_samples"),
            "{e}"
        );
    }
}
