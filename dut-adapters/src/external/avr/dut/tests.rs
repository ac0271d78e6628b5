//! The AVR adapter's digital pins, end to end on a firmware built with avr-gcc.

use super::*;
use std::process::Command;

const CPM_DBC: &str = include_str!("../../../../../scenarios/cpm/cpm.dbc");

/// `firmware/probes/digital_mirror.c` for the ATmega2560, or `None` without avr-gcc.
fn mirror_firmware() -> Option<PathBuf> {
    let dir = std::env::temp_dir().join(format!("hilbench-avr-digital-{}", std::process::id()));
    std::fs::create_dir_all(&dir).ok()?;
    let out = dir.join("digital_mirror.elf");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("firmware/probes/digital_mirror.c");
    let ok = Command::new("avr-gcc")
        .args([
            "-mmcu=atmega2560",
            "-DF_CPU=16000000UL",
            "-Os",
            "-Wall",
            "-Werror",
            "-o",
        ])
        .arg(&out)
        .arg(&src)
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!("skipped: avr-gcc is missing (apt-get install gcc-avr avr-libc)");
        return None;
    }
    Some(out)
}

fn config(extra: &str) -> AvrConfig {
    let text = format!(
        "[[digital_in]]\npin = \"PD2\"\nsignal = \"CpmFeedback.limit_fwd\"\n\
         [[digital_out]]\npin = \"PD3\"\nsignal = \"CpmCommand.drive_enable\"\n{extra}"
    );
    let table: toml::Table = toml::from_str(&text).expect("toml");
    AvrConfig::from_table(Some(&table)).expect("config")
}

/// A CpmFeedback frame with the limit switch `limit`, off the wire at `t`.
fn feedback(dbc: &Dbc, limit: f64, t: SimTime) -> TimedFrame {
    let m = dbc.message("CpmFeedback").expect("CpmFeedback");
    let mut v = vec![0.0; m.signals.len()];
    v[m.signal_index("limit_fwd").expect("limit_fwd")] = limit;
    TimedFrame {
        t,
        frame: m.encode(&v).expect("encode"),
    }
}

/// The drive_enable of each frame sent, with the time of the edge it came from.
fn enables(dbc: &Dbc, tx: &Outbox) -> Vec<(f64, SimTime)> {
    let m = dbc.message("CpmCommand").expect("CpmCommand");
    let i = m.signal_index("drive_enable").expect("drive_enable");
    tx.sent()
        .iter()
        .map(|(f, sent)| {
            assert_eq!(f.id(), m.id);
            let mut v = vec![0.0; m.signals.len()];
            m.decode(f, &mut v).expect("decode");
            (v[i], *sent)
        })
        .collect()
}

#[test]
fn a_limit_input_from_the_dbc_reaches_the_firmware_and_its_output_pin_the_bus() {
    let Some(fw) = mirror_firmware() else {
        return;
    };
    let dbc = Dbc::parse(CPM_DBC).expect("dbc");
    let mut dut = AvrDut::load(&fw, &config(""), &dbc, 500_000).expect("load");
    let mut tx = Outbox::new();
    let us = SimTime::from_micros;
    // At reset the switch input is low: the firmware enables the drive within microseconds.
    tx.begin(us(1000));
    dut.step(us(1000), &[], &mut tx).expect("step");
    let got = enables(&dbc, &tx);
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].0, 1.0);
    assert!(got[0].1 < us(20), "enabled at {:?}", got[0].1);
    // The switch closes (limit_fwd = 1 off the wire at 1.5 ms): the drive is disabled a few
    // loop iterations later, stamped with the pin's edge.
    for (t, limit, want) in [(1500, 1.0, 0.0), (2500, 0.0, 1.0), (3500, 1.0, 0.0)] {
        let now = us(t + 500);
        tx.begin(now);
        dut.step(now, &[feedback(&dbc, limit, us(t))], &mut tx)
            .expect("step");
        let got = enables(&dbc, &tx);
        assert_eq!(got.len(), 1, "at {t} µs: {got:?}");
        assert_eq!(got[0].0, want, "at {t} µs");
        let lag = got[0].1.saturating_sub(us(t));
        assert!(
            got[0].1 >= us(t) && lag < us(5),
            "at {t} µs: edge at {:?}",
            got[0].1
        );
    }
    // The same level again changes nothing: no frame.
    tx.begin(us(5000));
    dut.step(us(5000), &[feedback(&dbc, 1.0, us(4500))], &mut tx)
        .expect("step");
    assert!(tx.is_empty(), "{tx:?}");
    assert_eq!(dut.pulses(), 0);
}

#[test]
fn an_active_low_input_inverts_and_an_output_shares_no_message_with_the_pulse() {
    let Some(fw) = mirror_firmware() else {
        return;
    };
    let dbc = Dbc::parse(CPM_DBC).expect("dbc");
    // Active low: limit_fwd = 0 drives the pin high, so the firmware disables the drive.
    let mut cfg = config("");
    cfg.digital_in[0].active_low = true;
    let mut dut = AvrDut::load(&fw, &cfg, &dbc, 500_000).expect("load");
    let mut tx = Outbox::new();
    let us = SimTime::from_micros;
    tx.begin(us(1000));
    dut.step(us(1000), &[feedback(&dbc, 0.0, us(500))], &mut tx)
        .expect("step");
    let got = enables(&dbc, &tx);
    // Enabled at reset (the pin starts low), then disabled when the frame drives it high.
    assert_eq!(
        got.iter().map(|g| g.0).collect::<Vec<_>>(),
        [1.0, 0.0],
        "{got:?}"
    );
    // A digital output in the pulse's message is refused, naming the field.
    let pulse = "[pwm]\npin = \"PB5\"\nsignal = \"CpmCommand.drive_command_v\"\n";
    let e = AvrDut::load(&fw, &config(pulse), &dbc, 500_000).expect_err("shared");
    assert!(
        e.to_string().contains("dut.avr.digital_out[0].signal")
            && e.to_string().contains("message of their own"),
        "{e}"
    );
}
