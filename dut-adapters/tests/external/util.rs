//! Shared helpers: a raw socketcand client, a server on a free port, and a servo rig.

use hilbench_core::dbc::Dbc;
use hilbench_core::reference::Reference;
use hilbench_core::{Controller, Plant, SimTime};
use hilbench_dut::external::socketcand::{Chunk, Framer};
use hilbench_dut::external::{ServerConfig, SocketcandServer};
use hilbench_engine::binding::{bind, Bindings};
use hilbench_engine::trial::{run_trial, TrialConfig, TrialOutput};
use hilbench_plants::servo::{Servo, ServoParams};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A server on a free loopback port with `f` applied to the default configuration.
pub fn server(f: impl FnOnce(&mut ServerConfig)) -> SocketcandServer {
    let mut cfg = ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        ..ServerConfig::default()
    };
    f(&mut cfg);
    SocketcandServer::bind(cfg).unwrap()
}

/// A raw socketcand client: whatever it reads is split into elements.
pub struct Client {
    pub stream: TcpStream,
    framer: Framer,
    pending: VecDeque<String>,
}

impl Client {
    pub fn connect(addr: SocketAddr) -> Client {
        let stream = TcpStream::connect(addr).unwrap();
        stream.set_nodelay(true).unwrap();
        Client {
            stream,
            framer: Framer::new(1 << 16),
            pending: VecDeque::new(),
        }
    }

    /// Connects and completes `< open vcan0 >` and `< rawmode >`.
    pub fn raw(addr: SocketAddr) -> Client {
        let mut c = Client::connect(addr);
        assert_eq!(c.next(Duration::from_secs(5)).as_deref(), Some("< hi >"));
        c.send("< open vcan0 >");
        assert_eq!(c.next(Duration::from_secs(5)).as_deref(), Some("< ok >"));
        c.send("< rawmode >");
        assert_eq!(c.next(Duration::from_secs(5)).as_deref(), Some("< ok >"));
        c
    }

    pub fn send(&mut self, text: &str) {
        self.stream.write_all(text.as_bytes()).unwrap();
    }

    /// The next element within `timeout`; `None` on timeout or when the server closed.
    pub fn next(&mut self, timeout: Duration) -> Option<String> {
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 4096];
        loop {
            if let Some(e) = self.pending.pop_front() {
                return Some(e);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return None;
            }
            self.stream.set_read_timeout(Some(left)).unwrap();
            match self.stream.read(&mut buf) {
                Ok(0) => return None,
                Ok(n) => {
                    let mut out = Vec::new();
                    self.framer.push(&buf[..n], &mut out);
                    for c in out {
                        match c {
                            Chunk::Element(e) => self.pending.push_back(e),
                            Chunk::Bad(m) => panic!("server sent a bad element: {m}"),
                        }
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return None
                }
                Err(_) => return None,
            }
        }
    }

    /// Whether the server has closed the connection (reads end of file) within `timeout`,
    /// discarding what arrives before.
    pub fn closed_within(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 4096];
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            self.stream.set_read_timeout(Some(left)).unwrap();
            match self.stream.read(&mut buf) {
                Ok(0) => return true,
                Ok(_) => {}
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(_) => return true,
            }
        }
    }
}

/// Whether the Python these tests need is here: `python3`, and in it `import {module}` of pip
/// package `package` when `need` names one (`Some(("can", "python-can"))`). When it is not, the test fails saying what is missing and how to install
/// it, unless `HILBENCH_SKIP_PYTHON=1` explicitly skips it (CI never sets it); then this prints
/// a SKIP line and returns `false`.
pub fn python(need: Option<(&str, &str)>, test: &str) -> bool {
    let code = need.map_or(String::new(), |(m, _)| format!("import {m}"));
    let probe = std::process::Command::new("python3")
        .args(["-c", &code])
        .output();
    if probe.as_ref().is_ok_and(|o| o.status.success()) {
        return true;
    }
    let what = need.map_or("python3".to_string(), |(_, p)| {
        format!("the Python package {p}")
    });
    if std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
        println!("SKIP {test}: {what} is missing; HILBENCH_SKIP_PYTHON=1");
        return false;
    }
    let why = match &probe {
        Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
        Err(e) => e.to_string(),
    };
    panic!(
        "{test} needs {what}: install Python 3 (`apt-get install python3 python3-pip`), then \
         `python3 -m pip install -r tests/requirements.txt` from the workspace root, or run \
         `scripts/test.sh`, which does both (or set HILBENCH_SKIP_PYTHON=1 to skip it). \
         `python3 -c \"{code}\"` said: {why}"
    );
}

/// The shipped servo DBC.
pub fn servo_dbc() -> Dbc {
    Dbc::parse(include_str!("../../../scenarios/servo/servo.dbc")).unwrap()
}

/// The shipped servo and its DBC binding, and a trial of `duration` at the default timing
/// (5 ms loop, 1 ms phase, no jitter), with the step test's watchdog.
pub fn servo_rig(duration: SimTime) -> (Dbc, Servo, Bindings, TrialConfig) {
    let dbc = servo_dbc();
    let plant = Servo::new(&ServoParams::default(), 1).unwrap();
    let bindings = bind(&dbc, plant.inputs(), plant.outputs()).unwrap();
    let cfg = TrialConfig::new(duration);
    (dbc, plant, bindings, cfg)
}

/// One servo trial of `duration` under `dut`: a 0 → 90° step at 0.5 s.
pub fn servo_step(dut: &mut dyn Controller, duration: SimTime) -> TrialOutput {
    let (dbc, mut plant, bindings, cfg) = servo_rig(duration);
    let reference = Reference::Step {
        t_s: 0.5,
        from: 0.0,
        to: 90.0,
    };
    run_trial(
        &mut plant,
        dut,
        &dbc,
        &bindings,
        &reference,
        &cfg,
        &mut (),
        &AtomicBool::new(false),
    )
    .unwrap()
}
