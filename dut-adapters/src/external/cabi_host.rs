//! A C ABI library in a child process: a crash, `abort`, `exit()`, infinite loop or `sleep` in
//! the library ends its trial with a reason, never the harness.
//!
//! Two halves, one protocol: the stdio line protocol of [`super::stdio`] (`docs/dut-protocols.md`).
//!
//! - [`host_main`] is the child: it loads the library with [`CabiDut::load`] and answers each
//!   `tick` by one [`CabiDut::step`]. The `hilbench` binary runs it as `hilbench __cabi-host LIB
//!   SEED PARAMS` (so an installed `hilbench` always finds its host: it is itself); this crate
//!   also builds it as the `hilbench-cabi-host` binary.
//! - [`CabiChild`] is the harness's side: a [`StdioDut`] running the host, that reports what the
//!   library did exactly as the in-process [`CabiDut`] does: the same name and version, the same
//!   frames, and the same error for a nonzero return code or an invalid frame. What only a child
//!   can report, it reports with the child's status: `signal: 11 (SIGSEGV)`, `exit status: 0`
//!   (an `exit(0)` inside `hb_step` ends the trial; it is not a pass), a timeout for a loop or a
//!   `sleep`.
//!
//! The host writes the protocol on a copy of its stdout and points the process's own stdout at
//! its stderr, so a library that prints cannot corrupt the protocol (its text shows in the
//! stderr tail of an error). It ignores SIGINT: Ctrl-C at a terminal reaches the whole process
//! group, and the harness, not the terminal, ends the child (the trial is then interrupted, not
//! crashed).
//!
//! Remote (RTR) frames: the stdio protocol carries a frame's id and data, not its RTR flag, so a
//! remote frame reaches a library in a child as a data frame of its length. The in-process mode
//! (`cabi-inproc:`) passes the flag.

// The host redirects its stdout and ignores SIGINT through libc: this module and `cabi` are the
// only places in the crate with `unsafe`.
#![allow(unsafe_code)]

use super::cabi::CabiDut;
use super::socketcand::{hex_bytes, parse_id};
use super::stdio::StdioDut;
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, Id, Outbox, SimTime, Step,
    TimedFrame,
};
use std::ffi::OsString;
use std::fmt::Write as _;
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// The argument that makes the `hilbench` binary the host: `hilbench __cabi-host LIB SEED
/// PARAMS`.
pub const HOST_ARG: &str = "__cabi-host";

/// The host's exit status when its arguments are wrong.
pub const EXIT_USAGE: i32 = 64;
/// The host's exit status when the library cannot be loaded or `hb_init` fails.
pub const EXIT_LOAD: i32 = 71;
/// The host's exit status when `hb_step` returned nonzero ([`ControllerError::Crashed`]).
pub const EXIT_CRASHED: i32 = 72;
/// The host's exit status when `hb_step` returned an invalid frame
/// ([`ControllerError::Protocol`]).
pub const EXIT_PROTOCOL: i32 = 73;
/// The host's exit status when the harness spoke out of protocol.
pub const EXIT_HARNESS: i32 = 74;

/// What starts the last stderr line of a host that ended on purpose; the harness trusts an
/// `EXIT_*` status only with this line, so a library's own `exit(72)` is reported as an exit.
const MARK: &str = "hilbench-cabi-host: ";

/// Longest line the host reads from the harness (the harness writes one frame per line).
const MAX_LINE: usize = 4096;

/// The host: `args` are LIB SEED PARAMS (the program name and [`HOST_ARG`] removed). Returns
/// the process's exit status; `0` after `bye` or the end of its stdin.
pub fn host_main(args: &[OsString]) -> i32 {
    let [lib, seed, params] = args else {
        eprintln!("{MARK}usage: hilbench-cabi-host LIB SEED PARAMS");
        return EXIT_USAGE;
    };
    let (Some(seed), Some(params)) = (
        seed.to_str().and_then(|s| s.parse::<u64>().ok()),
        params.to_str(),
    ) else {
        eprintln!("{MARK}SEED must be an unsigned integer and PARAMS UTF-8");
        return EXIT_USAGE;
    };
    // SIG_IGN for SIGINT: see the module's documentation.
    // SAFETY: setting a signal's disposition to SIG_IGN installs no handler code.
    unsafe { libc::signal(libc::SIGINT, libc::SIG_IGN) };
    let out = match protocol_stdout() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("{MARK}cannot set up its stdout: {e}");
            return EXIT_HARNESS;
        }
    };
    let stdin = std::io::stdin().lock();
    serve(Path::new(lib), params, seed, stdin, out)
}

/// A copy of fd 1 for the protocol; fd 1 itself then points at stderr (fd 2).
fn protocol_stdout() -> std::io::Result<std::fs::File> {
    use std::os::fd::AsFd;
    let proto = std::io::stdout().as_fd().try_clone_to_owned()?;
    // SAFETY: dup2 on two descriptors this process owns (0-2 are always open for a child the
    // harness spawned with piped stdio); Rust's stdout is unbuffered here (nothing was written).
    if unsafe { libc::dup2(2, 1) } < 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(std::fs::File::from(proto))
}

/// Ends the host on purpose: the marked reason on stderr, the status for it.
fn fail(code: i32, why: &str) -> i32 {
    eprintln!("{MARK}{why}");
    code
}

/// The host's loop over `input` and `output` (tests drive it in-process with buffers).
pub fn serve<R: BufRead, W: Write>(
    lib: &Path,
    params: &str,
    seed: u64,
    mut input: R,
    mut output: W,
) -> i32 {
    let mut buf = Vec::with_capacity(256);
    let mut next = move |input: &mut R| -> Option<String> {
        buf.clear();
        match input
            .by_ref()
            .take(MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut buf)
        {
            Ok(0) | Err(_) => None,
            Ok(_) => Some(String::from_utf8_lossy(&buf).trim_end().to_string()),
        }
    };
    match next(&mut input) {
        Some(l) if l.starts_with("hello hilbench-stdio 1 ") => {}
        Some(l) => return fail(EXIT_HARNESS, &format!("expected `hello`, got `{l}`")),
        None => return 0,
    }
    let mut dut = match CabiDut::load(lib, params, seed) {
        Ok(d) => d,
        Err(e) => return fail(EXIT_LOAD, &e.to_string()),
    };
    let info = dut.info();
    let ready = match &info.version {
        Some(v) => format!("ready {} {}\n", encode(&info.name), encode(v)),
        None => format!("ready {}\n", encode(&info.name)),
    };
    if output
        .write_all(ready.as_bytes())
        .and_then(|()| output.flush())
        .is_err()
    {
        return 0; // the harness is gone
    }
    let mut rx: Vec<TimedFrame> = Vec::new();
    let mut tx = Outbox::new();
    let mut reply = String::new();
    loop {
        let Some(line) = next(&mut input) else {
            return 0;
        };
        let mut w = line.split_ascii_whitespace();
        let (k, now) = match (w.next(), w.next(), w.next(), w.next()) {
            (Some("bye"), None, ..) => return 0,
            (None, ..) => continue,
            (Some("tick"), Some(k), Some(t), None) => match (k.parse::<u32>(), t.parse::<u64>()) {
                (Ok(k), Ok(t)) => (k, SimTime::from_nanos(t)),
                _ => return fail(EXIT_HARNESS, &format!("bad tick line `{line}`")),
            },
            _ => {
                return fail(
                    EXIT_HARNESS,
                    &format!("expected `tick K T_NS`, got `{line}`"),
                )
            }
        };
        rx.clear();
        loop {
            let Some(line) = next(&mut input) else {
                return 0;
            };
            if line == "end" {
                break;
            }
            match parse_rx(&line) {
                Some(f) => rx.push(f),
                None => return fail(EXIT_HARNESS, &format!("bad frame line `{line}`")),
            }
        }
        tx.begin(now);
        if let Err(e) = dut.step(now, &rx, &mut tx) {
            return match e {
                ControllerError::Protocol(m) => fail(EXIT_PROTOCOL, &m),
                ControllerError::Crashed(m) => fail(EXIT_CRASHED, &m),
                e => fail(EXIT_CRASHED, &e.to_string()),
            };
        }
        reply.clear();
        for f in tx.frames() {
            reply.push_str("frame ");
            write_id_data(&mut reply, f);
            reply.push('\n');
        }
        let _ = writeln!(reply, "done {k}");
        if output
            .write_all(reply.as_bytes())
            .and_then(|()| output.flush())
            .is_err()
        {
            return 0;
        }
    }
}

/// `frame T_NS ID DATAHEX` from the harness.
fn parse_rx(line: &str) -> Option<TimedFrame> {
    let mut w = line.split_ascii_whitespace();
    let (Some("frame"), Some(t), Some(id), data, None) =
        (w.next(), w.next(), w.next(), w.next(), w.next())
    else {
        return None;
    };
    let t = t.parse::<u64>().ok()?;
    let id: Id = parse_id(id).ok()?;
    let (buf, len) = hex_bytes(data.unwrap_or(""))?;
    let frame = CanFrame::from_parts(id, buf, len)?;
    Some(TimedFrame {
        t: SimTime::from_nanos(t),
        frame,
    })
}

/// `ID DATAHEX` as the stdio protocol writes them: 3 hex digits for a standard id, 8 for an
/// extended one.
fn write_id_data(out: &mut String, f: &CanFrame) {
    let _ = match f.id() {
        Id::Standard(id) => write!(out, "{:03X} ", id.as_raw()),
        Id::Extended(id) => write!(out, "{:08X} ", id.as_raw()),
    };
    for b in f.data() {
        let _ = write!(out, "{b:02X}");
    }
}

/// A name or version as one word of the `ready` line: `%`, whitespace and control characters
/// as `%XX`.
fn encode(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c == '%' || c.is_whitespace() || c.is_control() {
            let mut b = [0u8; 4];
            for byte in c.encode_utf8(&mut b).bytes() {
                let _ = write!(out, "%{byte:02X}");
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// The inverse of [`encode`]; a malformed escape is kept as it is.
fn decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |j: usize| {
            b.get(j)
                .and_then(|&c| char::from(c).to_digit(16))
                .map(|d| d as u8)
        };
        match (b[i], hex(i + 1), hex(i + 2)) {
            (b'%', Some(h), Some(l)) => {
                out.push(h << 4 | l);
                i += 3;
            }
            (c, ..) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Why [`CabiChild::spawn`] failed.
#[derive(Debug, thiserror::Error)]
pub enum CabiChildError {
    /// The library could not be loaded or `hb_init` failed: the text the in-process
    /// [`CabiDut::load`] gives ([`super::cabi::CabiError`]).
    #[error("{0}")]
    Load(String),
    /// The host could not be started, or did not complete the handshake.
    #[error(transparent)]
    Controller(#[from] ControllerError),
}

/// A C ABI library stepped in a child process, for one trial.
#[derive(Debug)]
pub struct CabiChild {
    inner: StdioDut,
    path: PathBuf,
}

impl CabiChild {
    /// Runs `host` (the host program and its leading arguments, e.g. `[hilbench, __cabi-host]`)
    /// with `lib`, `seed` and `params` for trial `trial`. `timeout` bounds the handshake and
    /// each step (as for any stdio controller); `stop` ends every wait within
    /// [`super::STOP_POLL`].
    pub fn spawn(
        host: &[String],
        lib: &Path,
        params: &str,
        seed: u64,
        trial: u32,
        timeout: Duration,
        stop: Arc<AtomicBool>,
    ) -> Result<CabiChild, CabiChildError> {
        let lib_arg = lib.to_str().ok_or_else(|| {
            CabiChildError::Load(format!(
                "{}: a C ABI library in a child process needs a UTF-8 path",
                lib.display()
            ))
        })?;
        let mut cmd = host.to_vec();
        cmd.extend([lib_arg.to_string(), seed.to_string(), params.to_string()]);
        let label = format!("hb_step of {}", lib.display());
        match StdioDut::spawn_as(&cmd, &label, trial, timeout, stop) {
            Ok(inner) => Ok(CabiChild {
                inner,
                path: lib.to_path_buf(),
            }),
            Err(e) => Err(match marked(&e) {
                Some((EXIT_LOAD, why)) => CabiChildError::Load(why),
                _ => CabiChildError::Controller(relabel(e, lib)),
            }),
        }
    }
}

/// The host's own reason for ending, if it ended on purpose: its `EXIT_*` status and the text
/// of its last marked stderr line.
fn marked(e: &ControllerError) -> Option<(i32, String)> {
    let ControllerError::Exited {
        status,
        stderr_tail,
    } = e
    else {
        return None;
    };
    let code: i32 = status.strip_prefix("exit status: ")?.trim().parse().ok()?;
    let why = stderr_tail.lines().last()?.strip_prefix(MARK)?;
    Some((code, why.to_string()))
}

/// Names the library rather than the host in an error about the child.
fn relabel(e: ControllerError, lib: &Path) -> ControllerError {
    let lib = lib.display();
    match e {
        ControllerError::Exited {
            status,
            stderr_tail,
        } => ControllerError::Exited {
            status: format!("{status} in the host process of {lib}"),
            stderr_tail,
        },
        e => e,
    }
}

impl Controller for CabiChild {
    fn info(&self) -> DutInfo {
        let (name, version) = self.inner.ready_words();
        DutInfo {
            name: decode(name),
            transport: format!("C ABI in a child process ({})", self.path.display()),
            version: version.map(decode),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        self.inner.step(now, rx, tx).map_err(|e| match marked(&e) {
            Some((EXIT_CRASHED, why)) => ControllerError::Crashed(why),
            Some((EXIT_PROTOCOL, why)) => ControllerError::Protocol(why),
            _ => relabel(e, &self.path),
        })
    }

    fn capabilities(&self) -> Capabilities {
        super::capabilities::CABI_HOST
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_survive_the_ready_line() {
        for s in ["servo-pi (C)", "100% a\tb", "plain", "é ü", ""] {
            let e = encode(s);
            assert!(!e.contains(char::is_whitespace), "{e}");
            assert_eq!(decode(&e), s);
        }
        assert_eq!(decode("%zz%4"), "%zz%4");
    }

    #[test]
    fn received_frames_parse_back() {
        let f = parse_rx("frame 1500 7F0 0102").expect("frame");
        assert_eq!(f.t, SimTime::from_nanos(1500));
        assert_eq!((f.frame.raw_id(), f.frame.data()), (0x7F0, &[1u8, 2][..]));
        let ext = parse_rx("frame 0 1ABCDEF0 ").expect("extended, no data");
        assert!(ext.frame.is_extended());
        for bad in [
            "frame 1 800 00",
            "frame x 7F0 00",
            "frame 1 7F0 0",
            "tick 1 2",
        ] {
            assert!(parse_rx(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn only_a_marked_status_is_the_hosts_own() {
        let exited = |status: &str, tail: &str| ControllerError::Exited {
            status: status.into(),
            stderr_tail: tail.into(),
        };
        assert_eq!(
            marked(&exited(
                "exit status: 72",
                "lib says\nhilbench-cabi-host: boom"
            )),
            Some((72, "boom".into()))
        );
        assert_eq!(marked(&exited("exit status: 72", "boom")), None);
        assert_eq!(
            marked(&exited("signal: 11 (SIGSEGV)", "hilbench-cabi-host: x")),
            None
        );
    }

    #[test]
    fn the_host_refuses_a_harness_out_of_protocol() {
        let mut out = Vec::new();
        let code = serve(
            Path::new("/nonexistent.so"),
            "",
            1,
            &b"nonsense\n"[..],
            &mut out,
        );
        assert_eq!(code, EXIT_HARNESS);
        assert!(out.is_empty());
        let code = serve(
            Path::new("/nonexistent.so"),
            "",
            1,
            &b"hello hilbench-stdio 1 trial 0\n"[..],
            &mut out,
        );
        assert_eq!(code, EXIT_LOAD);
    }
}
