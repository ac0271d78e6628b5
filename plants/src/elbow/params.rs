//! Parameters of the elbow plant, each with its source.
//!
//! Sources: **[000]** Schimoler 2008 (the thesis the plant reproduces; section numbers and
//! Appendix A/B). Values the thesis lacks come from the public models and tables collected in
//! `shared/notes/plant-parameters.md`: **[A26]** OpenSim Arm26 (`opensim-models`
//! `Models/Arm26/arm26.osim`, Holzbaur-derived); **[MoBL]** MoBL-ARMS (Saul et al. 2015, Comput
//! Methods Biomech Biomed Engin 18:1445; Holzbaur et al. 2005, Ann Biomed Eng 33:829). Design
//! values (no source found) are marked as such, with the reasoning, and are all scenario
//! parameters (`[plant_params]`).
//!
//! ## Coordinates and units
//!
//! - `fe` is the anatomical flexion angle: 0° = full extension, 90° = forearm horizontal with
//!   the humerus vertical, + = flexion. `ps` is the forearm rotation: −90° = full supination,
//!   0° = neutral, + = pronation. 000's controller code works in deviations from 90° flexion and
//!   from −90° (its Figure 41 caption); its errors are `measured − reference`, so the offsets
//!   cancel and the controllers here use anatomical angles throughout.
//! - Positioner positions are in inches, + = forward = paying cable out toward the arm (000
//!   Appendix A: a positive F/E error — arm flexed beyond its reference — sets the brachialis
//!   jog-forward bit to extend the arm, and a triceps load above its reference sets the triceps
//!   jog-forward bit to relieve it). Jog velocities are in the controller's user units per
//!   second, taken as inches per second (see `max_jog_velocity_in_s`). Loads are in lbf.
//!
//! ## Decisions where the thesis is silent or disagrees with itself
//!
//! - **Jog velocity unit.** 000 never states the ACR 8020's user-unit scaling (its PPU). We take
//!   one unit = one inch of ballscrew travel. Evidence: with the final controller's F/E gain
//!   `Kp = 0.04` (Appendix A) and the brachialis moment arm at 90° (2.25 cm [MoBL]), a velocity
//!   loop of 0.04 in/s per degree moves the joint at 2.6 °/s per degree of error — a first-order
//!   lag of 0.39 s, which is Table 5's average lag at P/S −90° (0.38 s). Millimetres would give
//!   0.015 s and motor revolutions would be far too fast.
//! - **`Jog Acc`/`Jog Dec` 3000** (Appendix A) are then 3000 in/s²: the drives reach any
//!   commanded jog speed within a few milliseconds, so the 70 ms delay and the loop period, not
//!   the acceleration limit, shape the response; the limit is kept for fidelity.
//! - **Series elasticity: a spring and the cable path** (000 section 3.1.3: the ballscrews are
//!   "connected to the arm through springs", no rate given). Each cable is two springs in
//!   series between its positioner and its insertion: the spring itself (`<m>_spring_lbf_per_in`)
//!   and the rest of the path — steel cable, load cell, tendon attachment
//!   (`<m>_stiffness_lbf_per_in`). Both carry the same tension (the load cell sits in series,
//!   000 section 3.1.4, and neither element has mass here), so the tension is
//!   `k_eff·max(δ, 0)` with `1/k_eff = 1/k_spring + 1/k_cable` and the spring stretches
//!   `T/k_spring` of the total `δ`; a slack cable leaves the spring at its free length. Two
//!   massless linear springs in series act as one: the split says which part is the spring (its
//!   rate is the thing a rig builder changes) and gives the spring's stretch as a probe; it adds
//!   no dynamics.
//!   - **Cable path** (all four): 400 lbf/in, design value, to be fitted by `hilbench fit`: a
//!     1/16 in 7×19 steel cable of about 1 m (metallic area ≈ 1.6e-3 in², rope modulus ≈ 11e6
//!     psi: `E·A/L` ≈ 430 lbf/in) with a miniature load cell (deflection of the order of 0.002
//!     in at full scale: > 10,000 lbf/in, negligible in series); the tendon's clamp or suture,
//!     which the thesis does not describe, can only make it softer. Allowed 10..=10000.
//!   - **Springs**, design values, to be fitted by `hilbench fit`. The loops that act
//!     through a cable fix the whole cable's rate (below); the spring is what remains after the
//!     cable path: `k_spring = 1 / (1/k_whole − 1/k_cable)`. A load loop with proportional gain
//!     `Kp` (in/s per lbf) sampled every `T` ≈ 0.0667 s with about one sample of command delay
//!     (70 ms) runs, per iteration, `F(n+1) = F(n) − a·(F(n−1) − F_ref)` with `a =
//!     k_eff·Kp·T`: `z² − z + a = 0`, stable for `a < 1`, well damped (|z|² = a) for `a ≈
//!     0.3-0.5`; 000 section 4.3.2 reports load loops that worked but tended to oscillate, so
//!     the rig's `a` lay below 1. `k_eff = k / (1 + k·r²/K_other)`, `k` the whole cable's rate,
//!     `K_other` the joint stiffness from the other cables (`Σ k·r²`, arms at 90° from the
//!     notes: biceps 4.58, brachialis 2.27, pronator teres 1.45, triceps 1.96 cm). Whole
//!     cables:
//!     - triceps (Kp 0.8, Appendix A `SV16`): 7.5 lbf/in → k·r² = 0.50 N·m/rad, `K_other` ≈
//!       21.6, `k_eff` ≈ 7.3 lbf/in, **a ≈ 0.39**;
//!     - biceps and pronator teres (Kp 0.3, `SV43`, `SV52`): 20 lbf/in → biceps k·r² = 7.35
//!       N·m/rad, `K_other` ≈ 14.7, `k_eff` ≈ 13 lbf/in, **a ≈ 0.27** (pronator teres ≈ 0.38);
//!     - brachialis: 150 lbf/in. Its load loop (branch 1, Kp 0.1, `SV25`): k·r² = 13.5
//!       N·m/rad, `K_other` ≈ 8.6, `k_eff` ≈ 58 lbf/in, **a ≈ 0.39**. Its displacement loop
//!       (branches 2 and 3) wants the brachialis to be the joint's stiffest spring: a
//!       positioner move turns the joint by the fraction `k·r²/Σ k·r²` (0.61 here) before the
//!       biceps and triceps load loops relax their cables, and `k·r²` must beat gravity's
//!       negative stiffness `m·g·d·|cos fe|` (1.9 N·m/rad at 135°) by a margin. Closed-loop
//!       evidence (hybrid controller, Table 5's −90° case, `tests/elbow_closed_loop.rs`, before
//!       the cable path was split off): with every cable at 10 lbf/in F/E error SD 26.6°;
//!       triceps 7.5 / small 20 / brachialis 40 → 15.4°; brachialis 100 → 3.2°; 150 → 2.9°;
//!       200 → 2.9°. Stiffer small cables (30) → 3.8°, softer (10) → worse, as their load
//!       loops slow down.
//!
//!     With the 400 lbf/in cable path the springs are **21** (biceps, pronator teres), **240**
//!     (brachialis) and **7.65 lbf/in** (triceps); whole cables 19.95, 150, 19.95, 7.5 lbf/in.
//!     Springs allowed 0.5..=1000.
//! - **P/S friction** (not in the seeds or the notes beyond [MoBL]'s viscous 0.1, a model
//!   tuning value): Coulomb `ps_coulomb_friction_nm` plus viscous `ps_damping_nms`. The
//!   Coulomb torque opposes the rotation while the forearm turns and holds it at rest while
//!   the net torque on it stays within the same value (break-away = Coulomb level; no Stribeck
//!   peak). Its sources on the rig: the articular surfaces (radial head on the capitellum and
//!   in the ulna's radial notch, the distal radioulnar joint), torque ≈ µ·N·r; the specimen's
//!   soft tissue; the potentiometer linkage of 000 Figure 2. Range: cartilage friction
//!   coefficients run from 0.002 to 0.3 or more (Ateshian 1998, J Tribol 120:241; lubricated
//!   cartilage 0.005-0.02, Charnley 1959), the radius is pressed into its joints by the biceps
//!   and pronator teres at 0.75 lbf up to their 25 lbf cells (3-111 N, 000 Appendix A and
//!   section 3.1.4), at a radius of ≈ 1.1 cm (the radial head's): 6e-5 to ≈ 0.37 N·m; allowed
//!   **0..=0.5 N·m** (the margin for soft tissue). Default **0.005 N·m**: design value at the
//!   middle values (µ ≈ 0.02, N ≈ 20 N), to be fitted by `hilbench fit`. 000 gives one
//!   constraint for the fit: Table 5's held P/S mean errors (−0.02° at −60°, 0.06° at −30°)
//!   under a P/S loop with almost no integral action (`SV35 = 0.008` lbf/deg per sample) mean
//!   the static P/S moment the small cables did not balance (gravity, passive tissue) was within
//!   the friction there. The viscous part keeps [MoBL]'s 0.1 N·m·s/rad (allowed 0..=10).
//!   Both act implicitly in the P/S velocity update (`I·(w' − w)/dt = τ − b·w' − T_c·s`, `s`
//!   the sign of `w'` or anything in [−1, 1] when `w' = 0`), so friction never reverses the
//!   motion, does no positive work, sticks exactly without chattering, and any damping is
//!   stable at any step. (F/E keeps its explicit viscous term.)
//! - **Why the P/S loop oscillates away from −90°** (issue 13; runs of `hilbench run
//!   scenarios/elbow/table5_ps_m60.toml` and `_m30`, 3 trials, and a reduced model of the P/S
//!   axis alone with F/E frozen). With the defaults the Appendix A P/S loop runs a limit cycle
//!   at 1.10 Hz, ±40° (SD 20-22°), from the first second, before F/E moves. It is not a
//!   transcription error: every P/S gain (`SV34`-`SV36`, `SV43`-`SV45`, `SV52`-`SV54`), the
//!   minimum loads, the velocity-form PID and every sign (`SV30 = SV29 − SV28`; `SV32 ≥ 0` to
//!   the biceps, a supinator; `SV41`/`SV50 < 0` winds the cable in) match Appendix A, and the
//!   same loop holds −90° within 0.22° SD; a wrong sign would run the forearm into a stop, not
//!   cycle about the reference (mean error −0.5°). It is a linear instability of a loop with
//!   almost no margin. Half-wave rectified, the P/S output drives one small cable's load loop
//!   (≈ −50° of lag at 1.1 Hz), through the 70 ms drive delay and half a 66.7 ms pass (≈
//!   −40°), onto a forearm that resists rotation with 1.6e-3 kg·m² and 0.1 N·m·s/rad only (an
//!   integrator, ≈ −95° at 1.1 Hz): inside ±80° it has no passive stiffness ([MoBL]'s
//!   ligaments, shifted, see `anatomy`), and the cables' springs are relaxed by their own load
//!   loops. At −60° the pronator teres holds gravity's 0.13 N·m (≈ 4.3 lbf),
//!   so the loop runs on its side, gain `Kp·r` = 0.4 lbf/deg × 0.77 cm. On the reduced model
//!   the equilibrium at −60° is unstable: a 0.5° kick grows to 98° peak to peak at 1.2 Hz. It
//!   is stable with 0.75 × the thesis's `Kp` (0.3), with ≤ 55 ms of delay, with ≥ 0.14
//!   N·m·s/rad of damping, or with no P/S gravity. At −90° the forearm rests on its supination
//!   stop (ligament stiffness ≈ 5 N·m/rad) and the biceps' arm is 0.13 cm, which is where 000
//!   tuned its gains (section 4.3.1). **Missing physics, not a bug:** the full model leaves the
//!   limit cycle (held P/S SD at −60° / −30°, 3 trials, defaults otherwise) with
//!   - Coulomb friction `ps_coulomb_friction_nm`: 0 → 22.1° / 21.3°; 0.02 → 20.6 / 10.9;
//!     0.05 → 18.2 / 1.9; 0.1 → 3.9 / 1.4; 0.15 → 0.12 / 0.34 (mean −1.15 / −0.55); ≥ 0.2 →
//!     0.05 / 0.05 (the joint no longer moves: it is held by friction alone);
//!   - viscous `ps_damping_nms`: 0.15 → 11.7° / 3.6°; 0.2 → 2.4 / 1.6; 0.3 → 2.3 / 1.5; 1.0 →
//!     2.1 / 1.3 (the remainder is mostly the start, not a cycle: the controller first relaxes
//!     the pronator teres to its 0.75 lbf minimum and the forearm sags by up to ≈ 6° under
//!     gravity until the P term has rebuilt the ≈ 4.3 lbf; at 1.0, SD 0.8° during the sine);
//!   - less P/S gravity (`ps_com_offset_m` 0: 1.0° / 1.6°), or less delay (35 ms: 2.4 / 1.6),
//!     for comparison.
//!
//!   So the cycle disappears for Coulomb ≥ ≈ 0.1 N·m (−60°; ≈ 0.05 at −30°) or viscous ≥ ≈ 0.2
//!   N·m·s/rad, both inside the physical bounds; 000's SDs of 0.49° and 0.16° lie between
//!   "cycling" and "stuck", in the 0.1-0.2 N·m range of Coulomb friction with the default
//!   gravity. Which of friction, damping and P/S gravity the specimen had is for `hilbench fit`
//!   (the defaults are not tuned to remove the cycle). `hilbench fit
//!   scenarios/elbow/elbow_000.fit.toml` (Appendix B Tables 3, 5 and 6; held out 4, 7 and 9)
//!   gives viscous damping 0.160 ± 0.007 N·m·s/rad and no break-away friction, with the
//!   loop's pass variation, a lighter specimen (0.51) and F/E damping: held P/S SD 1.24° /
//!   1.20° at −60° / −30°. Those values live in `scenarios/elbow/elbow_000.cal.toml`, which
//!   the Appendix B scenarios name; the defaults here stay the design values.
//! - **Gravity on P/S.** The radius and hand (half the forearm's mass, [MoBL]'s ≈ 2 cm offset
//!   from the P/S axis, low confidence) sit on top of the axis at neutral rotation with the
//!   forearm horizontal, so palm up (−90°) pronating lifts them and gravity *supinates*:
//!   potential `(m/2)·g·e·sin(fe)·cos(ps)`, moment `(m/2)·g·e·sin(fe)·sin(ps)` (≈ −0.15 N·m at
//!   fe 90°, ps −90°). The forearm therefore rests against its supination stop at −90°
//!   (`anatomy`): the start-up solver lets it settle there (≈ −90.9°) with biceps and pronator
//!   teres both at their minimum loads, which is why 000 holds −90° best (Table 5) and why its
//!   minimum loads can be 0.75 lbf.
//! - **Effective specimen mass.** 000 Figure 31's brachialis loads (~20 lbf flexing, ~10
//!   extending, ~15 mean at 90°) imply, statically, `forearm_mass_scale` ≈ 0.37 with the code's
//!   8 lbf triceps, or ≈ 0.12 with a 16 lbf triceps. Tables 3, 4 and 5 print identical columns
//!   for the 16 lbf triceps, the 0.75 lbf minimum loads and P/S −90°, so the baseline trial
//!   probably ran a 16 lbf triceps; a 0.12 scale (a 180 g forearm with hand) is not credible,
//!   so the rig's brachialis line of action probably had a larger arm than [MoBL]'s (which
//!   lowers the loads the same way). Decision: **scale 1.0** ([A26]'s forearm): the F/E
//!   tracking is insensitive to it (SD 2.9° at 1.0 and 0.4), while a lighter forearm presses
//!   less on the supination stop (P/S mean error +1.0° at 0.4). The plant's brachialis loads
//!   (≈ 27-43 lbf over the sine) are therefore about twice Figure 31's.
//! - **Damping.** Figure 31's flexion/extension difference (±5 lbf on the brachialis, ±0.5
//!   N·m) read as viscous resistance at the sine's peak speed gives ≈ 1 N·m·s/rad; in the closed
//!   loop 0.1 and 1.0 give F/E SD 2.9° and 3.0°. [MoBL]'s 0.1 is kept.
//! - **Inertial coupling** between the F/E and P/S axes (85° apart [MoBL]) and the dependence of
//!   the biceps flexion arm on forearm rotation are neglected: each muscle's path length is a sum
//!   of a function of `fe` and one of `ps`, so the cable forces derive from a potential and the
//!   passive system provably loses energy. The P/S arms of biceps and pronator teres are
//!   [MoBL]'s at 90° flexion, used at every F/E angle.
//! - **Limit switches** (000 section 3.1.5, Figure 4) are Hall sensors active only while the
//!   carriage's magnet is in line with them ("the sensor level goes low only at the limit"), so
//!   a carriage can run past one; a mechanical end stop `overtravel_in` beyond each switch stops
//!   it. Outputs read 1 at the limit (the inputs are electrically active-low, section 3.3.4).
//! - **Where the 70 ms delay sits** (000 section 4.4, Figures 44-45: software bit change to
//!   motion): on every command from the controller (velocities and direction bits). The PLC's
//!   jog kill acts on the drives' motion profiles without that delay, since the PLC and the
//!   profile generator run on the same ACR card (section 3.3.4, 1.5 ms scan).
//! - **Forearm segment values:** [A26] (1.53 kg, COM 0.181 m, 0.071 kg·m²) rather than [MoBL]
//!   (1.92 kg, 0.175 m, 0.082 kg·m²). With [A26] the static brachialis load at 90° against an
//!   8 lbf triceps is ≈ 30 lbf, nearer 000 Figure 31's 10-20 lbf than [MoBL]'s ≈ 37 lbf
//!   (cadaveric forearms are often lighter than the modelled adult). `forearm_mass_scale` varies
//!   it.

use crate::params::{check, ParamError};
use serde::Deserialize;

/// Elbow plant parameters. Every field is optional in a scenario's `[plant_params]`.
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ElbowParams {
    // --- Specimen ---------------------------------------------------------------------------
    /// Forearm + hand mass, kg. Default 1.53: [A26] (see the module docs for [MoBL]'s 1.92).
    pub forearm_mass_kg: f64,
    /// Distance of the forearm's centre of mass from the F/E axis, m. Default 0.181: [A26].
    pub forearm_com_m: f64,
    /// Forearm inertia about the F/E axis, kg·m². Default 0.071: [A26] (parallel-axis theorem
    /// about the joint axis, elbow 90°).
    pub fe_inertia_kgm2: f64,
    /// Inertia of the rotating part about the P/S axis, kg·m². Default 1.6e-3: [A26], the whole
    /// forearm about its long axis ([MoBL]'s radius + hand alone is 5.4e-4, low confidence); the
    /// specimen's potentiometer linkage (000 Figure 2) adds to it.
    pub ps_inertia_kgm2: f64,
    /// Scales mass, centre-of-mass moment and both inertias together (a lighter or heavier
    /// specimen). Default 1.0. Allowed 0.25..=4. `hilbench fit` searches 0.25..=1.5: 000
    /// Figure 31's brachialis loads imply an effective scale of 0.12-0.37 statically (module
    /// docs, "Effective specimen mass"; it also stands in for a longer brachialis arm than
    /// [MoBL]'s), and 1.5 × [A26] is 2.3 kg, Dempster's forearm + hand (0.022 × body mass, as
    /// Winter tabulates it; `shared/notes/plant-parameters.md`) of a 105 kg donor.
    pub forearm_mass_scale: f64,
    /// Gravitational acceleration, m/s². Default 9.81. The humerus is vertical, so gravity
    /// extends the forearm with a moment `m·g·d·sin(fe)`. 0 switches gravity off (tests).
    pub gravity_m_s2: f64,
    /// Offset of the rotating part's centre of mass from the P/S axis, m, with the radius +
    /// hand mass taken as half the forearm's; above the axis at neutral rotation, so gravity
    /// supinates a supinated forearm. Default 0.02: [MoBL] (low confidence; module docs).
    pub ps_com_offset_m: f64,
    /// Viscous damping of the F/E joint, N·m·s/rad. Default 0.10: [MoBL] (a model tuning value).
    /// `hilbench fit` searches 0.1..=2: 000 Figure 31's flexion/extension load difference reads
    /// as ≈ 1 (module docs, "Damping"); below [MoBL]'s 0.1 the hybrid controller's F/E loop
    /// runs the forearm away (at 0, Table 3's first trial passes the inclinometer's DBC range
    /// at 17.8 s).
    pub fe_damping_nms: f64,
    /// Viscous damping of the P/S joint, N·m·s/rad. Default 0.10: [MoBL] (a model tuning
    /// value; module docs, "P/S friction"). Allowed 0..=10. Acts implicitly with the Coulomb
    /// friction.
    pub ps_damping_nms: f64,
    /// Coulomb friction of the P/S joint, N·m: opposes the rotation while the forearm turns,
    /// and holds it at rest while the net torque stays within it (the break-away torque is the
    /// same). Default 0.005: design value, to be fitted by `hilbench fit` (µ ≈ 0.02 × ≈ 20 N ×
    /// the radial head's ≈ 1.1 cm; module docs, "P/S friction"). Allowed 0..=0.5.
    pub ps_coulomb_friction_nm: f64,
    /// Break-away (static) friction of the P/S joint, N·m: a joint at rest starts only when
    /// the net torque on it exceeds `max(ps_static_friction_nm, ps_coulomb_friction_nm)`, then
    /// slides against the Coulomb level (stick-slip). Default 0.005, the Coulomb default: no
    /// stick-slip. Articular cartilage's start-up friction exceeds its sliding friction and
    /// grows with the time the joint rests under load, from µ ≈ 0.01 to ≈ 0.2-0.3 after
    /// minutes (Forster & Fisher 1996, Proc Inst Mech Eng H 210:109), as the interstitial
    /// fluid pressure that carries the load seeps away; at the Coulomb level's loads and radius
    /// (module docs, "P/S friction") that is up to ≈ 0.37 N·m. Allowed **0..=0.5**, to be
    /// fitted by `hilbench fit`.
    pub ps_static_friction_nm: f64,
    /// Scales every passive end-range moment ([MoBL]'s ligament curves, see `anatomy`).
    /// Default 1.0. Allowed 0..=10.
    pub passive_stiffness_scale: f64,
    /// Scales every moment arm (F/E and P/S). Default 1.0. Allowed 0.25..=4.
    pub moment_arm_scale: f64,
    /// Initial F/E angle, deg. Default 90: 000 Appendix A holds the reference at horizontal
    /// flexion for the first 100 samples. Allowed 0..=140.
    pub fe0_deg: f64,
    /// Initial P/S angle, deg. Default −90 (full supination, 000 section 4.3.1's first case).
    /// Allowed −90..=90.
    pub ps0_deg: f64,
    /// An immovable obstacle in the arm's path (000 section 3.3.2): flexion cannot pass this
    /// angle, deg. Default none. Allowed `fe0_deg..=180`.
    pub obstacle_fe_deg: Option<f64>,

    // --- Cables (module docs, "Series elasticity") -------------------------------------
    /// Stiffness of the biceps cable path (steel cable, load cell, tendon attachment), in
    /// series with its spring, lbf/in. Default 400: design value, to be fitted by `hilbench
    /// fit` (a 1/16 in 7×19 cable of ≈ 1 m). Allowed 10..=10000.
    pub biceps_stiffness_lbf_per_in: f64,
    /// Stiffness of the brachialis cable path, lbf/in. Default 400: design value, as the
    /// biceps. Allowed 10..=10000.
    pub brachialis_stiffness_lbf_per_in: f64,
    /// Stiffness of the pronator teres cable path, lbf/in. Default 400: design value, as the
    /// biceps. Allowed 10..=10000.
    pub pronator_teres_stiffness_lbf_per_in: f64,
    /// Stiffness of the triceps cable path, lbf/in. Default 400: design value, as the biceps.
    /// Allowed 10..=10000.
    pub triceps_stiffness_lbf_per_in: f64,
    /// Rate of the spring between the biceps positioner and its cable (000 section 3.1.3),
    /// lbf/in. Default 21: design value, to be fitted by `hilbench fit`: with the cable path, a
    /// whole cable of 19.95 lbf/in for the biceps load loop (module docs). Allowed 0.5..=1000.
    pub biceps_spring_lbf_per_in: f64,
    /// Rate of the brachialis spring, lbf/in. Default 240: design value, to be fitted by
    /// `hilbench fit`: with the cable path, a whole cable of 150 lbf/in for the brachialis load
    /// and displacement loops (module docs). Allowed 0.5..=1000.
    pub brachialis_spring_lbf_per_in: f64,
    /// Rate of the pronator teres spring, lbf/in. Default 21: design value, as the biceps.
    /// Allowed 0.5..=1000.
    pub pronator_teres_spring_lbf_per_in: f64,
    /// Rate of the triceps spring, lbf/in. Default 7.65: design value, with the cable path a
    /// whole cable of 7.5 lbf/in for the triceps load loop (module docs). Allowed 0.5..=1000.
    /// `hilbench fit scenarios/elbow/fe_only_000.fit.toml` estimates 2.43 ± 0.41 from the
    /// F/E-only runs (Appendix B Tables 1-2, whose slow P-only triceps loop shows the spring in
    /// its load error; validated on held-out trials), in `fe_only_000.cal.toml`. The final
    /// controller's tables do not resolve it (Tables 3-9 keep their off counts at 2.43), so
    /// `elbow_000.cal.toml` runs the default.
    pub triceps_spring_lbf_per_in: f64,
    /// Whether the biceps cable is attached. Default true. 000 section 3.3.2's F/E-only tests
    /// use only brachialis and triceps (its Figure 5).
    pub biceps_attached: bool,
    /// Whether the pronator teres cable is attached. Default true.
    pub pronator_teres_attached: bool,
    /// Triceps tension at the start, lbf. Default 8: 000 Appendix A, the final controller's
    /// triceps reference `SV10 = 8`. The brachialis starts at the tension that balances gravity
    /// and the triceps; biceps and pronator teres start at `min_tension0_lbf`, one of them raised
    /// to balance the P/S axis.
    pub triceps_tension0_lbf: f64,
    /// Smaller of the biceps and pronator teres starting tensions, lbf. Default 0.75: 000
    /// Appendix A `SV37 = SV46 = 0.75`.
    pub min_tension0_lbf: f64,

    // --- Load cells (000 section 3.1.4: Transducer Techniques MDB, 25 and 50 lb) ------------
    /// Full scale of the biceps and pronator teres load cells, lbf. Default 25: 000 3.1.4.
    pub small_cell_fs_lbf: f64,
    /// Full scale of the brachialis and triceps load cells, lbf. Default 50: 000 3.1.4.
    pub large_cell_fs_lbf: f64,
    /// Load-cell noise SD as a fraction of full scale. Default 0.001 (0.025 lbf and 0.05 lbf):
    /// design value bounded by 000 Table 6, where the triceps load control's error SD is
    /// 0.05-0.06 lbf on the 50 lb cell (the SD of the error cannot be below the noise's).
    pub load_noise_frac_fs: f64,
    /// Load above which a cell is damaged, as a multiple of full scale. Default 1.5: 000 3.1.4
    /// ("about 150% of full scale before they are permanently damaged").
    pub damage_frac_fs: f64,

    // --- Angle sensors ----------------------------------------------------------------------
    /// Inclinometer (US Digital X3Q through an EDAC2, 000 section 3.1.4) noise SD, deg.
    /// Default 0.05: design value (no figure in 000); Table 5's held-angle SDs of 0.09° bound
    /// the sensor noise from above.
    pub inclinometer_noise_deg: f64,
    /// Inclinometer resolution, deg. Default 0.1: design value (a 3600-count-per-turn
    /// quadrature output). 0 = none.
    pub inclinometer_resolution_deg: f64,
    /// P/S potentiometer (Novotechnik P1401a on 5 V, 000 section 3.1.4) noise SD, deg.
    /// Default 0.05: design value, bounded by Table 5's 0.09° P/S error SD at −90°.
    pub pot_noise_deg: f64,
    /// Scales every sensor noise (load cells, inclinometer, potentiometer). Default 1.0.
    pub noise_scale: f64,

    // --- Positioners and PLC ----------------------------------------------------------------
    /// Command-to-motion delay, s. Default 0.070: 000 section 4.4, Figures 44-45.
    pub actuation_delay_s: f64,
    /// `Jog Acc`, in/s². Default 3000: 000 Appendix A (`Jog Acc X3000` … for all four axes).
    pub jog_acc_in_s2: f64,
    /// `Jog Dec`, in/s². Default 3000: 000 Appendix A.
    pub jog_dec_in_s2: f64,
    /// Fastest jog the drives follow, in/s. Default 10: design value (a BE-series servo on a
    /// 5 mm-lead ballscrew at 3000 rpm is ≈ 10 in/s); faster commands are clamped.
    pub max_jog_velocity_in_s: f64,
    /// Distance between each positioner's two limit switches, in. Default 8: design value (the
    /// thesis gives no stroke; F/E over 45°-135° needs ≈ 1.4 in of brachialis cable plus the
    /// spring's stretch). Allowed 0.5..=48.
    pub travel_in: f64,
    /// Each positioner's position at the start, in from its back switch. Default `None` =
    /// mid-travel. Setting it near 0 or `travel_in` poses a limit-switch perturbation.
    pub positioner0_in: Option<f64>,
    /// Width of the band in which a Hall limit switch is active, in. Default 0.05: design value.
    pub limit_band_in: f64,
    /// Distance from each switch to the positioner's mechanical end stop, in. Default 0.25:
    /// design value.
    pub overtravel_in: f64,
    /// PLC scan period, s. Default 0.0015: 000 section 3.3.4 ("the PLC is scanned every 1.5
    /// ms").
    pub plc_scan_s: f64,

    /// Physics step, s. Default 1e-4 (10 kHz). The stiffest mode (P/S end-range stiffening on
    /// the P/S inertia) has a period of ≈ 25 ms, so this is accuracy, not stability.
    pub step_s: f64,
}

impl Default for ElbowParams {
    fn default() -> Self {
        ElbowParams {
            forearm_mass_kg: 1.53,
            forearm_com_m: 0.181,
            fe_inertia_kgm2: 0.071,
            ps_inertia_kgm2: 1.6e-3,
            forearm_mass_scale: 1.0,
            gravity_m_s2: 9.81,
            ps_com_offset_m: 0.02,
            fe_damping_nms: 0.10,
            ps_damping_nms: 0.10,
            ps_coulomb_friction_nm: 0.005,
            ps_static_friction_nm: 0.005,
            passive_stiffness_scale: 1.0,
            moment_arm_scale: 1.0,
            fe0_deg: 90.0,
            ps0_deg: -90.0,
            obstacle_fe_deg: None,
            biceps_stiffness_lbf_per_in: 400.0,
            brachialis_stiffness_lbf_per_in: 400.0,
            pronator_teres_stiffness_lbf_per_in: 400.0,
            triceps_stiffness_lbf_per_in: 400.0,
            biceps_spring_lbf_per_in: 21.0,
            brachialis_spring_lbf_per_in: 240.0,
            pronator_teres_spring_lbf_per_in: 21.0,
            triceps_spring_lbf_per_in: 7.65,
            biceps_attached: true,
            pronator_teres_attached: true,
            triceps_tension0_lbf: 8.0,
            min_tension0_lbf: 0.75,
            small_cell_fs_lbf: 25.0,
            large_cell_fs_lbf: 50.0,
            load_noise_frac_fs: 0.001,
            damage_frac_fs: 1.5,
            inclinometer_noise_deg: 0.05,
            inclinometer_resolution_deg: 0.1,
            pot_noise_deg: 0.05,
            noise_scale: 1.0,
            actuation_delay_s: 0.070,
            jog_acc_in_s2: 3000.0,
            jog_dec_in_s2: 3000.0,
            max_jog_velocity_in_s: 10.0,
            travel_in: 8.0,
            positioner0_in: None,
            limit_band_in: 0.05,
            overtravel_in: 0.25,
            plc_scan_s: 0.0015,
            step_s: 1e-4,
        }
    }
}

impl ElbowParams {
    /// Stiffness of each cable path without its spring, in axis order (biceps, brachialis,
    /// pronator teres, triceps), lbf/in.
    pub fn cable_stiffness_lbf_per_in(&self) -> [f64; 4] {
        [
            self.biceps_stiffness_lbf_per_in,
            self.brachialis_stiffness_lbf_per_in,
            self.pronator_teres_stiffness_lbf_per_in,
            self.triceps_stiffness_lbf_per_in,
        ]
    }

    /// Each cable's spring rate, in axis order, lbf/in.
    pub fn spring_lbf_per_in(&self) -> [f64; 4] {
        [
            self.biceps_spring_lbf_per_in,
            self.brachialis_spring_lbf_per_in,
            self.pronator_teres_spring_lbf_per_in,
            self.triceps_spring_lbf_per_in,
        ]
    }

    /// Series stiffness of each whole cable (spring and cable path in series), in axis order,
    /// lbf/in: `1 / (1/k_spring + 1/k_cable)`.
    pub fn stiffness_lbf_per_in(&self) -> [f64; 4] {
        let (c, s) = (self.cable_stiffness_lbf_per_in(), self.spring_lbf_per_in());
        std::array::from_fn(|m| series(s[m], c[m]))
    }

    /// Parses a scenario's `[plant_params]` table over the defaults and checks every range.
    pub fn from_table(table: &toml::Table) -> Result<Self, ParamError> {
        let p: ElbowParams = crate::params::from_table(table)?;
        p.validate()?;
        Ok(p)
    }

    /// The starting positioner position, in.
    pub fn positioner0(&self) -> f64 {
        self.positioner0_in.unwrap_or(self.travel_in / 2.0)
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive: [(
            &'static str,
            f64,
            std::ops::RangeInclusive<f64>,
            &'static str,
        ); 8] = [
            (
                "forearm_mass_kg",
                self.forearm_mass_kg,
                0.1..=10.0,
                "0.1..=10 kg",
            ),
            (
                "forearm_com_m",
                self.forearm_com_m,
                0.01..=0.5,
                "0.01..=0.5 m",
            ),
            (
                "fe_inertia_kgm2",
                self.fe_inertia_kgm2,
                1e-3..=1.0,
                "1e-3..=1 kg·m²",
            ),
            (
                "ps_inertia_kgm2",
                self.ps_inertia_kgm2,
                1e-5..=0.1,
                "1e-5..=0.1 kg·m²",
            ),
            (
                "forearm_mass_scale",
                self.forearm_mass_scale,
                0.25..=4.0,
                "0.25..=4",
            ),
            ("gravity_m_s2", self.gravity_m_s2, 0.0..=20.0, "0..=20 m/s²"),
            (
                "ps_com_offset_m",
                self.ps_com_offset_m,
                0.0..=0.05,
                "0..=0.05 m",
            ),
            (
                "fe_damping_nms",
                self.fe_damping_nms,
                0.0..=10.0,
                "0..=10 N·m·s/rad",
            ),
        ];
        for (f, x, r, a) in positive {
            check(f, x, r, a)?;
        }
        check(
            "ps_damping_nms",
            self.ps_damping_nms,
            0.0..=10.0,
            "0..=10 N·m·s/rad",
        )?;
        check(
            "ps_coulomb_friction_nm",
            self.ps_coulomb_friction_nm,
            0.0..=0.5,
            "0..=0.5 N·m",
        )?;
        check(
            "ps_static_friction_nm",
            self.ps_static_friction_nm,
            0.0..=0.5,
            "0..=0.5 N·m",
        )?;
        check(
            "passive_stiffness_scale",
            self.passive_stiffness_scale,
            0.0..=10.0,
            "0..=10",
        )?;
        check(
            "moment_arm_scale",
            self.moment_arm_scale,
            0.25..=4.0,
            "0.25..=4",
        )?;
        check("fe0_deg", self.fe0_deg, 0.0..=140.0, "0..=140°")?;
        check("ps0_deg", self.ps0_deg, -90.0..=90.0, "-90..=90°")?;
        if let Some(o) = self.obstacle_fe_deg {
            check("obstacle_fe_deg", o, self.fe0_deg..=180.0, "fe0_deg..=180°")?;
        }
        for (f, v) in [
            (
                "biceps_stiffness_lbf_per_in",
                self.biceps_stiffness_lbf_per_in,
            ),
            (
                "brachialis_stiffness_lbf_per_in",
                self.brachialis_stiffness_lbf_per_in,
            ),
            (
                "pronator_teres_stiffness_lbf_per_in",
                self.pronator_teres_stiffness_lbf_per_in,
            ),
            (
                "triceps_stiffness_lbf_per_in",
                self.triceps_stiffness_lbf_per_in,
            ),
        ] {
            check(f, v, 10.0..=10_000.0, "10..=10000 lbf/in")?;
        }
        for (f, v) in [
            ("biceps_spring_lbf_per_in", self.biceps_spring_lbf_per_in),
            (
                "brachialis_spring_lbf_per_in",
                self.brachialis_spring_lbf_per_in,
            ),
            (
                "pronator_teres_spring_lbf_per_in",
                self.pronator_teres_spring_lbf_per_in,
            ),
            ("triceps_spring_lbf_per_in", self.triceps_spring_lbf_per_in),
        ] {
            check(f, v, 0.5..=1000.0, "0.5..=1000 lbf/in")?;
        }
        check(
            "triceps_tension0_lbf",
            self.triceps_tension0_lbf,
            0.0..=50.0,
            "0..=50 lbf",
        )?;
        check(
            "min_tension0_lbf",
            self.min_tension0_lbf,
            0.0..=25.0,
            "0..=25 lbf",
        )?;
        check(
            "small_cell_fs_lbf",
            self.small_cell_fs_lbf,
            1.0..=1000.0,
            "1..=1000 lbf",
        )?;
        check(
            "large_cell_fs_lbf",
            self.large_cell_fs_lbf,
            1.0..=1000.0,
            "1..=1000 lbf",
        )?;
        check(
            "load_noise_frac_fs",
            self.load_noise_frac_fs,
            0.0..=0.1,
            "0..=0.1",
        )?;
        check("damage_frac_fs", self.damage_frac_fs, 1.0..=10.0, "1..=10")?;
        check(
            "inclinometer_noise_deg",
            self.inclinometer_noise_deg,
            0.0..=10.0,
            "0..=10°",
        )?;
        check(
            "inclinometer_resolution_deg",
            self.inclinometer_resolution_deg,
            0.0..=5.0,
            "0..=5°",
        )?;
        check("pot_noise_deg", self.pot_noise_deg, 0.0..=10.0, "0..=10°")?;
        check("noise_scale", self.noise_scale, 0.0..=100.0, "0..=100")?;
        check(
            "actuation_delay_s",
            self.actuation_delay_s,
            0.0..=2.0,
            "0..=2 s",
        )?;
        check(
            "jog_acc_in_s2",
            self.jog_acc_in_s2,
            1.0..=1e6,
            "1..=1e6 in/s²",
        )?;
        check(
            "jog_dec_in_s2",
            self.jog_dec_in_s2,
            1.0..=1e6,
            "1..=1e6 in/s²",
        )?;
        check(
            "max_jog_velocity_in_s",
            self.max_jog_velocity_in_s,
            0.01..=100.0,
            "0.01..=100 in/s",
        )?;
        check("travel_in", self.travel_in, 0.5..=48.0, "0.5..=48 in")?;
        check(
            "limit_band_in",
            self.limit_band_in,
            1e-4..=1.0,
            "1e-4..=1 in",
        )?;
        check("overtravel_in", self.overtravel_in, 0.0..=5.0, "0..=5 in")?;
        if let Some(p) = self.positioner0_in {
            check("positioner0_in", p, 0.0..=self.travel_in, "0..=travel_in")?;
        }
        check("plc_scan_s", self.plc_scan_s, 1e-4..=0.1, "1e-4..=0.1 s")?;
        check("step_s", self.step_s, 1e-6..=1e-3, "1e-6..=1e-3 s")?;
        Ok(())
    }
}

/// Two springs in series, same units in and out.
pub fn series(a: f64, b: f64) -> f64 {
    a * b / (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ElbowParams::default().validate().expect("defaults valid");
        assert_eq!(ElbowParams::default().positioner0(), 4.0);
    }

    #[test]
    fn table_errors_name_the_field_and_range() {
        let t: toml::Table = toml::from_str("travel_in = 0.1").expect("toml");
        let e = ElbowParams::from_table(&t).expect_err("short travel");
        assert!(
            e.to_string().contains("travel_in") && e.to_string().contains("0.5..=48"),
            "{e}"
        );
        let t: toml::Table = toml::from_str("fe0_deg = nan").expect("toml");
        let e = ElbowParams::from_table(&t).expect_err("nan");
        assert!(e.to_string().contains("fe0_deg"), "{e}");
        let t: toml::Table = toml::from_str("wrist_mass = 3").expect("toml");
        let e = ElbowParams::from_table(&t).expect_err("unknown");
        assert!(e.to_string().contains("wrist_mass"), "{e}");
        let t: toml::Table =
            toml::from_str("fe0_deg = 100.0\nobstacle_fe_deg = 95.0").expect("toml");
        let e = ElbowParams::from_table(&t).expect_err("obstacle behind the start");
        assert!(e.to_string().contains("obstacle_fe_deg"), "{e}");
        let t: toml::Table =
            toml::from_str("actuation_delay_s = 0.1\nobstacle_fe_deg = 120.0").expect("toml");
        let p = ElbowParams::from_table(&t).expect("valid");
        assert_eq!(p.obstacle_fe_deg, Some(120.0));
        assert_eq!(p.actuation_delay_s, 0.1);
    }
}
