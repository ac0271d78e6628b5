//! What the servo's page plots (see [`hilbench_core::plot`]): the step's transient zoomed in,
//! with its band, limits and marks; the whole trial; the command and the amplifier's duty.

use hilbench_core::plot::{Level, PlotLine, PlotSpec, RigPlots, Style, Window};

const REFERENCE: PlotLine = PlotLine {
    column: "reference",
    label: "reference",
    style: Style::Reference,
    minus: None,
};
const MEASURED: PlotLine = PlotLine {
    column: "measured_angle_deg",
    label: "measured (pot through the 10-bit ADC, as the controller reads it)",
    style: Style::Measured,
    minus: None,
};
const TRUTH: PlotLine = PlotLine {
    column: "shaft_angle_deg",
    label: "ground truth (shaft angle)",
    style: Style::Truth,
    minus: None,
};

/// The angle plots, the command and the drive; every case's measured angle overlaid, zoomed on
/// the step.
pub const PLOTS: RigPlots = RigPlots {
    plots: &[
        PlotSpec {
            id: "step",
            title: "Step response (the transient)",
            y_label: "Angle (deg)",
            lines: &[REFERENCE, MEASURED, TRUTH],
            levels: &[],
            window: Window::Step,
            panel: false,
        },
        PlotSpec {
            id: "settle",
            title: "Settling into the band (the step's target zoomed)",
            y_label: "Angle (deg)",
            lines: &[REFERENCE, MEASURED, TRUTH],
            levels: &[],
            window: Window::Settle,
            panel: false,
        },
        PlotSpec {
            id: "angle",
            title: "Reference, measured and ground-truth angle (whole trial)",
            y_label: "Angle (deg)",
            lines: &[REFERENCE, MEASURED, TRUTH],
            levels: &[],
            window: Window::Whole,
            panel: false,
        },
        PlotSpec {
            id: "command",
            title: "Command sent by the controller (servo_write, −90..90)",
            y_label: "Command (servo-write)",
            lines: &[PlotLine {
                column: "servo_write",
                label: "servo_write",
                style: Style::Other,
                minus: None,
            }],
            levels: &[
                Level {
                    value: 90.0,
                    label: "clamp +90",
                },
                Level {
                    value: -90.0,
                    label: "clamp −90",
                },
            ],
            window: Window::Whole,
            panel: true,
        },
        PlotSpec {
            id: "drive",
            title: "Motor drive applied by the amplifier (duty −1..1)",
            y_label: "Drive (duty)",
            lines: &[PlotLine {
                column: "drive",
                label: "drive",
                style: Style::Other,
                minus: None,
            }],
            levels: &[],
            window: Window::Whole,
            panel: true,
        },
    ],
    overlay: Some(PlotSpec {
        id: "cases",
        title: "Every case's step response (measured angle, the plotted trial of each)",
        y_label: "Angle (deg)",
        lines: &[MEASURED, REFERENCE],
        levels: &[],
        window: Window::Step,
        panel: false,
    }),
};
