//! The search's proptest strategy: every dimension on an integer grid of offsets from its
//! unperturbed value ([`strategy`]), the value tree that shrinks a failure to a minimal one
//! ([`PerturbationTree`]), and the runner's seed and configuration.

use super::perturbation::tidy;
use super::{Baseline, Perturbation, Space};
use proptest::strategy::{NewTree, Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestRunner};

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
pub(super) fn config(cases: u32) -> Config {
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

#[cfg(test)]
mod tests {
    use super::*;
    use hilbench_core::scenario::Scenario;
    use proptest::test_runner::TestRng;
    use std::path::Path;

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
}
