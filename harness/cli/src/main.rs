//! `hilbench`: run, validate and grade hardware-in-the-loop scenarios.
//!
//! Exit codes: 0 every case passed, 1 error (bad input, I/O), 2 usage, 3 a graded failure,
//! 128 + the signal when stopped by one: 130 SIGINT (Ctrl-C), 143 SIGTERM, 129 SIGHUP (results
//! and recordings of what ran are still written; a second signal exits at once).

#![forbid(unsafe_code)]

#[macro_use]
mod stdout;
mod cli;
mod commands;
mod progress;
mod rt;
mod signals;

use clap::Parser;
use std::process::ExitCode;

/// How a command ended.
#[derive(Debug)]
pub enum Outcome {
    /// Everything passed.
    Pass,
    /// A graded failure: the controller did not meet the scenario's thresholds.
    Fail,
    /// Stopped by a signal (SIGINT, SIGTERM or SIGHUP); what ran is reported and recorded.
    Interrupted {
        /// The signal's number.
        signal: i32,
    },
}

fn main() -> ExitCode {
    // `hilbench __cabi-host LIB SEED PARAMS`: this binary as the child process that hosts a C ABI
    // library (`--dut cabi:`), before anything else (no argument parsing, no signal handlers).
    let mut raw = std::env::args_os().skip(1);
    if raw.next().as_deref()
        == Some(std::ffi::OsStr::new(
            hilbench_dut::external::cabi_host::HOST_ARG,
        ))
    {
        let rest: Vec<std::ffi::OsString> = raw.collect();
        let code = hilbench_dut::external::cabi_host::host_main(&rest);
        return ExitCode::from(u8::try_from(code).unwrap_or(1));
    }
    let args = cli::Cli::parse();
    stdout::set_color(args.color);
    let outcome = commands::dispatch(args);
    // Standard output that could not be written (a full disk; not a reader that closed it) lost
    // results: an I/O error, whatever the verdict (the message was printed when it happened).
    if stdout::failed() && !matches!(outcome, Ok(Outcome::Interrupted { .. }) | Err(_)) {
        return ExitCode::from(1);
    }
    match outcome {
        Ok(Outcome::Pass) => ExitCode::SUCCESS,
        Ok(Outcome::Fail) => ExitCode::from(3),
        // 128 + the signal, as shells report a process the signal ended.
        Ok(Outcome::Interrupted { signal }) => {
            ExitCode::from(u8::try_from(signals::exit_code(signal)).unwrap_or(130))
        }
        Err(e) => {
            eprintln!("{} {}", stdout::error_label(), chain(&e));
            ExitCode::from(1)
        }
    }
}

/// `--dut SPEC` for clap.
/// The default of every `--jobs`: the cores this process may use (1 if that cannot be told).
fn every_core() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

fn dut_spec(s: &str) -> Result<hilbench_cli::dut::DutSpec, String> {
    hilbench_cli::dut::DutSpec::parse(s)
}

/// The error and its causes, each said once: our errors already include their cause's text,
/// so a cause whose text the message so far contains is not repeated.
fn chain(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !msg.contains(&text) {
            if !msg.is_empty() {
                msg.push_str(": ");
            }
            msg.push_str(&text);
        }
    }
    msg
}
