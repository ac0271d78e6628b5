//! The knee CPM of 002 closed by its NI motion controller, without the engine: a hand loop steps
//! the plant, encodes the plant's and the front panel's frames with the shipped DBC, wakes the
//! controller at its 250 µs PID period (125 µs after each feedback frame, about where a 1 Mbit/s
//! bus delivers it), decodes the controller's frames and hands the commands to the plant one
//! physics step later. It shows the thesis's findings in kind, asserting physical bounds:
//! Table 4's auto-tune gains run away to the following-error trip; Table 5's manual gains hold
//! the unloaded motor and lose stability within seconds under load; a tuned set tracks
//! 750 °/min within ±3° under every loading condition; section 4.2's static trial holds each
//! 15° increment while the potentiometer's rests leave its fit; a mis-measured home offset runs
//! the extension into the forward limit switch, and the controller stops there.

use crate::util::repo;
use hilbench_controllers::cpm_motion::{
    fault, state, CpmMotion, KneeTable, MotionMode, MotionParams, NiGains, UserInputs,
};
use hilbench_controllers::DutError;
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{Controller, Frame, Outbox, Plant, SimTime, TimedFrame};
use hilbench_engine::loop_period::LoopPeriod;
use hilbench_engine::sched::WakeSchedule;
use hilbench_plants::cpm::{
    probe, Cpm, CpmParams, IN_DRIVE_COMMAND_V, IN_DRIVE_ENABLE, OUT_ENCODER, OUT_LIMIT_FWD,
    OUT_LIMIT_REV, OUT_POT_ADC,
};

/// The gain set tuned on the plant: stiffness and integral well inside the rigid-body limit
/// J·Ki_c < D_c·Kp_c for the heaviest configuration (condition 5 near 0°, about 1e-4 kg·m² at
/// the motor: margin 4), and a derivative small enough (Kd + Kv = 3000, against Table 5's 5400)
/// not to excite the rotor's ~250 Hz resonance against the leadscrew through the flexible
/// coupler, which a Kd of 6000 drives into ±10 A bursts.
pub const TUNED: NiGains = NiGains {
    kp: 800.0,
    ki: 400.0,
    il: 32767.0,
    kd: 2500.0,
    td: 2.0,
    kv: 500.0,
    vff: 0.0,
    aff: 0.0,
};

/// Table 4 (auto-tune) for a loading condition.
fn table4(cond: u8) -> NiGains {
    let (kp, kd) = [
        (3571., 211.),
        (4121., 213.),
        (3913., 210.),
        (1828., 241.),
        (1915., 213.),
    ][usize::from(cond) - 1];
    NiGains {
        kp,
        kd,
        ki: 19725.0,
        kv: 0.0,
        ..TUNED
    }
}

/// Table 5 (manual) for a loading condition.
fn table5(cond: u8) -> NiGains {
    let (kp, kd, ki, kv) = [
        (814., 4477., 8605., 2907.),
        (833., 4477., 8657., 1047.),
        (800., 4400., 8670., 1000.),
        (475., 4400., 8415., 1000.),
        (475., 4400., 8415., 1000.),
    ][usize::from(cond) - 1];
    NiGains {
        kp,
        kd,
        ki,
        kv,
        ..TUNED
    }
}

fn dbc() -> Dbc {
    let text = std::fs::read_to_string(repo().join("scenarios/cpm/cpm.dbc")).expect("cpm.dbc");
    Dbc::parse(&text).expect("cpm.dbc parses")
}

fn msg(dbc: &Dbc, name: &str) -> MessageDef {
    dbc.message(name)
        .unwrap_or_else(|| panic!("{name}"))
        .clone()
}

/// What a run saw.
#[derive(Debug, Default)]
struct Seen {
    /// Largest |knee − commanded knee| while the controller reported `moving`, deg.
    max_track_err_deg: f64,
    /// Reports seen in state `moving`.
    moving_reports: u32,
    /// Largest |current|, A, and when.
    max_current_a: f64,
    max_current_at_s: f64,
    /// Longest stretch with |current| above the continuous 5 A, s.
    longest_over_cont_s: f64,
    /// Knee range seen, deg.
    knee_min: f64,
    knee_max: f64,
    /// First time the controller reported each state.
    first_state_s: [Option<f64>; 6],
    /// First time the controller reported a commanded knee angle.
    first_cmd_s: Option<f64>,
    /// Largest |following error| reported, counts.
    max_ferr: f64,
    /// Largest encoder excursion from the start, counts.
    max_enc_move: f64,
    /// Last report: state, fault, cycles.
    state: u8,
    fault: u8,
    cycles: f64,
}

struct Rig {
    plant: Cpm,
    ctl: CpmMotion,
    fb: MessageDef,
    pot: MessageDef,
    panel: MessageDef,
    cmd: MessageDef,
    rep: MessageDef,
    cmd_rep: MessageDef,
    /// The last commanded knee angle the controller reported (none before its first).
    last_cmd_deg: Option<f64>,
    panel_values: [f64; 5],
    t: SimTime,
    k: u64,
    inbox: Vec<TimedFrame>,
    tx: Outbox,
    /// The controller's wake-ups: every 4 physics steps, 2 steps after each feedback frame.
    wakes: WakeSchedule,
    wake: SimTime,
    due: Vec<(SimTime, f64, f64)>,
    over_since: Option<f64>,
    enc0: f64,
    seen: Seen,
}

impl Rig {
    fn new(cond: u8, gains: NiGains, inputs: UserInputs, seed: u64) -> Rig {
        Rig::with_params(cond, gains, inputs, seed, &MotionParams::default())
    }

    fn with_params(
        cond: u8,
        gains: NiGains,
        inputs: UserInputs,
        seed: u64,
        motion: &MotionParams,
    ) -> Rig {
        let dbc = dbc();
        let p = CpmParams {
            loading_condition: cond,
            ..CpmParams::default()
        };
        let plant = Cpm::new(&p, seed).expect("plant");
        let ctl = CpmMotion::new(&dbc, motion, &gains).expect("controller");
        let knee0 = plant.probe(probe::KNEE_DEG);
        let dt = plant.step_period();
        let mut wakes = WakeSchedule::new(
            LoopPeriod::new(dt.saturating_mul(4), dt.saturating_mul(2), None, seed),
            ctl.capabilities().own_clock,
        );
        let wake = wakes.first();
        Rig {
            plant,
            ctl,
            fb: msg(&dbc, "CpmFeedback"),
            pot: msg(&dbc, "CpmPot"),
            panel: msg(&dbc, "CpmPanel"),
            cmd: msg(&dbc, "CpmCommand"),
            rep: msg(&dbc, "CpmReport"),
            cmd_rep: msg(&dbc, "CpmCommandReport"),
            last_cmd_deg: None,
            panel_values: [
                inputs.speed_deg_per_min,
                inputs.min_deg,
                inputs.max_deg,
                inputs.cycles,
                1.0,
            ],
            t: SimTime::ZERO,
            k: 0,
            inbox: Vec::new(),
            tx: Outbox::new(),
            wakes,
            wake,
            due: Vec::new(),
            over_since: None,
            enc0: 0.0,
            seen: Seen {
                knee_min: knee0,
                knee_max: knee0,
                ..Seen::default()
            },
        }
    }

    fn frame(&self, m: &MessageDef, values: &[f64]) -> TimedFrame {
        TimedFrame {
            t: self.t,
            frame: m.encode(values).expect("plant frame encodes"),
        }
    }

    /// One physics step (62.5 µs) with everything that falls on it.
    fn step(&mut self) {
        let dt = self.plant.step_period();
        // Commands whose frames have arrived take effect before the step.
        let now = self.t;
        let mut i = 0;
        while i < self.due.len() {
            if self.due[i].0 <= now {
                let (_, v, en) = self.due.remove(i);
                self.plant.command(now, IN_DRIVE_COMMAND_V, v);
                self.plant.command(now, IN_DRIVE_ENABLE, en);
            } else {
                i += 1;
            }
        }
        self.t += dt;
        self.plant.step(self.t);
        self.k += 1;
        let k = self.k;
        if k.is_multiple_of(4) {
            let enc = self.plant.sample(self.t, OUT_ENCODER);
            let fwd = self.plant.sample(self.t, OUT_LIMIT_FWD);
            let rev = self.plant.sample(self.t, OUT_LIMIT_REV);
            self.seen.max_enc_move = self.seen.max_enc_move.max((enc - self.enc0).abs());
            let f = self.frame(&self.fb.clone(), &[enc, fwd, rev]);
            self.inbox.push(f);
        }
        if k.is_multiple_of(16) {
            let pot = self.plant.sample(self.t, OUT_POT_ADC);
            let f = self.frame(&self.pot.clone(), &[pot]);
            self.inbox.push(f);
        }
        if k % 1600 == 1 {
            let f = self.frame(&self.panel.clone(), &self.panel_values.clone());
            self.inbox.push(f);
        }
        if self.t >= self.wake {
            let mut tx = std::mem::take(&mut self.tx);
            tx.begin(self.t);
            let step = self
                .ctl
                .step(self.t, &self.inbox, &mut tx)
                .expect("controller step");
            self.wake = self.wakes.next(self.t, step);
            self.inbox.clear();
            let mut vals = [0.0; 8];
            for &f in tx.frames() {
                if f.id() == self.cmd.id {
                    self.cmd
                        .decode(&f, &mut vals[..2])
                        .expect("command decodes");
                    self.due.push((self.t + dt, vals[0], vals[1]));
                } else if f.id() == self.cmd_rep.id {
                    self.cmd_rep
                        .decode(&f, &mut vals[..1])
                        .expect("command report decodes");
                    self.last_cmd_deg = Some(vals[0]);
                    self.seen.first_cmd_s.get_or_insert(self.t.as_secs_f64());
                } else if f.id() == self.rep.id {
                    let n = self.rep.signals.len();
                    self.rep.decode(&f, &mut vals[..n]).expect("report decodes");
                    self.on_report(vals);
                }
            }
            self.tx = tx;
        }
        let s = self.t.as_secs_f64();
        let i_a = self.plant.probe(probe::MOTOR_CURRENT_A).abs();
        if i_a > self.seen.max_current_a {
            self.seen.max_current_a = i_a;
            self.seen.max_current_at_s = s;
        }
        if i_a > 5.0 + 1e-9 {
            let since = *self.over_since.get_or_insert(s);
            self.seen.longest_over_cont_s = self.seen.longest_over_cont_s.max(s - since);
        } else {
            self.over_since = None;
        }
        let knee = self.plant.probe(probe::KNEE_DEG);
        self.seen.knee_min = self.seen.knee_min.min(knee);
        self.seen.knee_max = self.seen.knee_max.max(knee);
    }

    /// A `CpmReport`: following error, cycles done, state, fault.
    fn on_report(&mut self, v: [f64; 8]) {
        let st = v[2] as u8;
        let s = self.t.as_secs_f64();
        let slot = &mut self.seen.first_state_s[usize::from(st.min(5))];
        slot.get_or_insert(s);
        self.seen.state = st;
        self.seen.fault = v[3] as u8;
        self.seen.cycles = v[1];
        self.seen.max_ferr = self.seen.max_ferr.max(v[0].abs());
        if st == state::MOVING {
            // The controller sends the commanded angle before its report, from the first
            // contour sample on: moving without one is a broken report.
            let cmd = self.last_cmd_deg.expect("a commanded angle while moving");
            let err = (self.plant.probe(probe::KNEE_DEG) - cmd).abs();
            self.seen.max_track_err_deg = self.seen.max_track_err_deg.max(err);
            self.seen.moving_reports += 1;
        }
    }

    /// Runs until `secs` of virtual time or until `done` says so.
    fn run(&mut self, secs: f64, done: impl Fn(&Seen) -> bool) {
        let steps = (secs / self.plant.step_period().as_secs_f64()) as u64;
        for _ in 0..steps {
            self.step();
            if self.k.is_multiple_of(160) && done(&self.seen) {
                break;
            }
        }
    }
}

fn inputs(speed: f64, min: f64, max: f64, cycles: f64) -> UserInputs {
    UserInputs {
        speed_deg_per_min: speed,
        min_deg: min,
        max_deg: max,
        cycles,
    }
}

#[test]
fn cpm_dbc_binds_to_the_plant_and_the_controller() {
    let dbc = dbc();
    let plant = Cpm::new(&CpmParams::default(), 1).expect("plant");
    for m in dbc.messages() {
        for s in &m.signals {
            let ok = match m.sender.as_str() {
                "PLANT" => plant.outputs().iter().any(|o| o.name == s.name),
                "DUT" => {
                    plant.inputs().iter().any(|i| i.name == s.name)
                        || s.name == "dut_alive_counter"
                        || s.name.starts_with("report_")
                }
                "HARNESS" => s.name.starts_with("panel_") || s.name == "harness_alive_counter",
                other => panic!("unknown sender {other}"),
            };
            assert!(ok, "{}.{} from {}", m.name, s.name, m.sender);
        }
        if m.sender != "DUT" {
            assert!(m.cycle_time.is_some(), "{} needs GenMsgCycleTime", m.name);
        }
    }
    // The feedback frame runs at the PID period: 250 µs (a fractional GenMsgCycleTime).
    assert_eq!(
        msg(&dbc, "CpmFeedback").cycle_time,
        Some(SimTime::from_micros(250))
    );
    // One LSB of the command is one LSB of the NI board's 16-bit DAC.
    let cmd = msg(&dbc, "CpmCommand");
    let f = cmd.encode(&[-10.0, 1.0]).expect("encodes -10 V");
    assert_eq!(f.data(), &[0x00, 0x80, 0x01]);
    assert!(
        cmd.encode(&[10.0, 1.0]).is_err(),
        "+10 V is one LSB past the DAC's range"
    );
    CpmMotion::new(&dbc, &MotionParams::default(), &TUNED).expect("controller binds");
}

#[test]
fn out_of_range_panel_input_is_refused_before_anything_moves() {
    for (bad, field, range) in [
        (
            inputs(800.0, 0.0, 120.0, 2.0),
            "speed_deg_per_min",
            "30..=750",
        ),
        (inputs(300.0, -5.0, 120.0, 2.0), "min_deg", "0..=120"),
        (inputs(300.0, 90.0, 60.0, 2.0), "min_deg", "below max_deg"),
        (inputs(300.0, 0.0, 120.0, 0.0), "cycles", "1..=65535"),
    ] {
        match bad.validate() {
            Err(DutError::OutOfRange {
                field: f, allowed, ..
            }) => {
                assert_eq!(f, field);
                assert!(allowed.contains(range), "{allowed}");
            }
            other => panic!("{bad:?}: {other:?}"),
        }
        let mut rig = Rig::new(5, TUNED, bad, 3);
        rig.run(2.0, |_| false);
        assert_eq!(rig.seen.state, state::REFUSED, "{bad:?}");
        assert!(rig.seen.first_state_s[usize::from(state::HOMING)].is_none());
        assert!([fault::BAD_SPEED, fault::BAD_RANGE, fault::BAD_CYCLES].contains(&rig.seen.fault));
        // Holding position under the leg's weight: the encoder barely moves.
        assert!(
            rig.seen.max_enc_move < 50.0,
            "moved {}",
            rig.seen.max_enc_move
        );
    }
    assert!(inputs(30.0, 0.0, 120.0, 1.0).validate().is_ok());
    assert!(inputs(750.0, 119.0, 120.0, 65535.0).validate().is_ok());
}

#[test]
fn reference_move_finds_the_reverse_switch_and_zeroes_the_encoder_there() {
    let mut rig = Rig::new(5, TUNED, inputs(750.0, 0.0, 120.0, 1.0), 4);
    let start = rig.plant.probe(probe::SLIDER_IN);
    rig.run(40.0, |s| {
        s.first_state_s[usize::from(state::MOVING)].is_some()
    });
    let homed_at = rig.seen.first_state_s[usize::from(state::MOVING)].expect("homing finished");
    // Idle and the reference move command no knee angle: the first commanded angle comes with
    // the first contour (the same report), not before.
    assert_eq!(rig.seen.first_cmd_s, Some(homed_at), "{:?}", rig.seen);
    let zero = rig.ctl.zero().expect("zeroed");
    // The switch closes 0.05 in past 120°; the encoder count there, 10,000 counts/in from the
    // start, is the zero (the coupler's twist under the leg's weight shifts it a few counts).
    let (_, rev_switch) = rig.plant.switch_positions_in();
    let expected = (rev_switch - start) * 10_000.0;
    assert!((zero - expected).abs() < 30.0, "zero {zero} vs {expected}");
    // From 60° the slider travels about 12 in at 1 in/s, then backs off the switch slowly.
    assert!((11.0..20.0).contains(&homed_at), "homing took {homed_at} s");
    eprintln!("reference move from 60 deg: {homed_at:.2} s, zero {zero} (expected {expected:.1})");
}

#[test]
fn table_4_auto_tune_gains_run_away_and_trip_under_every_condition() {
    for cond in 1..=5u8 {
        let mut rig = Rig::new(cond, table4(cond), inputs(300.0, 30.0, 90.0, 2.0), 5);
        rig.run(8.0, |s| s.state == state::TRIPPED);
        let tripped = rig.seen.first_state_s[usize::from(state::TRIPPED)];
        let t = tripped.unwrap_or_else(|| panic!("condition {cond}: no trip; {:?}", rig.seen));
        assert_eq!(rig.seen.fault, fault::FOLLOWING_ERROR, "condition {cond}");
        // Section 4.1.1: the 32,767-count limit was reached "in less than 5 seconds".
        assert!(t < 5.0, "condition {cond}: tripped at {t} s");
        eprintln!("table 4, condition {cond}: following-error trip at {t:.3} s");
        // The motor is off after the trip.
        rig.run(0.01, |_| false);
        assert_eq!(rig.plant.probe(probe::MOTOR_CURRENT_A), 0.0);
        assert!(
            rig.seen.knee_min >= -5.0 && rig.seen.knee_max <= 125.0,
            "{:?}",
            rig.seen
        );
    }
}

#[test]
fn table_5_holds_the_unloaded_motor_and_loses_stability_under_load() {
    // Condition 1: the whole reference move and a cycle at 300 °/min without a trip, the
    // following error small throughout.
    let mut rig = Rig::new(1, table5(1), inputs(300.0, 30.0, 90.0, 1.0), 6);
    rig.run(60.0, |s| {
        s.state == state::DONE || s.state == state::TRIPPED
    });
    assert_eq!(rig.seen.state, state::DONE, "{:?}", rig.seen);
    assert!(rig.seen.max_ferr < 2000.0, "{:?}", rig.seen);
    eprintln!(
        "table 5, condition 1: done, largest following error {} counts",
        rig.seen.max_ferr
    );
    // Conditions 2-5: unstable within seconds (section 4.1.2: "after approximately 1 to 2
    // seconds of actuation"): the following error runs to the trip.
    for cond in 2..=5u8 {
        let mut rig = Rig::new(cond, table5(cond), inputs(300.0, 30.0, 90.0, 1.0), 6);
        rig.run(10.0, |s| s.state == state::TRIPPED);
        let t = rig.seen.first_state_s[usize::from(state::TRIPPED)]
            .unwrap_or_else(|| panic!("condition {cond} held: {:?}", rig.seen));
        assert!(t < 5.0, "condition {cond}: {t} s");
        assert_eq!(rig.seen.fault, fault::FOLLOWING_ERROR);
        eprintln!("table 5, condition {cond}: following-error trip at {t:.3} s");
    }
}

#[test]
fn tuned_gains_track_750_deg_per_min_within_3_deg_under_every_condition() {
    for cond in 1..=5u8 {
        let mut rig = Rig::new(cond, TUNED, inputs(750.0, 0.0, 120.0, 2.0), 7);
        rig.run(60.0, |s| {
            s.state == state::DONE || s.state == state::TRIPPED
        });
        let s = &rig.seen;
        assert_eq!(s.state, state::DONE, "condition {cond}: {s:?}");
        assert_eq!(s.cycles, 2.0);
        // Two 120° moves at 12.5 °/s are about 19 s of contour: reports every 10 ms.
        assert!(s.moving_reports > 1800, "condition {cond}: {s:?}");
        assert!(
            s.max_track_err_deg <= 3.0,
            "condition {cond}: tracking error {} deg",
            s.max_track_err_deg
        );
        // The drive's limits: 10 A peak, more than 5 A for at most 2.7 s.
        assert!(s.max_current_a <= 10.0 + 1e-9, "{s:?}");
        assert!(s.longest_over_cont_s <= 2.7 + 1e-3, "{s:?}");
        assert!(s.knee_min >= -1.0 && s.knee_max <= 121.0, "{s:?}");
        eprintln!(
            "tuned, condition {cond}: max tracking error {:.3} deg, max |i| {:.2} A at {:.2} s, \
             longest > 5 A {:.2} s, following error <= {} counts, knee {:.2}..{:.2} deg",
            s.max_track_err_deg,
            s.max_current_a,
            s.max_current_at_s,
            s.longest_over_cont_s,
            s.max_ferr,
            s.knee_min,
            s.knee_max
        );
    }
}

#[test]
fn the_controller_converts_with_the_plants_own_linkage_table() {
    // The controller keeps its own copy of Appendix A (as the LabVIEW program did); it must be
    // the plant's map, or every commanded angle would carry a calibration error.
    let plant = Cpm::new(&CpmParams::default(), 1).expect("plant");
    let table = KneeTable::appendix_a();
    let mut s = 10.0;
    while s < 31.0 {
        let (deg, slope) = table.knee(s);
        let mut hint = 0;
        let pt = plant.linkage().eval(s, &mut hint);
        assert!((deg - pt.knee_deg).abs() < 1e-9, "{s} in");
        assert!((slope - pt.deg_per_in).abs() < 1e-9, "{s} in");
        s += 0.0137;
    }
}

#[test]
fn a_closed_loop_run_is_bitwise_repeatable() {
    let trace = |seed: u64| {
        let mut rig = Rig::new(5, TUNED, inputs(750.0, 20.0, 100.0, 1.0), seed);
        let mut bits = Vec::new();
        for _ in 0..(20.0 / 6.25e-5) as u64 {
            rig.step();
            if rig.k.is_multiple_of(64) {
                bits.push(rig.plant.probe(probe::KNEE_DEG).to_bits());
                bits.push(rig.plant.probe(probe::MOTOR_CURRENT_A).to_bits());
                bits.push(rig.plant.probe(probe::POT_SENSOR_DEG).to_bits());
            }
        }
        bits
    };
    assert_eq!(trace(21), trace(21));
    assert_ne!(trace(21), trace(22), "the pot's noise follows the seed");
}

/// One sample of a run every 1 ms (the potentiometer's acquisition rate, so that averages over
/// whole seconds cancel the 100 Hz hum): time, knee (truth), potentiometer reading, commanded knee
/// (NaN before the first contour), controller state.
#[derive(Clone, Copy, Debug)]
struct Sample {
    t: f64,
    knee: f64,
    pot: f64,
    cmd: f64,
    state: u8,
}

fn record(rig: &mut Rig, secs: f64) -> Vec<Sample> {
    let mut out = Vec::new();
    for _ in 0..(secs / 6.25e-5) as u64 {
        rig.step();
        if rig.k.is_multiple_of(16) {
            out.push(Sample {
                t: rig.t.as_secs_f64(),
                knee: rig.plant.probe(probe::KNEE_DEG),
                pot: rig.plant.probe(probe::POT_SENSOR_DEG),
                cmd: rig.ctl.commanded_deg().unwrap_or(f64::NAN),
                state: rig.ctl.state(),
            });
            if rig.ctl.state() == state::DONE || rig.ctl.state() == state::TRIPPED {
                break;
            }
        }
    }
    out
}

#[test]
fn static_steps_are_checked_like_the_rest_of_the_parameters() {
    for (text, field) in [
        ("static_step_deg = 0.0", "static_step_deg"),
        ("static_step_deg = 150.0", "static_step_deg"),
        ("static_hold_s = -1.0", "static_hold_s"),
        ("static_hold_s = nan", "static_hold_s"),
    ] {
        let t: toml::Table = toml::from_str(text).expect("toml");
        let e = MotionParams::from_table(&t).expect_err(text);
        assert!(
            e.to_string().contains(field) && e.to_string().contains("section 4.2"),
            "{text}: {e}"
        );
    }
    let t: toml::Table = toml::from_str("motion = \"stepped\"").expect("toml");
    let e = MotionParams::from_table(&t).expect_err("unknown mode");
    assert!(e.to_string().contains("static_steps"), "{e}");
    let t: toml::Table = toml::from_str("motion = \"static_steps\"").expect("toml");
    let p = MotionParams::from_table(&t).expect("valid");
    assert_eq!(
        (p.motion, p.static_step_deg, p.static_hold_s),
        (MotionMode::StaticSteps, 15.0, 5.0)
    );
}

/// 002 section 4.2: extension from 120° to 0° in 15° increments at 750 °/min, resting 5 s at
/// each. The knee rests at every multiple of 15° in order and holds it; the potentiometer's
/// rests leave the reading the moving knee gives (the stop-and-go error).
#[test]
fn a_static_trial_rests_at_every_15_deg_increment_and_shows_the_stop_and_go_pot_error() {
    let motion = MotionParams {
        motion: MotionMode::StaticSteps,
        ..MotionParams::default()
    };
    // The slider alone and with the hanging mass. (Under the 36.2 lb specimen, condition 5, the
    // rests near 0° need more than the drive's 5 A continuous; it folds back after 2.7 s and the
    // leg sags into the forward switch: see scenarios/cpm/static_15deg.toml.)
    for cond in [2u8, 3] {
        let mut rig = Rig::with_params(cond, TUNED, inputs(750.0, 0.0, 120.0, 1.0), 8, &motion);
        let run = record(&mut rig, 100.0);
        let last = run.last().expect("samples");
        assert_eq!(last.state, state::DONE, "condition {cond}: {last:?}");
        assert_eq!(rig.ctl.cycles_done(), 1);
        // Rests: runs of one commanded angle while moving, at least 4.5 s long (the 10 ms
        // report grid plays no part: the commanded angle is the controller's own).
        let mut rests: Vec<(f64, Vec<Sample>)> = Vec::new();
        let mut cur: Vec<Sample> = Vec::new();
        for w in run.iter().filter(|s| s.state == state::MOVING) {
            if cur.last().is_some_and(|p| p.cmd != w.cmd) {
                if cur.len() >= 4500 {
                    rests.push((cur[0].cmd, std::mem::take(&mut cur)));
                }
                cur.clear();
            }
            cur.push(*w);
        }
        if cur.len() >= 4500 {
            rests.push((cur[0].cmd, cur));
        }
        let angles: Vec<f64> = rests.iter().map(|r| r.0).collect();
        let expected: Vec<f64> = (0..=8).rev().map(|k| 15.0 * f64::from(k)).collect();
        assert_eq!(angles.len(), 9, "condition {cond}: rests at {angles:?}");
        for (a, e) in angles.iter().zip(&expected) {
            assert!(
                (a - e).abs() < 1e-6,
                "condition {cond}: rests at {angles:?}"
            );
        }
        // Each rest lasts the 5 s asked (within a report period and a PID sample).
        for (a, r) in &rests {
            let len = r.last().expect("rest").t - r[0].t;
            assert!((4.9..5.1).contains(&len), "rest at {a}: {len} s");
        }
        let mut worst_rest_offset: f64 = 0.0;
        for (a, r) in &rests {
            // The servo holds the increment: over the last second the knee sits on it.
            let tail = &r[r.len() - 1000..];
            for s in tail {
                assert!(
                    (s.knee - a).abs() < 0.5,
                    "condition {cond}: {s:?} at rest {a}"
                );
            }
            // The pot averaged over that second (the 100 Hz hum and the noise average out):
            // its offset from the knee, within the ±3° linearity and the ±15° stop error.
            let off = tail.iter().map(|s| s.pot - s.knee).sum::<f64>() / tail.len() as f64;
            assert!(
                off.abs() <= 15.0 + 3.0 + 1.0,
                "rest at {a}: pot off by {off}"
            );
            worst_rest_offset = worst_rest_offset.max(off.abs());
        }
        // The rests' readings leave the ±3° of the fit that holds in motion: with a 15° error
        // pattern sampled at nine angles 60° of its phase apart, one rest is at least 13° off,
        // less the linearity.
        assert!(
            worst_rest_offset > 8.0,
            "condition {cond}: the rests read within {worst_rest_offset}° of the knee"
        );
        // Between rests the knee follows the stepped contour within the ±3° goal.
        let homed = run
            .iter()
            .position(|s| s.state == state::MOVING)
            .expect("homed");
        // From the first contour sample on: the commanded angle exists from there.
        let worst = run[homed..]
            .iter()
            .map(|s| (s.knee - s.cmd).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 3.0, "condition {cond}: tracking error {worst}°");
        eprintln!(
            "static trial, condition {cond}: 9 rests, max tracking error {worst:.3}°, worst \
             pot offset at rest {worst_rest_offset:.1}°, done at {:.1} s",
            last.t
        );
    }
}

/// A home offset mis-measured by 0.25 in (0.30 entered, the plant's switch 0.05 in past 120°):
/// every contour lands 0.25 in toward extension, the extension to 0° presses the forward limit
/// switch, and the controller turns the motor off with the forward-limit fault.
#[test]
fn a_mis_measured_home_offset_runs_into_the_forward_switch_and_the_controller_stops() {
    let motion = MotionParams {
        home_offset_in: 0.30,
        ..MotionParams::default()
    };
    for cond in [2u8, 5] {
        let mut rig = Rig::with_params(cond, TUNED, inputs(750.0, 0.0, 120.0, 2.0), 9, &motion);
        let (fwd_switch, _) = rig.plant.switch_positions_in();
        let (fwd_stop, _) = rig.plant.hard_stops_in();
        let mut trip: Option<(f64, f64, f64)> = None;
        for _ in 0..(60.0 / 6.25e-5) as u64 {
            rig.step();
            if trip.is_none() && rig.ctl.state() == state::TRIPPED {
                trip = Some((
                    rig.t.as_secs_f64(),
                    rig.plant.probe(probe::SLIDER_IN),
                    rig.ctl
                        .commanded_deg()
                        .expect("a contour was running at the trip"),
                ));
            }
            if let Some((t, ..)) = trip {
                if rig.t.as_secs_f64() > t + 2.0 {
                    break;
                }
            }
        }
        let (t, slider, cmd) = trip.unwrap_or_else(|| panic!("condition {cond}: no trip"));
        assert_eq!(rig.ctl.fault(), fault::LIMIT_FWD, "condition {cond}");
        // It tripped on the switch: the slider had reached it, before the contour's end and
        // during the first extension.
        assert!(slider >= fwd_switch, "condition {cond}: {slider} in");
        assert!(cmd > 0.5, "condition {cond}: the move was done ({cmd}°)");
        assert_eq!(rig.ctl.cycles_done(), 0);
        // The motor is off, and the slider never passed its hard stop.
        assert_eq!(rig.plant.probe(probe::MOTOR_CURRENT_A), 0.0);
        assert!(rig.seen.knee_min >= rig.plant.linkage().eval(fwd_stop, &mut 0).knee_deg - 1e-9);
        eprintln!(
            "limit switch, condition {cond}: forward-limit trip at {t:.3} s, slider {slider:.3} \
             in (switch {fwd_switch:.3}), commanded {cmd:.2}°, knee min {:.2}°",
            rig.seen.knee_min
        );
    }
}
