//! `hilbench search`: property-based search for a perturbation of a scenario that breaks its
//! contract, shrunk to a minimal one and written back as a scenario file that reproduces it.
//!
//! The contract is the scenario's own grading of one case: every threshold of `[grading.pass]`,
//! the stability verdict, the bus and heartbeat checks the engine adds, and a trial that runs to
//! its end (no watchdog stop, no controller failure); i.e. [`CaseResult::passed`].
//!
//! Each perturbation ([`Perturbation`]) is applied by editing the scenario as TOML and
//! validating the result again exactly as `hilbench run` would ([`Scenario::from_toml`] and
//! [`compose_in`]), so the reproducer is the very text that was run. Every dimension is drawn on an
//! integer grid of offsets from its unperturbed value (`0` = as written), and proptest's runner
//! shrinks a failure with this module's value tree ([`strategy`]): each dimension back to "as
//! written" where the failure does not need it, the rest bisected to the smallest change that
//! still fails. The grid also keeps the reproducer's numbers short.
//!
//! Determinism: the runner is seeded with a ChaCha generator from the search seed
//! ([`chacha_seed`]), failure persistence and every wall-clock limit are off, and each trial uses
//! the scenario's own seed: the same scenario and seed give the same search and the same
//! reproducer, byte for byte.

use crate::compose::{compose_in, ComposeError, Composed};
use crate::rigs::Registry;
use hilbench_core::result::{CaseResult, Stability};
use hilbench_core::scenario::{Jitter, ReferencePlan, Scenario, ScenarioError};
use hilbench_core::Id;
use hilbench_engine::RunError;
use proptest::strategy::{NewTree, Strategy, ValueTree};
use proptest::test_runner::{
    Config, RngAlgorithm, RngSeed, TestCaseError, TestError, TestRng, TestRunner,
};
use std::cell::RefCell;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Why a search could not be carried out (a found violation is not an error).
#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    /// The scenario, or a perturbed copy of it, is not valid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario cannot be set up.
    #[error(transparent)]
    Compose(#[from] ComposeError),
    /// A trial hit a harness fault.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Bad options, or a scenario search cannot handle.
    #[error("{0}")]
    Invalid(String),
}

/// The ranges searched. Every range is widened, if needed, to include the scenario's own value,
/// so "no perturbation" is always reachable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Space {
    /// Largest actuation (transport) delay, s: `actuation_delay_s` in `0..=max`.
    pub max_delay_s: f64,
    /// Largest uniform loop-period jitter, s: `loop_period.jitter.max_s` in `0..=max`.
    pub max_jitter_s: f64,
    /// Largest factor on the sensor noise ([`Knobs::noise`]): × `0..=max`.
    pub max_noise_scale: f64,
    /// Largest spike probability per sample: `spike_probability` in `0..=max`.
    pub max_spike_probability: f64,
    /// Relative spread of the four plant parameters of [`Knobs::spread`]: each ×
    /// `1-spread..=1+spread`.
    pub plant_spread: f64,
    /// Largest probability of a `drop` fault on the controller's command (`0`: no bus fault).
    pub max_drop_probability: f64,
    /// Search the initial angle ([`Knobs::angle`]) over the plant's range
    /// (false: keep the scenario's).
    pub vary_initial_angle: bool,
}

impl Space {
    /// The default space of the issue "Controller contracts under search".
    pub const DEFAULT: Space = Space {
        max_delay_s: 0.150,
        max_jitter_s: 0.010,
        max_noise_scale: 10.0,
        max_spike_probability: 0.05,
        plant_spread: 0.30,
        max_drop_probability: 0.3,
        vary_initial_angle: true,
    };

    /// Checks every bound against what a scenario accepts.
    pub fn validate(&self) -> Result<(), SearchError> {
        let checks = [
            ("--max-delay-s", self.max_delay_s, 0.0, 2.0),
            ("--max-jitter-s", self.max_jitter_s, 0.0, 1.0),
            ("--max-noise-scale", self.max_noise_scale, 0.0, 1000.0),
            (
                "--max-spike-probability",
                self.max_spike_probability,
                0.0,
                1.0,
            ),
            ("--plant-spread", self.plant_spread, 0.0, 0.9),
            (
                "--max-drop-probability",
                self.max_drop_probability,
                0.0,
                1.0,
            ),
        ];
        for (flag, v, lo, hi) in checks {
            if !(lo..=hi).contains(&v) {
                return Err(SearchError::Invalid(format!(
                    "{flag} {v}: allowed {lo}..={hi}"
                )));
            }
        }
        Ok(())
    }
}

impl Default for Space {
    fn default() -> Self {
        Space::DEFAULT
    }
}

/// Which `[plant_params]` field each searched dimension edits, per plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knobs {
    /// The actuation (transport) delay, s (`None`: the plant has none to vary).
    pub delay: Option<&'static str>,
    /// The sensor noise, scaled by the noise factor.
    pub noise: &'static str,
    /// The impulsive-spike probability (`None`: the plant has none).
    pub spikes: Option<&'static str>,
    /// Four plant (specimen) parameters, each scaled by `1 ± spread`.
    pub spread: [&'static str; 4],
    /// The initial angle, deg, searched over `Baseline::angle_range`.
    pub angle: &'static str,
    /// The controller's command message, which the drop fault targets.
    pub command: &'static str,
}

/// A rig's part of a [`Baseline`]: which parameters search varies and their values as the
/// scenario's `[plant_params]` give them ([`crate::rigs::RigKind::search_baseline`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantBaseline {
    /// Which parameter each dimension edits.
    pub knobs: Knobs,
    /// The actuation delay, s (0 where the plant has none).
    pub actuation_delay_s: f64,
    /// The noise parameter's value.
    pub noise_base: f64,
    /// The spike probability (0 where the plant has none).
    pub spike_probability: f64,
    /// The four spread parameters' values.
    pub spread_base: [f64; 4],
    /// The initial angle, deg.
    pub initial_angle_deg: f64,
    /// The initial angle's searched range, deg (the plant's accepted range).
    pub angle_range: (f64, f64),
}

/// The scenario's unperturbed values of every dimension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Baseline {
    /// Which parameter each dimension edits.
    pub knobs: Knobs,
    /// The actuation delay, s (0 where the plant has none).
    pub actuation_delay_s: f64,
    /// The uniform jitter's `max_s` (0 without jitter).
    pub jitter_max_s: f64,
    /// The scenario's jitter is half-normal: the jitter dimension is not searched.
    pub jitter_is_normal: bool,
    /// The noise parameter's value.
    pub noise_base: f64,
    /// The spike probability (0 where the plant has none).
    pub spike_probability: f64,
    /// The four spread parameters' values.
    pub spread_base: [f64; 4],
    /// The initial angle, deg.
    pub initial_angle_deg: f64,
    /// The initial angle's searched range, deg (the plant's accepted range).
    pub angle_range: (f64, f64),
}

impl Baseline {
    /// The values of `scenario` (defaults included), its plant one of the built-in rigs.
    pub fn of(scenario: &Scenario) -> Result<Baseline, SearchError> {
        Baseline::of_in(&Registry::builtin(), scenario)
    }

    /// The values of `scenario` (defaults included), its plant one of `registry`'s rigs.
    pub fn of_in(registry: &Registry, scenario: &Scenario) -> Result<Baseline, SearchError> {
        let err =
            |e: &dyn std::fmt::Display| SearchError::Invalid(format!("{}: {e}", scenario.file));
        let (jitter_max_s, jitter_is_normal) = match scenario.jitter {
            None => (0.0, false),
            Some(Jitter::Uniform { max_s }) => (max_s, false),
            Some(Jitter::Normal { .. }) => (0.0, true),
        };
        let Some(rig) = registry.find(&scenario.plant) else {
            let names: Vec<&str> = registry.names().collect();
            let known = match names.split_last() {
                Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
                _ => names.join(""),
            };
            return Err(SearchError::Invalid(format!(
                "{}: search knows the plants {known}, not `{}`",
                scenario.file, scenario.plant
            )));
        };
        let p = rig
            .search_baseline(&scenario.plant_params)
            .map_err(|e| err(&e))?;
        Ok(Baseline {
            knobs: p.knobs,
            actuation_delay_s: p.actuation_delay_s,
            jitter_max_s,
            jitter_is_normal,
            noise_base: p.noise_base,
            spike_probability: p.spike_probability,
            spread_base: p.spread_base,
            initial_angle_deg: p.initial_angle_deg,
            angle_range: p.angle_range,
        })
    }
}

/// One perturbation of a scenario. [`Perturbation::none`] is the scenario as written; shrinking
/// moves every field towards it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// Actuation (transport) delay, s (absolute).
    pub actuation_delay_s: f64,
    /// Uniform loop-period jitter `max_s`, s (absolute).
    pub jitter_max_s: f64,
    /// Factor on the sensor noise (1: as written).
    pub noise_scale: f64,
    /// Spike probability per ADC sample (absolute).
    pub spike_probability: f64,
    /// Factors on the four spread parameters of [`Knobs::spread`] (1: as written).
    pub spread: [f64; 4],
    /// Angle at the start of the trial, deg (absolute).
    pub initial_angle_deg: f64,
    /// A `drop` fault on the controller's command with this probability per frame (`None`: no
    /// added fault).
    pub drop_command_probability: Option<f64>,
}

impl Perturbation {
    /// No perturbation: the scenario as written.
    pub fn none(b: &Baseline) -> Perturbation {
        Perturbation {
            actuation_delay_s: b.actuation_delay_s,
            jitter_max_s: b.jitter_max_s,
            noise_scale: 1.0,
            spike_probability: b.spike_probability,
            spread: [1.0; 4],
            initial_angle_deg: b.initial_angle_deg,
            drop_command_probability: None,
        }
    }

    /// The `[plant_params]` fields this perturbation sets (those that differ from the scenario),
    /// with their new values.
    pub fn plant_edits(&self, b: &Baseline) -> Vec<(&'static str, f64)> {
        let none = Perturbation::none(b);
        let k = &b.knobs;
        let mut out = Vec::new();
        if let Some(name) = k.delay {
            if self.actuation_delay_s != none.actuation_delay_s {
                out.push((name, self.actuation_delay_s));
            }
        }
        if self.noise_scale != none.noise_scale {
            out.push((k.noise, tidy(b.noise_base * self.noise_scale)));
        }
        if let Some(name) = k.spikes {
            if self.spike_probability != none.spike_probability {
                out.push((name, self.spike_probability));
            }
        }
        for ((name, factor), base) in k.spread.iter().zip(self.spread).zip(b.spread_base) {
            if factor != 1.0 {
                out.push((name, tidy(base * factor)));
            }
        }
        if self.initial_angle_deg != none.initial_angle_deg {
            out.push((k.angle, self.initial_angle_deg));
        }
        out
    }

    /// One line per perturbed dimension, `what: as written -> perturbed`; empty for none.
    pub fn describe(&self, b: &Baseline) -> Vec<String> {
        let mut out = Vec::new();
        let none = Perturbation::none(b);
        if self.jitter_max_s != none.jitter_max_s {
            out.push(format!(
                "loop_period.jitter: uniform max_s {} -> {} s",
                b.jitter_max_s, self.jitter_max_s
            ));
        }
        let k = &b.knobs;
        for (name, value) in self.plant_edits(b) {
            let (was, note) = if Some(name) == k.delay {
                (b.actuation_delay_s, " s".to_string())
            } else if name == k.noise {
                (b.noise_base, format!(" (x{})", self.noise_scale))
            } else if Some(name) == k.spikes {
                (b.spike_probability, String::new())
            } else if let Some(i) = k.spread.iter().position(|n| *n == name) {
                (b.spread_base[i], format!(" (x{})", self.spread[i]))
            } else {
                (b.initial_angle_deg, " deg".to_string())
            };
            out.push(format!("plant_params.{name}: {was} -> {value}{note}"));
        }
        if let Some(p) = self.drop_command_probability {
            out.push(format!(
                "bus.faults: + drop of the command frame, probability {p}"
            ));
        }
        out
    }
}

/// Rounds away binary noise (`0.30000000000000004` → `0.3`) so the reproducer's numbers read as
/// the grid they came from. Deterministic: a fixed decimal format.
fn tidy(x: f64) -> f64 {
    format!("{x:.12}").parse().unwrap_or(x)
}

/// One searched dimension: values `identity + k·step` for integer `k` in `kmin..=kmax`, so `k = 0`
/// is "as written", the point shrinking moves towards.
#[derive(Clone, Copy, Debug)]
struct Dim {
    identity: f64,
    step: f64,
    lo: f64,
    hi: f64,
    kmin: i64,
    kmax: i64,
}

impl Dim {
    /// `lo..=hi` (widened to include `identity`) on a grid of `step`.
    fn new(identity: f64, lo: f64, hi: f64, step: f64) -> Dim {
        let lo = lo.min(identity);
        let hi = hi.max(identity);
        // The tolerance keeps a bound that is a whole number of steps on the grid.
        let kmin = ((lo - identity) / step - 1e-9).ceil() as i64;
        let kmax = ((hi - identity) / step + 1e-9).floor() as i64;
        Dim {
            identity,
            step,
            lo,
            hi,
            kmin: kmin.min(0),
            kmax: kmax.max(0),
        }
    }

    fn fixed(identity: f64) -> Dim {
        Dim::new(identity, identity, identity, 1.0)
    }

    fn value(&self, k: i64) -> f64 {
        if k == 0 {
            self.identity
        } else {
            tidy(self.identity + k as f64 * self.step).clamp(self.lo, self.hi)
        }
    }

    /// Draws `k` uniformly from the range (proptest's own sampling).
    fn draw(&self, runner: &mut TestRunner) -> Result<i64, proptest::test_runner::Reason> {
        if self.kmin == self.kmax {
            Ok(self.kmin)
        } else {
            Ok((self.kmin..=self.kmax).new_tree(runner)?.current())
        }
    }
}

/// Grid steps of the dimensions.
const DELAY_STEP_S: f64 = 1e-4;
const JITTER_STEP_S: f64 = 1e-5;
const NOISE_STEP: f64 = 0.01;
const SPIKE_STEP: f64 = 1e-4;
const PLANT_STEP: f64 = 0.005;
const ANGLE_STEP_DEG: f64 = 0.1;
const DROP_STEP: f64 = 0.001;

/// The dimensions, in the order they are shrunk: timing and sensor first, the initial angle
/// last, so a failure the initial angle alone explains is reported as that.
const DELAY: usize = 0;
const JITTER: usize = 1;
const NOISE: usize = 2;
const SPIKES: usize = 3;
const MECH: usize = 4;
const FRICTION: usize = 5;
const FULL_DRIVE: usize = 6;
const BACKLASH: usize = 7;
/// `k = 0`: no bus fault; `k > 0`: drop the command with probability `k · DROP_STEP`.
const DROP: usize = 8;
const ANGLE: usize = 9;
const DIMS: usize = 10;

/// The proptest strategy for [`Perturbation`]s of `base` within `space`.
///
/// Each case draws every dimension at once: uniformly on its grid, and the bus fault present
/// with probability 1/2. Its value tree shrinks to a minimal failing perturbation: first it tries
/// each perturbed dimension back at "as written" (keeping the change if the case still fails),
/// then it bisects each remaining one towards "as written", and it repeats both passes until a
/// round changes nothing. (proptest's tuple shrinking makes one left-to-right pass of bisection,
/// which leaves every dimension the first ones' failure needed perturbed; and it shrinks floats
/// in one jump to the end of their range, hence the integer grid.)
pub fn strategy(base: &Baseline, space: &Space) -> PerturbationStrategy {
    let plant = Dim::new(
        1.0,
        1.0 - space.plant_spread,
        1.0 + space.plant_spread,
        PLANT_STEP,
    );
    let mut dims = [Dim::fixed(0.0); DIMS];
    dims[DELAY] = if base.knobs.delay.is_some() {
        Dim::new(base.actuation_delay_s, 0.0, space.max_delay_s, DELAY_STEP_S)
    } else {
        Dim::fixed(base.actuation_delay_s)
    };
    dims[JITTER] = if base.jitter_is_normal {
        Dim::fixed(0.0)
    } else {
        Dim::new(base.jitter_max_s, 0.0, space.max_jitter_s, JITTER_STEP_S)
    };
    dims[NOISE] = Dim::new(1.0, 0.0, space.max_noise_scale, NOISE_STEP);
    dims[SPIKES] = if base.knobs.spikes.is_some() {
        Dim::new(
            base.spike_probability,
            0.0,
            space.max_spike_probability,
            SPIKE_STEP,
        )
    } else {
        Dim::fixed(base.spike_probability)
    };
    for i in [MECH, FRICTION, FULL_DRIVE, BACKLASH] {
        dims[i] = plant;
    }
    dims[DROP] = Dim::new(0.0, 0.0, space.max_drop_probability, DROP_STEP);
    dims[ANGLE] = if space.vary_initial_angle {
        Dim::new(
            base.initial_angle_deg,
            base.angle_range.0,
            base.angle_range.1,
            ANGLE_STEP_DEG,
        )
    } else {
        Dim::fixed(base.initial_angle_deg)
    };
    PerturbationStrategy { dims }
}

/// See [`strategy`].
#[derive(Clone, Copy, Debug)]
pub struct PerturbationStrategy {
    dims: [Dim; DIMS],
}

impl PerturbationStrategy {
    fn perturbation(&self, k: &[i64; DIMS]) -> Perturbation {
        let v = |i: usize| self.dims[i].value(k[i]);
        Perturbation {
            actuation_delay_s: v(DELAY),
            jitter_max_s: v(JITTER),
            noise_scale: v(NOISE),
            spike_probability: v(SPIKES),
            spread: [v(MECH), v(FRICTION), v(FULL_DRIVE), v(BACKLASH)],
            initial_angle_deg: v(ANGLE),
            drop_command_probability: (k[DROP] != 0).then(|| v(DROP)),
        }
    }
}

impl Strategy for PerturbationStrategy {
    type Tree = PerturbationTree;
    type Value = Perturbation;

    fn new_tree(&self, runner: &mut TestRunner) -> NewTree<Self> {
        let mut k = [0i64; DIMS];
        for (i, d) in self.dims.iter().enumerate() {
            k[i] = if i == DROP {
                let present =
                    d.kmax > 0 && proptest::bool::weighted(0.5).new_tree(runner)?.current();
                if present {
                    (1..=d.kmax).new_tree(runner)?.current()
                } else {
                    0
                }
            } else {
                d.draw(runner)?
            };
        }
        Ok(PerturbationTree {
            strategy: *self,
            accepted: k,
            current: k,
            phase: Phase::Zero(0),
            changed: false,
        })
    }
}

/// Where the shrinking is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Trying dimension `i` (and on) back at "as written".
    Zero(usize),
    /// Bisecting dimension `i` between `pass` (known to pass) and the accepted, failing value.
    Bisect { i: usize, pass: i64 },
    /// Nothing left to try.
    Done,
}

/// The value tree of [`PerturbationStrategy`]: grid offsets `k` per dimension, `0` = as
/// written. `accepted` is the smallest known failing point, `current` the one under test.
#[derive(Clone, Copy, Debug)]
pub struct PerturbationTree {
    strategy: PerturbationStrategy,
    accepted: [i64; DIMS],
    current: [i64; DIMS],
    phase: Phase,
    /// Whether this round accepted anything (another round follows if so).
    changed: bool,
}

impl PerturbationTree {
    /// Moves to the next point to test from the phase, or to `Done` (with `current` back at
    /// the accepted point). Returns whether there is one.
    fn propose(&mut self) -> bool {
        loop {
            match self.phase {
                Phase::Zero(i) if i >= DIMS => self.phase = Phase::Bisect { i: 0, pass: 0 },
                Phase::Zero(i) => {
                    if self.accepted[i] != 0 {
                        self.current = self.accepted;
                        self.current[i] = 0;
                        return true;
                    }
                    self.phase = Phase::Zero(i + 1);
                }
                Phase::Bisect { i, .. } if i >= DIMS => {
                    if self.changed {
                        self.changed = false;
                        self.phase = Phase::Zero(0);
                    } else {
                        self.phase = Phase::Done;
                    }
                }
                Phase::Bisect { i, pass } => {
                    let fail = self.accepted[i];
                    if (fail - pass).abs() <= 1 {
                        self.phase = Phase::Bisect { i: i + 1, pass: 0 };
                        continue;
                    }
                    // Towards `pass`; integer division rounds towards it for either sign.
                    self.current = self.accepted;
                    self.current[i] = pass + (fail - pass) / 2;
                    return true;
                }
                Phase::Done => {
                    self.current = self.accepted;
                    return false;
                }
            }
        }
    }
}

impl ValueTree for PerturbationTree {
    type Value = Perturbation;

    fn current(&self) -> Perturbation {
        self.strategy.perturbation(&self.current)
    }

    /// `current` failed: it is the new accepted point.
    fn simplify(&mut self) -> bool {
        if self.current != self.accepted {
            self.accepted = self.current;
            self.changed = true;
        }
        match self.phase {
            // Zero(i) was just tested (or this is the start): go on with the next dimension.
            Phase::Zero(i) if i < DIMS && self.current[i] == 0 => {
                self.phase = Phase::Zero(i + 1);
            }
            _ => {}
        }
        self.propose()
    }

    /// `current` passed: keep the accepted point and try the next thing.
    fn complicate(&mut self) -> bool {
        match self.phase {
            Phase::Zero(i) => self.phase = Phase::Zero(i + 1),
            Phase::Bisect { i, .. } => {
                self.phase = Phase::Bisect {
                    i,
                    pass: self.current[i],
                }
            }
            Phase::Done => {}
        }
        self.propose()
    }
}

/// The 32-byte ChaCha seed for search seed `seed`: four splitmix64 outputs, little-endian.
pub fn chacha_seed(seed: u64) -> [u8; 32] {
    let mut state = seed;
    let mut out = [0u8; 32];
    for chunk in out.chunks_exact_mut(8) {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        chunk.copy_from_slice(&(z ^ (z >> 31)).to_le_bytes());
    }
    out
}

/// The runner's configuration: every field set here, so no `PROPTEST_*` environment variable
/// can change a search.
fn config(cases: u32) -> Config {
    Config {
        cases,
        max_local_rejects: 65_536,
        max_global_rejects: cases.saturating_mul(4).max(64),
        max_flat_map_regens: 1_000_000,
        failure_persistence: None,
        source_file: None,
        test_name: None,
        fork: false,
        timeout: 0,
        // Wall-clock limits would make the result depend on the machine's speed.
        max_shrink_time: 0,
        max_shrink_iters: MAX_SHRINK_ITERS,
        max_default_size_range: 100,
        result_cache: proptest::test_runner::noop_result_cache,
        verbose: 0,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Random,
        ..Config::default()
    }
}

/// Most shrinking steps (trials) after the first failure. Ten dimensions of at most about
/// 2^12 grid points each need far fewer.
pub const MAX_SHRINK_ITERS: u32 = 1024;

/// What a search asks for.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    /// Perturbations to try.
    pub cases: u32,
    /// Search seed.
    pub seed: u64,
    /// The case (gain set) by label; `None`: the first.
    pub case: Option<crate::case::CaseSel>,
    /// Where the reproducer goes (it must exist: relative paths are rewritten against it).
    pub out_dir: PathBuf,
    /// The ranges.
    pub space: Space,
    /// Trials of a perturbation run at once (the result is the same whatever the number).
    pub jobs: usize,
    /// The rigs the scenario's plant is looked up in (`hilbench search`: the built-in ones).
    pub registry: Registry,
}

/// Where a search is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Trying case `n` of `of`.
    Exploring {
        /// 1-based.
        n: u32,
        /// Cases asked for.
        of: u32,
    },
    /// Shrinking step `n` after the first failure.
    Shrinking {
        /// 1-based.
        n: u32,
    },
}

/// A contract violation, shrunk.
#[derive(Clone, Debug)]
pub struct Violation {
    /// The case number (1-based) whose perturbation failed first.
    pub found_at_case: u32,
    /// Trials run while shrinking.
    pub shrink_steps: u32,
    /// The first failing perturbation, as drawn.
    pub original: Perturbation,
    /// The shrunk one.
    pub minimal: Perturbation,
    /// The graded result of the shrunk perturbation.
    pub result: CaseResult,
    /// The reproducer: a header comment and the scenario as run.
    pub reproducer: String,
    /// Where the reproducer belongs: `<out>/<name>-repro-<seed>.toml`.
    pub path: PathBuf,
}

/// How a search ended.
#[derive(Clone, Debug)]
pub enum SearchOutcome {
    /// Every case passed.
    Passed {
        /// Cases run.
        cases: u32,
        /// Perturbations refused as invalid scenarios (not counted in `cases`).
        rejected: u32,
    },
    /// A violation.
    Violated(Box<Violation>),
}

/// A scenario prepared for searching one of its cases.
#[derive(Debug)]
pub struct Search {
    scenario: Scenario,
    /// The scenario as given (for messages and the header).
    shown: String,
    base: Baseline,
    label: String,
    template: toml::Table,
    command: (u32, bool),
    out_dir: PathBuf,
    path: PathBuf,
    options: SearchOptions,
}

impl Search {
    /// Prepares `scenario`, loaded from `scenario_path`.
    pub fn new(
        scenario: Scenario,
        scenario_path: &Path,
        options: SearchOptions,
    ) -> Result<Search, SearchError> {
        options.space.validate()?;
        if !(1..=100_000).contains(&options.cases) {
            return Err(SearchError::Invalid(format!(
                "--cases {}: allowed 1..=100000",
                options.cases
            )));
        }
        let shown = scenario_path.display().to_string();
        let composed: Composed = compose_in(&options.registry, scenario.clone())?;
        let index = match &options.case {
            None => 0,
            Some(sel) => {
                let labels: Vec<&str> = composed.cases.iter().map(|c| c.label.as_str()).collect();
                sel.resolve(&labels)
                    .map_err(|e| SearchError::Invalid(format!("{shown}: {e}")))?
            }
        };
        let label = composed.cases[index].label.clone();
        let base = Baseline::of_in(&options.registry, &scenario)?;
        let command = match composed.dbc.message(base.knobs.command) {
            Some(m) => match m.id {
                Id::Standard(s) => (u32::from(s.as_raw()), false),
                Id::Extended(e) => (e.as_raw(), true),
            },
            None => {
                return Err(SearchError::Invalid(format!(
                    "{shown}: the DBC has no {} message to drop",
                    base.knobs.command
                )))
            }
        };
        let mut template: toml::Table =
            toml::from_str(&scenario.source_text).map_err(|e| ScenarioError::Parse {
                file: shown.clone(),
                message: e.to_string().trim_end().to_string(),
            })?;
        // One trial, or two where a channel limits the precision across trials (it needs two).
        let trials = if scenario
            .grading
            .channels
            .iter()
            .any(|c| c.pass.max_precision.is_some())
        {
            2
        } else {
            1
        };
        template.insert("trials".into(), toml::Value::Integer(trials));
        let seed = i64::try_from(scenario.seed).map_err(|_| {
            SearchError::Invalid(format!(
                "{shown}: seed {} does not fit a TOML integer",
                scenario.seed
            ))
        })?;
        template.insert("seed".into(), toml::Value::Integer(seed));
        if let Some(toml::Value::Table(dut)) = template.get_mut("dut") {
            if let Some(toml::Value::Array(gains)) = dut.get_mut("gains") {
                let one = gains[index].clone();
                *gains = vec![one];
            }
        }
        let scenario_dir = scenario_path.parent().unwrap_or(Path::new("."));
        rebase_paths(&mut template, scenario_dir, &options.out_dir);
        let file = format!("{}-repro-{}.toml", file_safe(&scenario.name), options.seed);
        let path = options.out_dir.join(file);
        let search = Search {
            scenario,
            shown,
            base,
            label,
            template,
            command,
            out_dir: options.out_dir.clone(),
            path,
            options,
        };
        // The scenario as written must run as the reproducer would.
        search.prepare(&Perturbation::none(&search.base))?;
        Ok(search)
    }

    /// The scenario's unperturbed values.
    pub fn baseline(&self) -> &Baseline {
        &self.base
    }

    /// The searched case's label.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Where a reproducer would be written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The scenario text for perturbation `p`: the scenario as written, one trial (two where a
    /// channel limits the precision across trials), its seed,
    /// only the searched case's gains, and `p` applied.
    pub fn text(&self, p: &Perturbation) -> Result<String, SearchError> {
        let mut t = self.template.clone();
        let edits = p.plant_edits(&self.base);
        if !edits.is_empty() {
            let pp = table_at(&mut t, "plant_params");
            for (name, v) in edits {
                pp.insert(name.into(), toml::Value::Float(v));
            }
        }
        if p.jitter_max_s != self.base.jitter_max_s {
            let mut j = toml::Table::new();
            j.insert("kind".into(), toml::Value::String("uniform".into()));
            j.insert("max_s".into(), toml::Value::Float(p.jitter_max_s));
            table_at(&mut t, "loop_period").insert("jitter".into(), toml::Value::Table(j));
        }
        if let Some(prob) = p.drop_command_probability {
            let mut f = toml::Table::new();
            f.insert("kind".into(), toml::Value::String("drop".into()));
            f.insert("id".into(), toml::Value::Integer(i64::from(self.command.0)));
            if self.command.1 {
                f.insert("extended".into(), toml::Value::Boolean(true));
            }
            f.insert("probability".into(), toml::Value::Float(prob));
            let bus = table_at(&mut t, "bus");
            let faults = bus
                .entry("faults")
                .or_insert_with(|| toml::Value::Array(Vec::new()));
            if let toml::Value::Array(a) = faults {
                a.push(toml::Value::Table(f));
            }
        }
        render(&t)
    }

    /// Validates and composes the scenario for `p`, exactly as `hilbench run` would load the
    /// reproducer (same text, same file name, relative paths against the output directory).
    fn prepare(&self, p: &Perturbation) -> Result<Composed, SearchError> {
        let text = self.text(p)?;
        let sc = Scenario::from_toml(&text, &self.path.display().to_string(), &self.out_dir)?;
        Ok(compose_in(&self.options.registry, sc)?)
    }

    /// Runs the case under `p` and grades it.
    pub fn run(&self, p: &Perturbation) -> Result<CaseResult, SearchError> {
        let composed = self.prepare(p)?;
        let out = composed.run_parallel(
            false,
            self.options.jobs,
            &mut |_, _| {},
            &AtomicBool::new(false),
        )?;
        out.result
            .cases
            .into_iter()
            .next()
            .ok_or_else(|| SearchError::Invalid(format!("{}: the run graded no case", self.shown)))
    }

    /// Searches `options.cases` perturbations; on a failure, shrinks it and builds the
    /// reproducer (which the caller writes to [`Violation::path`]).
    pub fn search(&self, progress: &mut dyn FnMut(Progress)) -> Result<SearchOutcome, SearchError> {
        struct State<'p> {
            progress: &'p mut dyn FnMut(Progress),
            passed: u32,
            rejected: u32,
            found_at: Option<u32>,
            shrink_steps: u32,
            first: Option<Perturbation>,
            error: Option<SearchError>,
        }
        let state = RefCell::new(State {
            progress,
            passed: 0,
            rejected: 0,
            found_at: None,
            shrink_steps: 0,
            first: None,
            error: None,
        });
        let cases = self.options.cases;
        let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &chacha_seed(self.options.seed));
        let mut runner = TestRunner::new_with_rng(config(cases), rng);
        let strat = strategy(&self.base, &self.options.space);
        let ran = runner.run(&strat, |p| {
            let mut st = state.borrow_mut();
            if st.error.is_some() {
                // A harness fault ends the search; let the runner run out quickly.
                return Ok(());
            }
            let event = match st.found_at {
                None => Progress::Exploring {
                    n: st.passed + 1,
                    of: cases,
                },
                Some(_) => {
                    st.shrink_steps += 1;
                    Progress::Shrinking { n: st.shrink_steps }
                }
            };
            (st.progress)(event);
            let composed = match self.prepare(&p) {
                Ok(c) => c,
                Err(e) => {
                    // A perturbation the plant refuses (e.g. a parameter pushed out of its range)
                    // is not part of the space.
                    st.rejected += 1;
                    return Err(TestCaseError::reject(e.to_string()));
                }
            };
            let result = match composed.run_parallel(
                false,
                self.options.jobs,
                &mut |_, _| {},
                &AtomicBool::new(false),
            ) {
                Ok(out) => out.result,
                Err(e) => {
                    st.error = Some(e.into());
                    return Ok(());
                }
            };
            if result.cases.iter().all(|c| c.passed) {
                if st.found_at.is_none() {
                    st.passed += 1;
                }
                Ok(())
            } else {
                if st.found_at.is_none() {
                    st.found_at = Some(st.passed + 1);
                    st.first = Some(p);
                }
                Err(TestCaseError::fail("contract violated"))
            }
        });
        let st = state.into_inner();
        if let Some(e) = st.error {
            return Err(e);
        }
        match ran {
            Ok(()) => Ok(SearchOutcome::Passed {
                cases: st.passed,
                rejected: st.rejected,
            }),
            Err(TestError::Abort(why)) => Err(SearchError::Invalid(format!(
                "{}: the search gave up: {why} ({} perturbations refused as invalid scenarios)",
                self.shown, st.rejected
            ))),
            Err(TestError::Fail(_, minimal)) => {
                let result = self.run(&minimal)?;
                if result.passed {
                    return Err(SearchError::Invalid(format!(
                        "{}: the shrunk perturbation passed when run again: the run is not \
                         deterministic",
                        self.shown
                    )));
                }
                let found_at_case = st.found_at.unwrap_or(1);
                let original = st.first.unwrap_or(minimal);
                let mut v = Violation {
                    found_at_case,
                    shrink_steps: st.shrink_steps,
                    original,
                    minimal,
                    result,
                    reproducer: String::new(),
                    path: self.path.clone(),
                };
                v.reproducer = format!("{}{}", self.header(&v), self.text(&minimal)?);
                Ok(SearchOutcome::Violated(Box::new(v)))
            }
        }
    }

    /// The ranges searched, one line per dimension.
    pub fn describe_space(&self) -> Vec<String> {
        let s = &self.options.space;
        let b = &self.base;
        let k = &b.knobs;
        let angle = if s.vary_initial_angle {
            format!("{}..={} deg", b.angle_range.0, b.angle_range.1)
        } else {
            "fixed".to_string()
        };
        let jitter = if b.jitter_is_normal {
            "fixed (the scenario's half-normal jitter)".to_string()
        } else {
            format!("uniform max_s 0..={} s", s.max_jitter_s)
        };
        vec![
            match k.delay {
                Some(n) => format!("{n} 0..={} s", s.max_delay_s),
                None => "actuation delay: none in this plant".to_string(),
            },
            format!("loop_period.jitter {jitter}"),
            format!("{} x 0..={}", k.noise, s.max_noise_scale),
            match k.spikes {
                Some(n) => format!("{n} 0..={}", s.max_spike_probability),
                None => "spikes: none in this plant".to_string(),
            },
            format!(
                "{} x {}..={}",
                k.spread.join(", "),
                tidy(1.0 - s.plant_spread),
                tidy(1.0 + s.plant_spread)
            ),
            if s.max_drop_probability > 0.0 {
                format!(
                    "bus fault: none, or drop of the command id {:#x} with probability 0..={}",
                    self.command.0, s.max_drop_probability
                )
            } else {
                "bus fault: none".to_string()
            },
            format!("{} {angle}", k.angle),
        ]
    }

    fn header(&self, v: &Violation) -> String {
        let o = &self.options;
        let mut h = String::new();
        let _ = writeln!(
            h,
            "# Reproducer written by `hilbench search` (hilbench {}): `hilbench run` on this file",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(h, "# fails its contract and exits 3.");
        let _ = writeln!(h, "#");
        let _ = writeln!(
            h,
            "# Searched: {} (scenario \"{}\"), case \"{}\", --seed {} --cases {}.",
            self.shown, self.scenario.name, self.label, o.seed, o.cases
        );
        let _ = writeln!(
            h,
            "# The first failing perturbation was case {} of {}; shrinking ran {} trial(s).",
            v.found_at_case, o.cases, v.shrink_steps
        );
        let _ = writeln!(h, "# Space searched:");
        for line in self.describe_space() {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "#");
        let _ = writeln!(h, "# What failed:");
        for line in failures(&v.result) {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "#");
        let _ = writeln!(
            h,
            "# Minimal perturbation (shrunk), against the scenario as written:"
        );
        for line in or_none(v.minimal.describe(&self.base)) {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "# First failing perturbation, before shrinking:");
        for line in or_none(v.original.describe(&self.base)) {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "#");
        let _ = writeln!(
            h,
            "# Below: the scenario as run, with the perturbation applied, trials = 1, its seed, and"
        );
        let _ = writeln!(h, "# only this case's gain set.");
        h.push('\n');
        h
    }
}

fn or_none(lines: Vec<String>) -> Vec<String> {
    if lines.is_empty() {
        vec!["none: the scenario as written fails".to_string()]
    } else {
        lines
    }
}

/// What failed in `case`: each failing check with its value and threshold, a stability verdict,
/// and an end other than "finished", trial by trial.
pub fn failures(case: &CaseResult) -> Vec<String> {
    let mut out = Vec::new();
    let many = case.trials.len() > 1;
    for t in &case.trials {
        let at = if many {
            format!("trial {}: ", t.trial)
        } else {
            String::new()
        };
        for c in t.checks.iter().filter(|c| !c.passed) {
            if c.metric == "stability" {
                out.push(format!(
                    "{at}stability: {} (must be stable)",
                    stability(&t.stability)
                ));
            } else {
                let value = c
                    .value
                    .map_or("none (not reached)".to_string(), |v| format!("{v:.4}"));
                out.push(format!(
                    "{at}{} = {value} (must be {} {})",
                    c.metric, c.op, c.limit
                ));
            }
        }
        if let Some(why) = hilbench_reports::text::end_phrase(&t.end) {
            out.push(format!("{at}end: {why}"));
        }
    }
    for c in case.case_checks.iter().filter(|c| !c.passed) {
        let value = c
            .value
            .map_or("none (not reached)".to_string(), |v| format!("{v:.4}"));
        out.push(format!(
            "{} = {value} (must be {} {})",
            c.metric, c.op, c.limit
        ));
    }
    if out.is_empty() {
        out.push("the case did not pass".to_string());
    }
    out
}

fn stability(s: &Stability) -> String {
    match s {
        Stability::Stable => "stable".into(),
        Stability::SustainedOscillation {
            amplitude_deg,
            frequency_hz,
        } => format!("sustained oscillation, {amplitude_deg:.3} deg at {frequency_hz:.3} Hz"),
        Stability::Diverging { growth_ratio } => format!("diverging, growth {growth_ratio:.3}"),
        Stability::NotAssessed => "not assessed".into(),
    }
}

/// The table at top-level key `key`, created if absent (replaced if not a table).
fn table_at<'a>(t: &'a mut toml::Table, key: &str) -> &'a mut toml::Table {
    let v = t
        .entry(key)
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !v.is_table() {
        *v = toml::Value::Table(toml::Table::new());
    }
    match v {
        toml::Value::Table(t) => t,
        _ => unreachable!("just made a table"),
    }
}

/// Top-level keys in the order a scenario file is usually written; others follow, sorted.
const ORDER: &[&str] = &[
    "name",
    "description",
    "plant",
    "calibration",
    "duration_s",
    "trials",
    "seed",
    "trace_period_s",
    "reference",
    "dut",
    "plant_params",
    "loop_period",
    "bus",
    "watchdog",
    "grading",
    "compare",
];

/// The scenario table as TOML: plain keys first, then tables, each group in [`ORDER`].
fn render(t: &toml::Table) -> Result<String, SearchError> {
    let is_section = |v: &toml::Value| match v {
        toml::Value::Table(_) => true,
        toml::Value::Array(a) => !a.is_empty() && a.iter().all(toml::Value::is_table),
        _ => false,
    };
    let mut keys: Vec<&String> = t.keys().collect();
    let rank = |k: &str| ORDER.iter().position(|o| *o == k).unwrap_or(ORDER.len());
    keys.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    let mut plain = toml::Table::new();
    let mut out = String::new();
    // A Table serialises its plain keys in its (sorted) order; emit them one by one instead.
    for k in keys.iter().filter(|k| !is_section(&t[k.as_str()])) {
        plain.clear();
        plain.insert((*k).clone(), t[k.as_str()].clone());
        out.push_str(&ser(&plain)?);
    }
    for k in keys.iter().filter(|k| is_section(&t[k.as_str()])) {
        plain.clear();
        plain.insert((*k).clone(), t[k.as_str()].clone());
        out.push('\n');
        out.push_str(&ser(&plain)?);
    }
    Ok(out)
}

fn ser(t: &toml::Table) -> Result<String, SearchError> {
    toml::to_string(t).map_err(|e| SearchError::Invalid(format!("cannot write TOML: {e}")))
}

/// Rewrites the scenario's relative file references (`bus.dbc`, a trace reference's `file`,
/// `compare.file`, `calibration`) from `from` (the scenario's directory) to `to` (the reproducer's).
fn rebase_paths(t: &mut toml::Table, from: &Path, to: &Path) {
    let fix = |v: &mut toml::Value| {
        if let toml::Value::String(s) = v {
            *s = rebase(s, from, to);
        }
    };
    if let Some(toml::Value::Table(bus)) = t.get_mut("bus") {
        if let Some(v) = bus.get_mut("dbc") {
            fix(v);
        }
    }
    if let Some(toml::Value::Table(r)) = t.get_mut("reference") {
        if r.get("kind").and_then(toml::Value::as_str) == Some("trace") {
            if let Some(v) = r.get_mut("file") {
                fix(v);
            }
        }
    }
    if let Some(toml::Value::Table(c)) = t.get_mut("compare") {
        if let Some(v) = c.get_mut("file") {
            fix(v);
        }
    }
    if let Some(v) = t.get_mut("calibration") {
        fix(v);
    }
}

/// `rel` (relative to `from`) as a path relative to `to`; unchanged if absolute, or if either
/// directory cannot be resolved (validation then names the file).
fn rebase(rel: &str, from: &Path, to: &Path) -> String {
    if Path::new(rel).is_absolute() {
        return rel.to_string();
    }
    let (Ok(target), Ok(base)) = (from.join(rel).canonicalize(), to.canonicalize()) else {
        return rel.to_string();
    };
    let t: Vec<Component> = target.components().collect();
    let b: Vec<Component> = base.components().collect();
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    out.to_string_lossy().into_owned()
}

/// `name` with everything but ASCII letters, digits, `-`, `_` and `.` replaced by `_`: a file
/// name that cannot leave its directory (no `/`, no `\\`).
pub fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// True when the scenario is a sweep: its "one trial" runs every frequency point.
pub fn is_sweep(s: &Scenario) -> bool {
    matches!(s.reference, ReferencePlan::Sweep { .. })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Baseline {
        let sc = Scenario::from_toml(
            "name = \"t\"\nplant = \"servo\"\nduration_s = 1.0\n[reference]\nkind = \"constant\"\nvalue = 0.0\n",
            "t.toml",
            Path::new("."),
        )
        .expect("valid");
        Baseline::of(&sc).expect("baseline")
    }

    #[test]
    fn grid_values_are_tidy_and_zero_is_as_written() {
        let d = Dim::new(0.002, 0.0, 0.05, SPIKE_STEP);
        assert_eq!(d.value(0), 0.002);
        assert_eq!(d.value(-20), 0.0);
        assert_eq!(d.value(1), 0.0021);
        assert_eq!(d.kmin, -20);
        assert_eq!(d.kmax, 480);
        let f = Dim::new(1.0, 0.7, 1.3, PLANT_STEP);
        assert_eq!((f.kmin, f.kmax), (-60, 60));
        assert_eq!(f.value(-60), 0.7);
        // A range narrower than the scenario's own value is widened to include it.
        let w = Dim::new(0.2, 0.0, 0.15, DELAY_STEP_S);
        assert_eq!((w.kmin, w.kmax), (-2000, 0));
    }

    /// Shrinks as proptest's runner does: simplify after a failure, complicate after a pass.
    fn shrink(tree: &mut PerturbationTree, fails: impl Fn(&Perturbation) -> bool) -> Perturbation {
        if tree.simplify() {
            loop {
                let more = if fails(&tree.current()) {
                    tree.simplify()
                } else {
                    tree.complicate()
                };
                if !more {
                    break;
                }
            }
        }
        tree.current()
    }

    /// A tree whose first value fails `fails`.
    fn failing_tree(
        b: &Baseline,
        seed: u64,
        fails: impl Fn(&Perturbation) -> bool,
    ) -> PerturbationTree {
        let s = strategy(b, &Space::DEFAULT);
        let mut runner = TestRunner::new_with_rng(
            config(1),
            TestRng::from_seed(RngAlgorithm::ChaCha, &chacha_seed(seed)),
        );
        loop {
            let t = s.new_tree(&mut runner).expect("tree");
            if fails(&t.current()) {
                return t;
            }
        }
    }

    #[test]
    fn an_always_failing_property_shrinks_to_no_perturbation() {
        let b = base();
        let mut tree = failing_tree(&b, 3, |_| true);
        assert_eq!(shrink(&mut tree, |_| true), Perturbation::none(&b));
        assert!(Perturbation::none(&b).describe(&b).is_empty());
    }

    #[test]
    fn shrinking_finds_the_threshold_of_one_dimension() {
        // Fails whenever the initial angle is at least 155.3 deg: the bisection ends there.
        let b = base();
        let fails = |p: &Perturbation| p.initial_angle_deg >= 155.3;
        let mut tree = failing_tree(&b, 5, fails);
        let p = shrink(&mut tree, fails);
        assert_eq!(
            p,
            Perturbation {
                initial_angle_deg: 155.3,
                ..Perturbation::none(&b)
            }
        );
    }

    #[test]
    fn shrinking_drops_the_dimensions_a_failure_does_not_need() {
        // A large delay fails alone; a moderate one only with extra noise. From a draw with both,
        // the minimal case is the large delay's threshold alone.
        let b = base();
        let fails = |p: &Perturbation| {
            p.actuation_delay_s >= 0.02 || (p.actuation_delay_s >= 0.01 && p.noise_scale >= 3.0)
        };
        let start = |p: &Perturbation| p.actuation_delay_s >= 0.05 && p.noise_scale >= 3.0;
        let mut tree = failing_tree(&b, 9, start);
        let p = shrink(&mut tree, fails);
        assert_eq!(
            p,
            Perturbation {
                actuation_delay_s: 0.02,
                ..Perturbation::none(&b)
            }
        );
    }

    #[test]
    fn seeds_expand_deterministically() {
        assert_eq!(chacha_seed(7), chacha_seed(7));
        assert_ne!(chacha_seed(7), chacha_seed(8));
    }

    #[test]
    fn rebase_walks_up_and_down() {
        let tmp = std::env::temp_dir().join(format!("hilbench-rebase-{}", std::process::id()));
        let a = tmp.join("a");
        let b = tmp.join("b").join("c");
        std::fs::create_dir_all(&a).expect("dir");
        std::fs::create_dir_all(&b).expect("dir");
        std::fs::write(a.join("x.dbc"), "").expect("file");
        assert_eq!(rebase("x.dbc", &a, &b), "../../a/x.dbc");
        assert_eq!(rebase("x.dbc", &a, &a), "x.dbc");
        assert_eq!(rebase("/abs/x.dbc", &a, &b), "/abs/x.dbc");
        let _ = std::fs::remove_dir_all(&tmp);
    }

    #[test]
    fn render_puts_plain_keys_first_in_file_order() {
        let t: toml::Table = toml::from_str(
            "seed = 1\nname = \"n\"\nplant = \"servo\"\n[reference]\nkind = \"step\"\n[[dut.gains]]\nkp = 1.0\n",
        )
        .expect("toml");
        let text = render(&t).expect("render");
        let name = text.find("name =").expect("name");
        let seed = text.find("seed =").expect("seed");
        let reference = text.find("[reference]").expect("reference");
        assert!(name < seed && seed < reference, "{text}");
        let back: toml::Table = toml::from_str(&text).expect("round trip");
        assert_eq!(back, t);
    }
}
