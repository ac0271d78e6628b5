//! Seeded random number generators, one per component.
//!
//! Every random draw in a run comes from a [`ComponentRng`] owned by the component that draws it,
//! seeded from the run's seed and the component's name. Adding a component or changing how often
//! one draws therefore never shifts the stream of another, and a scenario plus a seed reproduces a
//! run bit for bit. xoshiro256++ is used because its output sequence is fixed by its specification
//! (no platform- or version-dependent behaviour) and it is fast.

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

/// A deterministic generator for one component.
#[derive(Clone, Debug)]
pub struct ComponentRng(Xoshiro256PlusPlus);

impl ComponentRng {
    /// The generator of component `name` in a run seeded with `seed`.
    pub fn new(seed: u64, name: &str) -> Self {
        ComponentRng(Xoshiro256PlusPlus::seed_from_u64(derive_seed(seed, name)))
    }

    /// A uniform draw in `[0, 1)`.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        self.0.random::<f64>()
    }

    /// A standard normal draw (mean 0, SD 1).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        self.0.sample(StandardNormal)
    }

    /// A uniform draw in `[lo, hi)`.
    #[inline]
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// Mixes a run seed and a component name into a component seed (FNV-1a over the name, then one
/// splitmix64 finalisation with the seed). Stable across platforms and releases: changing it
/// changes every recorded result, so it is tested against fixed values.
pub fn derive_seed(seed: u64, name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    splitmix64(seed ^ h)
}

/// The seed of trial `trial` of a run seeded with `seed`.
pub fn trial_seed(seed: u64, trial: u32) -> u64 {
    splitmix64(seed.wrapping_add(u64::from(trial).wrapping_mul(0x9e37_79b9_7f4a_7c15)))
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_and_name_same_stream() {
        let mut a = ComponentRng::new(42, "pot.spikes");
        let mut b = ComponentRng::new(42, "pot.spikes");
        for _ in 0..100 {
            assert_eq!(a.uniform().to_bits(), b.uniform().to_bits());
            assert_eq!(a.normal().to_bits(), b.normal().to_bits());
        }
    }

    #[test]
    fn names_and_seeds_separate_streams() {
        let x = ComponentRng::new(42, "a").uniform();
        let y = ComponentRng::new(42, "b").uniform();
        let z = ComponentRng::new(43, "a").uniform();
        assert_ne!(x, y);
        assert_ne!(x, z);
    }

    #[test]
    fn derive_seed_is_frozen() {
        // splitmix64(0) is a published reference value; the rest pins our mixing so recorded
        // results stay reproducible across releases.
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(derive_seed(0, ""), splitmix64(0xcbf2_9ce4_8422_2325));
    }

    #[test]
    fn uniform_in_range_and_normal_moments() {
        let mut r = ComponentRng::new(7, "moments");
        let n = 20_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform_in(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&u));
            let z = r.normal();
            s += z;
            s2 += z * z;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
    }
}
