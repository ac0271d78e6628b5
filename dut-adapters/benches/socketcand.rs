//! socketcand loopback: the lockstep round trip (harness → DUT → harness for one tick) and
//! the frame throughput, against a Rust client on its own thread.
//!
//! `cargo bench -p hilbench-dut --bench socketcand`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use hilbench_core::{CanFrame, Controller, Outbox, SimTime, TimedFrame};
use hilbench_dut::external::socketcand::{format_send, parse_frame, Chunk, Framer};
use hilbench_dut::external::{
    ack_frame, ack_tick, Mode, ServerConfig, SocketcandServer, SyncIds, FLAG_TRIAL_OVER,
};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::thread;
use std::time::Duration;

/// A client that completes the handshake, then answers every HarnessSync with `answer`
/// frames of its own and the ack.
fn client(addr: SocketAddr, answer: usize) -> thread::JoinHandle<()> {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_nodelay(true).expect("nodelay");
    let mut buf = vec![0u8; 1 << 16];
    let mut expect = |s: &mut TcpStream, what: &str| {
        let n = s.read(&mut buf).expect("read");
        assert_eq!(&buf[..n], what.as_bytes());
    };
    expect(&mut s, "< hi >");
    s.write_all(b"< open vcan0 >").expect("write");
    expect(&mut s, "< ok >");
    s.write_all(b"< rawmode >").expect("write");
    expect(&mut s, "< ok >");
    thread::spawn(move || {
        let mut framer = Framer::new(256);
        let mut chunks = Vec::new();
        let mut reply = String::new();
        let cmd = CanFrame::standard(0x020, &[1, 2]).expect("frame");
        for _ in 0..answer {
            format_send(&cmd, &mut reply);
        }
        let mut buf = vec![0u8; 1 << 16];
        let mut out = String::new();
        loop {
            let n = match s.read(&mut buf) {
                Ok(0) | Err(_) => return,
                Ok(n) => n,
            };
            framer.push(&buf[..n], &mut chunks);
            for c in chunks.drain(..) {
                let Chunk::Element(e) = c else { continue };
                let Ok((f, _)) = parse_frame(&e) else {
                    continue;
                };
                if f.raw_id() == 0x7F0 && f.bytes()[6] & FLAG_TRIAL_OVER == 0 {
                    out.clear();
                    out.push_str(&reply);
                    let k = ack_tick(&f).unwrap_or(0);
                    format_send(&ack_frame(SyncIds::default().ack, k), &mut out);
                    if s.write_all(out.as_bytes()).is_err() {
                        return;
                    }
                }
            }
        }
    })
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("socketcand");
    for (case, n) in [("round_trip", 1usize), ("throughput", 1000)] {
        let srv = SocketcandServer::bind(ServerConfig {
            addr: "127.0.0.1:0".parse().expect("addr"),
            ..ServerConfig::default()
        })
        .expect("bind");
        let handle = client(srv.local_addr(), n);
        srv.wait_for_dut(Duration::from_secs(5)).expect("dut");
        let mut dut = srv.controller(
            Mode::Lockstep {
                timeout: Duration::from_secs(5),
            },
            0,
            SyncIds::default(),
        );
        let rx: Vec<TimedFrame> = (0..n as u64)
            .map(|i| TimedFrame {
                t: SimTime::from_micros(i),
                frame: CanFrame::standard(0x100, &[0xAA; 8]).expect("frame"),
            })
            .collect();
        let mut tx = Outbox::new();
        let mut now = SimTime::ZERO;
        // Frames each way per tick: rx and the sync out, the answer and the ack back.
        g.throughput(Throughput::Elements(2 * n as u64 + 2));
        g.bench_function(BenchmarkId::new(case, n), |b| {
            b.iter(|| {
                tx.clear();
                now += SimTime::from_millis(5);
                dut.step(now, &rx, &mut tx).expect("step");
                assert_eq!(tx.len(), n);
            })
        });
        drop(dut);
        drop(srv);
        let _ = handle.join();
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
