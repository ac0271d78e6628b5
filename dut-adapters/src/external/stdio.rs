//! A child process as the DUT, over a line protocol on its stdin and stdout (lockstep by
//! construction: each step waits for the child's `done`). Full description:
//! `docs/dut-protocols.md`.
//!
//! ```text
//! harness → child   hello hilbench-stdio 1 trial N          once, after spawning
//! child → harness   ready NAME [VERSION]
//! harness → child   tick K T_NS                             per step, K from 0
//!                   frame T_NS ID DATAHEX                   one per received frame
//!                   end
//! child → harness   frame ID DATAHEX                        any number
//!                   done K
//! harness → child   bye                                     when the trial ends
//! ```
//!
//! IDs are hex, 3 digits for a standard id and 8 for an extended one; DATAHEX is 0-8 bytes of
//! contiguous hex (possibly empty). Lines are at most [`MAX_LINE`] bytes. The child's stderr is
//! kept, the last [`STDERR_LINES`] lines or [`STDERR_BYTES`] bytes, for the error a crash
//! reports.

use super::socketcand::{hex_bytes, parse_id, truncate};
use super::{MAX_FRAMES_PER_STEP, STOP_POLL};
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, Id, Outbox, SimTime, Step,
    TimedFrame,
};
use std::collections::VecDeque;
use std::fmt::Write as _;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

/// Longest line accepted from the child, bytes.
pub const MAX_LINE: usize = 4096;
/// Lines of stderr kept.
pub const STDERR_LINES: usize = 20;
/// Bytes of stderr kept.
pub const STDERR_BYTES: usize = 4096;
/// The protocol's version, sent in `hello`.
pub const PROTOCOL_VERSION: u32 = 1;
/// How long the child has to exit after `bye` (or after its stdout closed) before it is killed.
const EXIT_GRACE: Duration = Duration::from_millis(500);
/// Steps the harness may be ahead of the child's stdin before it counts as not reading.
const STDIN_BACKLOG: usize = 64;

/// What the stdout reader hands the adapter.
#[derive(Debug)]
enum LineEvent {
    Line(String),
    TooLong(String),
    Eof,
}

/// The last lines of the child's stderr, bounded in lines and bytes.
#[derive(Debug, Default)]
struct Ring {
    lines: VecDeque<String>,
    bytes: usize,
}

impl Ring {
    fn push(&mut self, line: String) {
        self.bytes += line.len();
        self.lines.push_back(line);
        while self.lines.len() > STDERR_LINES || (self.bytes > STDERR_BYTES && self.lines.len() > 1)
        {
            if let Some(old) = self.lines.pop_front() {
                self.bytes -= old.len();
            }
        }
    }

    fn tail(&self) -> String {
        self.lines.iter().cloned().collect::<Vec<_>>().join("\n")
    }
}

/// Reads lines of at most `max` bytes; a longer line is reported by its beginning and skipped.
/// Returns `None` at end of file (or on a read error).
fn read_bounded<R: BufRead>(r: &mut R, max: usize, buf: &mut Vec<u8>) -> Option<Result<(), ()>> {
    buf.clear();
    match r.by_ref().take(max as u64 + 1).read_until(b'\n', buf) {
        Ok(0) | Err(_) => None,
        Ok(_) if buf.last() == Some(&b'\n') => {
            buf.pop();
            if buf.last() == Some(&b'\r') {
                buf.pop();
            }
            Some(Ok(()))
        }
        Ok(_) if buf.len() <= max => Some(Ok(())), // the last line, without a newline
        Ok(_) => {
            // Skip the rest of the line.
            let mut skip = Vec::new();
            loop {
                skip.clear();
                match r.by_ref().take(64 * 1024).read_until(b'\n', &mut skip) {
                    Ok(0) | Err(_) => break,
                    Ok(_) if skip.last() == Some(&b'\n') => break,
                    Ok(_) => {}
                }
            }
            Some(Err(()))
        }
    }
}

/// A child process as the controller under test, for one trial. Dropping it says `bye`, waits
/// briefly and kills the child if it is still running.
#[derive(Debug)]
pub struct StdioDut {
    child: Child,
    program: String,
    stdin: Option<SyncSender<String>>,
    lines: Receiver<LineEvent>,
    stderr: Arc<Mutex<Ring>>,
    stderr_done: Receiver<()>,
    name: String,
    version: Option<String>,
    /// NAME and VERSION of the `ready` line as sent (bounded by [`MAX_LINE`]).
    ready: (String, Option<String>),
    timeout: Duration,
    tick: u32,
    exited: Option<ExitStatus>,
    stop: Arc<AtomicBool>,
}

/// The controller's program as messages name it: for `/bin/sh -c "exec CMD"` (what `--dut
/// exec:CMD` runs), CMD as the user typed it, not the shell.
fn display_name(cmd: &[String]) -> String {
    match cmd {
        [sh, c, script] if sh == "/bin/sh" && c == "-c" => {
            truncate(script.strip_prefix("exec ").unwrap_or(script).trim(), 80)
        }
        [program, ..] => program.clone(),
        [] => String::new(),
    }
}

fn quote(line: &str) -> String {
    format!("`{}`", truncate(line, 80))
}

impl StdioDut {
    /// Spawns `cmd` (program and arguments) for trial `trial` and waits up to `timeout` for its
    /// `ready` line; `timeout` also bounds each step's wait for `done`.
    pub fn spawn(cmd: &[String], trial: u32, timeout: Duration) -> Result<Self, ControllerError> {
        Self::spawn_until(cmd, trial, timeout, Arc::default())
    }

    /// [`StdioDut::spawn`], with every wait on the child (the handshake, each step's `done`)
    /// also ending, within [`STOP_POLL`], when `stop` is set: the child is killed and the wait
    /// returns [`ControllerError::Interrupted`].
    pub fn spawn_until(
        cmd: &[String],
        trial: u32,
        timeout: Duration,
        stop: Arc<AtomicBool>,
    ) -> Result<Self, ControllerError> {
        Self::spawn_as(cmd, &display_name(cmd), trial, timeout, stop)
    }

    /// [`StdioDut::spawn_until`], with messages naming the controller `label`.
    pub(crate) fn spawn_as(
        cmd: &[String],
        label: &str,
        trial: u32,
        timeout: Duration,
        stop: Arc<AtomicBool>,
    ) -> Result<Self, ControllerError> {
        let Some((program, args)) = cmd.split_first() else {
            return Err(ControllerError::Crashed(
                "cannot start the DUT: the command is empty".into(),
            ));
        };
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| ControllerError::Crashed(format!("cannot start `{label}`: {e}")))?;
        // Messages name the controller's own program, not the shell `exec:` starts it with.
        let program = &label.to_string();
        let (Some(stdin), Some(stdout), Some(stderr)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(ControllerError::Crashed(format!(
                "cannot open the pipes of `{program}`"
            )));
        };
        let threads = Self::start_threads(stdin, stdout, stderr);
        let (stdin_tx, lines, ring, stderr_done) = match threads {
            Ok(t) => t,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(ControllerError::Crashed(format!(
                    "cannot start the I/O threads for `{program}`: {e}"
                )));
            }
        };
        let mut dut = StdioDut {
            child,
            program: program.clone(),
            stdin: Some(stdin_tx),
            lines,
            stderr: ring,
            stderr_done,
            name: program.clone(),
            version: None,
            ready: (String::new(), None),
            timeout,
            tick: 0,
            exited: None,
            stop,
        };
        dut.send(format!(
            "hello hilbench-stdio {PROTOCOL_VERSION} trial {trial}\n"
        ))?;
        let deadline = Instant::now() + timeout;
        loop {
            match dut.next_line(deadline, "`ready NAME [VERSION]`")? {
                l if l.trim().is_empty() => continue,
                l => {
                    let mut w = l.split_ascii_whitespace();
                    match (w.next(), w.next(), w.next(), w.next()) {
                        (Some("ready"), Some(name), version, None) => {
                            dut.name = truncate(name, 64);
                            dut.version = version.map(|v| truncate(v, 64));
                            dut.ready = (name.to_string(), version.map(str::to_string));
                            return Ok(dut);
                        }
                        _ => {
                            return Err(ControllerError::Protocol(format!(
                                "expected `ready NAME [VERSION]` from `{program}`, got {}",
                                quote(&l)
                            )))
                        }
                    }
                }
            }
        }
    }

    #[allow(clippy::type_complexity)] // the four ends of the I/O threads, used once
    fn start_threads(
        stdin: ChildStdin,
        stdout: impl Read + Send + 'static,
        stderr: impl Read + Send + 'static,
    ) -> std::io::Result<(
        SyncSender<String>,
        Receiver<LineEvent>,
        Arc<Mutex<Ring>>,
        Receiver<()>,
    )> {
        let (stdin_tx, stdin_rx) = mpsc::sync_channel::<String>(STDIN_BACKLOG);
        thread::Builder::new()
            .name("stdio-dut-stdin".into())
            .spawn(move || {
                let mut stdin = stdin;
                for text in stdin_rx {
                    if stdin
                        .write_all(text.as_bytes())
                        .and_then(|()| stdin.flush())
                        .is_err()
                    {
                        break;
                    }
                }
                // Dropping stdin closes the pipe: the child reads end of file.
            })?;
        let (line_tx, lines) = mpsc::sync_channel(1024);
        thread::Builder::new()
            .name("stdio-dut-stdout".into())
            .spawn(move || {
                let mut r = BufReader::new(stdout);
                let mut buf = Vec::with_capacity(256);
                loop {
                    let ev = match read_bounded(&mut r, MAX_LINE, &mut buf) {
                        None => LineEvent::Eof,
                        Some(Ok(())) => LineEvent::Line(String::from_utf8_lossy(&buf).into()),
                        Some(Err(())) => LineEvent::TooLong(
                            String::from_utf8_lossy(&buf[..buf.len().min(80)]).into(),
                        ),
                    };
                    let eof = matches!(ev, LineEvent::Eof);
                    if line_tx.send(ev).is_err() || eof {
                        break;
                    }
                }
            })?;
        let ring = Arc::new(Mutex::new(Ring::default()));
        let (done_tx, stderr_done) = mpsc::channel::<()>();
        let r2 = Arc::clone(&ring);
        thread::Builder::new()
            .name("stdio-dut-stderr".into())
            .spawn(move || {
                let _done = done_tx; // dropped at the end: the adapter sees the disconnect
                let mut r = BufReader::new(stderr);
                let mut buf = Vec::with_capacity(256);
                while let Some(res) = read_bounded(&mut r, STDERR_BYTES, &mut buf) {
                    let mut line = String::from_utf8_lossy(&buf).into_owned();
                    if res.is_err() {
                        line.push('…');
                    }
                    r2.lock().unwrap_or_else(|p| p.into_inner()).push(line);
                }
            })?;
        Ok((stdin_tx, lines, ring, stderr_done))
    }

    fn send(&mut self, text: String) -> Result<(), ControllerError> {
        let Some(tx) = &self.stdin else {
            return Err(self.exited_error());
        };
        match tx.try_send(text) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => {
                self.kill();
                Err(ControllerError::Protocol(format!(
                    "`{}` is not reading its stdin ({STDIN_BACKLOG} steps unread)",
                    self.program
                )))
            }
            // The writer stopped: the pipe broke, so the child has closed its stdin or exited.
            Err(TrySendError::Disconnected(_)) => Err(self.exited_error()),
        }
    }

    /// The next line from the child's stdout, by `deadline`.
    fn next_line(
        &mut self,
        deadline: Instant,
        waiting_for: &str,
    ) -> Result<String, ControllerError> {
        let event = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left.min(STOP_POLL)) {
                Err(RecvTimeoutError::Timeout) if self.stop.load(Ordering::Relaxed) => {
                    self.kill();
                    return Err(ControllerError::Interrupted(format!(
                        "waiting for {waiting_for} from `{}` (killed)",
                        self.program
                    )));
                }
                Err(RecvTimeoutError::Timeout) if !left.is_zero() => {}
                other => break other,
            }
        };
        match event {
            Ok(LineEvent::Line(l)) => Ok(l),
            Ok(LineEvent::TooLong(start)) => Err(ControllerError::Protocol(format!(
                "line longer than {MAX_LINE} bytes from `{}`: {}",
                self.program,
                quote(&start)
            ))),
            Ok(LineEvent::Eof) | Err(RecvTimeoutError::Disconnected) => Err(self.exited_error()),
            Err(RecvTimeoutError::Timeout) => {
                self.kill();
                Err(ControllerError::TimedOut(format!(
                    "no {waiting_for} from `{}` within {} ms (killed)",
                    self.program,
                    self.timeout.as_millis()
                )))
            }
        }
    }

    /// NAME and VERSION as the `ready` line gave them, untruncated (the C ABI host encodes a
    /// library's name there).
    pub(crate) fn ready_words(&self) -> (&str, Option<&str>) {
        (&self.ready.0, self.ready.1.as_deref())
    }

    fn kill(&mut self) {
        if self.exited.is_none() {
            let _ = self.child.kill();
            self.exited = self.child.wait().ok();
        }
    }

    /// The child closed its stdout: wait briefly for its exit status and its last stderr.
    fn exited_error(&mut self) -> ControllerError {
        let status = match self.exited {
            Some(s) => Some(s),
            None => {
                let deadline = Instant::now() + EXIT_GRACE;
                loop {
                    match self.child.try_wait() {
                        Ok(Some(s)) => break Some(s),
                        Ok(None) if Instant::now() < deadline => {
                            thread::sleep(Duration::from_millis(2))
                        }
                        _ => break None,
                    }
                }
            }
        };
        let status = match status {
            Some(s) => {
                self.exited = Some(s);
                s.to_string()
            }
            None => {
                self.kill();
                "closed its stdout but kept running; killed".into()
            }
        };
        // The stderr reader ends at the pipe's end of file, shortly after the exit.
        let _ = self.stderr_done.recv_timeout(Duration::from_millis(200));
        let stderr_tail = self.stderr.lock().unwrap_or_else(|p| p.into_inner()).tail();
        ControllerError::Exited {
            status,
            stderr_tail,
        }
    }

    /// Parses one line of the child's answer to tick `k`: `true` on `done k`.
    fn answer(&self, line: &str, k: u32, tx: &mut Outbox) -> Result<bool, ControllerError> {
        match parse_answer(line, k) {
            Ok(Answer::Blank) => Ok(false),
            Ok(Answer::Frame(f)) => {
                tx.push(f);
                Ok(false)
            }
            Ok(Answer::Done) => Ok(true),
            Err(why) => Err(ControllerError::Protocol(format!(
                "{why} from `{}` at tick {k}: {}",
                self.program,
                quote(line)
            ))),
        }
    }
}

/// One line of a child's answer to a tick.
#[derive(Clone, Debug, PartialEq)]
pub enum Answer {
    /// An empty or all-blank line (allowed, ignored).
    Blank,
    /// `frame ID DATAHEX`.
    Frame(CanFrame),
    /// `done K` for the tick being answered.
    Done,
}

/// Parses one line of a child's answer to tick `k` (sans I/O: the adapter and the fuzz target
/// call it). The error says what is wrong; the adapter adds the program and the line.
///
/// ```
/// use hilbench_dut::external::stdio::{parse_answer, Answer};
/// assert!(matches!(parse_answer("frame 020 30FD", 3), Ok(Answer::Frame(_))));
/// assert_eq!(parse_answer("done 3", 3), Ok(Answer::Done));
/// assert!(parse_answer("done 2", 3).unwrap_err().contains("expected done 3"));
/// ```
pub fn parse_answer(line: &str, k: u32) -> Result<Answer, String> {
    let mut w = line.split_ascii_whitespace();
    match (w.next(), w.next(), w.next(), w.next()) {
        (None, ..) => Ok(Answer::Blank),
        (Some("frame"), Some(id), data, None) => {
            let id: Id = parse_id(id).map_err(|e| format!("bad frame id ({e})"))?;
            let (buf, len) = hex_bytes(data.unwrap_or(""))
                .ok_or_else(|| "bad frame data (0-8 bytes of contiguous hex)".to_string())?;
            CanFrame::from_parts(id, buf, len)
                .map(Answer::Frame)
                .ok_or_else(|| "bad frame data".to_string())
        }
        (Some("done"), Some(n), None, None) => match n.parse::<u32>() {
            Ok(n) if n == k => Ok(Answer::Done),
            Ok(_) => Err(format!("`done` for the wrong tick (expected done {k})")),
            Err(_) => Err("`done` without a tick number".into()),
        },
        (Some("frame" | "done"), ..) => Err("wrong number of fields".into()),
        (Some(_), ..) => Err("unknown verb (expected `frame` or `done`)".into()),
    }
}

impl Controller for StdioDut {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: self.name.clone(),
            transport: "stdio (lockstep)".into(),
            version: self.version.clone(),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        let k = self.tick;
        let mut out = String::with_capacity(32 + 40 * rx.len());
        let _ = writeln!(out, "tick {k} {}", now.as_nanos());
        for f in rx {
            let _ = write!(out, "frame {} ", f.t.as_nanos());
            let _ = match f.frame.id() {
                Id::Standard(id) => write!(out, "{:03X} ", id.as_raw()),
                Id::Extended(id) => write!(out, "{:08X} ", id.as_raw()),
            };
            for b in f.frame.data() {
                let _ = write!(out, "{b:02X}");
            }
            out.push('\n');
        }
        out.push_str("end\n");
        self.send(out)?;
        let deadline = Instant::now() + self.timeout;
        let start = tx.len();
        loop {
            let line = self.next_line(deadline, &format!("`done {k}`"))?;
            match self.answer(&line, k, tx) {
                Ok(true) => break,
                Ok(false) if tx.len() - start > MAX_FRAMES_PER_STEP => {
                    tx.truncate(start);
                    self.kill();
                    return Err(ControllerError::Flood(format!(
                        "`{}` sent more than {MAX_FRAMES_PER_STEP} frames at tick {k} without \
                         `done {k}` (the limit per step; killed)",
                        self.program
                    )));
                }
                Ok(false) => {}
                Err(e) => {
                    tx.truncate(start);
                    return Err(e);
                }
            }
        }
        self.tick = self.tick.wrapping_add(1);
        Ok(Step::ON_TIME)
    }

    fn capabilities(&self) -> Capabilities {
        super::capabilities::STDIO
    }
}

impl Drop for StdioDut {
    fn drop(&mut self) {
        if self.exited.is_some() {
            return;
        }
        if let Some(tx) = self.stdin.take() {
            let _ = tx.try_send("bye\n".into());
            // Dropping the sender lets the writer finish and close the child's stdin.
        }
        let deadline = Instant::now() + EXIT_GRACE;
        loop {
            match self.child.try_wait() {
                Ok(Some(_)) => return,
                Ok(None) if Instant::now() < deadline => thread::sleep(Duration::from_millis(2)),
                _ => break,
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_reader_cuts_long_lines_and_resumes() {
        let text = format!("short\n{}\nnext\nlast", "x".repeat(100));
        let mut r = BufReader::new(text.as_bytes());
        let mut buf = Vec::new();
        assert_eq!(read_bounded(&mut r, 10, &mut buf), Some(Ok(())));
        assert_eq!(buf, b"short");
        assert_eq!(read_bounded(&mut r, 10, &mut buf), Some(Err(())));
        assert_eq!(read_bounded(&mut r, 10, &mut buf), Some(Ok(())));
        assert_eq!(buf, b"next");
        assert_eq!(read_bounded(&mut r, 10, &mut buf), Some(Ok(())));
        assert_eq!(buf, b"last");
        assert_eq!(read_bounded(&mut r, 10, &mut buf), None);
    }

    /// issue 14: every stdio error named `/bin/sh`, the shell `exec:` starts the program with.
    #[test]
    fn messages_name_the_program_not_the_shell() {
        let sh = |s: &str| vec!["/bin/sh".to_string(), "-c".into(), s.into()];
        assert_eq!(
            display_name(&sh("exec python3 ctl.py 2")),
            "python3 ctl.py 2"
        );
        assert_eq!(display_name(&sh("ctl --fast")), "ctl --fast");
        assert_eq!(display_name(&["./ctl".into(), "-v".into()]), "./ctl");
        let err = StdioDut::spawn(&sh("exec sleep 30"), 0, Duration::from_millis(200))
            .expect_err("never ready");
        let text = err.to_string();
        assert!(text.contains("from `sleep 30`"), "{text}");
        assert!(!text.contains("/bin/sh"), "{text}");
    }

    #[test]
    fn stderr_ring_keeps_the_last_lines_within_bounds() {
        let mut ring = Ring::default();
        for i in 0..100 {
            ring.push(format!("line {i}"));
        }
        assert_eq!(ring.lines.len(), STDERR_LINES);
        assert!(ring.tail().ends_with("line 99"));
        assert!(ring.tail().starts_with("line 80"));
        let mut ring = Ring::default();
        for _ in 0..3 {
            ring.push("y".repeat(3000));
        }
        assert_eq!(ring.lines.len(), 1);
        assert!(ring.bytes <= STDERR_BYTES);
    }
}
