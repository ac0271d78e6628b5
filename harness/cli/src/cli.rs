//! Command-line arguments.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Hardware-in-the-loop test harness for biomechanics rig controllers.
#[derive(Debug, Parser)]
#[command(name = "hilbench", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario in virtual time and grade it (default: the servo step test of 003 Table 8).
    Run(RunArgs),
    /// Check scenario files without running them.
    Validate(ValidateArgs),
    /// Feed a recorded run's sensor stream to a controller and report where its commands
    /// diverge from the recorded ones (exit 3 if they do).
    Replay(ReplayArgs),
}

/// `hilbench run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML). Without it, the embedded scenarios/servo/step.toml.
    pub scenario: Option<PathBuf>,
    /// Base seed (overrides the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Trials per gain set (overrides the scenario's; 1..=100000).
    #[arg(long)]
    pub trials: Option<u32>,
    /// Write the full result as JSON to this file (`-` for stdout, replacing the table).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the summary table (mean, SD per case and metric) as CSV to this file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the per-trial metrics as CSV to this file.
    #[arg(long, value_name = "FILE")]
    pub trials_csv: Option<PathBuf>,
    /// Write the report as Markdown to this file.
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
    /// Write each trial's time series (reference, ground truth, sensor reading, command) as CSV
    /// files into this directory.
    #[arg(long, value_name = "DIR")]
    pub trace: Option<PathBuf>,
    /// Record the run to this MCAP file (bus frames, sensor readings, commands, ground truth,
    /// events, results; the scenario attached), for Foxglove or the mcap tools.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Write the bus traffic to this file in candump -L format (can-utils, python-can, cantools).
    #[arg(long, value_name = "FILE.log")]
    pub candump: Option<PathBuf>,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `hilbench validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Scenario files or directories (searched for *.toml).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
}

/// `hilbench replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording, as written by `hilbench run --record FILE.mcap`.
    #[arg(value_name = "RUN.mcap")]
    pub recording: PathBuf,
    /// Replay only this case (its label, e.g. "Kp=2 Ki=0.5"; default: every recorded case).
    #[arg(long, value_name = "LABEL")]
    pub case: Option<String>,
    /// Replay only this trial (default: every recorded trial).
    #[arg(long, value_name = "K")]
    pub trial: Option<u32>,
    /// Replace the controller's proportional gain (0..=1000).
    #[arg(long, value_name = "X")]
    pub kp: Option<f64>,
    /// Replace the controller's integral gain (0..=1000).
    #[arg(long, value_name = "Y")]
    pub ki: Option<f64>,
    /// Use this scenario file instead of the one attached to the recording.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Largest |replayed - recorded| that is not a divergence, in each signal's unit (default:
    /// half the signal's DBC factor, i.e. any different raw value diverges).
    #[arg(long, value_name = "T")]
    pub tolerance: Option<f64>,
}
