//! Unit tests of the hybrid controller.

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

/// One step of `c` (either of 000's controllers) with every input on the bus, the setpoint at
/// `setpoint`; the reported references, if sent.
pub(crate) fn step_reporting(
    c: &mut dyn Controller,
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
    let mut tx = Outbox::new();
    c.step(SimTime::from_millis(67 * k), &rx, &mut tx)
        .expect("steps");
    let m = dbc.message("ElbowDutReference").expect("in the DBC");
    let reported = tx.frames().find(|f| f.id() == m.id).map(|f| {
        let mut out = [0.0; 2];
        m.decode(f, &mut out).expect("decodes");
        out
    });
    reported
}

#[test]
fn the_reference_tracked_is_the_generators_or_the_bus_and_is_reported() {
    let dbc = Dbc::parse(include_str!("../../../scenarios/elbow/elbow.dbc")).expect("dbc");
    // From the bus: reported as received, from the first iteration on.
    let mut bus = ElbowHybrid::new(&dbc, &HybridParams::default()).expect("controller");
    let mut none_yet = Outbox::new();
    bus.step(SimTime::ZERO, &[], &mut none_yet).expect("steps");
    let m = dbc.message("ElbowDutReference").expect("in the DBC");
    assert!(
        none_yet.frames().all(|f| f.id() != m.id),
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
