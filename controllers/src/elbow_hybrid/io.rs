//! The controller's CAN side: reading the rig's frames and writing the jogs and reports.

use super::*;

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
        tx: &mut Outbox,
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
        tx: &mut Outbox,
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
