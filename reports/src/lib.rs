//! # hilbench-reports
//!
//! Renders a [`RunResult`] for people and for tools. Tables follow the source theses' layout:
//! one column per gain set, one row per metric, each cell `mean ± SD` over the trials (003
//! Table 8 for steps, Tables 10-11 for tracking), in blocks of at most four gain sets as the
//! thesis prints them.
//!
//! - [`table`]: the table model shared by every format;
//! - [`text`]: the terminal rendering and the verdict;
//! - [`markdown`], [`csv`], [`latex`]: the same tables for documents, spreadsheets and papers;
//! - [`junit`]: JUnit XML for CI, one test case per case and trial;
//! - [`baseline`]: suite results, regression baselines and their comparison;
//! - [`html`]: one self-contained page with the tables and SVG plots of the time series;
//! - [`fit_page`]: the page of a fit: parameters, and data against the model before and after;
//! - [`thesis_table`]: result tables laid out as a thesis prints them (000 Appendix B);
//! - [`score`]: a model's figure against a published one: within, near or off.
//!
//! ```
//! use hilbench_reports::table::display_name;
//! assert_eq!(display_name("overshoot_pct"), ("Overshoot", "%"));
//! ```

#![forbid(unsafe_code)]

pub mod baseline;
pub mod csv;
pub mod fit_page;
pub mod html;
mod html_plots;
pub mod junit;
pub mod latex;
pub mod markdown;
pub mod score;
mod svg;
pub mod table;
pub mod text;
pub mod thesis_table;

pub use hilbench_core::result::RunResult;
