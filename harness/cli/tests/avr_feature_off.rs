//! `--dut avr:` in a build without the `avr` feature (the default): a clear error naming the
//! rebuild.
#![cfg(not(feature = "avr"))]

mod common;

use common::hilbench;

/// Without the `avr` feature, `--dut avr:` says how to get it instead of failing obscurely.
#[test]
fn dut_avr_without_the_feature_says_how_to_build_it() {
    let o = hilbench(&[
        "run",
        "scenarios/servo/step_avr.toml",
        "--dut",
        "avr:servo_pi.elf",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--features hilbench-cli/avr"), "{err}");
}
