//! Unit tests of the CPM motion controller.

use super::*;

fn gains(kp: f64, ki: f64, kd: f64, kv: f64) -> NiGains {
    NiGains {
        kp,
        ki,
        il: 32767.0,
        kd,
        td: 2.0,
        kv,
        vff: 0.0,
        aff: 0.0,
    }
}

#[test]
fn proportional_term_is_dac_lsb_per_count() {
    let mut pid = NiPid::new(gains(814.0, 0.0, 0.0, 0.0));
    assert_eq!(pid.update(10.0, 0.0), 8140.0);
    // Clamped to the 16-bit DAC.
    assert_eq!(pid.update(100.0, 0.0), 32767.0);
    assert_eq!(pid.update(-100.0, 0.0), -32767.0);
    assert!((8140.0 * VOLTS_PER_LSB - 2.484).abs() < 1e-3);
}

#[test]
fn integral_sums_the_error_and_divides_by_256() {
    let mut pid = NiPid::new(gains(0.0, 256.0, 0.0, 0.0));
    // Σe after n samples of e = 3 is 3n; I = Ki·Σ/256 = 3n.
    for n in 1..=10 {
        assert_eq!(pid.update(3.0, 0.0), 3.0 * f64::from(n));
    }
    // Ilim bounds Σ/256: with Ilim = 2 the term saturates at Ki·2 = 512.
    let mut pid = NiPid::new(NiGains {
        il: 2.0,
        ..gains(0.0, 256.0, 0.0, 0.0)
    });
    for _ in 0..1000 {
        pid.update(3.0, 0.0);
    }
    assert_eq!(pid.update(3.0, 0.0), 512.0);
    assert_eq!(pid.integral_sum(), 512.0);
}

#[test]
fn derivative_and_velocity_are_taken_every_td_samples_and_held() {
    // Kd = 10, Td = 2: D is recomputed on samples 0, 2, 4 … from the error change over Td.
    let mut pid = NiPid::new(gains(0.0, 0.0, 10.0, 0.0));
    let outs: Vec<f64> = [1.0, 2.0, 3.0, 4.0, 5.0]
        .iter()
        .map(|&e| pid.update(e, 0.0))
        .collect();
    assert_eq!(outs, [10.0, 10.0, 20.0, 20.0, 20.0]);
    // Kv opposes the encoder's motion: x rising 1 count per sample moves 2 counts per Td,
    // so from sample 2 on the term is −Kv·2 (no error: the trajectory follows the encoder).
    let mut pid = NiPid::new(gains(0.0, 0.0, 0.0, 5.0));
    pid.reset_at(0.0);
    let outs: Vec<f64> = (0..5)
        .map(|x| pid.update(f64::from(x), f64::from(x)))
        .collect();
    assert_eq!(outs, [0.0, 0.0, -10.0, -10.0, -10.0]);
}

#[test]
fn rezero_keeps_the_loop_output() {
    let g = gains(100.0, 50.0, 300.0, 200.0);
    let (mut a, mut b) = (NiPid::new(g), NiPid::new(g));
    for k in 0..20 {
        let (r, x) = (f64::from(k) * 3.0, f64::from(k) * 2.9);
        a.update(r, x);
        b.update(r, x);
    }
    b.rezero(12_345.0);
    for k in 20..40 {
        let (r, x) = (f64::from(k) * 3.0, f64::from(k) * 2.9);
        let (ya, yb) = (a.update(r, x), b.update(r - 12_345.0, x - 12_345.0));
        assert!((ya - yb).abs() < 1e-6, "{ya} vs {yb}");
    }
}

/// The report after the encoder jumps `jump` counts away from where an idle loop holds it
/// (following error +`jump`): following error, state, fault and trip bit.
fn report_after_a_jump(jump: f64) -> (f64, f64, f64, f64) {
    let dbc = Dbc::parse(include_str!("../../../scenarios/cpm/cpm.dbc")).expect("cpm.dbc");
    let g = gains(800.0, 400.0, 2500.0, 500.0);
    let mut c = CpmMotion::new(&dbc, &MotionParams::default(), &g).expect("controller");
    let fb = dbc.message(CpmMotion::FEEDBACK).expect("feedback").clone();
    let rep = dbc.message(CpmMotion::REPORT).expect("report").clone();
    let at = |t: SimTime, counts: f64| TimedFrame {
        t,
        frame: fb.encode(&[counts, 0.0, 0.0]).expect("feedback encodes"),
    };
    let mut tx = Outbox::new();
    c.step(SimTime::ZERO, &[at(SimTime::ZERO, 0.0)], &mut tx)
        .expect("step");
    tx.clear();
    let t = SimTime::from_millis(10);
    c.step(t, &[at(t, -jump)], &mut tx).expect("step");
    let f = tx.frames().find(|f| f.id() == rep.id).expect("a report");
    let mut v = vec![0.0; rep.signals.len()];
    rep.decode(f, &mut v).expect("report decodes");
    let get = |name: &str| v[rep.signal_index(name).expect(name)];
    (
        get("report_following_error_counts"),
        get("report_state"),
        get("report_fault_code"),
        get("report_following_error_trip"),
    )
}

/// Section 4.1.1's trip, of either sign: the report names the trip and carries the error at
/// it, not a value clamped to the limit (a positive trip used to read exactly +32767, the
/// limit itself, and pass a `|e| <= 32767` check).
#[test]
fn a_following_error_trip_of_either_sign_is_reported_as_a_trip_with_its_error() {
    for jump in [32_768.0, 40_000.0, -32_768.0, -40_000.0] {
        let (e, st, f, trip) = report_after_a_jump(jump);
        assert_eq!(e, jump, "the error at the trip, unclamped");
        assert_eq!(st, f64::from(state::TRIPPED), "{jump}");
        assert_eq!(f, f64::from(fault::FOLLOWING_ERROR), "{jump}");
        assert_eq!(trip, 1.0, "{jump}");
    }
    // At the limit (|e| = 32,767, not beyond it) the loop runs on: no trip.
    for jump in [32_767.0, -32_767.0] {
        let (e, st, f, trip) = report_after_a_jump(jump);
        assert_eq!((e, st, f, trip), (jump, f64::from(state::IDLE), 0.0, 0.0));
    }
}

#[test]
fn gains_must_be_ni_integers_in_range() {
    let t: toml::Table = toml::from_str("kp = 814\nkd = 4477\nki = 8605\nkv = 2907").expect("toml");
    let g = NiGains::from_table(&t, "dut.gains[0]").expect("table 5");
    assert_eq!((g.td, g.il), (2.0, 32767.0));
    for (text, field) in [
        ("kp = 40000", "kp"),
        ("kp = 1\nki = 0.5", "ki"),
        ("kp = 1\ntd = 64", "td"),
        ("kp = nan", "kp"),
    ] {
        let t: toml::Table = toml::from_str(text).expect("toml");
        let e = NiGains::from_table(&t, "dut.gains[2]").expect_err(text);
        assert!(
            e.to_string().contains(&format!("dut.gains[2].{field}")),
            "{e}"
        );
    }
    let t: toml::Table = toml::from_str("kp = 1\nkf = 2").expect("toml");
    let e = NiGains::from_table(&t, "dut.gains[0]").expect_err("unknown");
    assert!(e.to_string().contains("kf"), "{e}");
}

#[test]
fn params_are_checked() {
    let t: toml::Table = toml::from_str("pid_period_s = 0.01").expect("toml");
    let e = MotionParams::from_table(&t).expect_err("too slow");
    assert!(
        e.to_string().contains("pid_period_s") && e.to_string().contains("5e-3"),
        "{e}"
    );
    let t: toml::Table =
        toml::from_str("pot_filter = \"bessel\"\npot_filter_cutoff_hz = 600.0").expect("toml");
    let e = MotionParams::from_table(&t).expect_err("over Nyquist");
    assert!(e.to_string().contains("Nyquist"), "{e}");
    for text in ["test_move_in = 30.0", "test_move_speed_in_s = 0.0"] {
        let t: toml::Table = toml::from_str(text).expect("toml");
        let e = MotionParams::from_table(&t).expect_err(text);
        assert!(e.to_string().contains("section 4.1.1"), "{e}");
    }
    let t: toml::Table = toml::from_str("motion = \"test_move\"").expect("toml");
    let p = MotionParams::from_table(&t).expect("valid");
    assert_eq!(
        (p.motion, p.test_move_in, p.test_move_speed_in_s),
        (MotionMode::TestMove, 1.0, 0.04)
    );
    let t: toml::Table = toml::from_str("pot_filter = \"inverse_chebyshev\"").expect("toml");
    let p = MotionParams::from_table(&t).expect("valid");
    assert_eq!(p.pot_filter, PotFilterKind::InverseChebyshev);
    assert_eq!(p.counts_per_in(), 10_000.0);
}

#[test]
fn knee_table_passes_through_appendix_a() {
    let t = KneeTable::appendix_a();
    for (i, s) in KneeTable::SLIDER_IN.iter().enumerate() {
        let deg = 15.0 * i as f64;
        assert!((t.knee(*s).0 - deg).abs() < 1e-9);
        assert!((t.slider(deg) - s).abs() < 1e-9);
        assert!(t.knee(*s).1 < 0.0);
    }
}

#[test]
fn pvt_contour_turns_the_knee_at_constant_angular_velocity() {
    let (table, p) = (KneeTable::appendix_a(), MotionParams::default());
    let speed = 750.0 / 60.0;
    let pvt = Pvt::knee_move(
        120.0,
        0.0,
        speed,
        p.knee_accel_deg_s2,
        p.pvt_interval_s,
        |d| CpmMotion::counts_of(&table, &p, d),
    );
    // 120° at 12.5 °/s plus one ramp time (speed/accel).
    let expected = 120.0 / speed + speed / p.knee_accel_deg_s2;
    assert!((pvt.duration() - expected).abs() < p.pvt_interval_s + 1e-9);
    assert_eq!(pvt.direction(), 1.0, "extension is forward");
    // In the cruise, the knee angle of the interpolated counts moves 12.5 °/s.
    let s_zero = KneeTable::SLIDER_IN[8] - p.home_offset_in;
    let knee_at = |t: f64| table.knee(s_zero + pvt.at(t).0 / p.counts_per_in()).0;
    let mut t = 0.5;
    while t < pvt.duration() - 0.5 {
        let w = (knee_at(t + 0.001) - knee_at(t)) / 0.001;
        assert!((w + speed).abs() < 0.01 * speed, "at {t}: {w} °/s");
        t += 0.0371;
    }
    // The ends are the angles asked for.
    assert!((knee_at(0.0) - 120.0).abs() < 1e-6 && knee_at(pvt.duration()).abs() < 1e-6);
}
