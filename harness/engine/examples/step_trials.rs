//! Runs the 003 step trial N times (default 20), unrecorded, for profilers: instruction counts
//! under `valgrind --tool=callgrind` are repeatable where wall-clock times on a shared machine
//! are not. `cargo run --release -p hilbench-engine --example step_trials -- 20`

use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::dbc::Dbc;
use hilbench_core::reference::Reference;
use hilbench_core::{Plant, SimTime};
use hilbench_engine::binding::bind;
use hilbench_engine::trial::{run_trial, TrialConfig};
use hilbench_plants::servo::{Servo, ServoParams};
use std::sync::atomic::AtomicBool;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: u32 = std::env::args().nth(1).map_or(Ok(20), |a| a.parse())?;
    let dbc = Dbc::parse(include_str!("../../../scenarios/servo/servo.dbc"))?;
    let probe = Servo::new(&ServoParams::default(), 0)?;
    let bindings = bind(&dbc, probe.inputs(), probe.outputs())?;
    let reference = Reference::Step {
        t_s: 1.0,
        from: 0.0,
        to: 90.0,
    };
    let cfg = TrialConfig::new(SimTime::from_secs(15));
    let mut frames = 0;
    for k in 0..n {
        let mut plant = Servo::new(&ServoParams::default(), u64::from(k))?;
        let mut dut = ServoPi::new(&dbc, Gains { kp: 2.0, ki: 0.5 }, Params::default())?;
        let out = run_trial(
            &mut plant,
            &mut dut,
            &dbc,
            &bindings,
            &reference,
            &cfg,
            &mut (),
            &AtomicBool::new(false),
        )?;
        frames += out.bus.frames;
    }
    println!("{n} trials, {frames} frames");
    Ok(())
}
