//! The controller side of the SocketCAN proof (`scripts/vmcan-test.sh`): the 003 reference PI
//! (ServoPi, speaking the shipped servo DBC) on a CAN interface in real time, stepped every 5 ms
//! on the wall clock by `run_controller_on_socketcan`.
//!
//! ```text
//! vmcan_controller [IFACE [DURATION_S [KP [KI]]]]     defaults: vcan0 4 2 0.5
//! vmcan_controller IFACE lockstep [KP [KI]]          one lockstep trial, until the harness ends it
//! ```
//!
//! In lockstep it answers each `HarnessSync` (`run_controller_on_socketcan_lockstep`), stepping
//! the PI at 1 ms + k·5 ms, the harness's wake-up times.
//!
//! Exits 0 when it stepped, received frames and sent frames; 1 otherwise.

use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::dbc::Dbc;
use hilbench_dut::external::socketcan::{
    run_controller_on_socketcan, run_controller_on_socketcan_lockstep,
};
use hilbench_dut::external::SyncIds;
use std::process::ExitCode;
use std::time::Duration;

fn arg<T: std::str::FromStr>(args: &[String], i: usize, default: T) -> Result<T, String> {
    match args.get(i) {
        None => Ok(default),
        Some(s) => s
            .parse()
            .map_err(|_| format!("argument {i} `{s}` is not valid")),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let run = || -> Result<bool, String> {
        let iface = args.get(1).cloned().unwrap_or_else(|| "vcan0".into());
        let lockstep = args.get(2).map(String::as_str) == Some("lockstep");
        let kp: f64 = arg(&args, 3, 2.0)?;
        let ki: f64 = arg(&args, 4, 0.5)?;
        let dbc = Dbc::parse(include_str!("../../scenarios/servo/servo.dbc"))
            .map_err(|e| e.to_string())?;
        let mut pi =
            ServoPi::new(&dbc, Gains { kp, ki }, Params::default()).map_err(|e| e.to_string())?;
        let period = Duration::from_millis(5);
        let stats = if lockstep {
            let phase = Duration::from_millis(1);
            let sync = SyncIds::from_dbc(&dbc);
            let idle = Duration::from_secs(30);
            run_controller_on_socketcan_lockstep(&mut pi, &iface, period, phase, sync, idle)
                .map_err(|e| e.to_string())?
        } else {
            let duration_s: f64 = arg(&args, 2, 4.0)?;
            let duration = Duration::try_from_secs_f64(duration_s).map_err(|e| e.to_string())?;
            run_controller_on_socketcan(&mut pi, &iface, duration, period)
                .map_err(|e| e.to_string())?
        };
        println!(
            "controller{}: {} steps, {} frames in, {} frames out, {} echoes dropped, {} overruns, max lateness {:.3} ms, integrator {:.4}",
            if lockstep { " (lockstep)" } else { "" },
            stats.steps,
            stats.frames_in,
            stats.frames_out,
            stats.echoes_dropped,
            stats.overruns,
            stats.max_lateness_s * 1e3,
            pi.pi().integral
        );
        Ok(stats.steps > 0 && stats.frames_in > 0 && stats.frames_out > 0)
    };
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            println!("controller: FAIL (no traffic)");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("controller: error: {e}");
            ExitCode::from(1)
        }
    }
}
