//! The output error of a parameter vector on a set of data: each data set simulated with the
//! parameters in place, as residuals in units of the data's own spread.
//!
//! - **Summary tables** (closed loop): each matched case of the scenario is run with its
//!   controller, and each published figure gives one residual,
//!   `(model mean − published mean) / scale`, where `scale` is the published SD, floored by the
//!   fit file's `[fit.scale]` for the metric (a figure published with SD 0 is still only as
//!   exact as its instrument), and 10 % of the published mean where neither is given.
//! - **Recordings** (open loop): the recorded commands are replayed through the plant at their
//!   recorded times and each measured column is compared with the plant's probe of that name at
//!   the same times; residual `(simulated − measured) / (SD(measured) · √N)`, so that a channel's
//!   sum of squares is its NRMSE² and a channel of many samples weighs no more than one of few.
//!
//! The cost is the sum of squared residuals. Cases and recordings run in parallel; each is
//! seeded by its scenario, so the result does not depend on how many run at once.

use super::data::{Data, Recording};
use super::spec::{Dataset, Free};
use hilbench_core::result::{CaseResult, Metric};
use hilbench_core::scenario::Scenario;
use hilbench_core::SimTime;
use hilbench_engine::CaseSpec;
use std::collections::BTreeMap;

/// The residual of a figure the model could not produce (a step that never rose, say), in
/// scale units: large enough to dominate, finite so the simplex can still order its vertices.
pub const MISSING_RESIDUAL: f64 = 10.0;

/// The residual of a figure whose simulation failed at the parameters tried: so large that such
/// a point never wins over one where the plant runs, finite so the simplex can still order it.
pub const FAILED_RESIDUAL: f64 = 1e6;

/// `row` names a case whose parameters include each of `row`'s at the same value.
pub fn matches(row: &[Metric], case: &[Metric]) -> bool {
    row.iter().all(|r| {
        case.iter().any(|c| {
            c.name == r.name
                && c.value
                    .zip(r.value)
                    .is_some_and(|(a, b)| (a - b).abs() < 1e-9)
        })
    })
}

/// One published figure beside the model's.
#[derive(Clone, Debug)]
pub struct Cell {
    /// The case's label.
    pub case: String,
    /// Metric name.
    pub metric: String,
    /// Published mean and SD.
    pub published: f64,
    /// Published SD.
    pub sd: Option<f64>,
    /// The decimals the published mean is printed with, when known.
    pub decimals: Option<u32>,
    /// The model's mean over its trials (`None`: it could not be computed).
    pub model: Option<f64>,
    /// The model's SD over its trials.
    pub model_sd: Option<f64>,
    /// The cost scale used.
    pub scale: f64,
    /// Why the model gave no figure, when its simulation failed (a plant driven outside its
    /// sensors' or the DBC's range by the parameters tried, say).
    pub failed: Option<String>,
}

impl Cell {
    /// The residual in scale units.
    pub fn residual(&self) -> f64 {
        match (self.model, &self.failed) {
            (_, Some(_)) => FAILED_RESIDUAL,
            (Some(m), None) => (m - self.published) / self.scale,
            (None, None) => MISSING_RESIDUAL,
        }
    }
}

/// A recorded channel beside its simulation.
#[derive(Clone, Debug)]
pub struct Channel {
    /// The probe name.
    pub name: String,
    /// Times of the compared samples, s.
    pub t_s: Vec<f64>,
    /// Measured values.
    pub measured: Vec<f64>,
    /// Simulated values.
    pub simulated: Vec<f64>,
}

impl Channel {
    fn sd(x: &[f64]) -> f64 {
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
    }

    /// Root-mean-square error over the measured SD.
    pub fn nrmse(&self) -> f64 {
        let n = self.measured.len() as f64;
        let mse = self
            .measured
            .iter()
            .zip(&self.simulated)
            .map(|(m, s)| (s - m).powi(2))
            .sum::<f64>()
            / n;
        mse.sqrt() / Self::sd(&self.measured).max(1e-12)
    }

    /// Variance accounted for: 1 − var(measured − simulated) / var(measured).
    pub fn vaf(&self) -> f64 {
        let e: Vec<f64> = self
            .measured
            .iter()
            .zip(&self.simulated)
            .map(|(m, s)| m - s)
            .collect();
        1.0 - (Self::sd(&e) / Self::sd(&self.measured).max(1e-12)).powi(2)
    }

    fn residuals(&self, out: &mut Vec<f64>) {
        let k = 1.0 / (Self::sd(&self.measured).max(1e-12) * (self.measured.len() as f64).sqrt());
        out.extend(
            self.measured
                .iter()
                .zip(&self.simulated)
                .map(|(m, s)| (s - m) * k),
        );
    }
}

/// What one data set gave at one parameter vector.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// Published figures beside the model's.
    Summary(Vec<Cell>),
    /// Recorded channels beside the simulation.
    Recording(Vec<Channel>),
}

impl Outcome {
    /// Appends this data set's residuals.
    pub fn residuals(&self, out: &mut Vec<f64>) {
        match self {
            Outcome::Summary(cells) => out.extend(cells.iter().map(Cell::residual)),
            Outcome::Recording(chs) => chs.iter().for_each(|c| c.residuals(out)),
        }
    }

    /// The sum of squared residuals.
    pub fn cost(&self) -> f64 {
        let mut r = Vec::new();
        self.residuals(&mut r);
        r.iter().map(|x| x * x).sum()
    }
}

/// `sc` with `values` of `free` in its `[plant_params]` (and its pass variation).
fn with_params(sc: &Scenario, free: &[Free], values: &[f64]) -> Scenario {
    let mut sc = sc.clone();
    for (f, x) in free.iter().zip(values) {
        super::spec::apply(&mut sc, &f.name, *x);
    }
    sc
}

/// One unit of work: a case of a summary data set at one of its seeds, or a whole recording.
enum Task {
    Case {
        set: usize,
        case: usize,
        spec: CaseSpec,
        /// The base seed to run with; `None`: the scenario's.
        seed: Option<u64>,
    },
    Recording {
        set: usize,
    },
}

impl Task {
    fn set(&self) -> usize {
        match self {
            Task::Case { set, .. } | Task::Recording { set } => *set,
        }
    }
}

enum Done {
    Case(Box<CaseResult>),
    /// The case's simulation failed at these parameters: its figures are missing.
    Failed {
        label: String,
        params: Vec<Metric>,
        why: String,
    },
    Recording(Vec<Channel>),
}

/// Simulates every data set of `sets` with `values` of `free`, `jobs` at a time.
pub fn evaluate(
    sets: &[Dataset],
    free: &[Free],
    values: &[f64],
    scale: &BTreeMap<String, f64>,
    jobs: usize,
) -> Result<Vec<Outcome>, String> {
    // The cases each summary set needs, from its scenario's case list (which does not depend on
    // the plant's parameters).
    let mut tasks = Vec::new();
    for (si, set) in sets.iter().enumerate() {
        match &set.data {
            Data::Summary(table) => {
                let composed =
                    crate::compose::compose(set.scenario.clone()).map_err(|e| e.to_string())?;
                let seeds: Vec<Option<u64>> = if set.seeds.is_empty() {
                    vec![None]
                } else {
                    set.seeds.iter().copied().map(Some).collect()
                };
                for (ci, c) in composed.cases.into_iter().enumerate() {
                    if table.rows.iter().any(|r| matches(&r.params, &c.params)) {
                        for &seed in &seeds {
                            tasks.push(Task::Case {
                                set: si,
                                case: ci,
                                spec: c.clone(),
                                seed,
                            });
                        }
                    }
                }
            }
            Data::Recording(_) => tasks.push(Task::Recording { set: si }),
        }
    }
    let done = super::parallel_map(&tasks, jobs, |task| match task {
        Task::Case {
            set,
            case,
            spec,
            seed,
        } => run_case(&sets[*set], free, values, *case, spec, *seed),
        Task::Recording { set } => match &sets[*set].data {
            Data::Recording(rec) => replay(&sets[*set], rec, free, values).map(Done::Recording),
            Data::Summary(_) => Err("internal: a summary set given as a recording".into()),
        },
    })?
    .into_iter()
    .collect::<Result<Vec<Done>, String>>()?;
    // Gather per set, in task order (deterministic).
    let mut out = Vec::with_capacity(sets.len());
    for (si, set) in sets.iter().enumerate() {
        let mut mine = tasks
            .iter()
            .zip(&done)
            .filter(|(t, _)| t.set() == si)
            .map(|(_, d)| d);
        match &set.data {
            Data::Summary(table) => {
                let (mut cases, mut failed) = (Vec::new(), Vec::new());
                for d in mine {
                    match d {
                        Done::Case(c) => cases.push(c.as_ref()),
                        Done::Failed { label, params, why } => {
                            failed.push((label.as_str(), params.as_slice(), why.as_str()));
                        }
                        Done::Recording(_) => {}
                    }
                }
                out.push(Outcome::Summary(cells(set, table, &cases, &failed, scale)?));
            }
            Data::Recording(_) => match mine.next() {
                Some(Done::Recording(chs)) => out.push(Outcome::Recording(chs.clone())),
                _ => return Err("a recording did not run".into()),
            },
        }
    }
    Ok(out)
}

/// Runs case `case` (written as `spec`) of the set's scenario with the parameters in place,
/// from base seed `seed` (`None`: the scenario's).
fn run_case(
    set: &Dataset,
    free: &[Free],
    values: &[f64],
    case: usize,
    spec: &CaseSpec,
    seed: Option<u64>,
) -> Result<Done, String> {
    let failed = |why: String| Done::Failed {
        label: spec.label.clone(),
        params: spec.params.clone(),
        why,
    };
    // Parameters that are each within their bounds may still be refused together (the servo's
    // spike_min_deg above its spike_max_deg, say): like a failed run, a point to avoid.
    let mut sc = with_params(&set.scenario, free, values);
    if let Some(seed) = seed {
        sc.seed = seed;
    }
    let mut composed = match crate::compose::compose(sc) {
        Ok(c) => c,
        Err(e) => return Ok(failed(e.to_string())),
    };
    composed.keep_only_case(case)?;
    // A run that fails at these parameters (the plant driven past a sensor's or the DBC's range)
    // is a point the search must avoid, not the end of the fit: its figures are missing. The
    // fit refuses a start point where this happens.
    let out = match composed.run(false, &mut |_, _| {}) {
        Ok(out) => out,
        Err(e) => return Ok(failed(e.to_string())),
    };
    let c = out
        .result
        .cases
        .into_iter()
        .next()
        .ok_or("the run gave no case")?;
    Ok(Done::Case(Box::new(c)))
}

/// The published figures of `table` beside the model's, for the cases that ran.
fn cells(
    set: &Dataset,
    table: &hilbench_core::result::Comparison,
    cases: &[&CaseResult],
    failed: &[(&str, &[Metric], &str)],
    scale: &BTreeMap<String, f64>,
) -> Result<Vec<Cell>, String> {
    let mut out = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        if let Some((label, _, why)) = failed.iter().find(|(_, p, _)| matches(&row.params, p)) {
            out.push(Cell {
                case: (*label).to_string(),
                metric: row.metric.clone(),
                published: row.mean,
                sd: row.sd,
                decimals: row.mean_decimals,
                model: None,
                model_sd: None,
                scale: 1.0,
                failed: Some((*why).to_string()),
            });
            continue;
        }
        // The case's runs: one per seed of the set (one when it names none).
        let runs: Vec<&CaseResult> = cases
            .iter()
            .copied()
            .filter(|c| matches(&row.params, &c.params))
            .collect();
        let Some(case) = runs.first() else {
            continue;
        };
        let figure = |case: &CaseResult| {
            case.summary
                .iter()
                .find(|s| s.name == row.metric)
                .map(|s| (s.mean, s.sd))
                .or_else(|| {
                    case.case_metrics
                        .iter()
                        .find(|m| m.name == row.metric)
                        .map(|m| (m.value, None))
                })
        };
        let Some(first) = figure(case) else {
            let mut known: Vec<&str> = case.summary.iter().map(|s| s.name.as_str()).collect();
            known.extend(case.case_metrics.iter().map(|m| m.name.as_str()));
            return Err(format!(
                "{}: metric `{}` is not one the run of {} grades; it grades {}",
                set.file,
                row.metric,
                set.scenario_file,
                known.join(", ")
            ));
        };
        // Over several seeds: the mean of each run's figure, and the mean of their SDs over
        // trials; a run without the figure makes it missing.
        let s = if runs.len() == 1 {
            first
        } else {
            type Figure = (Option<f64>, Option<f64>);
            let figures: Vec<Figure> = runs.iter().filter_map(|c| figure(c)).collect();
            let n = runs.len() as f64;
            let mean_of = |part: fn(&Figure) -> Option<f64>| {
                (figures.len() == runs.len())
                    .then(|| figures.iter().map(part).sum::<Option<f64>>())
                    .flatten()
                    .map(|sum| sum / n)
            };
            (mean_of(|f| f.0), mean_of(|f| f.1))
        };
        // `[fit.scale]` names a metric whole (`ps_displacement_deg.error_sd`) or by the part
        // after a channel's name (`error_sd`, for every channel).
        let floor = scale
            .get(&row.metric)
            .or_else(|| row.metric.rsplit_once('.').and_then(|(_, m)| scale.get(m)))
            .copied()
            .unwrap_or(0.0);
        let sd = row.sd.unwrap_or(0.0);
        let scale = if sd > 0.0 || floor > 0.0 {
            sd.max(floor)
        } else {
            (0.1 * row.mean.abs()).max(1e-9)
        };
        out.push(Cell {
            case: case.label.clone(),
            metric: row.metric.clone(),
            published: row.mean,
            sd: row.sd,
            decimals: row.mean_decimals,
            model: s.0.filter(|x| x.is_finite()),
            model_sd: s.1,
            scale,
            failed: None,
        });
    }
    Ok(out)
}

/// Where a recording's measured column comes from in the simulation.
#[derive(Copy, Clone)]
enum Measured {
    /// A probe (ground truth or a diagnostic).
    Probe(usize),
    /// A sensor output, sampled through the sensor chain.
    Output(usize),
}

/// Replays a recording's commands open-loop through the plant of case 0 of the set's scenario.
fn replay(
    set: &Dataset,
    rec: &Recording,
    free: &[Free],
    values: &[f64],
) -> Result<Vec<Channel>, String> {
    let composed = crate::compose::compose(with_params(&set.scenario, free, values))
        .map_err(|e| e.to_string())?;
    let mut plant = composed.plant(0, set.scenario.seed)?;
    let inputs: Vec<Option<usize>> = rec
        .columns
        .iter()
        .map(|c| plant.inputs().iter().position(|s| s.name == c))
        .collect();
    // A column that names an input is a command, even where a probe has the same name (the
    // servo's `servo_write` probe echoes its last command); one that names an output is the
    // sensor's reading, sampled through the plant's sensor chain; otherwise a probe.
    let probes: Vec<Option<Measured>> = rec
        .columns
        .iter()
        .zip(&inputs)
        .map(|(c, i)| match i {
            Some(_) => None,
            None => plant
                .outputs()
                .iter()
                .position(|s| s.name == c)
                .map(Measured::Output)
                .or_else(|| {
                    plant
                        .probes()
                        .iter()
                        .position(|s| s.name == c)
                        .map(Measured::Probe)
                }),
        })
        .collect();
    let mut chs: Vec<Option<Channel>> = rec
        .columns
        .iter()
        .zip(&probes)
        .map(|(c, p)| {
            p.map(|_| Channel {
                name: c.clone(),
                t_s: Vec::new(),
                measured: Vec::new(),
                simulated: Vec::new(),
            })
        })
        .collect();
    let dt = plant.step_period();
    let mut next_step = dt;
    for (row, &t) in rec.t_s.iter().enumerate() {
        let now = SimTime::from_secs_f64(t).ok_or_else(|| format!("t_s = {t}: out of range"))?;
        while next_step <= now {
            plant.step(next_step);
            next_step += dt;
        }
        for (k, ch) in chs.iter_mut().enumerate() {
            let (Some(ch), Some(p)) = (ch, probes[k]) else {
                continue;
            };
            let m = rec.values[k][row];
            if m.is_finite() {
                ch.t_s.push(t);
                ch.measured.push(m);
                ch.simulated.push(match p {
                    Measured::Probe(i) => plant.probe(i),
                    Measured::Output(i) => plant.sample(now, i),
                });
            }
        }
        for (k, input) in inputs.iter().enumerate() {
            let v = rec.values[k][row];
            if let (Some(i), true) = (input, v.is_finite()) {
                plant.command(now, *i, v);
            }
        }
    }
    let chs: Vec<Channel> = chs.into_iter().flatten().collect();
    if let Some(c) = chs.iter().find(|c| c.measured.len() < 2) {
        return Err(format!(
            "{}: column `{}` has fewer than two measured values",
            set.file, c.name
        ));
    }
    Ok(chs)
}
