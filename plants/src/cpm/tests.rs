//! Physical checks of the CPM plant: the drive's limits, the linkage, the loads, the sensors, and
//! invariants as properties.

use super::*;
use proptest::prelude::*;

fn params(cond: u8) -> CpmParams {
    CpmParams {
        loading_condition: cond,
        ..CpmParams::default()
    }
}

fn quiet(cond: u8) -> CpmParams {
    CpmParams {
        noise_scale: 0.0,
        ..params(cond)
    }
}

/// Runs `secs` with drive command `v` (enabled); returns the time at the end.
fn run(p: &mut Cpm, from: SimTime, secs: f64, v: f64) -> SimTime {
    let steps = (secs / p.dt_s).round() as u64;
    let mut t = from;
    p.command(t, IN_DRIVE_COMMAND_V, v);
    for _ in 0..steps {
        t += p.step_period();
        p.step(t);
    }
    t
}

#[test]
fn current_follows_the_demand_through_the_current_loop() {
    // At stall against the reverse hard stop, one step from zero current gives the exact
    // first-order response of the drive's current loop.
    let pr = CpmParams {
        knee0_deg: 120.0,
        ..quiet(2)
    };
    let mut p = Cpm::new(&pr, 1).expect("valid");
    p.command(SimTime::ZERO, IN_DRIVE_COMMAND_V, 2.0);
    p.step(p.step_period());
    let expected = 2.0 * (1.0 - (-pr.step_s / pr.current_loop_tau_s).exp());
    assert!((p.probe(probe::MOTOR_CURRENT_A) - expected).abs() < 1e-12);
    assert_eq!(p.probe(probe::DRIVE_DEMAND_A), 2.0);
}

#[test]
fn drive_clips_at_10_a_and_folds_back_to_5_a_after_2_7_s() {
    // Pressed against the reverse hard stop (0.3 in behind 120°), the motor stalls and its
    // current is the drive's.
    let pr = CpmParams {
        knee0_deg: 120.0,
        ..quiet(2)
    };
    let mut p = Cpm::new(&pr, 1).expect("valid");
    let t = run(&mut p, SimTime::ZERO, 1.0, -9.99);
    assert!((p.probe(probe::MOTOR_CURRENT_A) + 9.99).abs() < 1e-6);
    assert_eq!(p.probe(probe::SLIDER_IN), p.hard_stops_in().1);
    // 12 V of command is clipped to the 10 A peak (the command itself is clipped to ±10 V).
    let t = run(&mut p, t, 1.0, -12.0);
    assert!((p.probe(probe::MOTOR_CURRENT_A) + 10.0).abs() < 1e-6);
    assert_eq!(p.probe(probe::DRIVE_LIMITED), 0.0);
    // The timer started with the first step: 2.7 s of demand above 5 A fold the drive back.
    let t = run(&mut p, t, 0.69, -12.0);
    assert_eq!(p.probe(probe::DRIVE_LIMITED), 0.0, "at {t}");
    let t = run(&mut p, t, 0.02, -12.0);
    assert_eq!(p.probe(probe::DRIVE_LIMITED), 1.0, "at {t}");
    assert_eq!(p.probe(probe::MOTOR_CURRENT_A), -5.0);
    let mut events = Vec::new();
    p.drain_events(&mut events);
    let kinds: Vec<_> = events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds.iter().filter(|k| **k == "current_limit").count(),
        1,
        "{events:?}"
    );
    assert!(kinds.contains(&"hard_stop") && kinds.contains(&"limit_switch"));
    // A demand within the continuous limit runs the timer down at the same rate: 2.7 s later the
    // full peak is available again.
    let t = run(&mut p, t, 2.6, -4.0);
    assert_eq!(p.probe(probe::DRIVE_LIMITED), 1.0);
    let t = run(&mut p, t, 0.2, -4.0);
    assert_eq!(p.probe(probe::DRIVE_LIMITED), 0.0);
    run(&mut p, t, 0.5, -8.0);
    assert!((p.probe(probe::MOTOR_CURRENT_A) + 8.0).abs() < 1e-6);
}

#[test]
fn the_bus_voltage_bounds_the_current_against_back_emf() {
    // The bare motor (condition 1) at a full 10 A demand accelerates until the 24 V bus can no
    // longer push current against the back-EMF: the speed settles where the current just
    // balances friction, near V_bus / K_E (8700 rpm).
    let pr = quiet(1);
    let mut p = Cpm::new(&pr, 1).expect("valid");
    run(&mut p, SimTime::ZERO, 1.5, 10.0);
    let rpm = p.probe(probe::MOTOR_SPEED_RPM);
    let top = pr.bus_voltage_v / pr.ke_v_s_per_rad() * 60.0 / TAU;
    assert!(rpm < top && rpm > 0.95 * top, "{rpm} vs {top}");
    let i = p.probe(probe::MOTOR_CURRENT_A);
    assert!(i > 0.0 && i < 1.0, "{i}");
}

#[test]
fn knee_and_slider_follow_appendix_a() {
    for (deg, s) in TABLE_KNEE_DEG.iter().zip(TABLE_SLIDER_IN) {
        let p = Cpm::new(
            &CpmParams {
                knee0_deg: *deg,
                ..quiet(5)
            },
            1,
        )
        .expect("valid");
        assert!((p.probe(probe::KNEE_DEG) - deg).abs() < 1e-9);
        assert!((p.probe(probe::SLIDER_IN) - s).abs() < 1e-9);
    }
}

#[test]
fn encoder_counts_2000_per_revolution_10000_per_inch() {
    // Condition 1 has no coupler: the (virtual) slider is exactly lead × turns.
    let mut p = Cpm::new(&quiet(1), 1).expect("valid");
    let s0 = p.probe(probe::SLIDER_IN);
    let t = run(&mut p, SimTime::ZERO, 0.05, 3.0);
    run(&mut p, t, 0.5, 0.0);
    let counts = p.sample(t, OUT_ENCODER);
    let inches = p.probe(probe::SLIDER_IN) - s0;
    assert!(counts > 1000.0, "{counts}");
    assert!(
        (counts - 10_000.0 * inches).abs() <= 1.0,
        "{counts} vs {inches} in"
    );
}

#[test]
fn gravity_lets_the_leg_down_toward_extension_with_the_drive_off() {
    let mut p = Cpm::new(&quiet(5), 1).expect("valid");
    p.command(SimTime::ZERO, IN_DRIVE_ENABLE, 0.0);
    let t = run(&mut p, SimTime::ZERO, 3.0, 0.0);
    // It falls past 0° into the forward hard stop and rests there.
    assert_eq!(p.probe(probe::SLIDER_IN), p.hard_stops_in().0);
    assert_eq!(p.probe(probe::KNEE_VELOCITY_DEG_S), 0.0);
    assert!(p.probe(probe::KNEE_DEG) < 0.0);
    assert_eq!(p.sample(t, OUT_LIMIT_FWD), 1.0);
    assert_eq!(p.sample(t, OUT_LIMIT_REV), 0.0);
    let mut events = Vec::new();
    p.drain_events(&mut events);
    let kinds: Vec<_> = events.iter().map(|e| e.kind).collect();
    // The switch first, then the stop; the rotor, still spinning at about 6000 rpm, winds the
    // coupler and bounces the slider off the stop once or twice (each bounce clear of the stop
    // is a new contact and a new event).
    assert_eq!(kinds[0], "limit_switch", "{events:?}");
    assert!(kinds.len() >= 2 && kinds.len() <= 4, "{events:?}");
    assert!(kinds[1..].iter().all(|k| *k == "hard_stop"), "{events:?}");
    // The slider alone (condition 2) has no weight along its axis: friction holds it.
    let mut p = Cpm::new(&quiet(2), 1).expect("valid");
    let s0 = p.probe(probe::SLIDER_IN);
    p.command(SimTime::ZERO, IN_DRIVE_ENABLE, 0.0);
    run(&mut p, SimTime::ZERO, 1.0, 0.0);
    assert_eq!(p.probe(probe::SLIDER_IN), s0);
    // The hanging mass (condition 3) pulls it forward against the slider's friction plus the
    // motor's, reduced to the slider (10 N + 8.47e-3 N·m / 8.09e-4 m = 20.5 N): the thesis's
    // 2 kg (19.6 N) stays put, 3 kg (29.4 N) runs forward.
    let pr = quiet(3);
    let hold = pr.slider_friction_n + pr.motor_friction_oz_in * NM_PER_OZ_IN / pr.lead_m_per_rad();
    assert!(pr.hanging_mass_kg * G < hold && 1.5 * pr.hanging_mass_kg * G > hold);
    for (scale, moves) in [(1.0, false), (1.5, true)] {
        let mut p = Cpm::new(
            &CpmParams {
                load_scale: scale,
                ..pr
            },
            1,
        )
        .expect("valid");
        p.command(SimTime::ZERO, IN_DRIVE_ENABLE, 0.0);
        run(&mut p, SimTime::ZERO, 1.0, 0.0);
        assert_eq!(
            p.probe(probe::SLIDER_IN) > s0 + 0.1,
            moves,
            "load_scale {scale}"
        );
    }
}

#[test]
fn holding_the_leg_needs_the_gravity_torque_through_the_linkage() {
    // Static balance at 30°: K_T·i = ½·P·cos(θ/2)·|dθ/dφ| ± friction (motor + slider).
    let pr = CpmParams {
        knee0_deg: 30.0,
        ..quiet(5)
    };
    let p = Cpm::new(&pr, 1).expect("valid");
    let loads = pr.loads();
    let mut hint = 0;
    let pt = p.linkage().eval(p.probe(probe::SLIDER_IN), &mut hint);
    let dth = pt.deg_per_in.to_radians() * pr.lead_in_per_rev / TAU;
    let torque = 0.5 * loads.potential_nm * (15f64).to_radians().cos() * dth.abs();
    let fric = pr.motor_friction_oz_in * NM_PER_OZ_IN + pr.slider_friction_n * pr.lead_m_per_rad();
    // Reverse (flexing) current holds the leg against its weight.
    let i_mid = -torque / pr.kt_nm_per_a();
    let i_band = fric / pr.kt_nm_per_a();
    // Settle at the balance current, then step within and beyond the friction band (a step of
    // x·band can overshoot the coupler's torque to 2x·band, so "within" is under half of it).
    for (x, moves) in [(0.4, false), (-0.4, false), (1.3, true), (-1.3, true)] {
        let mut p = Cpm::new(&pr, 1).expect("valid");
        let t = run(&mut p, SimTime::ZERO, 0.5, i_mid / pr.drive_gain_a_per_v);
        let s0 = p.probe(probe::SLIDER_IN);
        run(&mut p, t, 0.5, (i_mid + x * i_band) / pr.drive_gain_a_per_v);
        let moved = (p.probe(probe::SLIDER_IN) - s0).abs();
        assert_eq!(moved > 1e-3, moves, "{x} band: moved {moved} in");
        if !moves {
            assert!(moved < 1e-5, "{x} band: moved {moved} in");
        }
    }
}

#[test]
fn limit_switches_close_just_past_the_table_ends() {
    let pr = quiet(1);
    let mut p = Cpm::new(
        &CpmParams {
            knee0_deg: 0.0,
            ..pr
        },
        1,
    )
    .expect("valid");
    // At exactly 0° neither switch is pressed.
    assert_eq!(p.sample(SimTime::ZERO, OUT_LIMIT_FWD), 0.0);
    let (fwd, rev) = p.switch_positions_in();
    assert!((fwd - 29.581).abs() < 1e-9 && (rev - 11.279).abs() < 1e-9);
    let mut t = SimTime::ZERO;
    p.command(t, IN_DRIVE_COMMAND_V, 0.5);
    while p.probe(probe::SLIDER_IN) < fwd {
        t += p.step_period();
        p.step(t);
        assert_eq!(
            p.sample(t, OUT_LIMIT_FWD),
            f64::from(u8::from(p.probe(probe::SLIDER_IN) >= fwd))
        );
    }
    assert_eq!(p.sample(t, OUT_LIMIT_FWD), 1.0);
    let mut events = Vec::new();
    p.drain_events(&mut events);
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].kind, "limit_switch");
    // The knee of the condition-1 virtual slider is clamped at the hard stops' angles.
    run(&mut p, t, 2.0, 3.0);
    let lim = p.linkage().knee_deg(p.hard_stops_in().0);
    assert!((p.probe(probe::KNEE_DEG) - lim).abs() < 1e-9);
}

#[test]
fn quiet_potentiometer_reads_within_its_accuracy_and_adc_step() {
    for deg in [0.0, 17.0, 45.0, 90.0, 120.0] {
        let pr = CpmParams {
            knee0_deg: deg,
            ..quiet(5)
        };
        let mut p = Cpm::new(&pr, 11).expect("valid");
        p.sample(SimTime::ZERO, OUT_POT_ADC);
        let read = p.probe(probe::POT_SENSOR_DEG);
        let lsb = 340.0 / 4096.0;
        assert!(
            (read - deg).abs() <= pr.pot_accuracy_deg + lsb,
            "{deg}: {read}"
        );
    }
}

#[test]
fn hum_is_at_100_hz_and_the_stop_error_grows_at_rest() {
    let pr = CpmParams {
        pot_accuracy_deg: 0.0,
        pot_noise_sd_deg: 0.0,
        stop_error_deg: 0.0,
        ..params(5)
    };
    let mut p = Cpm::new(&pr, 5).expect("valid");
    // One second at 1 kHz: the 100 Hz component carries the hum's amplitude, 60 Hz nothing.
    let ys: Vec<f64> = (0..1000u64)
        .map(|k| {
            p.sample(SimTime::from_millis(k), OUT_POT_ADC);
            p.probe(probe::POT_SENSOR_DEG)
        })
        .collect();
    let amp = |f: f64| {
        let (mut c, mut s) = (0.0, 0.0);
        for (k, y) in ys.iter().enumerate() {
            let w = TAU * f * k as f64 / 1000.0;
            c += y * w.cos();
            s += y * w.sin();
        }
        2.0 * c.hypot(s) / ys.len() as f64
    };
    assert!(
        (amp(100.0) - pr.hum_amplitude_deg).abs() < 0.1,
        "{}",
        amp(100.0)
    );
    assert!(amp(60.0) < 0.1);
    // The stop-and-go error: still for 6 s, the reading drifts to its static offset with the
    // stop time constant; noise_scale scales it.
    let pr = CpmParams {
        pot_accuracy_deg: 0.0,
        pot_noise_sd_deg: 0.0,
        hum_amplitude_deg: 0.0,
        ..params(5)
    };
    let mut p = Cpm::new(&pr, 5).expect("valid");
    let first = p.sample(SimTime::from_millis(1), OUT_POT_ADC);
    let _ = first;
    let r0 = p.probe(probe::POT_SENSOR_DEG);
    let mut last = r0;
    for k in 2..6000u64 {
        p.sample(SimTime::from_millis(k), OUT_POT_ADC);
        last = p.probe(probe::POT_SENSOR_DEG);
    }
    let offset = last - p.probe(probe::KNEE_DEG);
    assert!(offset.abs() <= pr.stop_error_deg + 0.1, "{offset}");
    assert!(
        (r0 - p.probe(probe::KNEE_DEG)).abs() < 0.2,
        "starts on the fit: {r0}"
    );
}

#[test]
fn safe_stop_cuts_the_current_for_good() {
    let mut p = Cpm::new(&quiet(2), 1).expect("valid");
    let t = run(&mut p, SimTime::ZERO, 0.1, 3.0);
    assert!(p.probe(probe::MOTOR_CURRENT_A) > 2.0);
    p.safe_stop(t);
    let t = run(&mut p, t, 0.001, 3.0);
    p.command(t, IN_DRIVE_ENABLE, 1.0);
    run(&mut p, t, 0.5, 5.0);
    assert_eq!(p.probe(probe::MOTOR_CURRENT_A), 0.0);
    assert_eq!(p.probe(probe::MOTOR_SPEED_RPM), 0.0, "coasted to rest");
}

#[test]
fn same_seed_same_bits() {
    let run_once = |seed: u64| {
        let mut p = Cpm::new(&params(5), seed).expect("valid");
        let mut out = Vec::new();
        let mut t = SimTime::ZERO;
        for k in 0..40_000u64 {
            if k % 4 == 0 {
                let v = -3.0 + 4.0 * ((k as f64) * 2e-4).sin();
                p.command(t, IN_DRIVE_COMMAND_V, v);
                out.push(p.sample(t, OUT_ENCODER).to_bits());
            }
            if k % 16 == 0 {
                out.push(p.sample(t, OUT_POT_ADC).to_bits());
            }
            t += p.step_period();
            p.step(t);
            out.push(p.probe(probe::KNEE_DEG).to_bits());
            out.push(p.probe(probe::MOTOR_CURRENT_A).to_bits());
        }
        out
    };
    assert_eq!(run_once(77), run_once(77));
    assert_ne!(run_once(77), run_once(78), "another seed, other pot noise");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Whatever the commands (NaN included, the drive toggled), the knee stays within the
    /// linkage's range between the hard stops, the current never exceeds the 10 A peak, and it
    /// exceeds the 5 A continuous limit for at most 2.7 s at a stretch.
    #[test]
    fn knee_in_range_and_current_within_the_drive_limits(
        cond in 1u8..=5,
        knee0 in 0.0..120.0f64,
        cmds in proptest::collection::vec(
            (prop_oneof![-10.0..10.0f64, Just(f64::NAN), Just(10.0), Just(-10.0)], 0.0..1.0f64),
            1..12,
        ),
    ) {
        let pr = CpmParams { loading_condition: cond, knee0_deg: knee0, ..CpmParams::default() };
        let mut p = Cpm::new(&pr, 3).expect("valid");
        let l = p.linkage().clone();
        let (fwd, rev) = p.hard_stops_in();
        let (lo, hi) = (l.knee_deg(fwd), l.knee_deg(rev));
        let mut t = SimTime::ZERO;
        let mut over = 0.0f64;
        for (v, en) in cmds {
            p.command(t, IN_DRIVE_COMMAND_V, v);
            p.command(t, IN_DRIVE_ENABLE, if en < 0.9 { 1.0 } else { 0.0 });
            for _ in 0..8000 {
                t += p.step_period();
                p.step(t);
                let k = p.probe(probe::KNEE_DEG);
                prop_assert!((lo - 1e-9..=hi + 1e-9).contains(&k), "knee {k} outside {lo}..{hi}");
                let i = p.probe(probe::MOTOR_CURRENT_A).abs();
                prop_assert!(i <= pr.peak_current_a + 1e-12, "{i} A");
                over = if i > pr.continuous_current_a + 1e-12 { over + pr.step_s } else { 0.0 };
                prop_assert!(over <= pr.peak_time_s + pr.step_s, "{over} s above 5 A");
            }
            let code = p.sample(t, OUT_POT_ADC);
            prop_assert!((0.0..=4095.0).contains(&code));
        }
    }

    /// With the drive off, friction and damping only take energy out: the mechanical energy
    /// (kinetic, coupler spring, gravity) never rises above where it was when the drive went
    /// off, beyond the semi-implicit integrator's own exchange between kinetic and spring energy
    /// (a few per cent of the oscillating energy at 16 kHz). The runs stay clear of the hard
    /// stops, whose inelastic clamp is not energy-exact.
    #[test]
    fn passive_energy_never_rises(
        cond in 2u8..=5,
        knee0 in 40.0..100.0f64,
        v in -4.0..4.0f64,
        spin in 1u32..100,
    ) {
        let pr = CpmParams { loading_condition: cond, knee0_deg: knee0, ..quiet(cond) };
        let mut p = Cpm::new(&pr, 1).expect("valid");
        let t = run(&mut p, SimTime::ZERO, f64::from(spin) * 1e-3, v);
        p.command(t, IN_DRIVE_ENABLE, 0.0);
        let mut t = t;
        t += p.step_period();
        p.step(t);
        let e0 = p.mechanical_energy_j();
        let (k0, s0, _) = p.energy_parts_j();
        let tol = 0.05 * (k0 + s0) + 1e-9;
        for _ in 0..3200 {
            prop_assert!(!p.at_stop, "reached a hard stop");
            t += p.step_period();
            p.step(t);
            let e = p.mechanical_energy_j();
            prop_assert!(e <= e0 + tol, "{e} > {e0}");
        }
    }
}

/// The drive's analog input acts in the next physics step (the current loop's lag is physics,
/// not a delay), and is reported with the time it was received; nothing acts after a safe stop.
#[test]
fn drive_commands_act_in_the_next_step_and_say_so() {
    let mut p = Cpm::new(&quiet(1), 1).expect("cpm");
    let t = run(&mut p, SimTime::ZERO, 0.1, 0.0);
    let mut acts = Vec::new();
    p.drain_actuations(&mut acts);
    assert_eq!(acts.len(), 1, "the command at t = 0: {acts:?}");
    let received = t + SimTime::from_micros(10);
    p.command(received, IN_DRIVE_COMMAND_V, 1.0);
    let next = t + p.step_period();
    p.step(next);
    p.step(next + p.step_period());
    acts.clear();
    p.drain_actuations(&mut acts);
    assert_eq!(
        acts,
        vec![Actuation {
            received,
            applied: next
        }]
    );
    p.safe_stop(next);
    p.command(next, IN_DRIVE_COMMAND_V, 2.0);
    p.step(next + p.step_period() + p.step_period());
    acts.clear();
    p.drain_actuations(&mut acts);
    assert!(acts.is_empty(), "{acts:?}");
}
