//! Parameters of the knee CPM plant, each with its source.
//!
//! Values come from Parsons 2010 (`002`, the thesis the plant reproduces) where it gives them;
//! from the Pittman and National Instruments datasheets for the motor and drive; from
//! anthropometric tables for the specimen (sources in `shared/notes/plant-parameters.md`); and
//! otherwise are design values, marked as such with the reasoning. Every field is a scenario
//! parameter (`[plant_params]`).
//!
//! ## Decisions where the seeds disagree with themselves
//!
//! - **Limit switches: the table, not the text.** Section 2.6 puts the forward switch 35 in and
//!   the reverse switch 11 in from the telescoping joint (after Thompson 2008), while Appendix A,
//!   which the thesis itself uses for every contour move, spans 29.531 in (0°) to 11.329 in
//!   (120°). No offset reconciles them (the text's span is 24.0 in, the table's 18.2 in), and
//!   35 in would put the slider 5.5 in past 0°, about 80° of hyperextension on the table's end
//!   slope, while section 2.1 says the device turns through 120° and section 2.6 says the
//!   forward switch marks "the maximum knee extension angle" and the reverse one "the maximum
//!   knee flexion angle". The switches are therefore placed at the table's ends, each
//!   [`CpmParams::limit_overtravel_in`] (0.05 in) beyond it so that a move to exactly 0° or 120°
//!   does not press them, and the slider's mechanical end stops a further
//!   [`CpmParams::hard_stop_overtravel_in`] beyond the switches (section 2.6: driving past the
//!   ends bumps the slider into the panel).
//! - **Encoder counts per revolution: 2000, not 500.** Table 3 lists 500 CPR (the encoder's
//!   lines); sections 2.4 and 3.1 configure 2000 counts per revolution (quadrature), and the
//!   thesis's own figures agree with 2000 (100 counts/s is 0.01 in/s on the slider; 750°/min
//!   needs about 30,000 counts/s). Appendix A's "Encoder Counts" column is the slider increment
//!   at 500 counts per revolution and is not used (see [`super::linkage`]).
//! - **Motor constants.** Table 3 gives the 14201S001's K_T 3.72 oz·in/A and K_E 2.75 V/krpm
//!   (a 12 V winding: K_E × 4230 rpm = 11.6 V). The resistance and rotor inertia are not in 002;
//!   they come from the Ametek Pittman 14201S003 datasheet, the same 14201 frame with a winding
//!   of twice the constants (K_T 7.44 oz·in/A, K_E 5.50 V/krpm, the same 4230 rpm, 10 oz·in
//!   continuous and 63 oz·in peak): rotor inertia 1.6e-3 oz·in·s² (1.1e-5 kg·m²), friction
//!   torque 1.2 oz·in, viscous damping 0.17 oz·in/krpm and motor constant
//!   K_M = 4.45 oz·in/√W are properties of the frame, so they carry over; the resistance of the
//!   thesis's winding follows as R = (K_T / K_M)² = (3.72 / 4.45)² = 0.70 Ω (the note's
//!   "about 0.7 Ω" from the 12 V stall, now from the datasheet's K_M).
//! - **Loads of the five loading conditions (section 4.1).** 1: the motor alone, its shaft not
//!   coupled to the slider (the "tactile" load of a hand on the shaft is not modelled: it is a
//!   person stabilising the motor, not a load to grade a controller against). 2: the slider
//!   through the flexible coupler of section 2.3. 3: condition 2 plus a hanging mass (the thesis
//!   used 1, 1.5 and 2 kg; default 2 kg) on a string over the table edge. 4 and 5: the device and
//!   the specimen. In conditions 1-3 the device is not attached, but the plant still reports the
//!   knee angle, potentiometer and limit switches the slider position implies (for condition 1
//!   the slider the motor's turns would have driven), so that every condition can be run and
//!   graded the same way. Conditions 4 ("device load in extension") and 5 ("in flexion") are the
//!   same hardware; the thesis tested extension moves and flexion moves separately. The model
//!   loads both alike, and its gravity load differs by direction by itself: the leg's weight
//!   opposes flexion (the motor lifts it) and assists extension (the motor holds it back), and
//!   the device's own links add to it, as the thesis says ("the load for flexion is higher than
//!   the load for extension due to the weight of the device itself").
//! - **The leg's load.** The thesis gives only the largest specimen, 36.225 lb (section 2.3,
//!   Table 2). The load model treats the device as the commercial CPM it resembles (section 2.1:
//!   hip pivot, thigh and tibial links, the foot carriage on the slider), approximated as an
//!   isosceles slider-crank: thigh and shank links of length L at θ/2 to the base, so the knee
//!   rises as L·sin(θ/2). L = 0.462 m fits 2L·cos(θ/2) to Appendix A's ends (18.2 in of travel).
//!   Only the *load* uses this geometry (gravity through sin(θ/2), the segments' inertia); the
//!   *kinematics* are Appendix A's. The limb's segment masses, centres of mass and radii of
//!   gyration are Winter's and Rajagopal's (fields below). The specimen alone then needs
//!   22.6 oz·in of motor torque at 0°, where the linkage's mechanical advantage is lowest
//!   (dθ/ds = 17.5°/in at the table's end): within 4 % of Table 2's "max. motor torque"
//!   23.344 oz·in, which Thompson 2008 computed for the same specimen (a test checks it). The
//!   device's two 1.5 kg links add 4.7 oz·in: 27.3 oz·in, 7.3 A, more than the drive's 5 A
//!   continuous limit (18.6 oz·in). The thesis's own motor selection (10 oz·in continuous) sits
//!   under Table 2's requirement, and the model keeps that: under condition 5 a turnaround at
//!   0° keeps the current above 5 A for about 1.9 s at 750 °/min, and for more than the drive's
//!   2.7 s at 600 °/min and below, where the drive folds back and the leg sags toward the
//!   forward stop (a range from 10°, or a 24.8 lb limb, the lower limb of a 70 kg donor, stays
//!   within the limit).

use crate::params::{check, ParamError};
use serde::Deserialize;

/// oz·in to N·m.
pub const NM_PER_OZ_IN: f64 = 7.061_552e-3;
/// Pounds (force or mass at standard gravity) to kg.
pub const KG_PER_LB: f64 = 0.453_592_37;
/// Inches to metres.
pub const M_PER_IN: f64 = 0.0254;
/// Standard gravity, m/s².
pub const G: f64 = 9.806_65;

/// CPM plant parameters. Every field is optional in a scenario's `[plant_params]`.
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CpmParams {
    /// Loading condition of 002 section 4.1, 1..=5 (see the module docs). Default 5: the device
    /// with the specimen, what the rig is for.
    pub loading_condition: u8,
    /// Scales the specimen's weight and inertia and the hanging mass (a perturbation the search
    /// varies). Default 1.0. Allowed 0..=3.
    pub load_scale: f64,
    /// Scales the potentiometer's random and systematic disturbances (wiper noise, mains hum,
    /// the stop-and-go error; not the ±3° linearity, which is [`CpmParams::pot_accuracy_deg`]).
    /// Default 1.0. Allowed 0..=10.
    pub noise_scale: f64,
    /// Knee flexion angle at the start of the trial, deg. Default 60: design value (the device
    /// left mid-range); the controller's reference move finds the switches from anywhere.
    /// Allowed 0..=120.
    pub knee0_deg: f64,
    /// Physics step, s. Default 6.25e-5 (16 kHz): the NI board's 62.5 µs PID time base, so that
    /// its 250 µs PID sample and the 1 kHz potentiometer acquisition fall on the physics grid.
    /// Stability alone would allow 100 µs (DESIGN.md's 10 kHz): the stiffest mode, the coupler
    /// between rotor and screw, rings at about 280 Hz, 57 steps per period at 16 kHz.
    /// Allowed 1e-6..=5e-4.
    pub step_s: f64,

    // ---- Motor (Pittman 14201S001, Table 3; frame data from the 14201S003 datasheet) ----
    /// Torque constant, oz·in/A. Default 3.72: 002 Table 3.
    pub kt_oz_in_per_a: f64,
    /// Back-EMF constant, V/krpm. Default 2.75: 002 Table 3.
    pub ke_v_per_krpm: f64,
    /// No-load speed at the winding's rated voltage, rpm. Default 4230: 002 Table 3. Used to
    /// report the rated voltage, K_E × speed ([`CpmParams::rated_voltage_v`]).
    pub no_load_rpm: f64,
    /// Continuous torque, oz·in. Default 10: 002 Table 3 (reported, not enforced: the drive's
    /// current limits are what the rig enforces).
    pub continuous_torque_oz_in: f64,
    /// Peak (stall) torque, oz·in. Default 63: 002 Table 3 (reported; the 10 A drive limit keeps
    /// the torque under 37.2 oz·in).
    pub peak_torque_oz_in: f64,
    /// Winding resistance, Ω. Default 0.70: R = (K_T / K_M)² with K_M = 4.45 oz·in/√W of the
    /// 14201 frame (Pittman 14201S003 datasheet); see the module docs.
    pub resistance_ohm: f64,
    /// Rotor inertia, kg·m². Default 1.1e-5 (1.6e-3 oz·in·s²): Pittman 14201S003 datasheet.
    pub rotor_inertia_kgm2: f64,
    /// Motor friction torque, oz·in. Default 1.2: Pittman 14201S003 datasheet.
    pub motor_friction_oz_in: f64,
    /// Motor viscous damping, oz·in/krpm. Default 0.17: Pittman 14201S003 datasheet.
    pub motor_viscous_oz_in_per_krpm: f64,
    /// Encoder counts per motor revolution (quadrature). Default 2000: 002 sections 2.4, 3.1.
    pub encoder_counts_per_rev: u32,

    // ---- Drive (NI MID-7654) ----
    /// Transconductance of the current-mode drive, A per V of command. Default 1.0: design value.
    /// The MID-7654 turns the ±10 V command into a current (its user guide, Figures 4-5: current
    /// proportional to the command, clipped at I_peak, and at I_cont after 2.7 s), with a gain
    /// set by its current-range jumpers that the thesis does not give; 1 A/V puts the full ±10 V
    /// command at the 10 A peak of section 2.2.
    pub drive_gain_a_per_v: f64,
    /// Peak current, A. Default 10: 002 section 2.2.
    pub peak_current_a: f64,
    /// Continuous current, A. Default 5: 002 section 2.2.
    pub continuous_current_a: f64,
    /// Longest time the drive delivers more than the continuous current, s. Default 2.7: 002
    /// section 2.2 (MID-7654 user guide, Figure 5). After it the drive folds back to the
    /// continuous limit until its timer has run down again (the timer counts up while the
    /// demand exceeds the continuous current and down, at the same rate, while it does not).
    pub peak_time_s: f64,
    /// Drive bus voltage, V. Default 24: design value, the supply of the slider's original 24 V
    /// motor (section 2.1); the 12 V winding then never runs out of voltage below 8000 rpm, and
    /// the current limits, not the voltage, bound the motor.
    pub bus_voltage_v: f64,
    /// Time constant of the drive's current loop, s. Default 2e-4: design value (a PWM servo
    /// drive's current loop closes at a few kHz; the MID-7654's bandwidth is not published).
    pub current_loop_tau_s: f64,

    // ---- Drive train ----
    /// Leadscrew lead, inches per revolution. Default 0.2: 002 section 2.4.
    pub lead_in_per_rev: f64,
    /// Torsional stiffness of the coupler chain between motor and slider shaft (section 2.3: a
    /// 0.89 in steel coupler in series with a ¼ in flexible coupler), N·m/rad. Default 20:
    /// design value, in the range of small helical-beam couplings (a few to a few tens of
    /// N·m/rad); the thesis's own tuning rule (section 4.1.2, ω_res = √(k/I)) rests on it.
    pub coupler_stiffness_nm_per_rad: f64,
    /// Damping across the coupler, N·m·s/rad. Default 2e-4: design value (about 3 % of critical
    /// for the rotor against the screw; aluminium beam couplings are lightly damped).
    pub coupler_damping_nms_per_rad: f64,
    /// Leadscrew inertia, kg·m². Default 4.5e-5: design value, a ⅝ in steel screw 36 in long
    /// (½·m·r² with m = 1.42 kg; the 0.2 in lead is the single-start ⅝-5 thread), about four
    /// times the rotor. The thesis gives neither the screw's size nor its inertia, and this is
    /// the value that matters most for Tables 4-5: a screw inertia scales with d⁴ (a ⅜ in screw
    /// would be 8 times lighter), and with the ⅝ in screw the rotor alone (condition 1) sits
    /// inside Table 5's rigid-body stability limit while the rotor with the screw (conditions
    /// 2-5) sits outside it, the pattern of section 4.1.2 (see the controller's docs,
    /// `hilbench_controllers::cpm_motion`).
    pub screw_inertia_kgm2: f64,
    /// Slider carriage mass, kg. Default 1.5: design value (an aluminium carriage).
    pub slider_mass_kg: f64,
    /// Coulomb friction of the slider and screw, N at the slider. Default 10: design value.
    pub slider_friction_n: f64,
    /// Viscous friction of the slider and screw, N per m/s. Default 20: design value.
    pub slider_viscous_n_per_m_s: f64,
    /// Hanging mass of loading condition 3, kg. Default 2.0: 002 section 4.1 (1, 1.5 or 2 kg).
    /// It pulls the slider forward (over the table edge at the slider's far end).
    pub hanging_mass_kg: f64,

    // ---- Specimen and device (conditions 4 and 5) ----
    /// Specimen (lower limb) weight, lb. Default 36.225: 002 section 2.3, Table 2 (the largest
    /// specimen the device was designed for).
    pub specimen_weight_lb: f64,
    /// Thigh share of the limb's mass. Default 0.621: Winter, thigh 0.100 of body mass out of a
    /// lower limb of 0.161 (thigh 0.100 + leg 0.0465 + foot 0.0145).
    pub thigh_mass_fraction: f64,
    /// Length of each link of the isosceles load geometry, m. Default 0.462: fitted to Appendix
    /// A's ends (see the module docs).
    pub segment_length_m: f64,
    /// Thigh centre of mass from the hip, m. Default 0.200: Winter, 0.433 × thigh length.
    pub thigh_com_m: f64,
    /// Thigh radius of gyration about the hip, m. Default 0.249: Winter, 0.540 × thigh length.
    pub thigh_gyration_m: f64,
    /// Shank + foot centre of mass from the knee, m. Default 0.253: Rajagopal 2016 model.
    pub shank_com_m: f64,
    /// Shank + foot radius of gyration about the knee, m. Default 0.292: Rajagopal 2016,
    /// √(0.449 kg·m² / 5.27 kg).
    pub shank_gyration_m: f64,
    /// Mass of each of the device's femoral and tibial links (uniform bars of the segment
    /// length), kg. Default 1.5: design value (6061-T6 bar, section 2.1).
    pub device_link_mass_kg: f64,

    // ---- Travel ----
    /// How far beyond each end of Appendix A the limit switch closes, in. Default 0.05: design
    /// value (see the module docs): about 0.8° past 0° and 0.2° past 120°.
    pub limit_overtravel_in: f64,
    /// How far beyond each limit switch the slider's hard stop is, in. Default 0.25: design
    /// value (the push-button's over-travel and the slider's bumper).
    pub hard_stop_overtravel_in: f64,

    // ---- Potentiometer (Bourns 6637) and its acquisition ----
    /// Electrical travel, deg. Default 340: 002 section 2.5.
    pub pot_range_deg: f64,
    /// Potentiometer reading at 0° of knee flexion, deg of its travel. Default 110: design value
    /// (mounted so that 0-120° sits mid-travel).
    pub pot_offset_deg: f64,
    /// Potentiometer supply, V. Default 5: design value (the drive's +5 V).
    pub pot_supply_v: f64,
    /// ADC resolution, bits. Default 12: the PCI-7340's analog inputs (NI 7340 user manual,
    /// "Analog Feedback": 12-bit ADC).
    pub adc_bits: u8,
    /// ADC input span, V (from 0). Default 5: design value (the 7340's 0-5 V range matched to
    /// the 5 V supply).
    pub adc_span_v: f64,
    /// Accuracy (independent linearity) of the potentiometer, ± deg. Default 3: 002 section 2.5.
    /// Modelled as a smooth, fixed error curve (one period over the travel, random phase per
    /// seed): a systematic error, not noise.
    pub pot_accuracy_deg: f64,
    /// Wiper and wiring noise SD, deg. Default 0.3: design value.
    pub pot_noise_sd_deg: f64,
    /// Mains hum amplitude, deg. Default 5: design value. 002 section 4.2 sees oscillations "of
    /// approximately 100 Hz" large enough to need a filter (Figures 26-27); the 10 Hz filters
    /// leave the ±2° the thesis reports in motion.
    pub hum_amplitude_deg: f64,
    /// Hum frequency, Hz. Default 100: 002 section 4.2 ("approximately 100 Hz"; 120 Hz, the
    /// rectified 60 Hz mains of an Ohio lab, is the likely true source).
    pub hum_hz: f64,
    /// Amplitude of the stop-and-go error, deg. Default 15: 002 section 4.2 (Figure 29: at rest
    /// between moves the readings leave the linear fit by up to ±15°, while in continuous motion
    /// they stay within ±2°). Modelled phenomenologically: while the knee is still, the reading
    /// drifts toward a fixed angle-dependent offset; in motion it returns to the fit.
    pub stop_error_deg: f64,
    /// Time constant of the drift when the knee stops, s. Default 1.0: design value (Figure 29's
    /// 4-6 s rests show settled offsets).
    pub stop_tau_s: f64,
    /// Time constant of the return when the knee moves again, s. Default 0.3: design value.
    pub go_tau_s: f64,
    /// Knee speed below which the knee counts as stopped, deg/s. Default 0.5: design value.
    pub stop_speed_deg_s: f64,
}

impl Default for CpmParams {
    fn default() -> Self {
        CpmParams {
            loading_condition: 5,
            load_scale: 1.0,
            noise_scale: 1.0,
            knee0_deg: 60.0,
            step_s: 6.25e-5,
            kt_oz_in_per_a: 3.72,
            ke_v_per_krpm: 2.75,
            no_load_rpm: 4230.0,
            continuous_torque_oz_in: 10.0,
            peak_torque_oz_in: 63.0,
            resistance_ohm: 0.70,
            rotor_inertia_kgm2: 1.1e-5,
            motor_friction_oz_in: 1.2,
            motor_viscous_oz_in_per_krpm: 0.17,
            encoder_counts_per_rev: 2000,
            drive_gain_a_per_v: 1.0,
            peak_current_a: 10.0,
            continuous_current_a: 5.0,
            peak_time_s: 2.7,
            bus_voltage_v: 24.0,
            current_loop_tau_s: 2e-4,
            lead_in_per_rev: 0.2,
            coupler_stiffness_nm_per_rad: 20.0,
            coupler_damping_nms_per_rad: 2e-4,
            screw_inertia_kgm2: 4.5e-5,
            slider_mass_kg: 1.5,
            slider_friction_n: 10.0,
            slider_viscous_n_per_m_s: 20.0,
            hanging_mass_kg: 2.0,
            specimen_weight_lb: 36.225,
            thigh_mass_fraction: 0.621,
            segment_length_m: 0.462,
            thigh_com_m: 0.200,
            thigh_gyration_m: 0.249,
            shank_com_m: 0.253,
            shank_gyration_m: 0.292,
            device_link_mass_kg: 1.5,
            limit_overtravel_in: 0.05,
            hard_stop_overtravel_in: 0.25,
            pot_range_deg: 340.0,
            pot_offset_deg: 110.0,
            pot_supply_v: 5.0,
            adc_bits: 12,
            adc_span_v: 5.0,
            pot_accuracy_deg: 3.0,
            pot_noise_sd_deg: 0.3,
            hum_amplitude_deg: 5.0,
            hum_hz: 100.0,
            stop_error_deg: 15.0,
            stop_tau_s: 1.0,
            go_tau_s: 0.3,
            stop_speed_deg_s: 0.5,
        }
    }
}

/// The loads of one configuration, reduced to the knee and the slider (see [`CpmParams::loads`]).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Loads {
    /// The motor shaft is coupled to the slider (conditions 2-5).
    pub attached: bool,
    /// Device and specimen attached (conditions 4-5).
    pub device: bool,
    /// Gravity potential of the limb and links: V(θ) = `potential_nm` · sin(θ/2), J.
    pub potential_nm: f64,
    /// Inertia about the knee axis, reduced to θ: J(θ) = a − b·cos θ, kg·m².
    pub knee_inertia_a: f64,
    /// See `knee_inertia_a`.
    pub knee_inertia_b: f64,
    /// Mass moving with the slider (carriage, hanging mass), kg.
    pub slider_mass_kg: f64,
    /// Constant forward force on the slider (the hanging mass's weight), N.
    pub slider_force_n: f64,
}

impl CpmParams {
    /// Parses a scenario's `[plant_params]` table over the defaults and checks every range.
    pub fn from_table(table: &toml::Table) -> Result<Self, ParamError> {
        let p: CpmParams = crate::params::from_table(table)?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            "loading_condition",
            f64::from(self.loading_condition),
            1.0..=5.0,
            "1..=5 (002 section 4.1)",
        )?;
        check("load_scale", self.load_scale, 0.0..=3.0, "0..=3")?;
        check("noise_scale", self.noise_scale, 0.0..=10.0, "0..=10")?;
        check("knee0_deg", self.knee0_deg, 0.0..=120.0, "0..=120°")?;
        check("step_s", self.step_s, 1e-6..=5e-4, "1e-6..=5e-4 s")?;
        let positive: [(&'static str, f64, f64, &'static str); 22] = [
            (
                "kt_oz_in_per_a",
                self.kt_oz_in_per_a,
                100.0,
                "0 < x <= 100 oz·in/A",
            ),
            (
                "ke_v_per_krpm",
                self.ke_v_per_krpm,
                100.0,
                "0 < x <= 100 V/krpm",
            ),
            ("no_load_rpm", self.no_load_rpm, 1e5, "0 < x <= 1e5 rpm"),
            (
                "continuous_torque_oz_in",
                self.continuous_torque_oz_in,
                1e4,
                "0 < x <= 1e4 oz·in",
            ),
            (
                "peak_torque_oz_in",
                self.peak_torque_oz_in,
                1e4,
                "0 < x <= 1e4 oz·in",
            ),
            (
                "resistance_ohm",
                self.resistance_ohm,
                100.0,
                "0 < x <= 100 Ω",
            ),
            (
                "rotor_inertia_kgm2",
                self.rotor_inertia_kgm2,
                1.0,
                "0 < x <= 1 kg·m²",
            ),
            (
                "drive_gain_a_per_v",
                self.drive_gain_a_per_v,
                100.0,
                "0 < x <= 100 A/V",
            ),
            (
                "peak_current_a",
                self.peak_current_a,
                100.0,
                "0 < x <= 100 A",
            ),
            ("peak_time_s", self.peak_time_s, 3600.0, "0 < x <= 3600 s"),
            (
                "bus_voltage_v",
                self.bus_voltage_v,
                1000.0,
                "0 < x <= 1000 V",
            ),
            (
                "current_loop_tau_s",
                self.current_loop_tau_s,
                0.1,
                "0 < x <= 0.1 s",
            ),
            (
                "lead_in_per_rev",
                self.lead_in_per_rev,
                10.0,
                "0 < x <= 10 in/rev",
            ),
            (
                "coupler_stiffness_nm_per_rad",
                self.coupler_stiffness_nm_per_rad,
                1e4,
                "0 < x <= 1e4 N·m/rad",
            ),
            (
                "screw_inertia_kgm2",
                self.screw_inertia_kgm2,
                1.0,
                "0 < x <= 1 kg·m²",
            ),
            (
                "slider_mass_kg",
                self.slider_mass_kg,
                100.0,
                "0 < x <= 100 kg",
            ),
            (
                "segment_length_m",
                self.segment_length_m,
                2.0,
                "0 < x <= 2 m",
            ),
            (
                "pot_range_deg",
                self.pot_range_deg,
                3600.0,
                "0 < x <= 3600°",
            ),
            ("pot_supply_v", self.pot_supply_v, 100.0, "0 < x <= 100 V"),
            ("adc_span_v", self.adc_span_v, 100.0, "0 < x <= 100 V"),
            ("stop_tau_s", self.stop_tau_s, 100.0, "0 < x <= 100 s"),
            ("go_tau_s", self.go_tau_s, 100.0, "0 < x <= 100 s"),
        ];
        for (field, x, max, allowed) in positive {
            if !(x > 0.0 && x <= max) {
                return Err(ParamError::OutOfRange {
                    field,
                    value: x,
                    allowed,
                });
            }
        }
        check(
            "continuous_current_a",
            self.continuous_current_a,
            0.0..=self.peak_current_a,
            "0..=peak_current_a",
        )?;
        let nonneg: [(&'static str, f64, f64, &'static str); 21] = [
            (
                "motor_friction_oz_in",
                self.motor_friction_oz_in,
                100.0,
                "0..=100 oz·in",
            ),
            (
                "motor_viscous_oz_in_per_krpm",
                self.motor_viscous_oz_in_per_krpm,
                100.0,
                "0..=100 oz·in/krpm",
            ),
            (
                "coupler_damping_nms_per_rad",
                self.coupler_damping_nms_per_rad,
                1.0,
                "0..=1 N·m·s/rad",
            ),
            (
                "slider_friction_n",
                self.slider_friction_n,
                1e4,
                "0..=1e4 N",
            ),
            (
                "slider_viscous_n_per_m_s",
                self.slider_viscous_n_per_m_s,
                1e5,
                "0..=1e5 N·s/m",
            ),
            ("hanging_mass_kg", self.hanging_mass_kg, 20.0, "0..=20 kg"),
            (
                "specimen_weight_lb",
                self.specimen_weight_lb,
                100.0,
                "0..=100 lb",
            ),
            (
                "thigh_mass_fraction",
                self.thigh_mass_fraction,
                1.0,
                "0..=1",
            ),
            ("thigh_com_m", self.thigh_com_m, 2.0, "0..=2 m"),
            ("thigh_gyration_m", self.thigh_gyration_m, 2.0, "0..=2 m"),
            ("shank_com_m", self.shank_com_m, 2.0, "0..=2 m"),
            ("shank_gyration_m", self.shank_gyration_m, 2.0, "0..=2 m"),
            (
                "device_link_mass_kg",
                self.device_link_mass_kg,
                50.0,
                "0..=50 kg",
            ),
            (
                "limit_overtravel_in",
                self.limit_overtravel_in,
                2.0,
                "0..=2 in",
            ),
            (
                "hard_stop_overtravel_in",
                self.hard_stop_overtravel_in,
                2.0,
                "0..=2 in",
            ),
            ("pot_offset_deg", self.pot_offset_deg, 3600.0, "0..=3600°"),
            ("pot_accuracy_deg", self.pot_accuracy_deg, 90.0, "0..=90°"),
            ("pot_noise_sd_deg", self.pot_noise_sd_deg, 90.0, "0..=90°"),
            ("hum_amplitude_deg", self.hum_amplitude_deg, 90.0, "0..=90°"),
            ("stop_error_deg", self.stop_error_deg, 90.0, "0..=90°"),
            (
                "stop_speed_deg_s",
                self.stop_speed_deg_s,
                100.0,
                "0..=100 °/s",
            ),
        ];
        for (field, x, max, allowed) in nonneg {
            check(field, x, 0.0..=max, allowed)?;
        }
        check("hum_hz", self.hum_hz, 0.0..=10_000.0, "0..=10000 Hz")?;
        check(
            "encoder_counts_per_rev",
            f64::from(self.encoder_counts_per_rev),
            1.0..=1e7,
            "1..=1e7 counts",
        )?;
        check(
            "adc_bits",
            f64::from(self.adc_bits),
            1.0..=24.0,
            "1..=24 bits",
        )?;
        check(
            "shank_gyration_m",
            self.shank_gyration_m,
            self.shank_com_m..=2.0,
            "shank_com_m..=2 m (a radius of gyration about the knee is at least the COM distance)",
        )?;
        check(
            "thigh_gyration_m",
            self.thigh_gyration_m,
            self.thigh_com_m..=2.0,
            "thigh_com_m..=2 m (a radius of gyration about the hip is at least the COM distance)",
        )?;
        Ok(())
    }

    /// K_T in N·m/A.
    pub fn kt_nm_per_a(&self) -> f64 {
        self.kt_oz_in_per_a * NM_PER_OZ_IN
    }

    /// K_E in V·s/rad.
    pub fn ke_v_s_per_rad(&self) -> f64 {
        self.ke_v_per_krpm / (1000.0 * std::f64::consts::TAU / 60.0)
    }

    /// The winding's rated voltage, K_E × no-load speed, V (11.6 V for Table 3).
    pub fn rated_voltage_v(&self) -> f64 {
        self.ke_v_per_krpm * self.no_load_rpm / 1000.0
    }

    /// Slider travel per radian of screw, m.
    pub fn lead_m_per_rad(&self) -> f64 {
        self.lead_in_per_rev * M_PER_IN / std::f64::consts::TAU
    }

    /// The loads of the configured loading condition.
    pub fn loads(&self) -> Loads {
        let cond = self.loading_condition;
        let attached = cond >= 2;
        let device = cond >= 4;
        let hang = if cond == 3 {
            self.hanging_mass_kg * self.load_scale
        } else {
            0.0
        };
        let (potential_nm, a, b) = if device {
            let l = self.segment_length_m;
            let limb = self.specimen_weight_lb * KG_PER_LB * self.load_scale;
            let m_t = limb * self.thigh_mass_fraction;
            let m_s = limb - m_t;
            let m_d = self.device_link_mass_kg;
            let c_s = self.shank_com_m;
            // Heights: thigh COM c_t·sin(θ/2); shank COM (L − c_s)·sin(θ/2); links at L/2.
            let p = G * (m_t * self.thigh_com_m + m_s * (l - c_s) + m_d * l);
            // Kinetic energy on θ̇ (each link turns at θ̇/2; the shank's COM moves along
            // ((L + c)·cos α, (L − c)·sin α), α = θ/2, so its speed² is
            // (θ̇/2)²·(L² + c² − 2Lc·cos θ)).
            let j_t = m_t * self.thigh_gyration_m.powi(2) + m_d * l * l / 3.0;
            let j_s_com = m_s * (self.shank_gyration_m.powi(2) - c_s * c_s) + m_d * l * l / 12.0;
            let a =
                0.25 * (j_t + j_s_com + m_s * (l * l + c_s * c_s) + m_d * (l * l + l * l / 4.0));
            let b = 0.25 * (2.0 * l * c_s * m_s + l * l * m_d);
            (p, a, b)
        } else {
            (0.0, 0.0, 0.0)
        };
        Loads {
            attached,
            device,
            potential_nm,
            knee_inertia_a: a,
            knee_inertia_b: b,
            slider_mass_kg: if attached {
                self.slider_mass_kg + hang
            } else {
                0.0
            },
            slider_force_n: hang * G,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpm::linkage::Linkage;

    #[test]
    fn defaults_are_valid_and_give_table_3_in_si() {
        let p = CpmParams::default();
        p.validate().expect("defaults valid");
        assert!((p.kt_nm_per_a() - 0.026_27).abs() < 1e-5);
        assert!((p.ke_v_s_per_rad() - 0.026_26).abs() < 1e-5);
        // K_T and K_E are the same constant in SI for an ideal motor: Table 3 agrees to 0.1 %.
        assert!((p.kt_nm_per_a() / p.ke_v_s_per_rad() - 1.0).abs() < 2e-3);
        assert!((p.rated_voltage_v() - 11.63).abs() < 0.01);
        // R from the frame's motor constant: (3.72/4.45)².
        assert!((p.resistance_ohm - (3.72f64 / 4.45).powi(2)).abs() < 0.01);
    }

    /// Table 2's required max. motor torque (23.344 oz·in, Thompson 2008, for the 36.225 lb
    /// specimen) against the model's gravity load of the specimen alone at its worst angle (0°,
    /// where dθ/ds is largest); the device's links add to it.
    #[test]
    fn gravity_load_reproduces_table_2_max_motor_torque() {
        let worst = |p: &CpmParams| {
            let loads = p.loads();
            let l = Linkage::appendix_a();
            let mut worst: f64 = 0.0;
            let mut hint = 0;
            for k in 0..=1200 {
                let th = f64::from(k) * 0.1;
                let s = l.slider_in(th);
                let pt = l.eval(s, &mut hint);
                let knee_torque = 0.5 * loads.potential_nm * (th.to_radians() / 2.0).cos();
                let dth_dphi =
                    pt.deg_per_in.to_radians() * p.lead_in_per_rev / std::f64::consts::TAU;
                worst = worst.max(knee_torque * dth_dphi.abs());
            }
            worst / NM_PER_OZ_IN
        };
        let specimen = worst(&CpmParams {
            device_link_mass_kg: 0.0,
            ..CpmParams::default()
        });
        assert!(
            (specimen - 23.344).abs() / 23.344 < 0.05,
            "{specimen} oz·in"
        );
        let with_links = worst(&CpmParams::default());
        assert!(
            with_links > specimen && with_links < 30.0,
            "{with_links} oz·in"
        );
        // More than the 5 A continuous current can give (18.6 oz·in), less than the 10 A peak.
        let kt = CpmParams::default().kt_oz_in_per_a;
        assert!(with_links / kt > 5.0 && with_links / kt < 10.0);
    }

    /// Table 2's max. motor speed (953.15 rpm) is what 750 °/min needs where the linkage is
    /// slowest; the interpolated table gives it within 15 %.
    #[test]
    fn table_2_max_motor_speed_from_the_linkage() {
        let p = CpmParams::default();
        let l = Linkage::appendix_a();
        let mut hint = 0;
        let mut min_slope = f64::INFINITY;
        for k in 0..=1200 {
            let s = l.slider_in(f64::from(k) * 0.1);
            min_slope = min_slope.min(l.eval(s, &mut hint).deg_per_in.abs());
        }
        let rpm = 750.0 / min_slope / p.lead_in_per_rev;
        assert!((rpm - 953.15).abs() / 953.15 < 0.15, "{rpm} rpm");
    }

    #[test]
    fn table_errors_name_the_field_and_range() {
        let t: toml::Table = toml::from_str("loading_condition = 6").expect("toml");
        let e = CpmParams::from_table(&t).expect_err("6");
        assert!(
            e.to_string().contains("loading_condition") && e.to_string().contains("1..=5"),
            "{e}"
        );
        let t: toml::Table = toml::from_str("knee0_deg = nan").expect("toml");
        let e = CpmParams::from_table(&t).expect_err("nan");
        assert!(e.to_string().contains("knee0_deg"), "{e}");
        let t: toml::Table = toml::from_str("gear_ratio = 3").expect("toml");
        let e = CpmParams::from_table(&t).expect_err("unknown");
        assert!(e.to_string().contains("gear_ratio"), "{e}");
        let t: toml::Table = toml::from_str("continuous_current_a = 12.0").expect("toml");
        let e = CpmParams::from_table(&t).expect_err("over peak");
        assert!(e.to_string().contains("continuous_current_a"), "{e}");
    }

    #[test]
    fn conditions_attach_what_section_4_1_says() {
        let at = |c: u8| {
            CpmParams {
                loading_condition: c,
                ..CpmParams::default()
            }
            .loads()
        };
        assert!(!at(1).attached && at(1).slider_mass_kg == 0.0);
        assert!(at(2).attached && !at(2).device && at(2).slider_force_n == 0.0);
        assert!((at(3).slider_force_n - 2.0 * G).abs() < 1e-12);
        assert!(at(4).device && at(4) == at(5));
        assert!(at(5).potential_nm > 30.0);
    }
}
