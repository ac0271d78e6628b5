//! The AVR adapter's speed: one 15 s trial of the servo step test (003 section 6.2) with 003's
//! PI as firmware on a simulated ATmega2560, the servo plant and the simulated bus included,
//! wired by pins (`servo_pi`, step_avr.toml) and over CAN through the emulated MCP2515
//! (`servo_pi_can`, step_avr_can.toml), against the same trial with the in-process reference
//! PI. Simulated seconds per wall second is 15 s divided by the time criterion reports.
//!
//! `cargo bench -p hilbench-dut --features avr --bench avr` (needs avr-gcc and make to build the
//! firmware: apt-get install gcc-avr avr-libc make).

use criterion::{criterion_group, criterion_main, Criterion};
use hilbench_controllers::servo_pi::{Gains, Params, ServoPi};
use hilbench_core::dbc::Dbc;
use hilbench_core::scenario::{DbcSource, Scenario};
use hilbench_core::Controller;
use hilbench_dut::external::avr::{AvrConfig, AvrDut};
use hilbench_engine::run::{run_scenario, CaseSpec, Rig};
use hilbench_engine::trial::Pacing;
use hilbench_plants::servo::{Servo, ServoParams};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `make` in `dut-adapters/firmware/<source>`, Kp = 2, Ki = 0.5.
fn firmware(source: &str) -> PathBuf {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bench_{source}.elf"));
    let status = std::process::Command::new("make")
        .args(["-s", "-B", "-C"])
        .arg(repo().join("dut-adapters/firmware").join(source))
        .arg(format!("OUT={}", out.display()))
        .args(["KP=2", "KI=0.5"])
        .status()
        .expect("make (and avr-gcc) run");
    assert!(status.success(), "the firmware builds");
    out
}

fn load(name: &str) -> (Scenario, Dbc) {
    let mut sc = Scenario::load(&repo().join("scenarios/servo").join(name)).expect("scenario");
    sc.trials = 1;
    let dbc = match &sc.dbc {
        DbcSource::Default => {
            Dbc::parse(include_str!("../../scenarios/servo/servo.dbc")).expect("dbc")
        }
        DbcSource::File { text, .. } => Dbc::parse(text).expect("dbc"),
    };
    (sc, dbc)
}

/// One trial of `sc` with the controller `dut` builds.
fn trial(sc: &Scenario, dbc: &Dbc, dut: &dyn Fn() -> Box<dyn Controller>) {
    let plant = ServoParams::from_table(&sc.plant_params).expect("plant");
    let cases = [CaseSpec {
        label: "Kp=2 Ki=0.5".into(),
        params: Vec::new(),
    }];
    let mut build = |_case: usize, seed: u64| -> Result<Rig, String> {
        let servo = Servo::new(&plant, seed).map_err(|e| e.to_string())?;
        Ok((Box::new(servo), dut()))
    };
    let out = run_scenario(
        sc,
        dbc,
        &hilbench_plants::servo::SPEC,
        &cases,
        &mut build,
        &Pacing::Virtual,
        false,
        &mut |_, _| {},
        &mut (),
        &AtomicBool::new(false),
    )
    .expect("runs");
    assert!(out.result.passed);
}

fn bench(c: &mut Criterion) {
    let fw = firmware("servo_pi");
    let can_fw = firmware("servo_pi_can");
    let (avr_sc, avr_dbc) = load("step_avr.toml");
    let cfg = AvrConfig::from_table(avr_sc.dut_avr.as_ref()).expect("pin map");
    let (can_sc, can_dbc) = load("step_avr_can.toml");
    let can_cfg = AvrConfig::from_table(can_sc.dut_avr.as_ref()).expect("pin map");
    let (ref_sc, ref_dbc) = load("step.toml");
    let gains = Gains { kp: 2.0, ki: 0.5 };
    let mut g = c.benchmark_group("avr");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("servo_step/firmware_15s", |b| {
        b.iter(|| {
            trial(&avr_sc, &avr_dbc, &|| {
                Box::new(AvrDut::load(&fw, &cfg, &avr_dbc, avr_sc.bitrate).expect("firmware loads"))
            })
        })
    });
    g.bench_function("servo_step/can_firmware_15s", |b| {
        b.iter(|| {
            trial(&can_sc, &can_dbc, &|| {
                Box::new(
                    AvrDut::load(&can_fw, &can_cfg, &can_dbc, can_sc.bitrate)
                        .expect("firmware loads"),
                )
            })
        })
    });
    g.bench_function("servo_step/reference_15s", |b| {
        b.iter(|| {
            trial(&ref_sc, &ref_dbc, &|| {
                Box::new(ServoPi::new(&ref_dbc, gains, Params::default()).expect("pi"))
            })
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
