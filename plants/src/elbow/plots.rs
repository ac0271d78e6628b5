//! What the elbow's page plots (see [`hilbench_core::plot`]): F/E and P/S against the
//! references the controller tracked (what 000 section 4.1 grades), the P/S error against the
//! 1° goal for the held degree of freedom (000 section 4.1), each cable's load against
//! its reference with the slack and overload lines, and the four positioners.
//!
//! The controller reports reference loads for the biceps and the pronator teres (Appendix A
//! SV60/SV61, `report_*_ref_lbf`); the brachialis and the triceps have none on the bus, so
//! their panels show the load alone. The overload lines are the load cells' full scale and 150 %
//! of it (000 3.1.4: 25 lb cells on the biceps and pronator teres, 50 lb on the brachialis and
//! triceps, the defaults of [`super::ElbowParams`]); slack is a tension of 0 lbf.

use hilbench_core::plot::{Level, PlotLine, PlotSpec, RigPlots, Style, Window};

const FE_MEASURED: PlotLine = PlotLine {
    column: "fe_sensor_deg",
    label: "inclinometer (as the controller reads it)",
    style: Style::Measured,
    minus: None,
};

const SMALL_CELL: &[Level] = &[
    Level {
        value: 37.5,
        label: "damage 150 % (37.5)",
    },
    Level {
        value: 25.0,
        label: "full scale 25",
    },
    Level {
        value: 0.0,
        label: "slack",
    },
];
const LARGE_CELL: &[Level] = &[
    Level {
        value: 75.0,
        label: "damage 150 % (75)",
    },
    Level {
        value: 50.0,
        label: "full scale 50",
    },
    Level {
        value: 0.0,
        label: "slack",
    },
];

/// One cable's panel: its tension (truth), its load cell's reading and, for a cable whose
/// reference load the controller reports (`with_reference`), that reference.
macro_rules! cable {
    ($id:literal, $title:literal, $m:literal, $levels:expr, with_reference) => {
        PlotSpec {
            lines: &[
                PlotLine {
                    column: concat!("report_", $m, "_ref_lbf"),
                    label: "reference load (the controller's)",
                    style: Style::Reference,
                    minus: None,
                },
                PlotLine {
                    column: concat!("load_sensor_", $m, "_lbf"),
                    label: "load cell",
                    style: Style::Measured,
                    minus: None,
                },
                PlotLine {
                    column: concat!("tension_", $m, "_lbf"),
                    label: "cable tension (ground truth)",
                    style: Style::Truth,
                    minus: None,
                },
            ],
            ..cable!($id, $title, $m, $levels)
        }
    };
    ($id:literal, $title:literal, $m:literal, $levels:expr) => {
        PlotSpec {
            id: $id,
            title: $title,
            y_label: "Load (lbf)",
            lines: &[
                PlotLine {
                    column: concat!("load_sensor_", $m, "_lbf"),
                    label: "load cell",
                    style: Style::Measured,
                    minus: None,
                },
                PlotLine {
                    column: concat!("tension_", $m, "_lbf"),
                    label: "cable tension (ground truth)",
                    style: Style::Truth,
                    minus: None,
                },
            ],
            levels: $levels,
            window: Window::Whole,
            panel: true,
        }
    };
}

/// F/E, P/S, the four cables and the positioners; every case's F/E overlaid.
pub const PLOTS: RigPlots = RigPlots {
    plots: &[
        PlotSpec {
            id: "fe",
            title: "Flexion/extension against the controller's reference",
            y_label: "F/E angle (deg)",
            lines: &[
                PlotLine {
                    column: "report_fe_ref_deg",
                    label: "reference (report_fe_ref_deg)",
                    style: Style::Reference,
                    minus: None,
                },
                FE_MEASURED,
                PlotLine {
                    column: "fe_deg",
                    label: "ground truth",
                    style: Style::Truth,
                    minus: None,
                },
            ],
            levels: &[],
            window: Window::Whole,
            panel: false,
        },
        PlotSpec {
            id: "ps",
            title: "Pronation/supination against the controller's reference",
            y_label: "P/S angle (deg)",
            lines: &[
                PlotLine {
                    column: "report_ps_ref_deg",
                    label: "reference (report_ps_ref_deg)",
                    style: Style::Reference,
                    minus: None,
                },
                PlotLine {
                    column: "ps_sensor_deg",
                    label: "potentiometer (as the controller reads it)",
                    style: Style::Measured,
                    minus: None,
                },
                PlotLine {
                    column: "ps_deg",
                    label: "ground truth",
                    style: Style::Truth,
                    minus: None,
                },
            ],
            levels: &[],
            window: Window::Whole,
            panel: false,
        },
        PlotSpec {
            id: "ps_error",
            title: "P/S error (the held DOF; 000's goal: mean, SD and precision under 1°)",
            y_label: "P/S error (deg)",
            lines: &[
                PlotLine {
                    column: "ps_sensor_deg",
                    label: "potentiometer − reference",
                    style: Style::Measured,
                    minus: Some("report_ps_ref_deg"),
                },
                PlotLine {
                    column: "ps_deg",
                    label: "ground truth − reference",
                    style: Style::Truth,
                    minus: Some("report_ps_ref_deg"),
                },
            ],
            levels: &[
                Level {
                    value: 1.0,
                    label: "+1°",
                },
                Level {
                    value: -1.0,
                    label: "−1°",
                },
            ],
            window: Window::Whole,
            panel: false,
        },
        cable!(
            "load_biceps",
            "Biceps load (25 lb cell)",
            "biceps",
            SMALL_CELL,
            with_reference
        ),
        cable!(
            "load_brachialis",
            "Brachialis load (50 lb cell)",
            "brachialis",
            LARGE_CELL
        ),
        cable!(
            "load_pronator_teres",
            "Pronator teres load (25 lb cell)",
            "pronator_teres",
            SMALL_CELL,
            with_reference
        ),
        cable!(
            "load_triceps",
            "Triceps load (50 lb cell)",
            "triceps",
            LARGE_CELL
        ),
        PlotSpec {
            id: "positioners",
            title: "Ballscrew positioners",
            y_label: "Position (in)",
            lines: &[
                PlotLine {
                    column: "positioner_biceps_in",
                    label: "biceps",
                    style: Style::Other,
                    minus: None,
                },
                PlotLine {
                    column: "positioner_brachialis_in",
                    label: "brachialis",
                    style: Style::Other,
                    minus: None,
                },
                PlotLine {
                    column: "positioner_pronator_teres_in",
                    label: "pronator teres",
                    style: Style::Other,
                    minus: None,
                },
                PlotLine {
                    column: "positioner_triceps_in",
                    label: "triceps",
                    style: Style::Other,
                    minus: None,
                },
            ],
            levels: &[],
            window: Window::Whole,
            panel: false,
        },
    ],
    overlay: Some(PlotSpec {
        id: "cases",
        title: "Every case's F/E angle (inclinometer, the plotted trial of each)",
        y_label: "F/E angle (deg)",
        lines: &[FE_MEASURED],
        levels: &[],
        window: Window::Whole,
        panel: false,
    }),
};
