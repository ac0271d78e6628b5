//! One module per subcommand.

mod fit;
mod merge;
mod plot;
mod replay;
mod run;
mod scorecard;
mod search;
mod suite;
mod tables;
mod validate;

use crate::cli::{Cli, Command};
use crate::Outcome;
use anyhow::Context;
use std::path::Path;

/// Writes an output file, or to stdout when `path` is `-` (see [`take_stdout`]).
pub(super) fn write_output(path: &Path, what: &str, contents: &str) -> anyhow::Result<()> {
    if is_stdout(path) {
        let nl = if contents.ends_with('\n') { "" } else { "\n" };
        crate::stdout::write_stdout(format_args!("{contents}{nl}"));
        return Ok(());
    }
    std::fs::write(path, contents)
        .with_context(|| format!("cannot write the {what} to {}", path.display()))
}

/// Whether an output path means standard output.
pub(super) fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// When one of `outputs` (flag, path) is `-`, gives it stdout (the report goes to stderr).
/// Refuses two outputs on stdout, and `-` for an output that cannot go there.
pub(super) fn take_stdout(
    outputs: &[(&str, Option<&Path>)],
    binary: &[&str],
) -> anyhow::Result<()> {
    let on_stdout: Vec<&str> = outputs
        .iter()
        .filter(|(_, p)| p.is_some_and(is_stdout))
        .map(|(f, _)| *f)
        .collect();
    if let Some(flag) = on_stdout.iter().find(|f| binary.contains(f)) {
        anyhow::bail!("{flag} -: this output cannot go to standard output; name a file");
    }
    match on_stdout.as_slice() {
        [] => {}
        [_] => crate::stdout::take_for_output(),
        [a, b, ..] => anyhow::bail!(
            "{a} - and {b} -: only one output can go to standard output (nothing was run)"
        ),
    }
    Ok(())
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Serve(args) => {
            let mut run = args.run;
            if let Some(dut) = &run.dut {
                crate::cli::usage_error(format!(
                    "serve: --dut {dut} does not apply: serve's controller is the socketcand \
                     client on --listen; for another controller use `hilbench run --dut {dut}`"
                ));
            }
            run.dut = Some(hilbench_cli::dut::DutSpec::Socketcand(args.listen));
            run::run(run)
        }
        Command::Validate(args) => validate::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Suite(args) => suite::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Search(args) => search::run(args),
        Command::Tables(args) => tables::run(args),
        Command::Fit(args) => fit::run(args),
    }
}
