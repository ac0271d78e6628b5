//! The search itself ([`Search::search`]): proptest's runner over the strategy, each
//! perturbation run and graded, the first failure shrunk; and what it reports on the way
//! ([`Progress`]) and at the end ([`SearchOutcome`], [`Violation`]).

use super::strategy::{chacha_seed, config, strategy};
use super::{Perturbation, Search, SearchError};
use hilbench_core::result::CaseResult;
use proptest::test_runner::{RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};
use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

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

impl Search {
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
}
