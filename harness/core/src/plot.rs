//! A rig's plots, described as data: which trace columns each plot of the HTML report draws,
//! and the limits drawn with them.
//!
//! Each plant module says what a controls engineer looks at on its rig (`PLOTS` beside the
//! plant); the report draws whatever the description names, so a new rig brings its plots with
//! it and the report code never asks which rig it is drawing. A column is named as the trace
//! names it: `reference`, a plant probe (`knee_deg`), a harness signal (`ps_setpoint_deg`), a
//! controller's `report_*` signal (`report_commanded_deg`) or `bus_load_pct`. A line whose column
//! the run did not record is left out, and a plot with none is not drawn.
//!
//! ```
//! use hilbench_core::plot::{Level, PlotLine, PlotSpec, Style, Window};
//! const CURRENT: PlotSpec = PlotSpec {
//!     id: "current",
//!     title: "Motor current against the drive's limits",
//!     y_label: "Current (A)",
//!     lines: &[PlotLine { column: "motor_current_a", label: "motor current", style: Style::Truth, minus: None }],
//!     levels: &[Level { value: 5.0, label: "continuous 5 A" }],
//!     window: Window::Whole,
//!     panel: true,
//! };
//! assert_eq!(CURRENT.lines[0].column, "motor_current_a");
//! ```

/// How a line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// What the controller is asked to follow: a wide light band under the others.
    Reference,
    /// What the rig's sensor reports (what the controller reads): thin, dark blue.
    Measured,
    /// Ground truth from the plant: orange.
    Truth,
    /// Any other series, coloured in turn from the report's palette.
    Other,
}

/// One line of a plot: a trace column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlotLine {
    /// The trace column.
    pub column: &'static str,
    /// Its name in the legend.
    pub label: &'static str,
    /// How it is drawn.
    pub style: Style,
    /// When given, the line is `column − minus` (an error against a reference column), sample
    /// by sample; not drawn where either is missing.
    pub minus: Option<&'static str>,
}

/// A horizontal limit line (slack, full scale, a drive's current limit), in the plot's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    /// Where, in the y axis's unit.
    pub value: f64,
    /// Written at the line's right end.
    pub label: &'static str,
}

/// Which part of the trial a plot shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Window {
    /// The whole trial.
    Whole,
    /// The transient of a step in the `reference` column, with the settling band, the
    /// scenario's overshoot and settling-time limits and the rise and settling marks of the
    /// trial's own metrics (003 section 3.2). When the reference is not a step (it must hold
    /// one value, jump once and hold the other), the plot is left out; an overlay falls back to
    /// the whole trial.
    Step,
    /// The same time window as [`Window::Step`], the y axis zoomed on the step's target: the
    /// settling band, the overshoot limit and the settling mark, where a 5 % band of a 90°
    /// step is readable. Values beyond the axis are drawn at its edge. Left out, as
    /// [`Window::Step`], without a step.
    Settle,
}

/// One plot of a rig's page.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotSpec {
    /// A stable identifier, unique among the rig's plots (the HTML's `data-plot`).
    pub id: &'static str,
    /// The caption.
    pub title: &'static str,
    /// The y axis's label, with its unit.
    pub y_label: &'static str,
    /// The lines, drawn in this order (so the first is underneath).
    pub lines: &'static [PlotLine],
    /// Limit lines.
    pub levels: &'static [Level],
    /// The time window.
    pub window: Window,
    /// Drawn half-width, beside the next half-width plot (false: the page's full width).
    pub panel: bool,
}

/// Everything a rig's page plots: its own plots for each case's plotted trial, and one line
/// overlaid from every case (the bus load and the event marks are drawn for every rig).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigPlots {
    /// The plots of each case's trial, in page order.
    pub plots: &'static [PlotSpec],
    /// The plot in which every case's trial is overlaid: its first line is drawn once per case
    /// (its label the case's), every `Reference` line once, from the first case.
    pub overlay: Option<PlotSpec>,
}

impl RigPlots {
    /// No plots of its own (the report then draws only the bus load).
    pub const NONE: RigPlots = RigPlots {
        plots: &[],
        overlay: None,
    };

    /// Every column any plot names, each once, in order of first mention.
    pub fn columns(&self) -> Vec<&'static str> {
        let mut out: Vec<&'static str> = Vec::new();
        for spec in self.plots.iter().chain(self.overlay.iter()) {
            for l in spec.lines {
                for c in std::iter::once(l.column).chain(l.minus) {
                    if !out.contains(&c) {
                        out.push(c);
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_columns_are_listed_once_in_order() {
        const A: PlotSpec = PlotSpec {
            id: "a",
            title: "A",
            y_label: "deg",
            lines: &[
                PlotLine {
                    column: "reference",
                    label: "r",
                    style: Style::Reference,
                    minus: None,
                },
                PlotLine {
                    column: "x",
                    label: "x",
                    style: Style::Measured,
                    minus: None,
                },
            ],
            levels: &[],
            window: Window::Whole,
            panel: false,
        };
        let rig = RigPlots {
            plots: &[A],
            overlay: Some(PlotSpec {
                lines: &[PlotLine {
                    column: "y",
                    label: "y",
                    style: Style::Other,
                    minus: None,
                }],
                ..A
            }),
        };
        assert_eq!(rig.columns(), ["reference", "x", "y"]);
        assert!(RigPlots::NONE.columns().is_empty());
    }
}
