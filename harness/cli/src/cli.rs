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
    /// Colour the verdicts (PASS green; FAIL, REGRESSION and WORSE red) and `error:`: `auto`
    /// on a terminal unless NO_COLOR is set (CLICOLOR_FORCE forces it), `always`, `never`.
    /// Files are never coloured.
    #[arg(long, global = true, value_enum, default_value_t = ColorWhen::Auto, value_name = "WHEN")]
    pub color: ColorWhen,
}

/// Ends the process with a usage error (exit 2), as clap reports a flag that does not belong:
/// for the combinations clap's attributes cannot state (a flag that the chosen controller
/// would ignore).
pub fn usage_error(message: impl std::fmt::Display) -> ! {
    use clap::CommandFactory;
    Cli::command()
        .error(clap::error::ErrorKind::ArgumentConflict, message)
        .exit()
}

/// `--color WHEN`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorWhen {
    /// On a terminal, unless NO_COLOR is set.
    Auto,
    /// Always (also into a pipe).
    Always,
    /// Never.
    Never,
}

/// `--record-format FORMAT`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RecordFormatArg {
    /// Protobuf messages, their schemas embedded (the default).
    Protobuf,
    /// JSON messages with JSON schemas.
    Json,
}

impl From<RecordFormatArg> for hilbench_engine::record::mcap::RecordFormat {
    fn from(f: RecordFormatArg) -> Self {
        match f {
            RecordFormatArg::Protobuf => Self::Protobuf,
            RecordFormatArg::Json => Self::Json,
        }
    }
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario in virtual time and grade it (default: the servo step test of 003 Table 8).
    Run(RunArgs),
    /// Run a scenario with a socketcand server as the controller's bus: a python-can program
    /// (interface="socketcand") or any socketcand client is the controller under test, in
    /// lockstep with virtual time (or in real time with --realtime).
    Serve(ServeArgs),
    /// Check scenario files without running them.
    Validate(ValidateArgs),
    /// Feed a recorded run's sensor stream to a controller and report where its commands
    /// diverge from the recorded ones (exit 3 if they do): the rig's reference controller (any
    /// rig), its gains changed with --kp/--ki, or an external controller with --dut.
    Replay(ReplayArgs),
    /// Draw a run's HTML page after the fact: from a recording (run --record RUN.mcap: the same
    /// page as run --html, plots included) or from a JSON result (run --json: tables, verdict
    /// and events, no plots).
    Plot(PlotArgs),
    /// Run every scenario of a directory (or one shard of them), optionally in parallel and
    /// against a regression baseline (exit 3 on a failing case, or with --baseline on a
    /// regression).
    Suite(SuiteArgs),
    /// Merge the JSON results of a sharded suite into one and report on it like `suite`.
    Merge(MergeArgs),
    /// Search perturbations of a scenario (actuation delay, loop jitter, sensor noise and spikes,
    /// plant parameters, initial angle, dropped commands) for one that breaks a case's pass/fail
    /// contract; shrink it and write it as a scenario file that reproduces it (exit 3).
    Search(SearchArgs),
    /// Regenerate published result tables (000 Appendix B) from the scenarios that declare a
    /// [table], and score every published figure of the scenarios with a [compare] file (within,
    /// near or off; fitted, held out or not fitted): Markdown on stdout and in --out, CSV in --out.
    Tables(TablesArgs),
    /// Estimate plant parameters from data (summary tables, closed loop; or a recording, open
    /// loop) and write them as a calibration file that scenarios name with `calibration = …`.
    Fit(FitArgs),
}

/// `hilbench fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The fit file (TOML): free parameters and bounds, data to fit on and to validate on.
    pub spec: PathBuf,
    /// Write the calibration here instead of the fit file's `output`.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Simulations at once (default: every core).
    #[arg(long, short, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Simulations of the fit data at most (overrides the fit file's `max_evaluations`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(10..=100_000))]
    pub max_evaluations: Option<u32>,
    /// Write a page with the fitted parameters and every data set against the model before and
    /// after (recordings as plots of the measured signal against the simulated one).
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
    /// Print every published cell beside the model's, before and after.
    #[arg(long, short)]
    pub verbose: bool,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `hilbench tables`.
#[derive(Debug, Args)]
pub struct TablesArgs {
    /// Scenario files or directories (searched recursively for *.toml with a [table] or a
    /// [compare]).
    #[arg(default_value = "scenarios")]
    pub paths: Vec<PathBuf>,
    /// Directory for the Markdown and CSV files.
    #[arg(long, value_name = "DIR", default_value = "out/tables")]
    pub out: PathBuf,
    /// Also write each table as LaTeX (booktabs) beside its Markdown in --out (`.tex`): the
    /// same cells.
    #[arg(long)]
    pub latex: bool,
    /// Scenarios to run at once (default: every core). The tables are the same whatever the
    /// number.
    #[arg(long, short, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Trials per case (overrides the scenarios'; precision needs at least 2).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub trials: Option<u32>,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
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
    /// Write the full result as JSON to this file. For this and every other text output, `-`
    /// is stdout, and the report then goes to stderr.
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
    /// Write the report's tables as LaTeX (booktabs) to this file, for a paper: the Markdown
    /// report's tables, cell for cell.
    #[arg(long, value_name = "FILE.tex")]
    pub latex: Option<PathBuf>,
    /// Write the result as JUnit XML (one test case per gain set and trial) to this file.
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Write each trial's time series (reference, ground truth, sensor reading, command) as CSV
    /// files into this directory.
    #[arg(long, value_name = "DIR")]
    pub trace: Option<PathBuf>,
    /// Record the run to this MCAP file (bus frames, sensor readings, commands, ground truth,
    /// events, results; the scenario attached), for Foxglove or the mcap tools.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// How --record encodes its bus frames, values and events: protobuf (default; Foxglove and
    /// the mcap readers decode it with the schema embedded in the file) or json (JSON messages
    /// with JSON schemas, as recordings were before).
    #[arg(long, value_name = "FORMAT", requires = "record")]
    pub record_format: Option<RecordFormatArg>,
    /// Write the bus traffic to this file in candump -L format (can-utils, python-can, cantools).
    #[arg(long, value_name = "FILE.log")]
    pub candump: Option<PathBuf>,
    /// Write a self-contained HTML report to this file: the tables, and SVG plots of each
    /// case's first trial (reference, measured and truth, error, command, drive; bus, events).
    #[arg(long, value_name = "FILE.html")]
    pub html: Option<PathBuf>,
    /// The controller under test: `reference` (the plant's own, default), `exec:CMD ARGS…` (a
    /// child process over stdio), `cabi:PATH` (a C ABI shared library), `socketcand[:ADDR]`
    /// (a python-can client of a socketcand server, default 127.0.0.1:29536; see also `serve`),
    /// `socketcan:IFACE` (a Linux CAN interface, with --realtime), `avr:FIRMWARE.elf` (AVR
    /// firmware on simavr, wired by the scenario's `[dut.avr]`; built with `--features avr`).
    /// (Default `reference`; `serve` refuses it: its controller is the client on --listen.)
    #[arg(long, value_name = "SPEC", value_parser = |s: &str| crate::dut_spec(s))]
    pub dut: Option<hilbench_cli::dut::DutSpec>,
    /// With --dut avr: the MCU to emulate (atmega2560 | atmega328p), instead of the scenario's
    /// `[dut.avr] mcu`. The firmware must be built for it, and the pin map must fit it.
    #[arg(long, value_name = "MCU")]
    pub mcu: Option<String>,
    /// With --dut avr: the MCU's clock, Hz, instead of the scenario's `[dut.avr] f_cpu_hz`
    /// (the firmware's F_CPU must agree, or its timers run fast or slow).
    #[arg(long, value_name = "HZ")]
    pub mcu_hz: Option<u32>,
    /// Run only one case: N (0-based, in the scenario's order) or its label ("Kp=2 Ki=0.5").
    /// Needed for a controller that cannot be handed a case's gains when the scenario has
    /// several.
    #[arg(long, value_name = "N|LABEL", value_parser = hilbench_cli::case::CaseSel::parse)]
    pub case: Option<hilbench_cli::case::CaseSel>,
    /// How long the harness waits for an external controller's answer to a lockstep tick, ms
    /// (default 2000; for exec:, cabi:, socketcand and socketcan: in lockstep only).
    #[arg(long, value_name = "MS",
          value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub lockstep_timeout_ms: Option<u64>,
    /// How long a socketcand server waits for its controller to connect, s (default 120; for
    /// socketcand only).
    #[arg(long, value_name = "S",
          value_parser = clap::value_parser!(u64).range(1..=86_400))]
    pub connect_timeout_s: Option<u64>,
    /// The socketcand channel name the controller opens (default vcan0; for socketcand only).
    #[arg(long, value_name = "NAME")]
    pub channel: Option<String>,
    /// Pace the run by the wall clock (for firmware that cannot be stepped) instead of virtual
    /// time; the result reports how late the controller's wake-ups came and the overruns.
    #[arg(long)]
    pub realtime: bool,
    /// With --realtime: spin this long before each deadline instead of sleeping, µs (0: sleep
    /// only; the spin hides the OS's wake-up latency at the cost of a busy core).
    #[arg(long, value_name = "US", default_value_t = 200, requires = "realtime",
          value_parser = clap::value_parser!(u64).range(0..=100_000))]
    pub spin_us: u64,
    /// With --realtime: run the pacer under SCHED_FIFO at this priority (1..=99) with the
    /// process's memory locked; refused, naming what is missing, where the kernel does not
    /// permit it. The result says how the pacer was scheduled.
    #[arg(long, value_name = "N", requires = "realtime",
          value_parser = clap::value_parser!(u8).range(1..=99))]
    pub rt_priority: Option<u8>,
    /// Trials at once (default: every core). The result is the same whatever the number.
    /// Trials run one at a time with --record or --candump (a recording is in trial order), with
    /// an external controller, and with --realtime.
    #[arg(long, short, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// More detail: after the table, every trial on its own (seed, verdict, how it ended,
    /// failed checks, events by kind, metrics).
    #[arg(long, short)]
    pub verbose: bool,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `hilbench serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on (loopback unless told otherwise).
    #[arg(long, value_name = "ADDR", default_value = hilbench_cli::dut::DEFAULT_SOCKETCAND)]
    pub listen: std::net::SocketAddr,
    /// Everything `run` takes (its --dut is set to socketcand on --listen).
    #[command(flatten)]
    pub run: RunArgs,
}

/// `hilbench validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Scenario files or directories (searched for *.toml).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
}

/// `hilbench plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The recording (`hilbench run --record RUN.mcap`) or JSON result (`hilbench run --json`).
    #[arg(value_name = "RUN.mcap|RESULT.json")]
    pub input: PathBuf,
    /// Write the page here (`-`: standard output).
    #[arg(long, short, value_name = "FILE.html")]
    pub out: PathBuf,
}

/// `hilbench replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording, as written by `hilbench run --record FILE.mcap`.
    #[arg(value_name = "RUN.mcap")]
    pub recording: PathBuf,
    /// Replay only this case: N (0-based, in the recording's order, which is the scenario's
    /// for a run of every case) or its label ("Kp=2 Ki=0.5"); default: every recorded case.
    #[arg(long, value_name = "N|LABEL", value_parser = hilbench_cli::case::CaseSel::parse)]
    pub case: Option<hilbench_cli::case::CaseSel>,
    /// Replay only this trial (default: every recorded trial).
    #[arg(long, value_name = "K")]
    pub trial: Option<u32>,
    /// Replace the reference controller's proportional gain (0..=1000; for a rig whose
    /// reference controller is a PI, as the servo's is).
    #[arg(long, value_name = "X")]
    pub kp: Option<f64>,
    /// Replace the reference controller's integral gain (0..=1000; as --kp).
    #[arg(long, value_name = "Y")]
    pub ki: Option<f64>,
    /// The controller to check against the recording, as `run --dut` takes it: `reference`
    /// (the rig's own with each case's parameters, default), `exec:CMD ARGS…`, `cabi:PATH`,
    /// `cabi-inproc:PATH`, `socketcand[:ADDR]`, `avr:FIRMWARE.elf`; stepped in lockstep on the
    /// recorded schedule. A controller that is not handed a case's gains (exec, socketcand,
    /// avr) replays one case: the recording's only one, or the one --case picks. Not with
    /// --kp/--ki.
    #[arg(long, value_name = "SPEC", value_parser = |s: &str| crate::dut_spec(s))]
    pub dut: Option<hilbench_cli::dut::DutSpec>,
    /// With an external --dut: how long the harness waits for its answer to a lockstep tick,
    /// ms (default 2000).
    #[arg(long, value_name = "MS",
          value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub lockstep_timeout_ms: Option<u64>,
    /// Use this scenario file instead of the one attached to the recording.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Largest |replayed - recorded| that is not a divergence, in each signal's unit (default:
    /// half the signal's DBC factor, i.e. any different raw value diverges).
    #[arg(long, value_name = "T")]
    pub tolerance: Option<f64>,
}

/// `hilbench suite`.
#[derive(Debug, Args)]
pub struct SuiteArgs {
    /// Scenario files or directories (searched recursively for *.toml, run in path order).
    #[arg(default_value = "scenarios")]
    pub paths: Vec<PathBuf>,
    /// Scenarios to run at once (each scenario's result is the same whatever the number).
    #[arg(long, short, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: u32,
    /// Run only shard K of N: the scenarios whose index i in path order has i % N == K - 1.
    /// `auto` reads K and N from a Slurm job array (SLURM_ARRAY_TASK_ID, _COUNT, _MIN, _MAX)
    /// or from HILBENCH_SHARD_INDEX (0-based) and HILBENCH_SHARD_COUNT; `auto/N` also from a
    /// Kubernetes indexed Job's JOB_COMPLETION_INDEX (0-based), N being its completions.
    #[arg(long, value_name = "K/N|auto", value_parser = hilbench_cli::shard::parse,
          conflicts_with = "update_baseline")]
    pub shard: Option<hilbench_cli::shard::ShardArg>,
    /// Trials per gain set for every scenario (overrides the scenarios'; 1..=100000).
    #[arg(long)]
    pub trials: Option<u32>,
    /// Write every run's full result as JSON to this file (what `hilbench merge` reads).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write one self-contained HTML page for the whole suite: each scenario's tables and the
    /// plots of each case's first trial.
    #[arg(long, value_name = "FILE.html")]
    pub html: Option<PathBuf>,
    /// Reports and the baseline.
    #[command(flatten)]
    pub report: SuiteReportArgs,
    /// More detail: every scenario's whole report (its tables), not only its line.
    #[arg(long, short)]
    pub verbose: bool,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// What `suite` and `merge` write and compare.
#[derive(Clone, Debug, Args)]
pub struct SuiteReportArgs {
    /// Write JUnit XML to this file, one <testsuite> per scenario.
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Write a Markdown summary to this file (for a CI job summary or a PR comment).
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
    /// Write the summary's tables as LaTeX (booktabs) to this file: the Markdown summary's
    /// tables, cell for cell.
    #[arg(long, value_name = "FILE.tex")]
    pub latex: Option<PathBuf>,
    /// Write every scenario's summary table (scenario, case, metric, mean, SD, n) as one CSV
    /// to this file, as `run --csv` writes one scenario's.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Compare every metric's mean with this baseline (JSON); exit 3 on a regression.
    #[arg(long, value_name = "FILE")]
    pub baseline: Option<PathBuf>,
    /// Rewrite the --baseline file from these results (keeping its tolerances) and exit 0.
    #[arg(long, requires = "baseline")]
    pub update_baseline: bool,
}

/// `hilbench merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The merged result to write.
    #[arg(value_name = "OUT.json")]
    pub out: PathBuf,
    /// The shards' results (`hilbench suite --shard K/N --json FILE`).
    #[arg(value_name = "IN.json", required = true)]
    pub inputs: Vec<PathBuf>,
    /// Write one HTML page for the merged suite, as `suite --html` does, without the plots
    /// (results keep no time series; `suite --html` on each shard has them).
    #[arg(long, value_name = "FILE.html")]
    pub html: Option<PathBuf>,
    /// Reports and the baseline.
    #[command(flatten)]
    pub report: SuiteReportArgs,
}

use hilbench_cli::search::Space;

/// `hilbench search`. Every range includes the scenario's own value; a bound equal to it turns
/// that dimension off.
#[derive(Debug, Args)]
pub struct SearchArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Perturbations to try (1..=100000).
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub cases: u32,
    /// Search seed (default: the scenario's seed). The same seed gives the same search and the
    /// same reproducer.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Directory for the reproducer, `<scenario-name>-repro-<seed>.toml` (created if missing).
    #[arg(long, value_name = "DIR", default_value = ".")]
    pub out: PathBuf,
    /// The case (gain set) to search: N (0-based, in the scenario's order) or its label
    /// ("Kp=2 Ki=0.5"); default: the first.
    #[arg(long, value_name = "N|LABEL", value_parser = hilbench_cli::case::CaseSel::parse)]
    pub case: Option<hilbench_cli::case::CaseSel>,
    /// Largest actuation delay tried, s (0..=2).
    #[arg(long, value_name = "S", default_value_t = Space::DEFAULT.max_delay_s)]
    pub max_delay_s: f64,
    /// Largest uniform loop-period jitter tried, s (0..=1).
    #[arg(long, value_name = "S", default_value_t = Space::DEFAULT.max_jitter_s)]
    pub max_jitter_s: f64,
    /// Largest factor on the sensor noise tried (0..=1000).
    #[arg(long, value_name = "X", default_value_t = Space::DEFAULT.max_noise_scale)]
    pub max_noise_scale: f64,
    /// Largest sensor spike probability per sample tried (0..=1).
    #[arg(long, value_name = "P", default_value_t = Space::DEFAULT.max_spike_probability)]
    pub max_spike_probability: f64,
    /// Relative spread of four plant parameters (0..=0.9; 0.3: each x 0.7..=1.3): the servo's
    /// mech_time_constant_s, friction_frac, full_drive_us, backlash_deg; the elbow's
    /// forearm_mass_scale, moment_arm_scale, passive_stiffness_scale, fe_damping_nms; the CPM's
    /// load_scale, coupler_stiffness_nm_per_rad, screw_inertia_kgm2, slider_friction_n.
    #[arg(long, value_name = "F", default_value_t = Space::DEFAULT.plant_spread)]
    pub plant_spread: f64,
    /// Largest probability of dropping the controller's command frame (0..=1; 0: no bus fault).
    #[arg(long, value_name = "P", default_value_t = Space::DEFAULT.max_drop_probability)]
    pub max_drop_probability: f64,
    /// Keep the scenario's initial angle instead of searching the plant's range.
    #[arg(long)]
    pub fixed_initial_angle: bool,
    /// Search only shard K of N of the campaign: ⌈cases / N⌉ perturbations from the shard's own
    /// seed (shard 1: the campaign's). `auto` as for `suite`. `hilbench merge` combines the
    /// shards' --json findings.
    #[arg(long, value_name = "K/N|auto", value_parser = hilbench_cli::shard::parse)]
    pub shard: Option<hilbench_cli::shard::ShardArg>,
    /// Write what the search found (the violation, or how many perturbations passed) as JSON
    /// to this file (what `hilbench merge` reads for a sharded campaign).
    #[arg(long, value_name = "FILE")]
    pub json: Option<std::path::PathBuf>,
    /// Trials of each perturbation run at once (default: every core). The search, its
    /// reproducer and its output are the same whatever the number.
    #[arg(long, short, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}
