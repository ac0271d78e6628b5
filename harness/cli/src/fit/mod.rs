//! `hilbench fit`: plant parameters estimated from data, by simulation-based output-error
//! estimation.
//!
//! A fit file ([`spec`]) names the free `[plant_params]` with their bounds, the data to fit
//! them on, and the data held out to validate them. [`objective`] turns a parameter vector
//! into residuals by simulating each data set (closed loop with the scenario's controller for
//! summary tables, open loop from the recorded commands for recordings); [`optim`] searches
//! with argmin's Nelder–Mead and estimates each parameter's confidence from the Jacobian;
//! [`overlay`] writes the fitted values as a calibration file a scenario names with
//! `calibration = "…"`, beside their bounds, the data and the costs.
//!
//! The same fit file gives the same fit: every simulation is seeded by its scenario.

pub mod data;
pub mod objective;
pub mod optim;
pub mod overlay;
pub mod spec;

use objective::Outcome;
use optim::Sensitivity;
use spec::{Dataset, FitSpec};

pub use hilbench_reports::score::Verdict;

/// How well one data set is matched.
#[derive(Clone, Debug)]
pub struct SetReport {
    /// The set's label.
    pub label: String,
    /// Its file, as the fit file names it.
    pub file: String,
    /// The seeds its figures are the mean over (empty: the scenario's own, once).
    pub seeds: Vec<u64>,
    /// At the start point.
    pub before: Outcome,
    /// At the fitted point.
    pub after: Outcome,
}

/// What a fit found.
#[derive(Clone, Debug)]
pub struct FitReport {
    /// Fitted values, in [`FitSpec::free`] order.
    pub values: Vec<f64>,
    /// Each parameter's sensitivity at the fitted values.
    pub sensitivity: Vec<Sensitivity>,
    /// The fitted-on sets.
    pub fit: Vec<SetReport>,
    /// The held-out sets.
    pub validate: Vec<SetReport>,
    /// Simulations of the fit data in the search.
    pub evaluations: u32,
    /// Simulations for the sensitivities.
    pub sensitivity_evaluations: u32,
}

impl FitReport {
    /// Total cost of the fitted-on sets (before, after).
    pub fn fit_cost(&self) -> (f64, f64) {
        cost_of(&self.fit)
    }

    /// Total cost of the held-out sets (before, after).
    pub fn validation_cost(&self) -> (f64, f64) {
        cost_of(&self.validate)
    }

    /// Per parameter, why the data cannot pin it down, if they cannot.
    pub fn warnings(&self, spec: &FitSpec) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for ((f, s), x) in spec.free.iter().zip(&self.sensitivity).zip(&self.values) {
            let why = if s.effect < optim::NO_EFFECT {
                Some(format!(
                    "not identifiable: at the fitted values it has no effect on the fitted data \
                     (a change of ±1-5 % of its range moved no residual), so the data say \
                     nothing about its value ({x}; the search started at {})",
                    f.start
                ))
            } else if s.sd_unit > 0.5 {
                Some(format!(
                    "poorly identified: its 1-SD interval ({:.3} of the range) spans more than \
                     half its bounds",
                    s.sd_unit
                ))
            } else {
                s.correlated.filter(|(_, c)| c.abs() > 0.95).map(|(k, c)| {
                    format!(
                        "correlated with {} (r = {c:.2}): the data pin down a combination \
                             of the two better than either",
                        spec.free[k].name
                    )
                })
            };
            if let Some(w) = why {
                out.push((f.name.clone(), w));
            }
        }
        out
    }
}

fn cost_of(sets: &[SetReport]) -> (f64, f64) {
    sets.iter().fold((0.0, 0.0), |(b, a), s| {
        (b + s.before.cost(), a + s.after.cost())
    })
}

fn residuals_of(outcomes: &[Outcome]) -> Vec<f64> {
    let mut r = Vec::new();
    for o in outcomes {
        o.residuals(&mut r);
    }
    r
}

/// `f` of every item, `jobs` at a time, in the items' order (so the result does not depend on
/// `jobs`).
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Result<Vec<R>, String> {
    let slots: Vec<std::sync::Mutex<Option<R>>> =
        items.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let work = || loop {
        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let Some(item) = items.get(i) else { break };
        let r = f(item);
        if let Ok(mut slot) = slots[i].lock() {
            *slot = Some(r);
        }
    };
    std::thread::scope(|s| {
        for _ in 1..jobs.clamp(1, items.len().max(1)) {
            s.spawn(work);
        }
        work();
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .map_err(|_| "a simulation thread panicked".to_string())?
                .ok_or_else(|| "a simulation did not run".to_string())
        })
        .collect()
}

/// `f` of every point, `jobs` at a time, in the points' order.
fn parallel(
    points: &[Vec<f64>],
    jobs: usize,
    f: impl Fn(&[f64]) -> Result<Vec<f64>, String> + Sync,
) -> Result<Vec<Vec<f64>>, String> {
    parallel_map(points, jobs, |u| f(u))?.into_iter().collect()
}

fn evaluate(
    spec: &FitSpec,
    sets: &[Dataset],
    u: &[f64],
    jobs: usize,
) -> Result<Vec<Outcome>, String> {
    let values: Vec<f64> = spec.free.iter().zip(u).map(|(f, x)| f.at(*x)).collect();
    objective::evaluate(sets, &spec.free, &values, &spec.scale, jobs)
}

/// Runs the fit: the start point, the search, the sensitivities and the held-out sets.
/// `progress(evaluations, best cost)` is called after each simulation of the fit data.
pub fn fit(
    spec: &FitSpec,
    jobs: usize,
    progress: &mut dyn FnMut(u32, f64),
) -> Result<FitReport, String> {
    let start: Vec<f64> = spec.free.iter().map(|f| f.unit(f.start)).collect();
    let before = evaluate(spec, &spec.fit, &start, jobs)?;
    // At the start point every simulation must run: a failure there is a set-up error (a
    // scenario the plant cannot run), not a region for the search to avoid.
    for (set, o) in spec.fit.iter().zip(&before) {
        if let Outcome::Summary(cells) = o {
            if let Some(c) = cells.iter().find(|c| c.failed.is_some()) {
                return Err(format!(
                    "{} ({}): case `{}` does not run at the start point: {}",
                    set.file,
                    set.scenario_file,
                    c.case,
                    c.failed.as_deref().unwrap_or("")
                ));
            }
        }
    }
    let validate_before = evaluate(spec, &spec.validate, &start, jobs)?;
    let n = std::cell::Cell::new(0u32);
    let best = std::cell::Cell::new(f64::INFINITY);
    let progress = std::cell::RefCell::new(progress);
    let note = |r: &[f64]| {
        n.set(n.get() + 1);
        best.set(best.get().min(r.iter().map(|x| x * x).sum()));
        (progress.borrow_mut())(n.get(), best.get());
    };
    let mut residuals = |u: &[f64]| -> Result<Vec<f64>, String> {
        let r = residuals_of(&evaluate(spec, &spec.fit, u, jobs)?);
        note(&r);
        Ok(r)
    };
    // Independent points (the search's starting set, the sensitivities) run `jobs` at a time,
    // each point's own simulations one after another: both cores are busy even when the data
    // are one recording.
    let mut batch = |points: &[Vec<f64>]| -> Result<Vec<Vec<f64>>, String> {
        let rs = parallel(points, jobs, |u| {
            Ok(residuals_of(&evaluate(spec, &spec.fit, u, 1)?))
        })?;
        for r in &rs {
            note(r);
        }
        Ok(rs)
    };
    let found = optim::minimise(&mut residuals, &mut batch, &start, spec.max_evaluations)?;
    // Recordings give smooth costs: a 1 % step keeps the linearisation honest where an
    // open-loop position drifts with the speed. Summary metrics are quantised (a rise time to
    // one 5 ms sample), so there a step of 5 % is needed to see any change at all.
    let recordings_only = spec
        .fit
        .iter()
        .all(|d| matches!(d.data, data::Data::Recording(_)));
    let h = if recordings_only { 0.01 } else { 0.05 };
    let m = residuals_of(&evaluate(spec, &spec.fit, &found.u, jobs)?).len();
    let n_free = spec.free.len();
    let sigma2 = if m > n_free {
        found.cost / (m - n_free) as f64
    } else {
        1.0
    };
    let mut quiet = |points: &[Vec<f64>]| -> Result<Vec<Vec<f64>>, String> {
        parallel(points, jobs, |u| {
            Ok(residuals_of(&evaluate(spec, &spec.fit, u, 1)?))
        })
    };
    let (sensitivity, sensitivity_evaluations) =
        optim::sensitivities(&mut quiet, &found.u, h, sigma2)?;
    let after = evaluate(spec, &spec.fit, &found.u, jobs)?;
    let validate_after = evaluate(spec, &spec.validate, &found.u, jobs)?;
    let sets = |list: &[Dataset], b: Vec<Outcome>, a: Vec<Outcome>| {
        list.iter()
            .zip(b.into_iter().zip(a))
            .map(|(d, (before, after))| SetReport {
                label: d.label.clone(),
                file: d.file.clone(),
                seeds: d.seeds.clone(),
                before,
                after,
            })
            .collect()
    };
    Ok(FitReport {
        values: spec
            .free
            .iter()
            .zip(&found.u)
            .map(|(f, u)| f.at(*u))
            .collect(),
        sensitivity,
        fit: sets(&spec.fit, before, after),
        validate: sets(&spec.validate, validate_before, validate_after),
        evaluations: found.evaluations,
        sensitivity_evaluations,
    })
}
