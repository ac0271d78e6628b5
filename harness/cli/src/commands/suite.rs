//! `hilbench suite`: run every scenario of a directory (or a shard of them), in parallel if
//! asked, print one line per scenario and a verdict, compare with a baseline, write the suite's
//! JSON, JUnit and Markdown.
//!
//! Each scenario runs exactly as `hilbench run` runs it, so its result does not depend on
//! `--jobs` or on the shard it falls in. Wall-clock times are printed, never written to the
//! JSON, which therefore is the same byte for byte however the suite was scheduled.

use crate::cli::{SuiteArgs, SuiteReportArgs};
use crate::signals::{Stop, DEFAULT_SIGNAL};
use crate::Outcome;
use anyhow::Context;
use hilbench_cli::compose::{compose, Composed};
use hilbench_core::result::RunResult;
use hilbench_core::scenario::Scenario;
use hilbench_reports::baseline::{self, Baseline, Change, ChangeKind, SuiteResult};
use hilbench_reports::{junit, markdown, text};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Every `*.toml` under `path` (recursively, in path order; not `*.fit.toml` or `*.cal.toml`),
/// or `path` itself if it is a file. A path that does not exist is an error if `must_exist`
/// (`suite`, `tables`); otherwise it is listed, for loading to say what is wrong with it
/// (`validate`, which reports file by file).
pub(super) fn collect(
    path: &Path,
    out: &mut Vec<PathBuf>,
    must_exist: bool,
) -> std::io::Result<()> {
    if path.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(path)?.collect::<Result<_, _>>()?;
        entries.sort_by_key(|e| e.path());
        for e in entries {
            let p = e.path();
            // `*.fit.toml` (fit files) and `*.cal.toml` (calibrations) live beside the
            // scenarios they serve but are not scenarios.
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if name.ends_with(".fit.toml") || name.ends_with(".cal.toml") {
                continue;
            }
            if p.is_dir() || p.extension().is_some_and(|x| x == "toml") {
                collect(&p, out, must_exist)?;
            }
        }
    } else if path.exists() || !must_exist {
        out.push(path.to_path_buf());
    } else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "no such file or directory",
        ));
    }
    Ok(())
}

/// The order of runs in every suite file: by scenario file, component by component, as the
/// directory walk finds them.
pub(super) fn by_file(a: &RunResult, b: &RunResult) -> std::cmp::Ordering {
    Path::new(&a.file).cmp(Path::new(&b.file))
}

use super::write_output as write_file;

/// The suite as pretty JSON with a final newline.
pub(super) fn suite_json(suite: &SuiteResult) -> anyhow::Result<String> {
    Ok(serde_json::to_string_pretty(suite)? + "\n")
}

/// The baseline named by `--baseline`: `None` when it does not exist and is to be created.
fn load_baseline(args: &SuiteReportArgs) -> anyhow::Result<Option<Baseline>> {
    let Some(path) = &args.baseline else {
        return Ok(None);
    };
    if args.update_baseline && !path.exists() {
        return Ok(None);
    }
    let text = hilbench_core::files::read_text(path).with_context(|| {
        format!(
            "cannot read the baseline {} (create it with --update-baseline)",
            path.display()
        )
    })?;
    let b: Baseline = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a hilbench baseline", path.display()))?;
    b.check()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(Some(b))
}

/// `PASS  servo-step   12/12 cases passed  0.241 s`, then the worst failure if any.
pub(super) fn scenario_line(run: &RunResult, width: usize, wall: Option<Duration>) -> String {
    let passed = run.cases.iter().filter(|c| c.passed).count();
    let status = if run.interrupted {
        "STOP"
    } else if run.passed {
        "PASS"
    } else {
        "FAIL"
    };
    let cases = format!("{passed}/{}", run.cases.len());
    let mut line = format!(
        "{status}  {:<width$}  {cases:>5} cases passed",
        run.scenario
    );
    if let Some(w) = wall {
        line.push_str(&format!("  {:>7.3} s", w.as_secs_f64()));
    }
    if let Some(worst) = text::worst_failure(run) {
        line.push_str(&format!("  worst: {worst}"));
    }
    line
}

/// Everything after the per-scenario lines, shared by `suite` and `merge`: each failing run's
/// failures, the comparison with the baseline, the files, the verdict and the outcome.
///
/// Without a baseline a failing case fails the command (exit 3). With one, only a regression
/// does, or a failing case the baseline does not record: the baseline holds the known state,
/// failures included. `--update-baseline` rewrites the baseline and passes. `errors` scenarios
/// could not run: that is an error, and the baseline is not updated.
///
/// The verdict is computed once ([`baseline::suite_verdict`]) and stated by every output: the
/// exit code, the last line, the JUnit XML (a known failure is skipped, not failed), the
/// Markdown and the HTML page (`html`: its path and each run's section). `walls` are the runs'
/// wall times, for JUnit's `time` (empty: not timed, as after `merge`).
pub(super) fn report(
    suite: &SuiteResult,
    args: &SuiteReportArgs,
    elapsed: Option<Duration>,
    errors: usize,
    walls: &[Option<f64>],
    html: Option<(&std::path::Path, &[String])>,
) -> anyhow::Result<Outcome> {
    let base = load_baseline(args)?;
    let runs = &suite.runs;
    for run in runs.iter().filter(|r| !r.passed) {
        outln!("\n{} ({}):", run.scenario, run.file);
        for line in text::verdict(run).lines() {
            outln!("  {line}");
        }
    }
    let changes: Option<Vec<Change>> = base.as_ref().map(|b| baseline::diff(b, runs));
    let base_name = args
        .baseline
        .as_deref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    if let (Some(b), Some(changes)) = (&base, &changes) {
        outln!();
        if changes.is_empty() {
            outln!("baseline {base_name}: no changes");
        } else {
            outln!("baseline {base_name}:");
            for c in changes {
                outln!("  {c}");
            }
        }
        let skipped = baseline::not_run(b, runs);
        if !skipped.is_empty() {
            outln!(
                "  ({} scenario(s) of the baseline not run: {})",
                skipped.len(),
                skipped.join(", ")
            );
        }
    }
    let against = base.as_ref().zip(changes.as_deref());
    let verdict = baseline::suite_verdict(runs, against);
    let known = against.map_or_else(junit::Known::new, |(b, c)| {
        baseline::known_failures(b, runs, c)
    });
    if let Some(path) = &args.junit {
        write_file(
            path,
            "JUnit XML",
            &junit::render_suite(
                runs,
                walls,
                &known,
                changes.as_deref().map(|c| (base_name.as_str(), c)),
            ),
        )?;
    }
    if let Some(path) = &args.markdown {
        let b = changes.as_deref().map(|c| (base_name.as_str(), c));
        write_file(
            path,
            "Markdown summary",
            &markdown::render_suite(suite, b, &verdict),
        )?;
    }
    if let Some(path) = &args.csv {
        write_file(
            path,
            "CSV summary",
            &hilbench_reports::csv::suite_summary(runs),
        )?;
    }
    if let Some(path) = &args.latex {
        let b = changes.as_deref().map(|c| (base_name.as_str(), c));
        let tex =
            hilbench_reports::latex::from_markdown(&markdown::render_suite(suite, b, &verdict));
        write_file(path, "LaTeX tables", &tex)?;
    }
    if let Some((path, sections)) = html {
        let refs: Vec<&RunResult> = runs.iter().collect();
        let page = hilbench_reports::html::render_suite(&refs, sections, &verdict);
        write_file(path, "HTML report", &page)?;
    }

    let cases: usize = runs.iter().map(|r| r.cases.len()).sum();
    let cases_passed: usize = runs
        .iter()
        .map(|r| r.cases.iter().filter(|c| c.passed).count())
        .sum();
    let failed = runs.iter().filter(|r| !r.passed).count();
    let took = elapsed.map_or(String::new(), |d| format!(" in {:.2} s", d.as_secs_f64()));
    let counts = format!("{cases_passed}/{cases} cases passed{took}");
    outln!();
    if runs.iter().any(|r| r.interrupted) {
        outln!("INTERRUPTED: stopped by the user; {counts}");
        // Results read back (merged shards) do not say which signal stopped them.
        return Ok(Outcome::Interrupted {
            signal: DEFAULT_SIGNAL,
        });
    }
    if errors > 0 {
        // The scenarios that ran are reported and compared above; the baseline is left alone.
        outln!("ERROR: {errors} scenario(s) could not run; {counts}");
        anyhow::bail!("{errors} scenario(s) could not run");
    }
    if args.update_baseline {
        let Some(path) = &args.baseline else {
            anyhow::bail!("--update-baseline needs --baseline FILE");
        };
        // The file is rewritten from these runs alone: say what that drops.
        let dropped = base
            .as_ref()
            .map(|b| baseline::not_run(b, runs).join(", "))
            .unwrap_or_default();
        if !dropped.is_empty() {
            outln!("dropped from the baseline (not run): {dropped}");
        }
        let tolerance = base.map(|b| b.tolerance);
        let new = Baseline::from_runs(runs, tolerance);
        write_file(
            path,
            "baseline",
            &(serde_json::to_string_pretty(&new)? + "\n"),
        )?;
        outln!(
            "UPDATED: {} now records {} scenario(s), {cases} case(s); {counts}",
            path.display(),
            new.scenarios.len()
        );
        return Ok(Outcome::Pass);
    }
    let Some(changes) = &changes else {
        return Ok(if verdict.passed() {
            outln!("PASS: all {} scenario(s) passed; {counts}", runs.len());
            Outcome::Pass
        } else {
            outln!(
                "FAIL: {failed} of {} scenario(s) failed; {counts}",
                runs.len()
            );
            Outcome::Fail
        });
    };
    let n = |k: ChangeKind| changes.iter().filter(|c| c.kind == k).count();
    let moved = format!(
        "{} worse, {} changed, {} missing; {} better, {} new",
        n(ChangeKind::Worse),
        n(ChangeKind::Changed),
        n(ChangeKind::Missing),
        n(ChangeKind::Better),
        n(ChangeKind::New)
    );
    match &verdict {
        baseline::SuiteVerdict::Regression { regressions } => {
            outln!(
                "REGRESSION: {regressions} regression(s) against {base_name} ({moved}); {counts}"
            );
            Ok(Outcome::Fail)
        }
        baseline::SuiteVerdict::Unrecorded { cases } => {
            outln!(
                "FAIL: {} failing case(s) not in the baseline {base_name}: {}; {counts}",
                cases.len(),
                cases.join(", ")
            );
            Ok(Outcome::Fail)
        }
        _ => {
            outln!(
                "PASS: {} against {base_name} ({moved}); {failed} scenario(s) fail their thresholds as recorded; {counts}",
                verdict.headline()
            );
            Ok(Outcome::Pass)
        }
    }
}

/// What a worker sends back: the scenario's index, its result or error, its wall time and its
/// HTML section (when a page is wanted).
type Done = (usize, anyhow::Result<RunResult>, Duration, Option<String>);
/// One scenario's outcome: result or error, wall time, HTML section.
pub(super) type Ran = (anyhow::Result<RunResult>, Duration, Option<String>);

/// Runs `composed` on `jobs` threads, calling `done` for each scenario in index order as soon
/// as it and every scenario before it have finished (so output keeps scenario order whatever
/// the completion order). `redraw` is called between completions with the trials done so far.
///
/// The longest scenarios (by simulated time: trials × trial length) start first, so one long
/// scenario picked up last does not leave the other threads idle at the end.
pub(super) fn run_all(
    composed: &[Composed],
    jobs: usize,
    html: bool,
    stop: &AtomicBool,
    redraw: &mut dyn FnMut(usize, usize),
    done: &mut dyn FnMut(usize, &anyhow::Result<RunResult>, Duration),
) -> Vec<Ran> {
    let mut order: Vec<usize> = (0..composed.len()).collect();
    let cost = |c: &Composed| c.total_trials() as u128 * u128::from(c.scenario.duration.as_nanos());
    order.sort_by_key(|&i| std::cmp::Reverse(cost(&composed[i])));
    let order = &order;
    let next = AtomicUsize::new(0);
    let trials_done = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Done>();
    let mut slots: Vec<Option<Ran>> = composed.iter().map(|_| None).collect();
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(composed.len()) {
            let tx = tx.clone();
            let (next, trials_done) = (&next, &trials_done);
            scope.spawn(move || {
                while let Some(&i) = order.get(next.fetch_add(1, Ordering::SeqCst)) {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let c = &composed[i];
                    let t0 = Instant::now();
                    let mut progress = |_: usize, _: usize| {
                        trials_done.fetch_add(1, Ordering::Relaxed);
                    };
                    // With an HTML page the traces are kept just long enough to plot.
                    let mut page = None;
                    let r = c
                        .run_recorded(html, &mut progress, &mut (), stop)
                        .map(|out| {
                            if html {
                                let plots = super::run::html_plots(&out, c);
                                page = Some(hilbench_reports::html::section(
                                    &out.result,
                                    &plots,
                                    c.rig().spec().plots,
                                ));
                            }
                            out.result
                        })
                        .map_err(anyhow::Error::from);
                    if tx.send((i, r, t0.elapsed(), page)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut shown = 0;
        loop {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok((i, r, wall, page)) => slots[i] = Some((r, wall, page)),
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            while let Some(Some((r, wall, _))) = slots.get(shown) {
                done(shown, r, *wall);
                shown += 1;
            }
            let finished = slots.iter().filter(|s| s.is_some()).count();
            redraw(trials_done.load(Ordering::Relaxed), finished);
        }
        // Stopped early (a signal): scenarios after one that never started are still shown.
        for (i, slot) in slots.iter().enumerate().skip(shown) {
            if let Some((r, wall, _)) = slot {
                done(i, r, *wall);
            }
        }
    });
    slots.into_iter().flatten().collect()
}

/// Runs the suite; exit 3 on a failing case (without a baseline) or a regression (with one).
pub fn run(args: SuiteArgs) -> anyhow::Result<Outcome> {
    if let Some(t) = args.trials {
        if !(1..=100_000).contains(&t) {
            anyhow::bail!("--trials {t}: allowed 1..=100000");
        }
    }
    let mut files = Vec::new();
    for p in &args.paths {
        collect(p, &mut files, true).with_context(|| format!("{}: cannot read", p.display()))?;
    }
    files.sort();
    files.dedup();
    if files.is_empty() {
        let paths: Vec<String> = args.paths.iter().map(|p| p.display().to_string()).collect();
        anyhow::bail!("no *.toml scenario files in {}", paths.join(", "));
    }
    // The whole suite's files, before sharding: every shard of it computes the same.
    let texts: Vec<(String, Vec<u8>)> = files
        .iter()
        .map(|f| {
            let text = hilbench_core::files::read_text(f).unwrap_or_default();
            (f.display().to_string(), text.into_bytes())
        })
        .collect();
    let tree = baseline::tree_fingerprint(texts.iter().map(|(p, t)| (p.as_str(), t.as_slice())));
    let shard = hilbench_cli::shard::from_args(args.shard).map_err(anyhow::Error::msg)?;
    if let Some((k, n)) = shard {
        let k = k as usize - 1;
        files = files
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % n as usize == k)
            .map(|(_, f)| f)
            .collect();
    }
    // Every file is checked before anything runs.
    let mut composed = Vec::with_capacity(files.len());
    let mut invalid = 0;
    for f in &files {
        let loaded = Scenario::load(f)
            .map_err(anyhow::Error::from)
            .and_then(|mut s| {
                if let Some(t) = args.trials {
                    s.trials = t;
                }
                compose(s).map_err(anyhow::Error::from)
            });
        match loaded {
            Ok(c) => composed.push(c),
            Err(e) => {
                invalid += 1;
                eprintln!("invalid {e:#}");
            }
        }
    }
    if invalid > 0 {
        anyhow::bail!("{invalid} of {} scenario file(s) invalid", files.len());
    }
    for (i, a) in composed.iter().enumerate() {
        if let Some(b) = composed[..i]
            .iter()
            .find(|b| b.scenario.name == a.scenario.name)
        {
            anyhow::bail!(
                "{} and {} are both named `{}`: scenario names identify runs in baselines and merged results",
                b.scenario.file,
                a.scenario.file,
                a.scenario.name
            );
        }
    }
    // Check the baseline before spending time on the runs.
    load_baseline(&args.report)?;

    // SIGINT, SIGTERM, SIGHUP: running scenarios end their trial in progress, no other starts,
    // and what ran is still reported and written.
    // Outputs checked before anything runs: distinct, writable, and none of them the baseline.
    {
        let outs: Vec<(&str, &Path)> = [
            ("--json", &args.json),
            ("--html", &args.html),
            ("--junit", &args.report.junit),
            ("--markdown", &args.report.markdown),
            ("--latex", &args.report.latex),
            ("--csv", &args.report.csv),
        ]
        .into_iter()
        .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
        .collect();
        let ins: Vec<(&str, &Path)> = args
            .report
            .baseline
            .as_deref()
            .map(|b| ("baseline", b))
            .into_iter()
            .collect();
        hilbench_cli::outputs::check(&outs, &ins)?;
        let outs: Vec<(&str, Option<&Path>)> = outs.iter().map(|(f, p)| (*f, Some(*p))).collect();
        super::take_stdout(&outs, &[])?;
    }
    let stop = Stop::install();
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let total_trials: usize = composed.iter().map(Composed::total_trials).sum();
    let width = composed
        .iter()
        .map(|c| c.scenario.name.chars().count())
        .max()
        .unwrap_or(0);
    let n = composed.len();
    let clear = || {
        if show_progress {
            eprint!("\r\x1b[K");
            let _ = std::io::stderr().flush();
        }
    };
    let t_start = Instant::now();
    let mut redraw = |trials: usize, scenarios: usize| {
        if show_progress {
            let eta = crate::progress::eta(t_start.elapsed(), trials, total_trials);
            eprint!(
                "\r\x1b[Ksuite: {scenarios}/{n} scenario(s), {trials}/{total_trials} trial(s){eta}"
            );
            let _ = std::io::stderr().flush();
        }
    };
    let mut errors = 0;
    let verbose = args.verbose;
    let mut done = |i: usize, r: &anyhow::Result<RunResult>, wall: Duration| {
        clear();
        match r {
            Ok(run) => {
                outln!("{}", scenario_line(run, width, Some(wall)));
                if verbose {
                    outln!("\n{}", text::render(run));
                }
            }
            Err(e) => {
                errors += 1;
                outln!(
                    "ERROR {:<width$}  {e:#}",
                    composed[i].scenario.name,
                    width = width + 1
                );
            }
        }
        let _ = std::io::stdout().flush();
    };
    let t0 = Instant::now();
    let jobs = args.jobs as usize;
    let html = args.html.is_some();
    let results = run_all(&composed, jobs, html, stop.flag(), &mut redraw, &mut done);
    let elapsed = t0.elapsed();
    clear();
    let not_started = n - results.len();
    let mut sections = Vec::new();
    let mut runs: Vec<RunResult> = Vec::new();
    let mut walls: Vec<Option<f64>> = Vec::new();
    for (r, wall, page) in results {
        if let Ok(run) = r {
            runs.push(run);
            walls.push(Some(wall.as_secs_f64()));
            sections.push(page.unwrap_or_default());
        }
    }

    let suite = SuiteResult {
        hilbench_version: env!("CARGO_PKG_VERSION").into(),
        shard,
        trials: args.trials,
        tree: Some(tree),
        runs,
    };
    if let Some(path) = &args.json {
        write_file(path, "suite JSON", &suite_json(&suite)?)?;
    }
    if stop.requested() {
        outln!("\nINTERRUPTED: stopped by the user; {not_started} scenario(s) not started");
        if let Some(path) = &args.report.junit {
            write_file(
                path,
                "JUnit XML",
                &junit::render_suite(&suite.runs, &walls, &junit::Known::new(), None),
            )?;
        }
        if let Some(path) = &args.html {
            let refs: Vec<&RunResult> = suite.runs.iter().collect();
            let verdict = baseline::suite_verdict(&suite.runs, None);
            let page = hilbench_reports::html::render_suite(&refs, &sections, &verdict);
            write_file(path, "HTML report", &page)?;
        }
        return Ok(Outcome::Interrupted {
            signal: stop.signal(),
        });
    }
    let html = args.html.as_deref().map(|p| (p, sections.as_slice()));
    report(&suite, &args.report, Some(elapsed), errors, &walls, html)
}
