//! `--dut avr:` end to end (feature `avr`): 003's PI as AVR firmware
//! (`dut-adapters/firmware/servo_pi`), built from source with avr-gcc, graded on the servo
//! plant through simavr against the in-process reference PI; two runs to the bit; bad firmware
//! files and broken firmwares (`dut-adapters/firmware/faulty`) each a clear error or graded
//! reason; the planted defect (the anti-windup removed) caught by the step test. The same PI
//! over CAN (`dut-adapters/firmware/servo_pi_can`, through the emulated MCP2515): graded
//! against the pins firmware and the reference, to the bit on two runs, and its broken builds
//! (no MCP2515 initialisation, the wrong bit rate) and pin maps each a clear reason.
//!
//! Without avr-gcc on the machine every test here says so and passes vacuously; CI installs it
//! (`.ci/run`).
#![cfg(feature = "avr")]

mod common;

use common::{hilbench, repo, s, scratch, stdout};
use std::path::{Path, PathBuf};
use std::process::Command;

fn have_avr_gcc() -> bool {
    let ok = Command::new("avr-gcc")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!("skipped: avr-gcc is missing (apt-get install gcc-avr avr-libc)");
    }
    ok
}

/// `make` in `dut-adapters/firmware/servo_pi` with `vars`, into `dir/name.elf`.
fn servo_firmware(dir: &Path, name: &str, vars: &[&str]) -> PathBuf {
    make_firmware("servo_pi", dir, name, vars)
}

/// `make` in `dut-adapters/firmware/servo_pi_can` with `vars`, into `dir/name.elf`.
fn can_firmware(dir: &Path, name: &str, vars: &[&str]) -> PathBuf {
    make_firmware("servo_pi_can", dir, name, vars)
}

fn make_firmware(source: &str, dir: &Path, name: &str, vars: &[&str]) -> PathBuf {
    let out = dir.join(format!("{name}.elf"));
    let o = Command::new("make")
        .arg("-s")
        .arg("-B")
        .arg("-C")
        .arg(repo().join("dut-adapters/firmware").join(source))
        .arg(format!("OUT={}", out.display()))
        .args(vars)
        .output()
        .expect("make runs");
    assert!(
        o.status.success(),
        "make {vars:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// `faulty.c` built with `-DFAULT_<fault>` for `mcu`.
fn faulty_firmware(dir: &Path, fault: &str, mcu: &str) -> PathBuf {
    let out = dir.join(format!("faulty_{fault}_{mcu}.elf"));
    let o = Command::new("avr-gcc")
        .arg(format!("-mmcu={mcu}"))
        .args(["-DF_CPU=16000000UL", "-Os", "-Wall", "-Werror"])
        .arg(format!("-DFAULT_{fault}"))
        .arg("-o")
        .arg(&out)
        .arg(repo().join("dut-adapters/firmware/faulty/faulty.c"))
        .output()
        .expect("avr-gcc runs");
    assert!(
        o.status.success(),
        "faulty.c {fault}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).expect("result JSON");
    serde_json::from_str(&text).expect("JSON")
}

/// The mean of metric `name` in case 0.
fn mean(v: &serde_json::Value, name: &str) -> f64 {
    v["cases"][0]["summary"]
        .as_array()
        .expect("summary")
        .iter()
        .find(|m| m["name"] == name)
        .and_then(|m| m["mean"].as_f64())
        .unwrap_or_else(|| panic!("no metric {name}"))
}

fn run_avr(scenario: &str, fw: &Path, trials: &str, out: &Path) -> std::process::Output {
    hilbench(&[
        "run",
        scenario,
        "--dut",
        &format!("avr:{}", fw.display()),
        "--trials",
        trials,
        "--json",
        s(out),
        "-q",
    ])
}

#[test]
fn the_firmware_pi_grades_within_tolerance_of_the_reference_pi() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("grade");
    let fw = servo_firmware(&dir, "servo_pi", &["KP=2", "KI=0.5"]);
    let (avr, reference) = (dir.join("avr.json"), dir.join("ref.json"));
    let o = run_avr("scenarios/servo/step_avr.toml", &fw, "4", &avr);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    // The reference PI with the same gains on the same plant (step.toml's case 0, Kp = 2,
    // Ki = 0.5), where the plant frames the commands into 20 ms pulses itself.
    let o = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--case",
        "0",
        "--trials",
        "4",
        "--json",
        s(&reference),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let (a, r) = (json(&avr), json(&reference));
    assert_eq!(a["passed"], true);
    for t in a["cases"][0]["trials"].as_array().expect("trials") {
        assert_eq!(t["end"]["kind"], "finished", "{t}");
    }
    let d = |m: &str| (mean(&a, m) - mean(&r, m), mean(&a, m), mean(&r, m));
    // Rise time (measured 0.049 vs 0.050 s): both loops act once per 20 ms frame; the firmware's
    // pulse takes effect at its falling edge (1.43-2.3 ms into the frame, plus up to the 0.5 ms
    // poll), the plant's frame at its start, and the firmware's ADC reads happen at its own
    // Timer3 phase. A millisecond either way is that phase, not the law.
    let (diff, fw_v, ref_v) = d("rise_time_s");
    assert!(diff.abs() <= 0.003, "rise {fw_v} vs {ref_v}");
    // Overshoot (measured 3.33 vs 4.15 deg on the rig's sensor, i.e. 3 ADC codes): the firmware
    // reads its setpoint through ADC1, so 90 deg arrives as code 328 = 89.78 deg; putting it at
    // code 329 (90.05 deg) raises the firmware's overshoot to 3.68 deg (measured), so that
    // quantisation is about 0.35 deg of the gap and the pulse timing above the rest. 32-bit
    // float against f64 moves the output by under 1e-4 units, far inside the servo's 5 us
    // deadband, and the pulse's 0.5 us resolution is 0.05 units.
    let (diff, fw_v, ref_v) = d("overshoot_deg");
    assert!(diff.abs() <= 1.0, "overshoot {fw_v} vs {ref_v}");
    // Settling (measured 0.086 vs 0.085 s): the same phase effects as the rise.
    let (diff, fw_v, ref_v) = d("settling_time_s");
    assert!(diff.abs() <= 0.01, "settling {fw_v} vs {ref_v}");
    // Steady state (measured 0.18 vs 0.15 deg): the firmware holds code 328 (89.78 deg), not 90;
    // both are within a code of the target and dominated by the sensor's noise and spikes.
    let (diff, fw_v, ref_v) = d("steady_state_error_deg");
    assert!(diff.abs() <= 0.3, "steady state {fw_v} vs {ref_v}");
}

#[test]
fn two_runs_of_the_firmware_are_identical_to_the_bit() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("determinism");
    let fw = servo_firmware(&dir, "servo_pi", &["KP=2", "KI=0.5"]);
    let (a, b) = (dir.join("a.json"), dir.join("b.json"));
    for out in [&a, &b] {
        let o = run_avr("scenarios/servo/step_avr.toml", &fw, "2", out);
        assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    }
    let (ta, tb) = (
        std::fs::read_to_string(&a).expect("a"),
        std::fs::read_to_string(&b).expect("b"),
    );
    assert!(ta.contains("overshoot_deg"));
    assert_eq!(ta, tb, "two runs of the same firmware differ");
}

#[test]
fn bad_firmware_files_are_refused_with_a_reason() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("bad-files");
    let scenario = "scenarios/servo/step_avr.toml";
    let refused = |fw: &Path, want: &str| {
        let o = run_avr(scenario, fw, "1", &dir.join("x.json"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", fw.display());
        assert!(
            err.contains(want),
            "{}: want {want:?} in {err}",
            fw.display()
        );
        assert!(!err.contains("panicked"), "{err}");
    };
    refused(&dir.join("missing.elf"), "No such file");
    let good = servo_firmware(&dir, "servo_pi", &[]);
    let bytes = std::fs::read(&good).expect("elf");
    let cut = dir.join("truncated.elf");
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).expect("write");
    refused(&cut, "truncated");
    std::fs::write(dir.join("text.elf"), b"not firmware\n").expect("write");
    refused(&dir.join("text.elf"), "not an ELF file");
    refused(
        &faulty_firmware(&dir, "SILENT", "atmega328p"),
        "built for avr5 (e_flags 0x5), but the atmega2560 is avr6",
    );
    // The harness itself: an x86-64 (or other host) ELF.
    refused(
        Path::new(env!("CARGO_BIN_EXE_hilbench")),
        "not for the AVR (EM_AVR = 83)",
    );
}

#[test]
fn a_pin_map_naming_a_pin_the_mcu_lacks_names_the_file_and_field() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("pins");
    let fw = faulty_firmware(&dir, "SILENT", "atmega328p");
    let text = std::fs::read_to_string(repo().join("scenarios/servo/step_avr.toml"))
        .expect("scenario")
        .replace("mcu = \"atmega2560\"", "mcu = \"atmega328p\"")
        .replace("pin = \"PB5\"", "pin = \"PL3\"")
        // The copy lives in the scratch directory: the shipped DBC and the plant's own defaults.
        .replace("dbc = \"servo_pins.dbc\"", "")
        .replace("calibration = \"servo_003.cal.toml\"", "");
    let file = dir.join("pins.toml");
    std::fs::write(&file, text).expect("write");
    let o = run_avr(s(&file), &fw, "1", &dir.join("x.json"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("pins.toml"), "{err}");
    assert!(err.contains("dut.avr.pwm.pin"), "{err}");
    assert!(err.contains("the atmega328p has no port L"), "{err}");
}

#[test]
fn broken_firmwares_end_their_trial_with_the_mcu_state() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("faulty");
    // (fault, end kind, text in the reason)
    let cases = [
        (
            "SILENT",
            "dut_timed_out",
            "no servo pulse on PB5 from the start",
        ),
        ("STOP", "dut_timed_out", "the pulses on PB5 stopped"),
        (
            "LONG_PULSE",
            "controller_failed",
            "outside the servo's 500..=2500 µs",
        ),
        (
            "HANG",
            "controller_failed",
            "a jump to itself with interrupts off",
        ),
        (
            "RETURN",
            "controller_failed",
            "a jump to itself with interrupts off",
        ),
        ("SLEEP", "controller_failed", "sleep with interrupts off"),
        ("WATCHDOG", "controller_failed", "the MCU reset itself"),
        ("BAD_JUMP", "controller_failed", "the PC left the program"),
        ("NULL_JUMP", "controller_failed", "a null function pointer"),
        ("UART_FLOOD", "dut_timed_out", "last lines: \""),
    ];
    for (fault, kind, want) in cases {
        let fw = faulty_firmware(&dir, fault, "atmega2560");
        let out = dir.join(format!("{fault}.json"));
        let o = run_avr("scenarios/servo/step_avr.toml", &fw, "1", &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{fault}: {err}");
        let v = json(&out);
        let end = &v["cases"][0]["trials"][0]["end"];
        assert_eq!(end["kind"], kind, "{fault}: {end}");
        let message = end["message"].as_str().expect("message");
        assert!(message.contains(want), "{fault}: {message}");
        // The MCU's state is in every reason.
        assert!(
            message.contains("PC 0x") && message.contains("cycle "),
            "{message}"
        );
        assert!(message.contains("UART0"), "{message}");
        // The UART's capture is bounded: a flood leaves a short reason.
        assert!(message.len() < 2000, "{fault}: {} bytes", message.len());
    }
}

#[test]
fn the_step_test_catches_the_firmware_without_anti_windup() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("windup");
    let vars = ["KP=1", "KI=0.2", "OUTPUT_LIMIT=15"];
    let good = servo_firmware(&dir, "clamped", &vars);
    let mut broken_vars = vars.to_vec();
    broken_vars.push("DEFECT=no_anti_windup");
    let broken = servo_firmware(&dir, "no_anti_windup", &broken_vars);
    let scenario = "scenarios/servo/windup_avr.toml";
    let (g, b) = (dir.join("good.json"), dir.join("broken.json"));
    let o = run_avr(scenario, &good, "2", &g);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let o = run_avr(scenario, &broken, "2", &b);
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
    // Measured: settling 0.27 s with the clamp, 2.7 s without (1 s allowed); the wound-up
    // integrator holds the shaft below the target after the step.
    let settling = |v: &serde_json::Value| mean(v, "settling_time_s");
    assert!(settling(&json(&g)) < 1.0);
    assert!(settling(&json(&b)) > 1.5, "{}", settling(&json(&b)));
}

const CAN_SCENARIO: &str = "scenarios/servo/step_avr_can.toml";

#[test]
fn the_can_firmware_grades_like_the_reference_and_the_pins_firmware() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("can-grade");
    let can = can_firmware(&dir, "servo_pi_can", &["KP=2", "KI=0.5"]);
    let pins = servo_firmware(&dir, "servo_pi", &["KP=2", "KI=0.5"]);
    let (c, p, r) = (
        dir.join("can.json"),
        dir.join("pins.json"),
        dir.join("ref.json"),
    );
    let o = run_avr(CAN_SCENARIO, &can, "4", &c);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let o = run_avr("scenarios/servo/step_avr.toml", &pins, "4", &p);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let o = hilbench(&[
        "run",
        "scenarios/servo/step.toml",
        "--case",
        "0",
        "--trials",
        "4",
        "--json",
        s(&r),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let (c, p, r) = (json(&c), json(&p), json(&r));
    assert_eq!(c["passed"], true);
    let trials = c["cases"][0]["trials"].as_array().expect("trials");
    for t in trials {
        assert_eq!(t["end"]["kind"], "finished", "{t}");
    }
    // The firmware is reached like any other DUT: its result names the AVR.
    assert!(
        c["dut"]["transport"]
            .as_str()
            .is_some_and(|t| t.contains("atmega2560")),
        "{}",
        c["dut"]
    );
    let d = |a: &serde_json::Value, b: &serde_json::Value, m: &str| {
        (mean(a, m) - mean(b, m), mean(a, m), mean(b, m))
    };
    // Against the reference, both loops see the same frames and their commands reach the plant
    // the same way (the plant frames them into its 20 ms pulses). What differs is CAN timing:
    // the firmware steps on each ServoFeedback frame (130 µs into each 5 ms period) with the
    // setpoint of the period before (ServoSetpoint comes 136 µs after it), so it sees the step
    // up to 5 ms late; its command leaves at the next 0.5 ms poll after about 50 µs of SPI
    // (22 bytes at 8 MHz SCK, 2 µs a byte here with SPI2X) and the MCU's float arithmetic. The
    // reference wakes at 1 ms into each period. Both land in the same 20 ms pulse frame unless
    // the shift crosses its edge, so rise and settling move by at most a little: measured
    // 0.0501 vs 0.0501 s and 0.0856 vs 0.0854 s. 32-bit float moves the output by under 1e-4
    // units; both are encoded at the DBC's 0.01.
    let (diff, fw, re) = d(&c, &r, "rise_time_s");
    assert!(diff.abs() <= 0.002, "rise {fw} vs {re}");
    let (diff, fw, re) = d(&c, &r, "settling_time_s");
    assert!(diff.abs() <= 0.005, "settling {fw} vs {re}");
    // Overshoot (measured equal, 4.154 deg): the same setpoint (90.00 deg, exact in the DBC's
    // 0.01 deg, where the pins firmware reads it through its ADC) and the same law.
    let (diff, fw, re) = d(&c, &r, "overshoot_deg");
    assert!(diff.abs() <= 0.3, "overshoot {fw} vs {re}");
    // Steady state (measured 0.157 vs 0.151 deg): within one ADC code (0.27 deg), dominated by
    // the sensor's noise and spikes meeting each loop's sampling instants.
    let (diff, fw, re) = d(&c, &r, "steady_state_error_deg");
    assert!(diff.abs() <= 0.27, "steady state {fw} vs {re}");
    // Against the pins firmware: the same PI, but the pins firmware reads its setpoint through
    // ADC1 (90 deg as code 328 = 89.78 deg) and its pulse acts at its falling edge in its own
    // frame; the tolerances of the pins test against the reference apply (measured: overshoot
    // 4.15 vs 3.33 deg, rise 0.050 vs 0.049 s).
    let (diff, fw, pi) = d(&c, &p, "overshoot_deg");
    assert!(diff.abs() <= 1.0, "overshoot {fw} vs pins {pi}");
    let (diff, fw, pi) = d(&c, &p, "rise_time_s");
    assert!(diff.abs() <= 0.003, "rise {fw} vs pins {pi}");
}

#[test]
fn two_runs_of_the_can_firmware_are_identical_to_the_bit() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("can-determinism");
    let fw = can_firmware(&dir, "servo_pi_can", &[]);
    let (a, b) = (dir.join("a.json"), dir.join("b.json"));
    for out in [&a, &b] {
        let o = run_avr(CAN_SCENARIO, &fw, "2", out);
        assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    }
    let (ta, tb) = (
        std::fs::read_to_string(&a).expect("a"),
        std::fs::read_to_string(&b).expect("b"),
    );
    assert!(ta.contains("overshoot_deg"));
    assert_eq!(ta, tb, "two runs of the same firmware differ");
}

#[test]
fn broken_can_firmwares_end_their_trial_with_the_mcp2515_state() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("can-broken");
    // (defect, end kind, texts in the reason)
    let cases: [(&str, &str, &[&str]); 2] = [
        (
            "no_init",
            "dut_timed_out",
            &[
                "no frame from the MCP2515 on the bus from the start",
                "never initialised: no SPI traffic",
                "no MCP2515 init (planted defect)",
            ],
        ),
        (
            // 1 Mbit/s on the 500 kbit/s bus: its first frame (a heartbeat) ends in error
            // frames, retransmitted until TEC reaches 128.
            "wrong_bitrate",
            "controller_failed",
            &[
                "the MCP2515 went error-passive",
                "1000000 bit/s",
                "on a 500000 bit/s bus",
                "0 frames sent",
            ],
        ),
    ];
    for (defect, kind, wants) in cases {
        let fw = can_firmware(&dir, defect, &[&format!("DEFECT={defect}")]);
        let out = dir.join(format!("{defect}.json"));
        let o = run_avr(CAN_SCENARIO, &fw, "1", &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{defect}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        let v = json(&out);
        let end = &v["cases"][0]["trials"][0]["end"];
        assert_eq!(end["kind"], kind, "{defect}: {end}");
        let message = end["message"].as_str().expect("message");
        for want in wants {
            assert!(
                message.contains(want),
                "{defect}: want {want:?} in {message}"
            );
        }
        assert!(message.contains("PC 0x"), "{message}");
        if defect == "wrong_bitrate" {
            // Error-passive is TEC >= 128, and with no frame ever sent each error frame was
            // one failed attempt of TEC += 8.
            let number = |before: &str| -> u64 {
                let at = message.find(before).expect("field") + before.len();
                let digits: String = message[at..]
                    .chars()
                    .take_while(|c| c.is_ascii_digit())
                    .collect();
                digits.parse().expect("a number")
            };
            let tec = number("TEC ");
            let errors = number("frames sent, ");
            assert!(tec >= 128, "{message}");
            assert_eq!(tec, 8 * errors, "{message}");
            // The bus's summary counts them.
            let bus = &v["cases"][0]["trials"][0]["bus"];
            assert_eq!(bus["error_frames"].as_u64(), Some(errors), "{bus}");
        }
    }
}

#[test]
fn an_mcp2515_pin_the_mcu_lacks_names_the_file_and_field() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("can-pins");
    let fw = faulty_firmware(&dir, "SILENT", "atmega328p");
    let base = std::fs::read_to_string(repo().join(CAN_SCENARIO))
        .expect("scenario")
        .replace("mcu = \"atmega2560\"", "mcu = \"atmega328p\"")
        .replace("calibration = \"servo_003.cal.toml\"", "");
    // The 328P has ports B-D: PE4 (the Mega's pin 2) is not there; nor is a bit 8.
    for (text, field, want) in [
        (
            base.clone(),
            "dut.avr.mcp2515.int",
            "the atmega328p has no port E",
        ),
        (
            base.replace("int = \"PE4\"", "int = \"PD2\"")
                .replace("cs = \"PB0\"", "cs = \"PB8\""),
            "dut.avr.mcp2515.cs",
            "the bit must be 0..=7",
        ),
    ] {
        let file = dir.join("pins.toml");
        std::fs::write(&file, text).expect("write");
        let o = run_avr(s(&file), &fw, "1", &dir.join("x.json"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("pins.toml"), "{err}");
        assert!(err.contains(field), "{err}");
        assert!(err.contains(want), "{err}");
    }
}

#[test]
fn bus_faults_and_recording_reach_the_can_firmware_like_any_dut() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("can-faults");
    let fw = can_firmware(&dir, "servo_pi_can", &[]);
    // The scenario with a bit error on a fifth of the firmware's ServoCommand frames (0x020),
    // beside a copy of its calibration.
    for f in ["step_avr_can.toml", "servo_003.cal.toml"] {
        std::fs::copy(repo().join("scenarios/servo").join(f), dir.join(f)).expect("copy");
    }
    let file = dir.join("step_avr_can.toml");
    let mut text = std::fs::read_to_string(&file).expect("scenario");
    text.push_str("\n[[bus.faults]]\nkind = \"corrupt\"\nid = 0x020\nprobability = 0.2\n");
    std::fs::write(&file, text).expect("write");
    let (out, log) = (dir.join("faults.json"), dir.join("bus.log"));
    let o = hilbench(&[
        "run",
        s(&file),
        "--dut",
        &format!("avr:{}", fw.display()),
        "--trials",
        "1",
        "--json",
        s(&out),
        "--candump",
        s(&log),
        "-q",
    ]);
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&out);
    let t = &v["cases"][0]["trials"][0];
    assert_eq!(t["end"]["kind"], "finished", "{t}");
    // Each corrupted attempt is an error frame on the simulated bus (TEC += 8), then
    // retransmitted; at one in five the DUT's TEC outruns its successes (-1 each) and the node
    // goes bus-off now and then, flushing the command it had queued.
    let bus = &t["bus"];
    let errors = bus["error_frames"].as_u64().expect("error_frames");
    let bus_off = bus["bus_off"].as_u64().expect("bus_off");
    assert!(errors > 100, "{bus}");
    assert!(bus_off > 0, "{bus}");
    // The recording has the firmware's commands and heartbeats, as the bus carried them: a
    // command every 5 ms except one lost to each bus-off (recovery takes 128 x 11 bits, 2.8 ms).
    let log = std::fs::read_to_string(&log).expect("candump");
    let stamp = |l: &str| -> f64 {
        l.trim_start_matches('(')
            .split(')')
            .next()
            .and_then(|t| t.parse().ok())
            .expect("a candump time stamp")
    };
    let commands: Vec<f64> = log
        .lines()
        .filter(|l| l.contains(" 020#"))
        .map(stamp)
        .collect();
    let gaps = commands.windows(2).filter(|w| w[1] - w[0] > 0.0075).count() as u64;
    assert!(commands.len() > 2900, "{} commands", commands.len());
    assert_eq!(gaps, bus_off, "{bus}");
    let heartbeats = log.lines().filter(|l| l.contains(" 701#")).count();
    assert!((149..=151).contains(&heartbeats), "{heartbeats} heartbeats");
}

#[test]
fn an_spi_byte_takes_eight_sck_periods() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("spi-timing");
    let fw = dir.join("spi_timing.elf");
    let o = Command::new("avr-gcc")
        .args([
            "-mmcu=atmega2560",
            "-DF_CPU=16000000UL",
            "-Os",
            "-Wall",
            "-Werror",
        ])
        .arg("-o")
        .arg(&fw)
        .arg(repo().join("dut-adapters/firmware/probes/spi_timing.c"))
        .output()
        .expect("avr-gcc runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("x.json");
    let o = run_avr(CAN_SCENARIO, &fw, "1", &out);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&out);
    let message = v["cases"][0]["trials"][0]["end"]["message"]
        .as_str()
        .expect("message")
        .to_string();
    // The probe's UART line: cycles of one byte at F_CPU/2, /4 and /128.
    let line = message
        .rsplit("last lines: \"")
        .next()
        .and_then(|l| l.split('"').next())
        .expect("a UART line");
    let cycles: Vec<u64> = line
        .split(' ')
        .map(|n| n.parse().expect("a number"))
        .collect();
    // 8 SCK periods (16, 32, 1024 cycles), plus at most 16 cycles of the probe's own loop,
    // where simavr 1.6 alone takes 100 µs (1600 cycles) for each.
    for (got, sck) in cycles.iter().zip([16u64, 32, 1024]) {
        assert!((sck..=sck + 16).contains(got), "{line}: {got} for {sck}");
    }
    assert_eq!(cycles.len(), 3, "{line}");
}

#[test]
fn the_firmwares_uart_lines_reach_the_result_the_recording_and_the_log() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("uart");
    let fw = servo_firmware(&dir, "servo_pi", &[]);
    let (out, rec) = (dir.join("uart.json"), dir.join("uart.mcap"));
    let o = hilbench(&[
        "run",
        "scenarios/servo/step_avr.toml",
        "--dut",
        &format!("avr:{}", fw.display()),
        "--trials",
        "1",
        "--json",
        s(&out),
        "--record",
        s(&rec),
        "-v",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let v = json(&out);
    let events: Vec<(f64, String)> = v["cases"][0]["trials"][0]["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter(|e| e["kind"] == "uart")
        .map(|e| {
            (
                e["t_s"].as_f64().expect("t_s"),
                e["detail"].as_str().expect("detail").to_string(),
            )
        })
        .collect();
    // servo_pi.c prints "servo_pi ready" once set up, then "t=<k> …" each second of its own
    // tick count: the k-th line leaves the UART just after k s (25 characters at 115200 baud
    // take 2.2 ms), and is stamped by the next poll of the MCU.
    let (t0, first) = &events[0];
    assert_eq!(first, "UART0: servo_pi ready");
    assert!(*t0 > 0.0 && *t0 < 0.01, "{t0}");
    for (k, (t, line)) in events.iter().enumerate().skip(1) {
        assert!(line.starts_with(&format!("UART0: t={k} D=")), "{line}");
        let lag = t - k as f64;
        assert!((0.0..0.01).contains(&lag), "line {k} at {t} s");
    }
    // One line a second of the 15 s trial (the last may be cut by the trial's end).
    assert!((14..=16).contains(&events.len()), "{events:?}");
    assert!(
        stdout(&o).contains(&format!("events: uart ×{}", events.len())),
        "{}",
        stdout(&o)
    );
    // The recording has the same lines on the trial's events channel, at the same times.
    let bytes = std::fs::read(&rec).expect("recording");
    let mut recorded = Vec::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap opens") {
        let m = m.expect("message reads");
        if !m.channel.topic.ends_with("/events") {
            continue;
        }
        // The recording's events are protobuf (the default `--record-format`).
        assert_eq!(m.channel.message_encoding, "protobuf");
        let e =
            <hilbench_engine::record::proto::EventMessage as prost::Message>::decode(&m.data[..])
                .expect("a hilbench.Event");
        if e.kind == "uart" {
            assert_eq!(m.log_time, e.t_ns);
            recorded.push((e.t_ns, e.detail));
        }
    }
    assert_eq!(recorded.len(), events.len());
    for ((t_ns, a), (t_s, b)) in recorded.iter().zip(&events) {
        assert_eq!(a, b);
        assert!((*t_ns as f64 / 1e9 - t_s).abs() < 1e-9, "{t_ns} vs {t_s}");
    }
}

/// `hilbench run SCENARIO --dut avr:FW ARGS… --trials 1 --json OUT -q`.
fn run_avr_with(scenario: &str, fw: &Path, args: &[&str], out: &Path) -> std::process::Output {
    let dut = format!("avr:{}", fw.display());
    let mut all = vec!["run", scenario, "--dut", &dut, "--trials", "1"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--json", s(out), "-q"]);
    hilbench(&all)
}

#[test]
fn mcu_flags_override_the_pin_map_and_its_checks_still_apply() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("mcu-flags");
    let out = dir.join("x.json");
    let mega = servo_firmware(&dir, "servo_pi", &[]);
    let uno = servo_firmware(&dir, "servo_pi_328p", &["MCU=atmega328p"]);
    let refused = |o: std::process::Output, want: &[&str]| {
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{err}");
        for w in want {
            assert!(err.contains(w), "want {w:?} in {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    };
    // The Mega's firmware on the MCU --mcu names: the ELF check applies to it.
    refused(
        run_avr_with(
            "scenarios/servo/step_avr.toml",
            &mega,
            &["--mcu", "atmega328p"],
            &out,
        ),
        &[
            "built for avr6",
            "the atmega328p is avr5",
            "(with --mcu atmega328p)",
        ],
    );
    // And the other way round, over the 328P scenario.
    refused(
        run_avr_with(
            "scenarios/servo/step_avr_328p.toml",
            &uno,
            &["--mcu", "atmega2560"],
            &out,
        ),
        &["built for avr5", "the atmega2560 is avr6"],
    );
    // The pin map is checked against it: the CAN scenario's INT pin is on port E.
    let can = can_firmware(&dir, "servo_pi_can", &[]);
    refused(
        run_avr_with(CAN_SCENARIO, &can, &["--mcu", "atmega328p"], &out),
        &[
            "step_avr_can.toml (with --mcu atmega328p)",
            "dut.avr.mcp2515.int",
            "no port E",
        ],
    );
    refused(
        run_avr_with(
            "scenarios/servo/step_avr.toml",
            &mega,
            &["--mcu", "attiny85"],
            &out,
        ),
        &[
            "dut.avr.mcu",
            "\"attiny85\": allowed atmega2560, atmega328p",
        ],
    );
    refused(
        run_avr_with(
            "scenarios/servo/step_avr.toml",
            &mega,
            &["--mcu-hz", "40000000"],
            &out,
        ),
        &["(with --mcu-hz 40000000)", "dut.avr.f_cpu_hz"],
    );
    // Without --dut avr: there is no MCU to choose.
    refused(
        hilbench(&[
            "run",
            "scenarios/servo/step.toml",
            "--mcu",
            "atmega328p",
            "--json",
            s(&out),
            "-q",
        ]),
        &["--mcu and --mcu-hz choose the MCU that --dut avr:"],
    );
    // The Uno's firmware over the Mega's scenario, with --mcu: it runs on the 328P (its pulse
    // is on PB1, not the scenario's PB5, so the trial ends without a pulse, with a reason);
    // --mcu-hz reaches the run's DUT description.
    let o = run_avr_with(
        "scenarios/servo/step_avr.toml",
        &uno,
        &["--mcu", "atmega328p", "--mcu-hz", "8000000"],
        &out,
    );
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&out);
    let transport = v["dut"]["transport"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(transport.contains("atmega328p @ 8 MHz"), "{v}");
    let end = &v["cases"][0]["trials"][0]["end"];
    assert_eq!(end["kind"], "dut_timed_out", "{end}");
    assert!(
        end["message"]
            .as_str()
            .is_some_and(|m| m.contains("no servo pulse on PB5")),
        "{end}"
    );
}

#[test]
fn the_pi_built_for_the_328p_grades_like_the_mega_build() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("328p");
    let mega = servo_firmware(&dir, "servo_pi", &[]);
    let uno = servo_firmware(&dir, "servo_pi_328p", &["MCU=atmega328p"]);
    let (m, u) = (dir.join("mega.json"), dir.join("uno.json"));
    let o = run_avr("scenarios/servo/step_avr.toml", &mega, "3", &m);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    // The 328P build overshoots past the scenario's 5 % (see the README's comparison): a
    // graded failure, not an error.
    let o = run_avr("scenarios/servo/step_avr_328p.toml", &uno, "3", &u);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stdout(&o));
    let (m, u) = (json(&m), json(&u));
    assert!(
        u["dut"]["transport"]
            .as_str()
            .is_some_and(|t| t.contains("atmega328p")),
        "{u}"
    );
    for t in u["cases"][0]["trials"].as_array().expect("trials") {
        assert_eq!(t["end"]["kind"], "finished", "{t}");
        assert_eq!(
            t["events"][0]["detail"], "UART0: servo_pi ready",
            "the 328P build runs the same program: {t}"
        );
    }
    // The same law on the same plant: the rise (one 20 ms frame behind the step on both) and
    // the steady state agree; the overshoot differs (the README says by how much and why).
    let rise = (mean(&u, "rise_time_s"), mean(&m, "rise_time_s"));
    assert!((rise.0 - rise.1).abs() < 0.002, "{rise:?}");
    for v in [&m, &u] {
        assert!(mean(v, "steady_state_error_deg") < 1.0);
        assert!(mean(v, "settling_time_s") < 0.5);
        assert!(mean(v, "overshoot_pct") < 10.0);
    }
    // The difference is the output stage, not the MCU: the Mega with the 328P's
    // interrupt-made pulse (latched at the rising edge) overshoots as the 328P does, and both
    // by more than the Mega's hardware pulse (whose new width simavr applies to the pulse
    // already running).
    let isr = servo_firmware(&dir, "servo_pi_isr", &["PULSE=isr"]);
    let i = dir.join("isr.json");
    let o = run_avr("scenarios/servo/step_avr.toml", &isr, "3", &i);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stdout(&o));
    let i = json(&i);
    let over = |v: &serde_json::Value| mean(v, "overshoot_deg");
    assert!(
        (over(&i) - over(&u)).abs() < 0.05,
        "{} vs {}",
        over(&i),
        over(&u)
    );
    assert!(over(&u) - over(&m) > 2.0, "{} vs {}", over(&u), over(&m));
}

/// The wire time of the first ServoCommand (0x020) of a candump log whose servo_write is
/// `value`.
fn first_command(log: &str, value: f64) -> Option<f64> {
    log.lines().filter(|l| l.contains(" 020#")).find_map(|l| {
        let t: f64 = l.trim_start_matches('(').split(')').next()?.parse().ok()?;
        let hex = l.split('#').nth(1)?.trim();
        let raw = i16::from_le_bytes([
            u8::from_str_radix(hex.get(0..2)?, 16).ok()?,
            u8::from_str_radix(hex.get(2..4)?, 16).ok()?,
        ]);
        ((f64::from(raw) * 0.01 - value).abs() < 0.05).then_some(t)
    })
}

#[test]
fn simavr_applies_a_new_ocr1a_as_the_readme_says() {
    if !have_avr_gcc() {
        return;
    }
    let dir = scratch("ocr1a");
    let src = repo().join("dut-adapters/firmware/probes/ocr1a_update.c");
    for (mcu, scenario) in [
        ("atmega2560", "scenarios/servo/step_avr.toml"),
        ("atmega328p", "scenarios/servo/step_avr_328p.toml"),
    ] {
        let fw = dir.join(format!("ocr1a_{mcu}.elf"));
        let o = Command::new("avr-gcc")
            .arg(format!("-mmcu={mcu}"))
            .args(["-DF_CPU=16000000UL", "-Os", "-Wall", "-Werror", "-o"])
            .arg(&fw)
            .arg(&src)
            .output()
            .expect("avr-gcc runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (out, log) = (
            dir.join(format!("{mcu}.json")),
            dir.join(format!("{mcu}.log")),
        );
        let o = hilbench(&[
            "run",
            scenario,
            "--dut",
            &format!("avr:{}", fw.display()),
            "--trials",
            "1",
            "--json",
            s(&out),
            "--candump",
            s(&log),
            "-q",
        ]);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stdout(&o));
        let log = std::fs::read_to_string(&log).expect("candump");
        // 1500 µs is servo-write 0, 2000 µs is 50.
        assert!(
            first_command(&log, 0.0).is_some(),
            "{mcu}: no 1500 µs pulse"
        );
        let wide = first_command(&log, 50.0);
        if mcu == "atmega2560" {
            // The pulse already running when OCR1A was written (it began at 1.000 s and would
            // have ended at 1.0015 s) ends at 1.002 s, not double-buffered: its command is on
            // the wire within one 0.5 ms poll and a frame's time after (double-buffered, the
            // first wide pulse would be the next frame's, at 1.022 s).
            let t = wide.expect("the Mega takes the new width");
            assert!(
                (1.002..1.0035).contains(&t),
                "first 2000 µs pulse's command at {t} s"
            );
        } else {
            // The 328P model never takes it.
            assert_eq!(wide, None, "the 328P took the new width at {wide:?}");
        }
    }
}
