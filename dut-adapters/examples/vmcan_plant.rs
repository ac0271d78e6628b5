//! The plant side of the SocketCAN proof (`scripts/vmcan-test.sh`): the servo plant under
//! `run_trial`, with a [`SocketCanDut`] on a CAN interface as its controller, paced by the
//! engine's wall-clock pacer. The controller is another process on the other side of the
//! interface (`vmcan_controller`).
//!
//! ```text
//! vmcan_plant [IFACE [DURATION_S]]     defaults: vcan0 3
//! vmcan_plant IFACE DURATION_S lockstep
//! ```
//!
//! With `lockstep` the trial over the interface runs in virtual time, in lockstep with
//! `vmcan_controller IFACE lockstep`, and must give the in-process trial's trace bit for bit.
//!
//! A 0 → 90° step at 0.5 s. It also runs the same trial with the in-process ServoPi in virtual
//! time and prints both step responses. Exits 0 when the trial finished (no watchdog), commands
//! came back over the interface and the servo settled near the target (within 5°); 1 otherwise.

use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::dbc::Dbc;
use hilbench_core::reference::Reference;
use hilbench_core::{Controller, Plant, SimTime};
use hilbench_dut::external::socketcan::{Mode, SocketCanDut};
use hilbench_engine::binding::bind;
use hilbench_engine::metrics::step::{step_metrics, StepSpec};
use hilbench_engine::trial::{run_trial, Pacing, TrialConfig, TrialOutput};
use hilbench_plants::servo::{probe, Servo, ServoParams};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

const STEP_T_S: f64 = 0.5;

fn trial(dut: &mut dyn Controller, duration_s: f64, pacing: Pacing) -> Result<TrialOutput, String> {
    let dbc =
        Dbc::parse(include_str!("../../scenarios/servo/servo.dbc")).map_err(|e| e.to_string())?;
    let mut plant = Servo::new(&ServoParams::default(), 1).map_err(|e| e.to_string())?;
    let bindings = bind(&dbc, plant.inputs(), plant.outputs()).map_err(|e| e.to_string())?;
    let cfg = TrialConfig {
        // Generous for an emulated VM: the command must come back through another process.
        watchdog: Some(SimTime::from_millis(250)),
        pacing,
        ..TrialConfig::new(SimTime::from_secs_f64(duration_s).ok_or("bad duration")?)
    };
    let reference = Reference::Step {
        t_s: STEP_T_S,
        from: 0.0,
        to: 90.0,
    };
    run_trial(
        &mut plant,
        dut,
        &dbc,
        &bindings,
        &reference,
        &cfg,
        &mut (),
        &AtomicBool::new(false),
    )
    .map_err(|e| e.to_string())
}

fn summary(label: &str, out: &TrialOutput) -> Option<f64> {
    let t = &out.trace.t_s;
    let y = &out.trace.probes[probe::SHAFT_ANGLE];
    let spec = StepSpec {
        t_step_s: STEP_T_S,
        initial: 0.0,
        target: 90.0,
        band_frac: 0.05,
        steady_window_s: 0.5,
    };
    let m = step_metrics(t, y, &spec).ok();
    let last = y.last().copied();
    println!(
        "{label}: end {:?}, {} wake-ups, {} frames on the simulated bus, heartbeat lapses {}, rise {:?} s, overshoot {:.2} %, settling {:?} s, final angle {:.2} deg",
        out.end,
        out.dut_wakeups,
        out.bus.frames,
        out.heartbeat_lapses,
        m.as_ref().and_then(|m| m.rise_time_s).map(|x| (x * 1e3).round() / 1e3),
        m.as_ref().map_or(f64::NAN, |m| m.overshoot_pct),
        m.as_ref().and_then(|m| m.settling_time_s).map(|x| (x * 1e3).round() / 1e3),
        last.unwrap_or(f64::NAN),
    );
    last
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let iface = args.get(1).cloned().unwrap_or_else(|| "vcan0".into());
    let duration_s: f64 = match args.get(2).map(|s| s.parse()) {
        None => 3.0,
        Some(Ok(d)) => d,
        Some(Err(_)) => {
            eprintln!("plant: DURATION_S must be a number");
            return ExitCode::from(2);
        }
    };
    let run = || -> Result<bool, String> {
        let dbc = Dbc::parse(include_str!("../../scenarios/servo/servo.dbc"))
            .map_err(|e| e.to_string())?;
        let mut reference = ServoPi::new(&dbc, Gains { kp: 2.0, ki: 0.5 }, Params::default())
            .map_err(|e| e.to_string())?;
        let virtual_out = trial(&mut reference, duration_s, Pacing::Virtual)?;
        summary("in-process ServoPi, virtual time", &virtual_out);
        if args.get(3).map(String::as_str) == Some("lockstep") {
            let mut dut = SocketCanDut::open(
                &iface,
                Mode::Lockstep {
                    timeout: Duration::from_secs(5),
                },
            )
            .map_err(|e| e.to_string())?;
            let wall = Instant::now();
            let out = trial(&mut dut, duration_s, Pacing::Virtual)?;
            let wall_s = wall.elapsed().as_secs_f64();
            summary(&format!("ServoPi over SocketCAN {iface}, lockstep"), &out);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let same = bits(&out.trace.t_s) == bits(&virtual_out.trace.t_s)
                && out.trace.probes.len() == virtual_out.trace.probes.len()
                && out
                    .trace
                    .probes
                    .iter()
                    .zip(&virtual_out.trace.probes)
                    .all(|(a, b)| bits(a) == bits(b))
                && out.end == virtual_out.end;
            println!(
                "plant (lockstep): wall {wall_s:.3} s for {duration_s} s, {} ticks; trace {} the in-process trial's",
                out.dut_wakeups,
                if same { "identical to" } else { "DIFFERS from" }
            );
            return Ok(same);
        }
        let mut dut = SocketCanDut::open(&iface, Mode::RealTime).map_err(|e| e.to_string())?;
        let wall = Instant::now();
        let pacing = Pacing::WallClock {
            spin: Duration::from_micros(200),
            // Half the 0.1 s watchdog: a stall of the emulated VM longer than that ends the
            // trial as the host's fault before the watchdog could blame the controller.
            max_stall: Duration::from_millis(50),
            scheduling: "normal scheduler".into(),
        };
        let out = trial(&mut dut, duration_s, pacing)?;
        let wall_s = wall.elapsed().as_secs_f64();
        let last = summary(&format!("ServoPi over SocketCAN {iface}, real time"), &out);
        let s = dut.stats();
        let late = out
            .realtime
            .as_ref()
            .map(|r| r.period_error.clone())
            .unwrap_or_default();
        println!(
            "plant: wall {wall_s:.3} s for {duration_s} s, wake-up lateness p50 {:.0} us, p99 {:.0} us, max {:.3} ms, {} overruns; {} frames written to {iface}, {} read, {} echoes dropped, {} error frames, {} deferred writes",
            late.p50_us,
            late.p99_us,
            late.max_us / 1e3,
            out.realtime.as_ref().map_or(0, |r| r.overruns),
            s.written, s.read, s.echoes_dropped, s.error_frames, s.deferred_writes
        );
        // The figures scripts/bench.sh puts in the README's latency table (µs).
        for (what, l) in [
            ("command over the bus", &out.bus.command_latency),
            ("command to motion", &out.bus.command_to_motion),
            (
                "in-process command to motion",
                &virtual_out.bus.command_to_motion,
            ),
        ] {
            if let Some(l) = l {
                println!(
                    "latency: {what}: n {} p50 {:.0} p95 {:.0} p99 {:.0} max {:.0} us",
                    l.n, l.p50_us, l.p95_us, l.p99_us, l.max_us
                );
            }
        }
        let finished = out.end == hilbench_core::result::EndReason::Finished;
        let settled = last.is_some_and(|a| (a - 90.0).abs() < 5.0);
        Ok(finished && s.read > 0 && settled)
    };
    match run() {
        Ok(true) => {
            println!("plant: PASS");
            ExitCode::SUCCESS
        }
        Ok(false) => {
            println!("plant: FAIL");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("plant: error: {e}");
            ExitCode::from(1)
        }
    }
}
