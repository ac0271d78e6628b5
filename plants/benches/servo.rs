//! Servo plant step with its actuator chain, and one ADC sample through the sensor chain every
//! 10 steps (the 200 Hz ADC against the 2 kHz physics).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use hilbench_core::{Plant, SimTime};
use hilbench_plants::servo::{Servo, ServoParams, IN_SERVO_WRITE, OUT_POT_ADC};
use std::hint::black_box;

const STEPS: u64 = 100_000;

fn servo_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant/servo");
    g.throughput(Throughput::Elements(STEPS));
    g.bench_function(format!("step_with_sensor_chain/{STEPS}"), |b| {
        b.iter_batched_ref(
            || Servo::new(&ServoParams::default(), 1).expect("default params are valid"),
            |s| {
                let dt = s.step_period();
                let mut t = SimTime::ZERO;
                let mut acc = 0.0;
                for k in 0..STEPS {
                    t += dt;
                    if k % 10 == 0 {
                        s.command(
                            t,
                            IN_SERVO_WRITE,
                            if k % 4000 < 2000 { 40.0 } else { -40.0 },
                        );
                        acc += s.sample(t, OUT_POT_ADC);
                    }
                    s.step(t);
                }
                black_box(acc)
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, servo_step);
criterion_main!(benches);
