//! The whole 003 step trial in virtual time: 15 s of the servo at 2 kHz physics, 200 Hz sensor
//! and setpoint frames and controller wake-ups on the simulated 500 kbit/s bus, every frame
//! through the DBC codec. Target: at least 10,000× real time (15 s in 1.5 ms). Also the same
//! trial recorded to MCAP and candump, for the cost of recording as a ratio.

use criterion::{criterion_group, criterion_main, Criterion};
use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::dbc::Dbc;
use hilbench_core::record::RecordSink;
use hilbench_core::reference::Reference;
use hilbench_core::Plant;
use hilbench_core::SimTime;
use hilbench_engine::binding::bind;
use hilbench_engine::record::{CandumpSink, McapSink};
use hilbench_engine::trial::{run_trial, TrialConfig};
use hilbench_plants::servo::{Servo, ServoParams};
use std::hint::black_box;
use std::io::Cursor;
use std::sync::atomic::AtomicBool;

const DBC: &str = include_str!("../../../scenarios/servo/servo.dbc");

fn step_trial(c: &mut Criterion) {
    let dbc = Dbc::parse(DBC).expect("the shipped DBC parses");
    let probe = Servo::new(&ServoParams::default(), 0).expect("default params");
    let bindings = bind(&dbc, probe.inputs(), probe.outputs()).expect("the shipped DBC binds");
    let reference = Reference::Step {
        t_s: 1.0,
        from: 0.0,
        to: 90.0,
    };
    let cfg = TrialConfig::new(SimTime::from_secs(15));
    let mut g = c.benchmark_group("scenario/servo_step");
    g.sample_size(50);
    g.bench_function("trial/15s", |b| {
        b.iter(|| {
            let mut plant = Servo::new(&ServoParams::default(), 1).expect("default params");
            let mut dut = ServoPi::new(&dbc, Gains { kp: 2.0, ki: 0.5 }, Params::default())
                .expect("the shipped DBC has the PI's messages");
            let out = run_trial(
                &mut plant,
                &mut dut,
                &dbc,
                &bindings,
                &reference,
                &cfg,
                &mut (),
                &AtomicBool::new(false),
            )
            .expect("trial runs");
            black_box(out.trace.len())
        })
    });
    // The same trial recorded: MCAP (zstd) into memory and candump into a sink, so the figure
    // is the encoding cost, not the disk's.
    g.bench_function("trial_recorded_mcap_candump/15s", |b| {
        b.iter(|| {
            let mut plant = Servo::new(&ServoParams::default(), 1).expect("default params");
            let mut dut = ServoPi::new(&dbc, Gains { kp: 2.0, ki: 0.5 }, Params::default())
                .expect("the shipped DBC has the PI's messages");
            let mcap =
                McapSink::new(Cursor::new(Vec::new()), "step.toml", "", &[]).expect("mcap header");
            let mut sinks = (mcap, CandumpSink::new(std::io::sink(), 1));
            sinks.begin_trial("bench", 0).expect("begin");
            let out = run_trial(
                &mut plant,
                &mut dut,
                &dbc,
                &bindings,
                &reference,
                &cfg,
                &mut sinks,
                &AtomicBool::new(false),
            )
            .expect("trial runs");
            sinks.finish().expect("finish");
            black_box(out.trace.len())
        })
    });
    g.finish();
}

criterion_group!(benches, step_trial);
criterion_main!(benches);
