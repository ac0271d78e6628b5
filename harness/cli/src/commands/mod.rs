//! One module per subcommand.

mod replay;
mod run;
mod validate;

use crate::cli::{Cli, Command};
use crate::Outcome;

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Replay(args) => replay::run(args),
    }
}
