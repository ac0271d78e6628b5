//! `--dut SPEC`: which controller is under test, and how it is reached.
//!
//! | spec | the controller | lockstep | real time |
//! |---|---|---|---|
//! | `reference` (default) | the plant's in-process reference controller, with each case's gains | yes | yes |
//! | `exec:CMD ARGS…` | a child process per trial over the stdio line protocol (`docs/dut-protocols.md`) | yes | no |
//! | `cabi:PATH` | a C ABI shared library per trial (`docs/c-abi.md`), given each case's gains, in a child process (a crash, `exit` or hang in it ends its trial, not the run) | yes | yes |
//! | `cabi-inproc:PATH` | the same library loaded into the harness's process: no process per trial and no pipe per step, but a crash in it takes the harness down | yes | yes |
//! | `socketcand[:ADDR]` | the first python-can/socketcand client of a server on ADDR (default 127.0.0.1:29536) | yes | yes |
//! | `socketcan:IFACE` | whatever answers on a Linux CAN interface (build with `--features socketcan`) | no | yes |
//! | `avr:FIRMWARE.elf` | AVR firmware on simavr, wired by the scenario's `[dut.avr]` pin map: pins, and/or CAN through an emulated MCP2515 (build with `--features avr`) | yes | no |
//!
//! A controller that cannot be handed a case's gains (`exec`, `socketcand`, `socketcan`, `avr`)
//! runs one case: the scenario's only one, or the one `--case` picks.

use crate::compose::{Composed, DutChoice};
use hilbench_core::{Capabilities, Controller};
use hilbench_dut::external::cabi::{params_string, CabiDut};
use hilbench_dut::external::cabi_host::{CabiChild, HOST_ARG};
use hilbench_dut::external::{Mode, ServerConfig, SocketcandServer, StdioDut, SyncIds};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The default socketcand address: loopback only, socketcand's port.
pub const DEFAULT_SOCKETCAND: &str = "127.0.0.1:29536";

/// A parsed `--dut`.
#[derive(Clone, Debug, PartialEq)]
pub enum DutSpec {
    /// The reference controller.
    Reference,
    /// A child process: the program and its arguments.
    Exec(Vec<String>),
    /// A shared library, in a child process.
    Cabi(PathBuf),
    /// A shared library, loaded into the harness's process.
    CabiInProcess(PathBuf),
    /// A socketcand server's first client.
    Socketcand(SocketAddr),
    /// A SocketCAN interface.
    SocketCan(String),
    /// AVR firmware on simavr.
    Avr(PathBuf),
}

impl std::fmt::Display for DutSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DutSpec::Reference => write!(f, "reference"),
            DutSpec::Exec(argv) => write!(
                f,
                "exec:{}",
                argv.last().map_or("", |c| c.trim_start_matches("exec "))
            ),
            DutSpec::Cabi(p) => write!(f, "cabi:{}", p.display()),
            DutSpec::CabiInProcess(p) => write!(f, "cabi-inproc:{}", p.display()),
            DutSpec::Socketcand(a) => write!(f, "socketcand:{a}"),
            DutSpec::SocketCan(i) => write!(f, "socketcan:{i}"),
            DutSpec::Avr(p) => write!(f, "avr:{}", p.display()),
        }
    }
}

impl DutSpec {
    /// Parses `--dut`, naming the accepted forms on failure.
    pub fn parse(s: &str) -> Result<DutSpec, String> {
        let forms = "reference, exec:CMD [ARGS…], cabi:PATH, cabi-inproc:PATH, \
                     socketcand[:ADDR], socketcan:IFACE, avr:FIRMWARE.elf";
        let (kind, rest) = match s.split_once(':') {
            Some((k, r)) => (k, Some(r)),
            None => (s, None),
        };
        match (kind, rest) {
            ("reference", None) => Ok(DutSpec::Reference),
            // Through the shell, so quoting and variables work as typed; `exec` makes the
            // program the child itself, so its exit status and signals reach the harness.
            ("exec", Some(cmd)) if !cmd.trim().is_empty() => Ok(DutSpec::Exec(vec![
                "/bin/sh".into(),
                "-c".into(),
                format!("exec {cmd}"),
            ])),
            ("exec", _) => Err("--dut exec: needs a command, e.g. exec:python3 ctl.py".into()),
            ("cabi", Some(p)) if !p.is_empty() => Ok(DutSpec::Cabi(PathBuf::from(p))),
            ("cabi-inproc", Some(p)) if !p.is_empty() => {
                Ok(DutSpec::CabiInProcess(PathBuf::from(p)))
            }
            ("socketcand", None) => Ok(DutSpec::Socketcand(
                DEFAULT_SOCKETCAND.parse().map_err(|e| format!("{e}"))?,
            )),
            ("socketcand", Some(a)) => a.parse().map(DutSpec::Socketcand).map_err(|_| {
                format!("--dut socketcand:{a}: not an IP address and port (e.g. 127.0.0.1:29536)")
            }),
            ("socketcan", Some(i)) if !i.is_empty() => Ok(DutSpec::SocketCan(i.into())),
            ("avr", Some(p)) if !p.is_empty() => Ok(DutSpec::Avr(PathBuf::from(p))),
            _ => Err(format!("--dut {s}: allowed {forms}")),
        }
    }

    /// What the controller it names honours, as its adapter states it
    /// ([`hilbench_dut::external::capabilities`]; the reference controllers honour everything).
    pub fn capabilities(&self) -> Capabilities {
        use hilbench_dut::external::capabilities as caps;
        match self {
            DutSpec::Reference => Capabilities::ALL,
            DutSpec::Exec(_) => caps::STDIO,
            DutSpec::Cabi(_) => caps::CABI_HOST,
            DutSpec::CabiInProcess(_) => caps::CABI_IN_PROCESS,
            DutSpec::Socketcand(_) => caps::SOCKETCAND,
            DutSpec::SocketCan(_) => caps::SOCKETCAN,
            DutSpec::Avr(_) => caps::AVR,
        }
    }

    /// Whether each case's gains reach it.
    pub fn takes_gains(&self) -> bool {
        matches!(
            self,
            DutSpec::Reference | DutSpec::Cabi(_) | DutSpec::CabiInProcess(_)
        )
    }
}

/// How an external controller is driven.
#[derive(Clone, Debug)]
pub struct DutOptions {
    /// Paced by the wall clock.
    pub realtime: bool,
    /// How long a lockstep tick may wait for the controller's answer.
    pub lockstep_timeout: Duration,
    /// How long `socketcand` waits for its client before the first trial.
    pub connect_timeout: Duration,
    /// The socketcand channel name clients must open.
    pub channel: String,
    /// The run's stop flag (SIGINT, SIGTERM, SIGHUP): every wait on an external controller
    /// polls it, so a signal is honoured whatever the controller is doing.
    pub stop: Arc<AtomicBool>,
    /// `--mcu`: the MCU for `avr:`, over the scenario's `[dut.avr] mcu`.
    pub mcu: Option<String>,
    /// `--mcu-hz`: its clock, over the scenario's `[dut.avr] f_cpu_hz`.
    pub mcu_hz: Option<u32>,
}

/// Puts the controller `spec` names into `composed`. Checks the mode and the cases first, and
/// for `socketcand` binds the server and waits for its client (printing where it listens).
pub fn install(
    composed: &mut Composed,
    spec: &DutSpec,
    opts: &DutOptions,
    case: Option<&crate::case::CaseSel>,
) -> anyhow::Result<()> {
    let caps = spec.capabilities();
    if opts.realtime && !caps.realtime {
        anyhow::bail!(
            "--dut {spec} cannot run in real time (it is stepped by the harness): drop --realtime"
        );
    }
    if !opts.realtime && !caps.lockstep {
        anyhow::bail!(
            "--dut {spec} cannot be stepped in virtual time (it runs on its own clock): add --realtime"
        );
    }
    if !matches!(spec, DutSpec::Avr(_)) && (opts.mcu.is_some() || opts.mcu_hz.is_some()) {
        anyhow::bail!(
            "--mcu and --mcu-hz choose the MCU that --dut avr:FIRMWARE.elf emulates; --dut \
             {spec} has none"
        );
    }
    if !caps.bus_faults && !composed.scenario.faults.is_empty() {
        anyhow::bail!(
            "{}: [[bus.faults]] cannot reach --dut {spec} (a real CAN interface); remove them",
            composed.scenario.file
        );
    }
    // The case is picked by the scenario's own labels, before an external controller's cases
    // are relabelled as running its own gains.
    let labels: Vec<String> = composed.cases.iter().map(|c| c.label.clone()).collect();
    let picked = match case {
        Some(sel) => Some(
            sel.resolve(&labels)
                .map_err(|e| anyhow::anyhow!("{}: {e}", composed.scenario.file))?,
        ),
        None if !spec.takes_gains() && labels.len() > 1 => anyhow::bail!(
            "{}: {} cases, but this controller cannot be given a case's gains: pick one with --case N or --case LABEL: {}",
            composed.scenario.file,
            labels.len(),
            crate::case::list(&labels)
        ),
        None => None,
    };
    if !spec.takes_gains() {
        composed.without_controller_gains();
    }
    if let Some(i) = picked {
        composed.keep_only_case(i).map_err(anyhow::Error::msg)?;
    }
    let trial = Arc::new(AtomicU32::new(0));
    let next_trial = move || trial.fetch_add(1, Ordering::SeqCst);
    let timeout = opts.lockstep_timeout;
    let stop = Arc::clone(&opts.stop);
    let choice = match spec {
        DutSpec::Reference => DutChoice::Reference,
        DutSpec::Exec(argv) => {
            let argv = argv.clone();
            DutChoice::External(Box::new(move |_case, _seed| {
                let d = StdioDut::spawn_until(&argv, next_trial(), timeout, Arc::clone(&stop))
                    .map_err(|e| e.to_string())?;
                Ok(Box::new(d) as Box<dyn Controller>)
            }))
        }
        DutSpec::Cabi(path) | DutSpec::CabiInProcess(path) => {
            if !path.is_file() {
                anyhow::bail!("--dut cabi:{}: no such file", path.display());
            }
            // dlopen searches the library path for a name without a slash, so `cabi:lib.so`
            // could load another library than the one checked above: load it by the path the
            // user typed, made absolute (issue 14).
            let absolute = std::path::absolute(path)
                .map_err(|e| anyhow::anyhow!("--dut cabi:{}: {e}", path.display()))?;
            let path = &absolute;
            let params: Vec<String> = (0..composed.cases.len())
                .map(|i| {
                    let empty = toml::Table::new();
                    let gains = composed.scenario.gains.get(i).unwrap_or(&empty);
                    params_string(&[
                        (&format!("dut.gains[{i}]"), gains),
                        ("dut.params", &composed.scenario.dut_params),
                    ])
                    .map_err(|e| anyhow::anyhow!("{}: {e}", composed.scenario.file))
                })
                .collect::<anyhow::Result<_>>()?;
            let path = path.clone();
            if matches!(spec, DutSpec::CabiInProcess(_)) {
                DutChoice::External(Box::new(move |case, seed| {
                    let p = params.get(case).map_or("", String::as_str);
                    let d = CabiDut::load(&path, p, seed).map_err(|e| e.to_string())?;
                    Ok(Box::new(d) as Box<dyn Controller>)
                }))
            } else {
                let host = cabi_host()?;
                DutChoice::External(Box::new(move |case, seed| {
                    let p = params.get(case).map_or("", String::as_str);
                    let d = CabiChild::spawn(
                        &host,
                        &path,
                        p,
                        seed,
                        next_trial(),
                        timeout,
                        Arc::clone(&stop),
                    )
                    .map_err(|e| e.to_string())?;
                    Ok(Box::new(d) as Box<dyn Controller>)
                }))
            }
        }
        DutSpec::Socketcand(addr) => {
            let server = SocketcandServer::bind(ServerConfig {
                addr: *addr,
                channel: opts.channel.clone(),
                ..ServerConfig::default()
            })
            .map_err(|e| anyhow::anyhow!("cannot listen on {addr}: {e}"))?;
            server.stop_on(Arc::clone(&stop));
            eprintln!(
                "socketcand server on {} (channel {}): waiting up to {:.0} s for the controller \
                 to connect, e.g. can.Bus(interface=\"socketcand\", host=\"{}\", port={}, \
                 channel=\"{}\")",
                server.local_addr(),
                opts.channel,
                opts.connect_timeout.as_secs_f64(),
                server.local_addr().ip(),
                server.local_addr().port(),
                opts.channel
            );
            server
                .wait_for_dut(opts.connect_timeout)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            eprintln!("socketcand: controller connected");
            let server = Arc::new(server);
            let sync = SyncIds::from_dbc(&composed.dbc);
            let mode = if opts.realtime {
                Mode::Realtime
            } else {
                Mode::Lockstep { timeout }
            };
            DutChoice::External(Box::new(move |_case, _seed| {
                Ok(Box::new(server.controller(mode, next_trial(), sync)) as Box<dyn Controller>)
            }))
        }
        #[cfg(feature = "socketcan")]
        DutSpec::SocketCan(iface) => {
            use hilbench_dut::external::socketcan::{Mode as CanMode, SocketCanDut};
            let mode = if opts.realtime {
                CanMode::RealTime
            } else {
                CanMode::Lockstep { timeout }
            };
            // Fail now, naming the interface, rather than in the first trial.
            SocketCanDut::open(iface, CanMode::RealTime)
                .map_err(|e| anyhow::anyhow!("--dut socketcan:{iface}: {e}"))?;
            let iface = iface.clone();
            let sync = SyncIds::from_dbc(&composed.dbc);
            DutChoice::External(Box::new(move |_case, _seed| {
                let d = SocketCanDut::open(&iface, mode)
                    .map_err(|e| e.to_string())?
                    .with_sync(sync, next_trial());
                Ok(Box::new(d) as Box<dyn Controller>)
            }))
        }
        #[cfg(feature = "avr")]
        DutSpec::Avr(path) => {
            use hilbench_dut::external::avr::{AvrConfig, AvrDut};
            let file = &composed.scenario.file;
            // --mcu and --mcu-hz stand in for the table's fields, so every check of the pin
            // map (and the ELF's) applies to the MCU they name.
            let mut table = composed.scenario.dut_avr.clone();
            let mut given = Vec::new();
            if let Some(t) = table.as_mut() {
                if let Some(m) = &opts.mcu {
                    t.insert("mcu".into(), toml::Value::String(m.clone()));
                    given.push(format!("--mcu {m}"));
                }
                if let Some(hz) = opts.mcu_hz {
                    t.insert("f_cpu_hz".into(), toml::Value::Integer(i64::from(hz)));
                    given.push(format!("--mcu-hz {hz}"));
                }
            }
            let with = if given.is_empty() {
                String::new()
            } else {
                format!(" (with {})", given.join(" "))
            };
            let cfg = AvrConfig::from_table(table.as_ref())
                .map_err(|e| anyhow::anyhow!("{file}{with}: {e}"))?;
            // Fail now, naming the file, rather than in the first trial.
            let dbc = composed.dbc.clone();
            let bitrate = composed.scenario.bitrate;
            AvrDut::load(path, &cfg, &dbc, bitrate).map_err(|e| match e {
                hilbench_dut::external::avr::AvrError::Wiring { .. } => {
                    anyhow::anyhow!("{file}{with}: {e}")
                }
                e => anyhow::anyhow!("--dut avr:{e}{with}"),
            })?;
            let path = path.clone();
            DutChoice::External(Box::new(move |_case, _seed| {
                let d = AvrDut::load(&path, &cfg, &dbc, bitrate).map_err(|e| e.to_string())?;
                Ok(Box::new(d) as Box<dyn Controller>)
            }))
        }
        #[cfg(not(feature = "avr"))]
        DutSpec::Avr(_) => anyhow::bail!(
            "--dut avr: this hilbench was built without the AVR adapter; install simavr \
             (apt-get install libsimavr-dev libelf-dev) and rebuild with \
             `cargo build --release --features hilbench-cli/avr`"
        ),
        #[cfg(not(feature = "socketcan"))]
        DutSpec::SocketCan(_) => anyhow::bail!(
            "--dut socketcan: this hilbench was built without SocketCAN; rebuild with \
             `cargo build --release --features hilbench-cli/socketcan`"
        ),
    };
    composed.dut_choice = choice;
    Ok(())
}

/// The C ABI host: this very binary, run as `hilbench __cabi-host` (`main` hands that argument
/// to the host before parsing anything), so an installed or freshly built `hilbench` always has
/// the host of its own version.
fn cabi_host() -> anyhow::Result<Vec<String>> {
    let exe = std::env::current_exe().map_err(|e| {
        anyhow::anyhow!("--dut cabi: cannot find this program to host the library: {e}")
    })?;
    let exe = exe.into_os_string().into_string().map_err(|p| {
        anyhow::anyhow!(
            "--dut cabi: this program's path {} is not UTF-8; use cabi-inproc:",
            std::path::Path::new(&p).display()
        )
    })?;
    Ok(vec![exe, HOST_ARG.into()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_name_the_accepted_forms() {
        assert_eq!(DutSpec::parse("reference"), Ok(DutSpec::Reference));
        let exec = DutSpec::parse("exec:python3 'my ctl.py' --kp 2").expect("exec");
        assert_eq!(
            exec,
            DutSpec::Exec(vec![
                "/bin/sh".into(),
                "-c".into(),
                "exec python3 'my ctl.py' --kp 2".into()
            ])
        );
        assert_eq!(exec.to_string(), "exec:python3 'my ctl.py' --kp 2");
        assert_eq!(
            DutSpec::parse("socketcand"),
            Ok(DutSpec::Socketcand(
                "127.0.0.1:29536".parse().expect("address")
            ))
        );
        assert_eq!(
            DutSpec::parse("socketcan:vcan0"),
            Ok(DutSpec::SocketCan("vcan0".into()))
        );
        for bad in [
            "",
            "exec:",
            "cabi:",
            "socketcand:localhost",
            "fpga:1",
            "reference:x",
        ] {
            let e = DutSpec::parse(bad).expect_err(bad);
            assert!(e.contains("--dut"), "{bad}: {e}");
        }
        assert!(DutSpec::parse("nope")
            .expect_err("unknown")
            .contains("socketcand[:ADDR]"));
    }

    #[test]
    fn each_kind_states_its_modes() {
        let modes = |s: &DutSpec| {
            let c = s.capabilities();
            (c.lockstep, c.realtime)
        };
        assert_eq!(modes(&DutSpec::Exec(vec!["x".into()])), (true, false));
        assert_eq!(modes(&DutSpec::SocketCan("can0".into())), (true, true));
        assert!(!DutSpec::SocketCan("can0".into()).capabilities().bus_faults);
        assert!(
            DutSpec::Socketcand(DEFAULT_SOCKETCAND.parse().expect("addr"))
                .capabilities()
                .bus_faults
        );
        assert!(!DutSpec::Exec(vec!["x".into()]).takes_gains());
        assert!(DutSpec::Cabi("x.so".into()).takes_gains());
        assert_eq!(modes(&DutSpec::Avr("fw.elf".into())), (true, false));
        assert!(!DutSpec::Avr("fw.elf".into()).takes_gains());
        assert_eq!(
            DutSpec::parse("avr:fw/servo_pi.elf"),
            Ok(DutSpec::Avr("fw/servo_pi.elf".into()))
        );
        assert!(DutSpec::parse("avr:").is_err());
        assert_eq!(
            DutSpec::parse("cabi:lib.so"),
            Ok(DutSpec::Cabi("lib.so".into()))
        );
        let inproc = DutSpec::parse("cabi-inproc:./lib.so").expect("cabi-inproc");
        assert_eq!(inproc, DutSpec::CabiInProcess("./lib.so".into()));
        assert_eq!(inproc.to_string(), "cabi-inproc:./lib.so");
        assert!(inproc.takes_gains());
        assert_eq!(modes(&inproc), (true, true));
        assert!(DutSpec::parse("cabi-inproc:").is_err());
    }
}
