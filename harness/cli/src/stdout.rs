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

/// Colour the report on stdout / on stderr ([`set_color`]).
static COLOR_OUT: AtomicBool = AtomicBool::new(false);
static COLOR_ERR: AtomicBool = AtomicBool::new(false);

/// Decides, once at start, whether the report and errors are coloured on each stream:
/// `--color auto` follows anstream's rules (a terminal; NO_COLOR, CLICOLOR_FORCE, TERM=dumb).
pub fn set_color(when: crate::cli::ColorWhen) {
    use crate::cli::ColorWhen;
    let on = |auto: anstream::ColorChoice| match when {
        ColorWhen::Always => true,
        ColorWhen::Never => false,
        ColorWhen::Auto => auto != anstream::ColorChoice::Never,
    };
    COLOR_OUT.store(
        on(anstream::AutoStream::choice(&std::io::stdout())),
        Ordering::Relaxed,
    );
    COLOR_ERR.store(
        on(anstream::AutoStream::choice(&std::io::stderr())),
        Ordering::Relaxed,
    );
}

/// Whether stderr is coloured (for `error:`).
pub fn stderr_colored() -> bool {
    COLOR_ERR.load(Ordering::Relaxed)
}

const GREEN: &str = "\x1b[1;32m";
const RED: &str = "\x1b[1;31m";
const RESET: &str = "\x1b[0m";

/// The verdict words of `text` coloured: PASS green; FAIL, REGRESSION and WORSE red, each
/// only as a whole word (`PASS:`, `… WORSE`), never inside another.
pub fn paint(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    let mut rest = text;
    while !rest.is_empty() {
        let end = rest
            .find(|c: char| !c.is_ascii_alphabetic())
            .unwrap_or(rest.len());
        if end == 0 {
            let c = rest.chars().next().map_or(1, char::len_utf8);
            out.push_str(&rest[..c]);
            rest = &rest[c..];
            continue;
        }
        let word = &rest[..end];
        match word {
            "PASS" => out.push_str(&format!("{GREEN}{word}{RESET}")),
            "FAIL" | "REGRESSION" | "WORSE" => out.push_str(&format!("{RED}{word}{RESET}")),
            _ => out.push_str(word),
        }
        rest = &rest[end..];
    }
    out
}

/// `error:` as the process prints it, coloured when stderr is.
pub fn error_label() -> String {
    if stderr_colored() {
        format!("{RED}error:{RESET}")
    } else {
        "error:".into()
    }
}

/// Gives stdout to an output (`--json -`, `--markdown -`, …): the report goes to stderr from
/// here on.
pub fn take_for_output() {
    TAKEN.store(true, Ordering::Relaxed);
}

/// Writes the report text `args`: to stdout, or to stderr once an output has taken stdout.
pub fn write(args: std::fmt::Arguments<'_>) {
    let to_stderr = TAKEN.load(Ordering::Relaxed);
    let colored = if to_stderr { &COLOR_ERR } else { &COLOR_OUT };
    if colored.load(Ordering::Relaxed) {
        let text = paint(&args.to_string());
        return write_plain(to_stderr, format_args!("{text}"));
    }
    write_plain(to_stderr, args);
}

fn write_plain(to_stderr: bool, args: std::fmt::Arguments<'_>) {
    if to_stderr {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_whole_verdict_words_are_painted() {
        assert_eq!(
            paint("PASS: all 5\nFAIL: 1 of 2\n  x: 1 -> 2 WORSE\nREGRESSION: 3"),
            format!(
                "{GREEN}PASS{RESET}: all 5\n{RED}FAIL{RESET}: 1 of 2\n  x: 1 -> 2 {RED}WORSE{RESET}\n{RED}REGRESSION{RESET}: 3"
            )
        );
        // Inside another word, in lower case, or next to a digit or a non-ASCII letter: left.
        assert_eq!(
            paint("PASSED FAILS fail PASS2 µPASSé"),
            "PASSED FAILS fail PASS2 µPASSé"
                .replace("PASS2", &format!("{GREEN}PASS{RESET}2"))
                .replace("µPASSé", &format!("µ{GREEN}PASS{RESET}é"))
        );
    }
}
