//! Physical checks of the servo plant against the datasheet figures and closed forms.

use super::*;
use proptest::prelude::*;

fn quiet() -> ServoParams {
    ServoParams {
        pot_noise_sd_v: 0.0,
        spike_probability: 0.0,
        ..ServoParams::default()
    }
}

/// Runs `servo` for `secs` with a constant command; returns the time at the end.
fn run(servo: &mut Servo, from: SimTime, secs: f64, write: f64) -> SimTime {
    let steps = (secs / servo.dt_s).round() as u64;
    let mut t = from;
    servo.command(t, IN_SERVO_WRITE, write);
    for _ in 0..steps {
        t += servo.step_period();
        servo.step(t);
    }
    t
}

#[test]
fn full_drive_reaches_the_datasheet_no_load_speed_less_friction() {
    let p = quiet();
    let mut s = Servo::new(&p, 1).expect("valid");
    run(&mut s, SimTime::ZERO, 0.5, 90.0); // about 180°: short of the end stop at 290°
    let expected = p.no_load_speed_dps() * (1.0 - p.friction_frac);
    let speed = s.probe(probe::SHAFT_SPEED);
    assert!(
        (speed - expected).abs() < 1e-6 * expected,
        "{speed} vs {expected}"
    );
    // 0.165 s/60° at 5 V: 60° of travel at full speed takes the datasheet's time (less friction).
    assert!((speed - 60.0 / 0.165 * (1.0 - p.friction_frac)).abs() < 1e-6);
}

#[test]
fn speed_rises_with_the_mechanical_time_constant() {
    let p = quiet();
    let mut s = Servo::new(&p, 1).expect("valid");
    // A command given at t = 0 misses the pulse that starts then and takes effect at the next
    // one, 20 ms later: the step ending at 20 ms is the first with drive. After a further time
    // constant the drive has acted for τ + one step, and the speed is 1 − e^(−(τ+dt)/τ) of its
    // final value (the exact solution the integrator implements).
    let t = run(&mut s, SimTime::ZERO, p.pwm_frame_s - p.step_s, 90.0);
    assert_eq!(s.probe(probe::SHAFT_SPEED), 0.0);
    let tau = p.mech_time_constant_s;
    run(&mut s, t, p.step_s + tau, 90.0);
    let final_speed = p.no_load_speed_dps() * (1.0 - p.friction_frac);
    let frac = s.probe(probe::SHAFT_SPEED) / final_speed;
    let expected = 1.0 - (-(tau + p.step_s) / tau).exp();
    assert!((frac - expected).abs() < 1e-9, "{frac} vs {expected}");
}

#[test]
fn null_and_deadband_hold_the_shaft_still() {
    let p = quiet();
    for write in [p.null_offset, p.null_offset + 0.2, p.null_offset - 0.2] {
        let mut s = Servo::new(&p, 1).expect("valid");
        run(&mut s, SimTime::ZERO, 2.0, write);
        assert_eq!(
            s.probe(probe::SHAFT_ANGLE),
            p.initial_angle_deg,
            "write {write}"
        );
        assert_eq!(s.probe(probe::DRIVE), 0.0);
    }
    // Servo-write 0 is 7.2 units past the null: the shaft turns forward (003 section 4.2).
    let mut s = Servo::new(&p, 1).expect("valid");
    run(&mut s, SimTime::ZERO, 0.5, 0.0);
    assert!(s.probe(probe::SHAFT_ANGLE) > 1.0);
}

#[test]
fn a_command_waits_for_the_next_pwm_frame() {
    let p = quiet();
    let mut s = Servo::new(&p, 1).expect("valid");
    let t = run(&mut s, SimTime::ZERO, 0.025, p.null_offset);
    // Command at 25 ms: frames at 20 and 40 ms, so no drive until 40 ms.
    let t = run(&mut s, t, 0.0145, 90.0);
    assert_eq!(s.probe(probe::DRIVE), 0.0, "at {t}");
    run(&mut s, t, 0.001, 90.0);
    assert_eq!(s.probe(probe::DRIVE), 1.0);
}

#[test]
fn backlash_delays_the_reading_after_a_reversal() {
    let p = ServoParams {
        backlash_deg: 2.0,
        ..quiet()
    };
    let mut s = Servo::new(&p, 1).expect("valid");
    let t = run(&mut s, SimTime::ZERO, 0.3, 30.0);
    s.sample(t, OUT_POT_ADC);
    let forward = s.probe(probe::POT_ANGLE);
    assert!((s.probe(probe::SHAFT_ANGLE) - forward - 1.0).abs() < 1e-9);
    // Reverse a little less than the play: the pot shaft does not move.
    let shaft = s.probe(probe::SHAFT_ANGLE);
    let mut t = t;
    while s.probe(probe::SHAFT_ANGLE) > shaft - 1.5 {
        t = run(&mut s, t, 0.0005, -30.0);
    }
    s.sample(t, OUT_POT_ADC);
    assert_eq!(s.probe(probe::POT_ANGLE), forward);
}

#[test]
fn adc_reads_the_angle_as_the_thesis_converts_it() {
    let p = ServoParams {
        initial_angle_deg: 97.0,
        backlash_deg: 0.0,
        ..quiet()
    };
    let mut s = Servo::new(&p, 1).expect("valid");
    let counts = s.sample(SimTime::ZERO, OUT_POT_ADC);
    // 97° of 280° on 5 V is 1.7321 V; floor(1.7321/5·1024) = 354.
    assert_eq!(counts, 354.0);
    // The controller's conversion (d = 5/1023, a = 280/5) reads 96.89°.
    let measured = s.probe(probe::MEASURED_ANGLE);
    assert!((measured - 354.0 * 280.0 / 1023.0).abs() < 1e-12);
    assert!((measured - 97.0).abs() < 280.0 / 1023.0);
}

#[test]
fn below_the_electrical_end_the_reading_clips_and_the_end_stop_holds() {
    let p = quiet();
    let mut s = Servo::new(&p, 1).expect("valid");
    let t = run(&mut s, SimTime::ZERO, 0.03, -90.0); // drives below 0°
    let angle = s.probe(probe::SHAFT_ANGLE);
    assert!(angle < 0.0 && angle > -p.pot_stop_margin_deg, "{angle}");
    assert_eq!(
        s.sample(t, OUT_POT_ADC),
        0.0,
        "blind below the electrical end"
    );
    let t = run(&mut s, t, 1.0, -90.0);
    assert_eq!(s.probe(probe::SHAFT_ANGLE), -p.pot_stop_margin_deg);
    assert_eq!(s.probe(probe::SHAFT_SPEED), 0.0);
    let mut events = Vec::new();
    s.drain_events(&mut events);
    assert_eq!(events.len(), 1, "one contact, one event: {events:?}");
    assert_eq!(events[0].kind, "end_stop");
    // Driving away leaves the stop; driving back is a new contact.
    let t = run(&mut s, t, 0.2, 90.0);
    assert!(s.probe(probe::SHAFT_ANGLE) > 0.0);
    run(&mut s, t, 1.0, -90.0);
    s.drain_events(&mut events);
    assert_eq!(events.len(), 2);
}

#[test]
fn spikes_last_one_sample() {
    let p = ServoParams {
        initial_angle_deg: 90.0,
        spike_probability: 0.05,
        spike_min_deg: 3.0,
        spike_max_deg: 5.0,
        pot_noise_sd_v: 0.0,
        ..ServoParams::default()
    };
    let mut s = Servo::new(&p, 9).expect("valid");
    let base = Servo::new(&quiet_at(90.0), 9)
        .expect("valid")
        .sample(SimTime::ZERO, OUT_POT_ADC);
    let (mut spikes, mut run_len, mut longest) = (0, 0, 0);
    for k in 0..20_000u64 {
        let c = s.sample(SimTime::from_millis(5 * k), OUT_POT_ADC);
        if c != base {
            let deg = (c - base).abs() * 280.0 / 1023.0;
            assert!((2.7..=5.3).contains(&deg), "spike of {deg}°");
            spikes += 1;
            run_len += 1;
        } else {
            run_len = 0;
        }
        longest = longest.max(run_len);
    }
    // Two spikes in a row happen by chance (p²): rare, but allowed; the rate is what matters.
    assert!(longest <= 3, "longest run {longest}");
    let rate = f64::from(spikes) / 20_000.0;
    assert!((rate - 0.05).abs() < 0.01, "rate {rate}");
}

fn quiet_at(angle: f64) -> ServoParams {
    ServoParams {
        initial_angle_deg: angle,
        ..quiet()
    }
}

#[test]
fn safe_stop_cuts_the_drive_for_good() {
    let p = quiet();
    let mut s = Servo::new(&p, 1).expect("valid");
    let t = run(&mut s, SimTime::ZERO, 0.2, 60.0);
    assert!(s.probe(probe::DRIVE) > 0.9);
    s.safe_stop(t);
    let t = run(&mut s, t, 0.001, 60.0);
    assert_eq!(s.probe(probe::DRIVE), 0.0);
    // Later commands are ignored and the shaft coasts to rest.
    run(&mut s, t, 0.5, 90.0);
    assert_eq!(s.probe(probe::DRIVE), 0.0);
    assert_eq!(s.probe(probe::SHAFT_SPEED), 0.0);
    assert_eq!(s.probe(probe::SERVO_WRITE), p.null_offset);
}

#[test]
fn same_seed_same_bits() {
    let run_once = || {
        let mut s = Servo::new(&ServoParams::default(), 77).expect("valid");
        let mut out = Vec::new();
        let mut t = SimTime::ZERO;
        for k in 0..4000u64 {
            if k % 10 == 0 {
                s.command(t, IN_SERVO_WRITE, 40.0 * ((k as f64) * 1e-3).sin());
                out.push(s.sample(t, OUT_POT_ADC).to_bits());
            }
            t += s.step_period();
            s.step(t);
            out.push(s.probe(probe::SHAFT_ANGLE).to_bits());
        }
        out
    };
    assert_eq!(run_once(), run_once());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the commands (NaN included), the shaft never outruns the no-load speed, the
    /// drive stays within ±1 and the ADC code stays within its range.
    #[test]
    fn speed_drive_and_codes_stay_in_range(
        cmds in proptest::collection::vec(prop_oneof![-200.0..200.0f64, Just(f64::NAN)], 1..40),
        supply in 4.8..6.0f64,
    ) {
        let p = ServoParams { supply_v: supply, ..ServoParams::default() };
        let mut s = Servo::new(&p, 3).expect("valid");
        let mut t = SimTime::ZERO;
        for c in cmds {
            s.command(t, IN_SERVO_WRITE, c);
            for _ in 0..100 {
                t += s.step_period();
                s.step(t);
                prop_assert!(s.probe(probe::SHAFT_SPEED).abs() <= p.no_load_speed_dps() * (1.0 + 1e-12));
                prop_assert!(s.probe(probe::DRIVE).abs() <= 1.0);
            }
            let code = s.sample(t, OUT_POT_ADC);
            prop_assert!((0.0..=1023.0).contains(&code));
            let angle = s.probe(probe::SHAFT_ANGLE);
            prop_assert!((-p.pot_stop_margin_deg..=p.pot_range_deg + p.pot_stop_margin_deg).contains(&angle));
        }
    }

    /// With the drive off, friction and back-EMF damping only remove kinetic energy: the speed
    /// magnitude never grows.
    #[test]
    fn coasting_never_speeds_up(write in 0.0..90.0f64, spin in 1u32..200) {
        let p = quiet();
        let mut s = Servo::new(&p, 1).expect("valid");
        let t = run(&mut s, SimTime::ZERO, f64::from(spin) * 1e-3, write);
        let mut last = s.probe(probe::SHAFT_SPEED).abs();
        let mut t = t;
        s.command(t, IN_SERVO_WRITE, p.null_offset);
        for _ in 0..400 {
            t += s.step_period();
            s.step(t);
            let now = s.probe(probe::SHAFT_SPEED).abs();
            if s.probe(probe::DRIVE) == 0.0 {
                prop_assert!(now <= last + 1e-12, "{now} > {last}");
            }
            last = now;
        }
    }
}
