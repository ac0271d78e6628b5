//! The CPM's whole run in virtual time, as `hilbench run` does it: `benches/data/cpm_10_cycles.toml`
//! (the tuned 750 °/min gains, 10 cycles of 0–120° under the heaviest loading condition, 115 s
//! simulated), composed from its file and graded, without recording or traces. 16 kHz physics,
//! the controller's 250 µs loop and about 9,300 frames a second on the 1 Mbit/s bus, every one
//! through the DBC codec. Target (DESIGN.md): at least 1000× real time (115 s in 0.115 s).

use criterion::{criterion_group, criterion_main, Criterion};
use hilbench_cli::compose::compose;
use hilbench_core::scenario::Scenario;
use std::hint::black_box;
use std::path::Path;

fn cpm_run(c: &mut Criterion) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data/cpm_10_cycles.toml");
    let scenario = Scenario::load(&file).expect("the bench scenario loads");
    let composed = compose(scenario).expect("the bench scenario composes");
    let mut g = c.benchmark_group("scenario/cpm_10_cycles");
    g.sample_size(10);
    g.bench_function("run/115s", |b| {
        b.iter(|| {
            let out = composed.run(false, &mut |_, _| {}).expect("the run runs");
            black_box(out.result.cases.len())
        })
    });
    g.finish();
}

criterion_group!(benches, cpm_run);
criterion_main!(benches);
