//! A scenario plus a seed gives the same result, bit for bit.

use crate::util::{load, load_text, run};

fn bits(out: &hilbench_engine::RunOutput) -> Vec<u64> {
    out.traces
        .iter()
        .flat_map(|(_, _, tr)| {
            tr.probes
                .iter()
                .flatten()
                .chain(&tr.reference)
                .map(|v| v.to_bits())
        })
        .collect()
}

#[test]
fn same_scenario_and_seed_same_bits() {
    let c = load("servo/step.toml", Some(2));
    let (a, b) = (run(&c, true), run(&c, true));
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(
        serde_json::to_string(&a.result).expect("json"),
        serde_json::to_string(&b.result).expect("json")
    );
}

#[test]
fn another_seed_draws_other_noise() {
    let mut c = load("servo/step.toml", Some(1));
    let a = run(&c, true);
    c.scenario.seed += 1;
    let b = run(&c, true);
    assert_ne!(bits(&a), bits(&b));
}

#[test]
fn jittered_loop_is_reproducible_and_differs_from_fixed() {
    let text = |jitter: &str| {
        format!(
            "name = \"j\"\nplant = \"servo\"\nduration_s = 4.0\n[reference]\nkind = \"step\"\nt_s = 1.0\nfrom = 0.0\nto = 90.0\n[loop_period]\n{jitter}\n"
        )
    };
    // Latency up to 8 ms: some commands now miss the 20 ms PWM pulse they would have caught (a
    // few ms of latency changes nothing physically: every command still beats the same pulse).
    let jittered = load_text(&text("jitter = { kind = \"uniform\", max_s = 0.008 }"));
    let fixed = load_text(&text(""));
    let (a, b, f) = (
        run(&jittered, true),
        run(&jittered, true),
        run(&fixed, true),
    );
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&f));
}
