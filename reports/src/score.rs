//! How a model's figure compares with a published one: the verdict `hilbench tables` and
//! `hilbench fit` give each cell.

/// How a model's figure compares with a published one, as `hilbench tables` scores a cell.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Within the published SD; with no SD (or an SD of 0), the same figure at its printed
    /// precision.
    Within,
    /// Within 2 SD, or within a factor of 2 where no SD (or an SD of 0) is published.
    Near,
    /// Neither.
    Off,
}

impl Verdict {
    /// Scores `model` against `published` ± `sd`, where the published figure is printed with
    /// `decimals` decimals (`None`: not known).
    ///
    /// With an SD: within 1 SD, near within 2. With none, the published figure is known only
    /// to its printed precision: within when the model's figure rounds to it (a model's 0.004
    /// against a published 0.00 is the same figure; with `decimals` unknown, only an equal one
    /// is), near within a factor of 2 of it. An SD published as 0 (every trial read the same
    /// ADC code, say) says the figure repeated, not that it is exact: it is scored as a figure
    /// with no SD.
    pub fn of(
        model: Option<f64>,
        published: f64,
        sd: Option<f64>,
        decimals: Option<u32>,
    ) -> Verdict {
        let Some(m) = model.filter(|m| m.is_finite()) else {
            return Verdict::Off;
        };
        let d = (m - published).abs();
        match sd.filter(|s| *s > 0.0) {
            Some(s) if d <= s => Verdict::Within,
            Some(s) if d <= 2.0 * s => Verdict::Near,
            Some(_) => Verdict::Off,
            None if same_when_printed(m, published, decimals) => Verdict::Within,
            None if published != 0.0 && m / published >= 0.5 && m / published <= 2.0 => {
                Verdict::Near
            }
            None => Verdict::Off,
        }
    }

    /// Counts of `verdicts` as `[within, near, off]`.
    pub fn tally(verdicts: impl IntoIterator<Item = Verdict>) -> [usize; 3] {
        let mut n = [0; 3];
        for v in verdicts {
            n[match v {
                Verdict::Within => 0,
                Verdict::Near => 1,
                Verdict::Off => 2,
            }] += 1;
        }
        n
    }

    /// `within`, `near` or `off`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Within => "within",
            Verdict::Near => "near",
            Verdict::Off => "off",
        }
    }
}

/// Whether `m` rounds to `published` at `decimals` decimals (`-0.004` and `0.00` at 2 do);
/// with `decimals` unknown, whether they are equal (to 1e-9, relative).
fn same_when_printed(m: f64, published: f64, decimals: Option<u32>) -> bool {
    let exact = (m - published).abs() <= 1e-9 * published.abs().max(1.0);
    match decimals
        .and_then(|n| i32::try_from(n).ok())
        .filter(|n| *n <= 15)
    {
        Some(n) => {
            let k = 10f64.powi(n);
            let (a, b) = ((m * k).round(), (published * k).round());
            // Past about 1e293 the scaled figures overflow, and two infinities are no match.
            (a.is_finite() && a == b) || exact
        }
        None => exact,
    }
}

#[cfg(test)]
mod tests {
    use super::Verdict;

    #[test]
    fn verdicts_follow_the_published_sd_or_a_factor_of_two() {
        assert_eq!(
            Verdict::of(Some(1.1), 1.0, Some(0.2), None),
            Verdict::Within
        );
        assert_eq!(Verdict::of(Some(1.3), 1.0, Some(0.2), None), Verdict::Near);
        assert_eq!(Verdict::of(Some(1.5), 1.0, Some(0.2), None), Verdict::Off);
        assert_eq!(Verdict::of(Some(0.6), 1.0, None, None), Verdict::Near);
        assert_eq!(Verdict::of(Some(2.5), 1.0, None, None), Verdict::Off);
        assert_eq!(
            Verdict::of(Some(0.05), 0.03, Some(0.0), None),
            Verdict::Near
        );
        assert_eq!(Verdict::of(None, 1.0, Some(5.0), None), Verdict::Off);
        assert_eq!(Verdict::of(Some(-1.0), 1.0, None, None), Verdict::Off);
        let all = [Verdict::Off, Verdict::Near, Verdict::Off, Verdict::Within];
        assert_eq!(Verdict::tally(all), [1, 1, 2]);
    }

    #[test]
    fn a_figure_without_an_sd_is_known_to_its_printed_precision() {
        // 000 Appendix B prints 0.00: anything that rounds to it at two decimals is that figure,
        // of either sign; 0.006 prints as 0.01 and is not (and 0.00 has no factor of 2).
        assert_eq!(
            Verdict::of(Some(-0.004), 0.0, None, Some(2)),
            Verdict::Within
        );
        assert_eq!(
            Verdict::of(Some(0.0049), 0.0, None, Some(2)),
            Verdict::Within
        );
        assert_eq!(Verdict::of(Some(0.006), 0.0, None, Some(2)), Verdict::Off);
        assert_eq!(Verdict::of(Some(-0.004), 0.0, None, None), Verdict::Off);
        // 0.07 against 0.074 at two decimals; at three, 0.074 is near (within a factor of 2).
        assert_eq!(
            Verdict::of(Some(0.074), 0.07, None, Some(2)),
            Verdict::Within
        );
        assert_eq!(
            Verdict::of(Some(0.074), 0.070, None, Some(3)),
            Verdict::Near
        );
        assert_eq!(Verdict::of(Some(0.076), 0.07, None, Some(2)), Verdict::Near);
        // An SD of 0 is no SD: the printed precision decides.
        assert_eq!(
            Verdict::of(Some(1.234), 1.23, Some(0.0), Some(2)),
            Verdict::Within
        );
        // With an SD, the SD decides, however the mean is printed.
        assert_eq!(
            Verdict::of(Some(1.004), 1.0, Some(0.001), Some(0)),
            Verdict::Off
        );
        // Figures too large to scale are compared as they are: 1e300 is not 1.5e300.
        assert_eq!(
            Verdict::of(Some(1e300), 1.5e300, None, Some(15)),
            Verdict::Near
        );
        // Integers: 12 against 11.6 at no decimals.
        assert_eq!(
            Verdict::of(Some(11.6), 12.0, None, Some(0)),
            Verdict::Within
        );
    }
}
