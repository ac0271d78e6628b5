//! What the CPM machine's page plots (see [`hilbench_core::plot`]): the knee against the
//! trajectory the controller commands (what 002 section 5 grades) and the error against the
//! ±3° accuracy goal of 002 section 5, the NI following error against its trip limit, the motor
//! current against the drive's limits.
//!
//! The limit lines are the defaults of [`super::CpmParams`] and of 002 section 4.1.1 (the
//! 32,767-count following-error limit); a scenario that changes the drive's limits in
//! `[plant_params]` still gets these lines.

use hilbench_core::plot::{Level, PlotLine, PlotSpec, RigPlots, Style, Window};

const COMMANDED: PlotLine = PlotLine {
    column: "report_commanded_deg",
    label: "commanded (the controller's PVT contour, report_commanded_deg)",
    style: Style::Reference,
    minus: None,
};
const KNEE: PlotLine = PlotLine {
    column: "knee_deg",
    label: "knee angle (ground truth)",
    style: Style::Truth,
    minus: None,
};

/// The knee, the following error and the motor current; every case's knee angle overlaid.
pub const PLOTS: RigPlots = RigPlots {
    plots: &[
        PlotSpec {
            id: "knee",
            title: "Knee angle against the commanded trajectory",
            y_label: "Knee angle (deg)",
            lines: &[
                COMMANDED,
                PlotLine {
                    column: "pot_sensor_deg",
                    label: "potentiometer (as the rig reads it)",
                    style: Style::Measured,
                    minus: None,
                },
                KNEE,
            ],
            levels: &[],
            window: Window::Whole,
            panel: false,
        },
        PlotSpec {
            id: "knee_error",
            title: "Knee angle error against the commanded trajectory",
            y_label: "Error (deg)",
            lines: &[
                PlotLine {
                    column: "pot_sensor_deg",
                    label: "potentiometer − commanded",
                    style: Style::Measured,
                    minus: Some("report_commanded_deg"),
                },
                PlotLine {
                    column: "knee_deg",
                    label: "knee (ground truth) − commanded",
                    style: Style::Truth,
                    minus: Some("report_commanded_deg"),
                },
            ],
            levels: &[
                Level {
                    value: 3.0,
                    label: "goal +3°",
                },
                Level {
                    value: -3.0,
                    label: "goal −3°",
                },
            ],
            window: Window::Whole,
            panel: false,
        },
        PlotSpec {
            id: "following_error",
            title: "Following error (NI PCI-7340) against its trip limit",
            y_label: "Following error (counts)",
            lines: &[PlotLine {
                column: "report_following_error_counts",
                label: "following error (report_following_error_counts)",
                style: Style::Other,
                minus: None,
            }],
            levels: &[
                Level {
                    value: 32_767.0,
                    label: "trip +32767",
                },
                Level {
                    value: -32_767.0,
                    label: "trip −32767",
                },
            ],
            window: Window::Whole,
            panel: true,
        },
        PlotSpec {
            id: "motor_current",
            title: "Motor current against the drive's limits",
            y_label: "Current (A)",
            lines: &[
                PlotLine {
                    column: "drive_demand_a",
                    label: "drive demand (after its peak clip)",
                    style: Style::Reference,
                    minus: None,
                },
                PlotLine {
                    column: "motor_current_a",
                    label: "motor current",
                    style: Style::Truth,
                    minus: None,
                },
            ],
            levels: &[
                Level {
                    value: 10.0,
                    label: "peak 10 A (2.7 s)",
                },
                Level {
                    value: 5.0,
                    label: "continuous 5 A",
                },
                Level {
                    value: -5.0,
                    label: "continuous −5 A",
                },
                Level {
                    value: -10.0,
                    label: "peak −10 A",
                },
            ],
            window: Window::Whole,
            panel: true,
        },
    ],
    overlay: Some(PlotSpec {
        id: "cases",
        title: "Every case's knee angle (ground truth, the plotted trial of each)",
        y_label: "Knee angle (deg)",
        lines: &[KNEE, COMMANDED],
        levels: &[],
        window: Window::Whole,
        panel: false,
    }),
};
