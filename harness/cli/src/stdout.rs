//! Standard output that a closed reader does not crash: `hilbench run --json - | head` ends
//! `head`'s input, and the write that finds the pipe closed (EPIPE) ends our output instead of
//! panicking as `println!` does. Every later write is dropped; the run itself goes on and exits
//! with its own verdict, its files written.
//!
//! SIGPIPE stays ignored (Rust's default): restoring its default action would also kill the
//! harness when a stdio controller dies while the harness writes to it, losing the recording.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once a write to stdout failed: its reader is gone.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Set when a write to stdout failed for another reason than a closed reader (a full disk): the
/// command then exits 1, as for any output file it could not write.
static FAILED: AtomicBool = AtomicBool::new(false);

/// Whether stdout lost text for another reason than its reader closing it.
pub fn failed() -> bool {
    FAILED.load(Ordering::Relaxed)
}

/// Set when an output flag names `-`: stdout carries that output alone, and the report
/// (`out!`/`outln!`) goes to stderr so the two never interleave.
static TAKEN: AtomicBool = AtomicBool::new(false);

/// Gives stdout to an output (`--json -`, `--markdown -`, …): the report goes to stderr from
/// here on.
pub fn take_for_output() {
    TAKEN.store(true, Ordering::Relaxed);
}

/// Writes the report text `args`: to stdout, or to stderr once an output has taken stdout.
pub fn write(args: std::fmt::Arguments<'_>) {
    if TAKEN.load(Ordering::Relaxed) {
        let _ = std::io::stderr().lock().write_fmt(args);
        return;
    }
    write_stdout(args);
}

/// Writes `args` to stdout, or nothing once stdout's reader has gone.
pub fn write_stdout(args: std::fmt::Arguments<'_>) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        CLOSED.store(true, Ordering::Relaxed);
        // A closed pipe is the reader's choice; anything else (a full disk) the user must hear
        // of, once.
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            FAILED.store(true, Ordering::Relaxed);
            eprintln!("error: cannot write to standard output ({e}); the rest of it is dropped");
        }
    }
}

/// `print!` to [`write`].
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::stdout::write(format_args!($($arg)*))
    };
}

/// `println!` to [`write`].
macro_rules! outln {
    () => {
        $crate::stdout::write(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::stdout::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}
