//! Simulated bus routing: encode a frame with the DBC codec, arbitrate it on the bus with its
//! exact stuffed length, complete it and decode it at the receiver. Two nodes submit at the same
//! instants (the servo's sensor and setpoint frames) so every round arbitrates. Target: at least
//! 10 M frames/s.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hilbench_core::dbc::Dbc;
use hilbench_core::SimTime;
use hilbench_engine::bus::SimBus;
use std::hint::black_box;

const DBC: &str = include_str!("../../../scenarios/servo/servo.dbc");
const ROUNDS: u64 = 10_000;

fn route(c: &mut Criterion) {
    let dbc = Dbc::parse(DBC).expect("the shipped DBC parses");
    let fb = dbc
        .message("ServoFeedback")
        .expect("feedback message")
        .clone();
    let sp = dbc
        .message("ServoSetpoint")
        .expect("setpoint message")
        .clone();
    let mut g = c.benchmark_group("bus/route");
    g.throughput(Throughput::Elements(2 * ROUNDS));
    g.bench_function(format!("encode_arbitrate_decode/{}", 2 * ROUNDS), |b| {
        b.iter(|| {
            let mut bus = SimBus::new(1_000_000, 3).expect("valid bus");
            let mut out = [0.0f64; 1];
            let mut acc = 0.0;
            let mut t = SimTime::ZERO;
            for k in 0..ROUNDS {
                let a = fb.encode(&[(k % 1024) as f64]).expect("in range");
                let s = sp.encode(&[(k % 9000) as f64 * 0.01]).expect("in range");
                let mut next = bus
                    .submit_batch(t, &[(0, a), (1, s)])
                    .expect("queues have room");
                while let Some(t_end) = next {
                    let (done, n) = bus.complete(t_end).expect("in flight");
                    let m = if done.frame.raw_id() == 0x100 {
                        &fb
                    } else {
                        &sp
                    };
                    m.decode(&done.frame, &mut out).expect("decodes");
                    acc += out[0];
                    t = t_end;
                    next = n;
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, route);
criterion_main!(benches);
