//! The elbow's signals: its inputs (the four positioners' jog commands and the PLC's), its
//! sensor outputs and its ground-truth probes, with their index constants.

use hilbench_core::SignalSpec;

/// Input indices.
pub mod input {
    /// `jog_velocity_<m>` is `JOG_VELOCITY + m`.
    pub const JOG_VELOCITY: usize = 0;
    /// `jog_fwd_<m>` is `JOG_FWD + m`.
    pub const JOG_FWD: usize = 4;
    /// `jog_back_<m>` is `JOG_BACK + m`.
    pub const JOG_BACK: usize = 8;
    /// `plc_reset`.
    pub const PLC_RESET: usize = 12;
}

/// Output indices.
pub mod output {
    /// `fe_inclinometer_deg`.
    pub const FE_INCLINOMETER: usize = 0;
    /// `ps_pot_deg`.
    pub const PS_POT: usize = 1;
    /// `load_<m>_lbf` is `LOAD + m`.
    pub const LOAD: usize = 2;
    /// `limit_<m>_fwd` is `LIMIT_FWD + m`.
    pub const LIMIT_FWD: usize = 6;
    /// `limit_<m>_back` is `LIMIT_BACK + m`.
    pub const LIMIT_BACK: usize = 10;
    /// `plc_latched`.
    pub const PLC_LATCHED: usize = 14;
}

/// Probe indices.
pub mod probe {
    /// `fe_deg`.
    pub const FE: usize = 0;
    /// `ps_deg`.
    pub const PS: usize = 1;
    /// `fe_velocity_dps`.
    pub const FE_VELOCITY: usize = 2;
    /// `ps_velocity_dps`.
    pub const PS_VELOCITY: usize = 3;
    /// `tension_<m>_lbf` is `TENSION + m`.
    pub const TENSION: usize = 4;
    /// `slack_<m>` is `SLACK + m`.
    pub const SLACK: usize = 8;
    /// `positioner_<m>_in` is `POSITIONER + m`.
    pub const POSITIONER: usize = 12;
    /// `positioner_velocity_<m>_in_s` is `POSITIONER_VELOCITY + m`.
    pub const POSITIONER_VELOCITY: usize = 16;
    /// `latched`.
    pub const LATCHED: usize = 20;
    /// `fe_sensor_deg`.
    pub const FE_SENSOR: usize = 21;
    /// `ps_sensor_deg`.
    pub const PS_SENSOR: usize = 22;
    /// `load_sensor_<m>_lbf` is `LOAD_SENSOR + m`.
    pub const LOAD_SENSOR: usize = 23;
    /// `obstacle_contact`.
    pub const OBSTACLE_CONTACT: usize = 27;
    /// `spring_<m>_in` is `SPRING + m`.
    pub const SPRING: usize = 28;
}

macro_rules! per_muscle {
    ($prefix:literal, $suffix:literal, $unit:literal, $doc:literal) => {
        [
            SignalSpec {
                name: concat!($prefix, "biceps", $suffix),
                unit: $unit,
                doc: concat!($doc, " (biceps)"),
            },
            SignalSpec {
                name: concat!($prefix, "brachialis", $suffix),
                unit: $unit,
                doc: concat!($doc, " (brachialis)"),
            },
            SignalSpec {
                name: concat!($prefix, "pronator_teres", $suffix),
                unit: $unit,
                doc: concat!($doc, " (pronator teres)"),
            },
            SignalSpec {
                name: concat!($prefix, "triceps", $suffix),
                unit: $unit,
                doc: concat!($doc, " (triceps)"),
            },
        ]
    };
}

const fn cat<const A: usize, const B: usize, const N: usize>(
    a: [SignalSpec; A],
    b: [SignalSpec; B],
) -> [SignalSpec; N] {
    let empty = SignalSpec {
        name: "",
        unit: "",
        doc: "",
    };
    let mut out = [empty; N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

pub(super) static INPUTS_ARR: [SignalSpec; 13] = cat::<12, 1, 13>(
    cat::<8, 4, 12>(
        cat::<4, 4, 8>(
            per_muscle!(
                "jog_velocity_",
                "",
                "in/s",
                "jog-velocity parameter, positive only (000 3.1.3; ACR P12348/P12604/P12860/P13116)"
            ),
            per_muscle!(
                "jog_fwd_",
                "",
                "",
                "jog-forward bit, 0/1: pay cable out (000 3.1.3; bits 796/828/860/892)"
            ),
        ),
        per_muscle!(
            "jog_back_",
            "",
            "",
            "jog-backward bit, 0/1: pull cable in (000 3.1.3; bits 797/829/861/893)"
        ),
    ),
    [SignalSpec {
        name: "plc_reset",
        unit: "",
        doc: "1 holds the PLC halted with bit 128 and 522 cleared and resets the axes on its rising edge; 0 restarts the PLC (000 3.3.4)",
    }],
);

pub(super) static OUTPUTS_ARR: [SignalSpec; 15] = cat::<14, 1, 15>(
    cat::<10, 4, 14>(
        cat::<6, 4, 10>(
            cat::<2, 4, 6>(
                [
                    SignalSpec {
                        name: "fe_inclinometer_deg",
                        unit: "deg",
                        doc: "flexion angle from the X3Q inclinometer (000 3.1.4), 0 = full extension",
                    },
                    SignalSpec {
                        name: "ps_pot_deg",
                        unit: "deg",
                        doc: "pronation angle from the P1401a potentiometer (000 3.1.4), -90 = full supination",
                    },
                ],
                per_muscle!("load_", "_lbf", "lbf", "load cell reading (000 3.1.4)"),
            ),
            per_muscle!(
                "limit_",
                "_fwd",
                "",
                "forward Hall limit switch, 1 at the limit (000 3.1.5)"
            ),
        ),
        per_muscle!(
            "limit_",
            "_back",
            "",
            "backward Hall limit switch, 1 at the limit (000 3.1.5)"
        ),
    ),
    [SignalSpec {
        name: "plc_latched",
        unit: "",
        doc: "PLC bit 128: a limit switch tripped and every jog is killed until reset (000 3.3.4)",
    }],
);

pub(super) static PROBES_ARR: [SignalSpec; 32] = cat::<28, 4, 32>(
    cat::<27, 1, 28>(
        cat::<23, 4, 27>(
            cat::<21, 2, 23>(
                cat::<20, 1, 21>(
                    cat::<16, 4, 20>(
                        cat::<12, 4, 16>(
                            cat::<8, 4, 12>(
                                cat::<4, 4, 8>(
                                    [
                                        SignalSpec {
                                            name: "fe_deg",
                                            unit: "deg",
                                            doc: "ground truth: flexion angle",
                                        },
                                        SignalSpec {
                                            name: "ps_deg",
                                            unit: "deg",
                                            doc: "ground truth: pronation angle",
                                        },
                                        SignalSpec {
                                            name: "fe_velocity_dps",
                                            unit: "deg/s",
                                            doc: "ground truth: flexion velocity",
                                        },
                                        SignalSpec {
                                            name: "ps_velocity_dps",
                                            unit: "deg/s",
                                            doc: "ground truth: pronation velocity",
                                        },
                                    ],
                                    per_muscle!(
                                        "tension_",
                                        "_lbf",
                                        "lbf",
                                        "ground truth: cable tension"
                                    ),
                                ),
                                per_muscle!("slack_", "", "", "1 while the cable is slack"),
                            ),
                            per_muscle!(
                                "positioner_",
                                "_in",
                                "in",
                                "ground truth: ballscrew position from the back switch"
                            ),
                        ),
                        per_muscle!(
                            "positioner_velocity_",
                            "_in_s",
                            "in/s",
                            "ground truth: ballscrew velocity, + forward"
                        ),
                    ),
                    ONE_LATCHED,
                ),
                [
                    SignalSpec {
                        name: "fe_sensor_deg",
                        unit: "deg",
                        doc: "the last inclinometer reading reported",
                    },
                    SignalSpec {
                        name: "ps_sensor_deg",
                        unit: "deg",
                        doc: "the last potentiometer reading reported",
                    },
                ],
            ),
            per_muscle!(
                "load_sensor_",
                "_lbf",
                "lbf",
                "the last load-cell reading reported"
            ),
        ),
        [SignalSpec {
            name: "obstacle_contact",
            unit: "",
            doc: "1 while the forearm rests against the obstacle",
        }],
    ),
    per_muscle!(
        "spring_",
        "_in",
        "in",
        "ground truth: the series spring's extension beyond its free length (000 3.1.3)"
    ),
);

const ONE_LATCHED: [SignalSpec; 1] = [SignalSpec {
    name: "latched",
    unit: "",
    doc: "ground truth: PLC bit 128",
}];
