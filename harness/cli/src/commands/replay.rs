//! `hilbench replay`: feed a recorded run's sensor stream to a controller and report, per
//! trial, where its commands diverge from the recorded ones. The controller is the rig's
//! reference controller (any rig) with each case's parameters, its PI gains possibly changed
//! (`--kp`, `--ki`, where the rig's controller has them), or an external one (`--dut SPEC`, as
//! `run --dut` takes it), so a firmware change is checked against a known-good recording.
//!
//! The scenario comes from the recording's attachment (or `--scenario`), with the run's seed
//! from the recording's metadata; it gives the DBC, the loop timing and the cases. Each
//! trial is replayed on the wake-up schedule the run used (its seed from the trial's recorded
//! result), so jittered runs replay too. Exit 0 when every trial is reproduced, 3 when one
//! diverges, 1 on an error, 2 for --dut with --kp/--ki.

use crate::cli::ReplayArgs;
use crate::Outcome;
use anyhow::{bail, Context};
use hilbench_cli::case::CaseSel;
use hilbench_cli::compose::{compose, default_scenario, Composed, DutChoice, DEFAULT_SCENARIO};
use hilbench_cli::dut::{DutOptions, DutSpec};
use hilbench_core::rng::trial_seed;
use hilbench_core::scenario::{Scenario, ScenarioError};
use hilbench_engine::loop_period::LoopPeriod;
use hilbench_engine::replay::{read_recording, replay_trial, Recording, ReplayReport};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// The directory of `path`, `.` when it has none.
fn dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The scenario of the replay: `--scenario FILE`, else the attached text. Files the attached
/// scenario names (DBC, trace, comparison) are looked up next to the recording, then next to
/// the scenario file the run was given (the recording's `scenario_file`), then in the current
/// directory; the embedded default scenario needs none.
fn load_scenario(args: &ReplayArgs, rec: &Recording) -> anyhow::Result<Scenario> {
    if let Some(path) = &args.scenario {
        return Ok(Scenario::load(path)?);
    }
    let Some(att) = &rec.scenario else {
        bail!(
            "{}: no scenario attached to the recording; give it with --scenario FILE",
            rec.path.display()
        );
    };
    let label = format!("{} (attached to {})", att.name, rec.path.display());
    let mut dirs = vec![dir_of(&rec.path)];
    if let Some(file) = rec.metadata.get("scenario_file") {
        dirs.push(dir_of(Path::new(file)));
    }
    dirs.push(PathBuf::from("."));
    dirs.dedup();
    let mut first_error = None;
    for dir in &dirs {
        // The files core reads, and the `[table]`'s published figures, which compose reads.
        let loaded = Scenario::from_toml(&att.text, &label, dir)
            .and_then(|sc| hilbench_cli::table_section::parse(&sc).map(|_| sc));
        match loaded {
            Ok(sc) => return Ok(sc),
            // A file it names is not there: try the next directory.
            Err(e @ ScenarioError::Read { .. }) => {
                first_error.get_or_insert(e);
            }
            Err(e) => return Err(e.into()),
        }
    }
    if att.text == DEFAULT_SCENARIO {
        return Ok(default_scenario()?);
    }
    match first_error {
        Some(e) => Err(anyhow::Error::new(e).context(format!(
            "looked for the files it names in {}",
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
        None => bail!("{label}: cannot load the scenario"),
    }
}

fn check_args(args: &ReplayArgs) -> anyhow::Result<()> {
    for (flag, v) in [("--kp", args.kp), ("--ki", args.ki)] {
        if let Some(v) = v {
            if !(0.0..=1000.0).contains(&v) {
                bail!("{flag} {v}: allowed 0..=1000");
            }
        }
    }
    if let Some(t) = args.tolerance {
        if !(t.is_finite() && t >= 0.0) {
            bail!("--tolerance {t}: allowed a finite value >= 0");
        }
    }
    Ok(())
}

/// `600 commands compared (and 30 DutHeartbeat frames)`.
fn compared(report: &ReplayReport) -> String {
    let n = report.commands_compared();
    let mut s = format!("{n} command{} compared", if n == 1 { "" } else { "s" });
    let others: Vec<String> = report
        .compared
        .iter()
        .filter(|c| c.heartbeat && c.frames > 0)
        .map(|c| format!("{} {}", c.frames, c.message))
        .collect();
    if !others.is_empty() {
        s.push_str(&format!(" (and {} frames)", others.join(", ")));
    }
    s
}

/// The report line after `Kp=2 Ki=0.5 trial 0: `.
fn describe(report: &ReplayReport) -> String {
    let mut s = compared(report);
    if report.identical() {
        s.push_str(", identical");
        // Within an explicit tolerance, say by how much they differ.
        if let Some((name, max)) = report.max_difference().filter(|m| m.1 > 0.0) {
            s.push_str(&format!(
                " within tolerance (max |difference| {max:.2} in {name})"
            ));
        }
        return s;
    }
    if let Some(d) = &report.first_divergence {
        let replayed = if d.replayed.is_nan() {
            "a frame that does not decode".to_string()
        } else {
            format!("{:.2}", d.replayed)
        };
        s.push_str(&format!(
            ", first divergence at {:.3} s in {}.{}: recorded {:.2}, replayed {replayed}",
            d.t.as_secs_f64(),
            d.message,
            d.signal,
            d.recorded,
        ));
        if let Some((name, max)) = report.max_difference() {
            let max = if max.is_finite() {
                format!("{max:.2}")
            } else {
                "undecodable".to_string()
            };
            s.push_str(&format!("; max |difference| {max} ({name})"));
        }
    }
    if report.missing > 0 || report.extra > 0 {
        let sep = if report.first_divergence.is_some() {
            "; "
        } else {
            ", "
        };
        s.push_str(&format!(
            "{sep}{} missing, {} extra",
            report.missing, report.extra
        ));
    }
    s
}

/// Replays the selected trials; exit code 3 when one diverges.
pub fn run(args: ReplayArgs) -> anyhow::Result<Outcome> {
    check_args(&args)?;
    let rec = read_recording(&args.recording)?;
    // An index counts the recording's cases in their recorded order; a label the recording
    // lacks is refused by `select`, listing each case with its trials.
    let label = match &args.case {
        None => None,
        Some(hilbench_cli::case::CaseSel::Label(l)) => Some(l.clone()),
        Some(sel) => {
            let cases = rec.cases();
            let i = sel
                .resolve(&cases)
                .map_err(|e| anyhow::anyhow!("{}: {e}", rec.path.display()))?;
            cases.get(i).map(|c| c.to_string())
        }
    };
    let picked = rec.select(label.as_deref(), args.trial)?;
    let mut scenario = load_scenario(&args, &rec)?;
    // The run's seed (after any --seed) is in the recording's metadata.
    if let Some(seed) = rec.metadata.get("seed") {
        scenario.seed = seed.parse().with_context(|| {
            format!(
                "{}: metadata seed = {seed:?} is not a seed",
                rec.path.display()
            )
        })?;
    }
    let mut composed = compose(scenario)?;
    let external = args
        .dut
        .as_ref()
        .filter(|spec| **spec != DutSpec::Reference);
    // Each recorded trial's case, by the scenario's own labels (before an external
    // controller's cases are relabelled as running its own gains); a recording of a
    // controller that was not handed the gains names its case as that relabels it, and so
    // matches when the controller replayed is one such too.
    let own_gains = external.is_some_and(|spec| !spec.takes_gains());
    let mut cases = Vec::with_capacity(picked.len());
    for t in &picked {
        let found = (0..composed.cases.len()).find(|&i| {
            composed.cases[i].label == t.case
                || (own_gains && composed.own_gains_case(i).label == t.case)
        });
        cases.push(match found {
            Some(i) => i,
            // Both gains given: the case's own gains are not needed.
            None if args.kp.is_some() && args.ki.is_some() => 0,
            None => bail!(
                "{}: case \"{}\" of the recording is not a gain set of {} (it has {}); give \
                 --kp and --ki to replay it",
                rec.path.display(),
                t.case,
                composed.scenario.file,
                composed
                    .cases
                    .iter()
                    .map(|c| format!("\"{}\"", c.label))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    if let Some(spec) = external {
        install_external(
            &mut composed,
            spec,
            &args,
            &mut cases,
            &rec.path,
            &rec.cases(),
        )?;
    }
    let sc = &composed.scenario;
    let overridden = args.kp.is_some() || args.ki.is_some();
    let mut all_identical = true;
    for (t, &case) in picked.into_iter().zip(&cases) {
        let seed = t.seed.unwrap_or_else(|| trial_seed(sc.seed, t.trial));
        let (mut dut, with) = match &composed.dut_choice {
            DutChoice::External(make) => (
                make(case, seed).map_err(anyhow::Error::msg)?,
                format!(
                    " (replayed with --dut {})",
                    external.map_or(String::new(), |s| s.to_string())
                ),
            ),
            DutChoice::Reference => {
                let (dut, gains) = composed
                    .controller(case, args.kp, args.ki)
                    .map_err(anyhow::Error::msg)?;
                let with = if overridden {
                    format!(" (replayed with {gains})")
                } else {
                    String::new()
                };
                (dut, with)
            }
        };
        let schedule = LoopPeriod::new(sc.loop_period, sc.loop_phase, sc.jitter, seed)
            .with_pass_variation(sc.pass_variation);
        let report = replay_trial(
            &t.frames,
            dut.as_mut(),
            &composed.dbc,
            schedule,
            t.end,
            sc.bitrate,
            args.tolerance,
        )
        .with_context(|| {
            format!(
                "{}: case \"{}\" trial {}",
                rec.path.display(),
                t.case,
                t.trial
            )
        })?;
        all_identical &= report.identical();
        outln!("{} trial {}{with}: {}", t.case, t.trial, describe(&report));
    }
    Ok(if all_identical {
        Outcome::Pass
    } else {
        Outcome::Fail
    })
}

/// Puts the external controller `spec` into `composed`, as `run --dut` does, in lockstep. A
/// controller that is not handed a case's gains runs one case: every replayed trial must be of
/// one case, which then is case 0 of `cases`.
fn install_external(
    composed: &mut Composed,
    spec: &DutSpec,
    args: &ReplayArgs,
    cases: &mut [usize],
    recording: &Path,
    recorded_cases: &[&str],
) -> anyhow::Result<()> {
    if args.kp.is_some() || args.ki.is_some() {
        crate::cli::usage_error(format!(
            "--kp and --ki replace the reference controller's gains; --dut {spec} has its own"
        ));
    }
    let one_case = if spec.takes_gains() {
        None
    } else {
        let mut distinct = cases.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        match distinct.as_slice() {
            [i] => Some(CaseSel::Index(*i)),
            _ => bail!(
                "{}: the trials to replay are of {} cases, but --dut {spec} cannot be given a \
                 case's gains: pick one with --case N or --case LABEL: {}",
                recording.display(),
                distinct.len(),
                hilbench_cli::case::list(recorded_cases)
            ),
        }
    };
    let opts = DutOptions {
        realtime: false,
        lockstep_timeout: Duration::from_millis(args.lockstep_timeout_ms.unwrap_or(2000)),
        connect_timeout: Duration::from_secs(120),
        channel: "vcan0".into(),
        stop: Arc::new(AtomicBool::new(false)),
        mcu: None,
        mcu_hz: None,
    };
    hilbench_cli::dut::install(composed, spec, &opts, one_case.as_ref())?;
    if one_case.is_some() {
        // Only that case is left.
        cases.iter_mut().for_each(|c| *c = 0);
    }
    Ok(())
}
