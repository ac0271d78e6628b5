//! Bus faults from a scenario's `[[bus.faults]]`, end to end: each is applied, logged and
//! counted, and the safety chain holds (a controller knocked off the bus stops the rig within
//! the watchdog timeout).

use crate::util::{load_text, run};
use hilbench_core::result::EndReason;

const BASE: &str = "name = \"f\"\nplant = \"servo\"\nduration_s = 3.0\ntrials = 1\nseed = 5\n[reference]\nkind = \"step\"\nt_s = 1.0\nfrom = 0.0\nto = 90.0\n";

fn with_faults(faults: &str) -> String {
    format!("{BASE}{faults}")
}

/// The controller goes bus-off at 1.5 s and never recovers: its commands are refused, and the
/// watchdog stops the actuators one timeout (0.1 s) after the last command that got through.
#[test]
fn a_controller_knocked_off_the_bus_stops_the_rig() {
    let out = run(
        &load_text(&with_faults(
            "[[bus.faults]]\nkind = \"bus_off\"\nnode = \"DUT\"\nat_s = 1.5\n",
        )),
        false,
    );
    let t = &out.result.cases[0].trials[0];
    match t.end {
        EndReason::WatchdogExpired {
            last_command_s,
            timeout_s,
        } => {
            assert!((1.49..1.5).contains(&last_command_s), "{last_command_s}");
            assert_eq!(timeout_s, 0.1);
        }
        ref other => panic!("ended {other:?}"),
    }
    assert!(
        t.bus.bus_off >= 1 && t.bus.refused_bus_off > 0,
        "{:?}",
        t.bus
    );
    assert!(t
        .events
        .iter()
        .any(|e| e.kind == "bus_fault" && e.detail.starts_with("bus_off")));
    assert!(t.events.iter().any(|e| e.kind == "watchdog"));
    assert!(!t.passed);
}

/// Dropped and corrupted command frames: the drops are lost, the corrupted ones retransmitted;
/// the loop still settles, and every applied fault is counted and logged.
#[test]
fn drops_and_error_frames_are_applied_and_logged() {
    let text = with_faults(
        "[[bus.faults]]\nkind = \"drop\"\nid = 0x20\nprobability = 0.2\n[[bus.faults]]\nkind = \"corrupt\"\nid = 0x100\nprobability = 0.1\n",
    );
    let out = run(&load_text(&text), false);
    let t = &out.result.cases[0].trials[0];
    assert_eq!(t.end, EndReason::Finished);
    // 600 commands at p = 0.2, 600 feedback frames at p = 0.1 (retransmissions draw again).
    assert!((80..160).contains(&t.bus.dropped), "{:?}", t.bus);
    assert!((35..100).contains(&t.bus.error_frames), "{:?}", t.bus);
    let logged = |kind: &str| {
        t.events
            .iter()
            .filter(|e| e.kind == "bus_fault" && e.detail.starts_with(kind))
            .count() as u64
    };
    assert_eq!(logged("drop"), t.bus.dropped);
    assert_eq!(logged("corrupt"), t.bus.error_frames);
    assert!(t.stability.is_stable(), "{:?}", t.stability);
    // The same seed draws the same faults.
    let again = run(&load_text(&text), false);
    assert_eq!(again.result.cases[0].trials[0].bus, t.bus);
}

/// A delayed feedback frame and a duplicated setpoint are applied on their schedule.
#[test]
fn delays_and_duplicates_follow_their_schedule() {
    let text = with_faults(
        "[[bus.faults]]\nkind = \"delay\"\nid = 0x100\ndelay_s = 0.004\nat_s = [1.0, 2.0]\n[[bus.faults]]\nkind = \"duplicate\"\nid = 0x110\nat_s = [0.5]\n",
    );
    let out = run(&load_text(&text), false);
    let t = &out.result.cases[0].trials[0];
    assert_eq!((t.bus.delayed, t.bus.duplicates), (2, 1), "{:?}", t.bus);
}

/// Faults that cannot apply are refused before anything runs, naming the fault and the field.
#[test]
fn impossible_faults_are_refused() {
    let bad_id = hilbench_core::scenario::Scenario::from_toml(
        &with_faults("[[bus.faults]]\nkind = \"drop\"\nid = 0x321\nprobability = 0.5\n"),
        "t.toml",
        std::path::Path::new("."),
    )
    .expect("valid schema");
    // Refused when composed, before anything runs (so `validate` refuses it too).
    let err = hilbench_cli::compose::compose(bad_id).expect_err("id not in the DBC");
    assert!(
        err.to_string().contains("bus.faults[0]") && err.to_string().contains("0x321"),
        "{err}"
    );
    let e = hilbench_core::scenario::Scenario::from_toml(
        &with_faults("[[bus.faults]]\nkind = \"drop\"\nid = 0x20\nprobability = 1.5\n"),
        "t.toml",
        std::path::Path::new("."),
    )
    .expect_err("probability out of range");
    assert!(e.to_string().contains("bus.faults[0].probability"), "{e}");
    let e = hilbench_core::scenario::Scenario::from_toml(
        &with_faults("[[bus.faults]]\nkind = \"bus_off\"\nnode = \"GATEWAY\"\nat_s = 1.0\n"),
        "t.toml",
        std::path::Path::new("."),
    )
    .expect_err("unknown node");
    assert!(
        e.to_string().contains("bus.faults[0].node")
            && e.to_string().contains("PLANT | HARNESS | DUT"),
        "{e}"
    );
}
