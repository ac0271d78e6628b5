//! `hilbench fit`: parameters recovered from recordings made with known values and noise; a
//! parameter without effect is flagged; bad fit files get errors that name the file and field.

use hilbench_cli::compose::compose;
use hilbench_cli::fit;
use hilbench_cli::fit::data::Recording;
use hilbench_cli::fit::spec::FitSpec;
use hilbench_core::scenario::Scenario;
use hilbench_core::SimTime;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scratch directory holding a copy of the scenario (and what it names) plus the test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbench-fit-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Deterministic N(0, sd) noise (xorshift64* and Box–Muller), so the test needs no RNG crate.
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self, sd: f64) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        sd * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// Records `plant_params` of `scenario` driven open loop by `commands(t)` (input name, value),
/// sampled every `dt_s` for `duration_s`, with `noise_sd` added to each measured probe.
fn record(
    scenario: &Path,
    params: &[(&str, f64)],
    commands: &dyn Fn(f64) -> Vec<(&'static str, f64)>,
    measured: &[(&str, f64)],
    dt_s: f64,
    duration_s: f64,
) -> Recording {
    let mut sc = Scenario::load(scenario).expect("scenario");
    for (k, v) in params {
        sc.plant_params.insert((*k).into(), toml::Value::Float(*v));
    }
    // Seeded as the fit seeds its replay (the scenario's seed): the plant's own random draws
    // (the PWM frame's phase, say) are then the same, and only the added noise differs.
    let seed = sc.seed;
    let composed = compose(sc).expect("compose");
    let mut plant = composed.plant(0, seed).expect("plant");
    let names: Vec<&str> = commands(0.0).iter().map(|(n, _)| *n).collect();
    let inputs: Vec<usize> = names
        .iter()
        .map(|n| {
            plant
                .inputs()
                .iter()
                .position(|s| s.name == *n)
                .expect("input")
        })
        .collect();
    let probes: Vec<usize> = measured
        .iter()
        .map(|(n, _)| {
            plant
                .probes()
                .iter()
                .position(|s| s.name == *n)
                .expect("probe")
        })
        .collect();
    let mut columns: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    columns.extend(measured.iter().map(|(n, _)| n.to_string()));
    let mut values = vec![Vec::new(); columns.len()];
    let mut t_s = Vec::new();
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
    let dt = plant.step_period();
    let mut next = dt;
    let rows = (duration_s / dt_s).round() as usize;
    for row in 0..rows {
        let t = row as f64 * dt_s;
        let now = SimTime::from_secs_f64(t).expect("time");
        while next <= now {
            plant.step(next);
            next += dt;
        }
        t_s.push(t);
        for (k, p) in probes.iter().enumerate() {
            values[names.len() + k].push(plant.probe(*p) + noise.normal(measured[k].1));
        }
        for (k, (_, v)) in commands(t).into_iter().enumerate() {
            values[k].push(v);
            plant.command(now, inputs[k], v);
        }
    }
    Recording {
        columns,
        t_s,
        values,
    }
}

/// Writes the recording and a fit file beside it; returns the fit file's path.
fn write_fit(dir: &Path, scenario: &Path, rec: &Recording, free: &str) -> PathBuf {
    std::fs::write(dir.join("rec.csv"), rec.to_csv()).expect("write recording");
    let fit = format!(
        "[fit]\nscenario = {sc:?}\noutput = \"cal.toml\"\nmax_evaluations = 150\n\n[fit.free]\n{free}\n\n\
         [[fit.data]]\nfile = \"rec.csv\"\n",
        sc = scenario.display().to_string()
    );
    let path = dir.join("fit.toml");
    std::fs::write(&path, fit).expect("write fit");
    path
}

fn fitted(spec: &FitSpec, report: &fit::FitReport, name: &str) -> f64 {
    let i = spec
        .free
        .iter()
        .position(|f| f.name == name)
        .expect("parameter");
    report.values[i]
}

/// The servo's commands: small (proportional) and large (saturating) pulses either side of the
/// null, so that both the speed and the amplifier's band show.
fn servo_commands(t: f64) -> Vec<(&'static str, f64)> {
    const NULL: f64 = -7.2;
    let pattern = [
        (0.4, 3.0),
        (0.4, -3.0),
        (0.06, 40.0),
        (0.06, -40.0),
        (0.4, 6.0),
        (0.4, -6.0),
        (0.06, 60.0),
        (0.06, -60.0),
    ];
    let period: f64 = pattern.iter().map(|p| p.0).sum();
    let mut x = t % period;
    for (d, v) in pattern {
        if x < d {
            return vec![("servo_write", NULL + v)];
        }
        x -= d;
    }
    vec![("servo_write", NULL)]
}

#[test]
fn the_servo_s_speed_and_amplifier_band_are_recovered_from_a_noisy_recording() {
    let dir = scratch("servo");
    let scenario = repo().join("scenarios/servo/step_datasheet.toml");
    let mut sc_text = std::fs::read_to_string(&scenario).expect("scenario");
    // Start mid-travel so the excitation never reaches an end stop.
    sc_text.push_str("\n[plant_params]\ninitial_angle_deg = 140.0\n");
    let scenario = dir.join("servo.toml");
    std::fs::write(&scenario, sc_text).expect("write");
    std::fs::create_dir_all(dir.join("data")).expect("data dir");
    std::fs::copy(
        repo().join("scenarios/servo/data/003_table8.csv"),
        dir.join("data/003_table8.csv"),
    )
    .expect("copy compare file");
    let truth = [("speed_factor", 2.7), ("full_drive_us", 180.0)];
    let rec = record(
        &scenario,
        &truth,
        &servo_commands,
        &[("shaft_angle_deg", 0.3)],
        0.005,
        4.0,
    );
    let path = write_fit(
        &dir,
        &scenario,
        &rec,
        "speed_factor = { min = 1.0, max = 6.0, start = 1.5 }\n\
         full_drive_us = { min = 10.0, max = 900.0, start = 400.0 }\n\
         spike_probability = [0.0, 0.1]",
    );
    let spec = FitSpec::load(&path).expect("fit file");
    let report = fit::fit(&spec, 2, &mut |_, _| {}).expect("fit");
    let speed = fitted(&spec, &report, "speed_factor");
    let band = fitted(&spec, &report, "full_drive_us");
    // Tolerance: 3 % of the true values, against 0.3 deg of sensor noise on 1600 samples.
    assert!((speed / 2.7 - 1.0).abs() < 0.03, "speed_factor {speed}");
    assert!((band / 180.0 - 1.0).abs() < 0.03, "full_drive_us {band}");
    // What is left is the sensor noise: NRMSE within 10 % of noise SD / signal SD.
    let fit::objective::Outcome::Recording(chs) = &report.fit[0].after else {
        panic!("a recording")
    };
    let m = &chs[0].measured;
    let mean = m.iter().sum::<f64>() / m.len() as f64;
    let sd = (m.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / m.len() as f64).sqrt();
    assert!(
        chs[0].nrmse() < 1.1 * 0.3 / sd,
        "NRMSE {} against noise {}",
        chs[0].nrmse(),
        0.3 / sd
    );
    // Spikes reach only the ADC, never the shaft the recording measured: no effect, flagged.
    let warnings = report.warnings(&spec);
    assert!(
        warnings
            .iter()
            .any(|(n, w)| n == "spike_probability" && w.contains("not identifiable")),
        "{warnings:?}"
    );
    // Speed and band trade off (both set the slope of the proportional region), which the
    // fit may say; but each is determined.
    assert!(
        !warnings
            .iter()
            .any(|(n, w)| n == "speed_factor" && !w.starts_with("correlated")),
        "{warnings:?}"
    );
    // The same fit file gives the same fit, bit for bit, whatever the number of threads.
    let again = fit::fit(&spec, 1, &mut |_, _| {}).expect("fit again");
    assert_eq!(
        report
            .values
            .iter()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>(),
        again.values.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_cpm_s_drive_gain_and_load_are_recovered_from_a_noisy_recording() {
    let dir = scratch("cpm");
    // The tuned scenario with its first case under loading condition 5 (the whole specimen, so
    // the load matters): the recording and the fit both use case 0's plant.
    let text = std::fs::read_to_string(repo().join("scenarios/cpm/tuned_750.toml"))
        .expect("scenario")
        .replacen(
            "plant = { loading_condition = 1 }",
            "plant = { loading_condition = 5 }",
            1,
        );
    let scenario = dir.join("cpm.toml");
    std::fs::write(&scenario, text).expect("write");
    // The drive enabled and the command voltage stepped up and down around the load's hold.
    let commands = |t: f64| -> Vec<(&'static str, f64)> {
        let v = match ((t / 0.5) as usize) % 4 {
            0 => 2.0,
            1 => -3.0,
            2 => 3.0,
            _ => -2.5,
        };
        vec![("drive_enable", 1.0), ("drive_command_v", v)]
    };
    let truth = [("drive_gain_a_per_v", 0.8), ("load_scale", 1.4)];
    let rec = record(
        &scenario,
        &truth,
        &commands,
        &[("knee_deg", 0.05), ("motor_speed_rpm", 5.0)],
        0.002,
        2.0,
    );
    let path = write_fit(
        &dir,
        &scenario,
        &rec,
        "drive_gain_a_per_v = { min = 0.2, max = 2.0, start = 1.0 }\n\
         load_scale = { min = 0.5, max = 2.5, start = 1.0 }",
    );
    let spec = FitSpec::load(&path).expect("fit file");
    let report = fit::fit(&spec, 2, &mut |_, _| {}).expect("fit");
    let gain = fitted(&spec, &report, "drive_gain_a_per_v");
    let load = fitted(&spec, &report, "load_scale");
    // Tolerance: 3 % for the drive's gain; 6 % for the load, which the data determine less well
    // (while the leg stands still, friction and load trade off).
    assert!((gain / 0.8 - 1.0).abs() < 0.03, "drive_gain_a_per_v {gain}");
    assert!((load / 1.4 - 1.0).abs() < 0.06, "load_scale {load}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn load_err(dir: &Path, text: &str) -> String {
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).expect("write");
    FitSpec::load(&path)
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn bad_fit_files_name_the_file_and_field() {
    let dir = scratch("bad");
    let sc = repo()
        .join("scenarios/servo/step_datasheet.toml")
        .display()
        .to_string();
    let table = repo()
        .join("scenarios/servo/data/003_table8_i05.csv")
        .display()
        .to_string();
    let head = format!("[fit]\nscenario = {sc:?}\noutput = \"c.toml\"\n");
    let data = format!("\n[[fit.data]]\nfile = {table:?}\n");
    // A parameter the plant does not have.
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\ngear_ratio = [1, 3]\n{data}"),
    );
    assert!(
        e.contains("bad.toml") && e.contains("fit.free") && e.contains("gear_ratio"),
        "{e}"
    );
    // Empty bounds, and NaN.
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = [3, 1]\n{data}"),
    );
    assert!(
        e.contains("fit.free.speed_factor") && e.contains("min < max"),
        "{e}"
    );
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = [nan, 2]\n{data}"),
    );
    assert!(e.contains("fit.free.speed_factor"), "{e}");
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = {{ min = 1, max = 2, start = 5 }}\n{data}"),
    );
    assert!(e.contains("fit.free.speed_factor.start"), "{e}");
    // A parameter outside the plant's own range, as a bound.
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = [1, 50]\n{data}"),
    );
    assert!(e.contains("speed_factor"), "{e}");
    // A recording without the plant's channels.
    std::fs::write(dir.join("rec.csv"), "t_s,volts\n0,1\n0.1,2\n").expect("write");
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = [1, 2]\n[[fit.data]]\nfile = \"rec.csv\"\n"),
    );
    assert!(
        e.contains("rec.csv")
            && e.contains("fit.data[0].file")
            && e.contains("`volts`")
            && e.contains("servo_write"),
        "{e}"
    );
    std::fs::write(dir.join("rec2.csv"), "t_s,servo_write\n0,1\n0.1,2\n").expect("write");
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = [1, 2]\n[[fit.data]]\nfile = \"rec2.csv\"\n"),
    );
    assert!(e.contains("measured column"), "{e}");
    // A missing data file, and no data at all.
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = [1, 2]\n[[fit.data]]\nfile = \"nope.csv\"\n"),
    );
    assert!(
        e.contains("nope.csv") && e.contains("fit.data[0].file"),
        "{e}"
    );
    let e = load_err(&dir, &format!("{head}[fit.free]\n{data}"));
    assert!(e.contains("fit.free"), "{e}");
    // A table naming a metric the run does not grade: found at the first simulation.
    std::fs::write(
        dir.join("t.csv"),
        "kp,ki,metric,mean,sd\n2,0.5,rise_time_s,0.05,0.004\n2,0.5,rise_tme_s,0.05,0.004\n",
    )
    .expect("write");
    let path = dir.join("typo.toml");
    std::fs::write(
        &path,
        format!("{head}max_evaluations = 10\n[fit.free]\nspeed_factor = [1, 2]\n[[fit.data]]\nfile = \"t.csv\"\n"),
    )
    .expect("write");
    let spec = FitSpec::load(&path).expect("loads");
    let e = fit::fit(&spec, 1, &mut |_, _| {}).expect_err("unknown metric");
    assert!(
        e.contains("t.csv") && e.contains("`rise_tme_s`") && e.contains("rise_time_s"),
        "{e}"
    );
    // A table whose rows match no case of the scenario.
    std::fs::write(
        dir.join("u.csv"),
        "kp,ki,metric,mean,sd\n9,9,rise_time_s,0.05,0.004\n",
    )
    .expect("write");
    let e = load_err(
        &dir,
        &format!("{head}[fit.free]\nspeed_factor = [1, 2]\n[[fit.data]]\nfile = \"u.csv\"\n"),
    );
    assert!(e.contains("u.csv") && e.contains("kp=9"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_shipped_servo_calibration_is_what_its_fit_file_gives() {
    // The calibration committed beside the servo scenarios must come from its fit file as it
    // stands: re-running the fit reproduces every fitted value.
    let spec = FitSpec::load(&repo().join("scenarios/servo/servo_003.fit.toml")).expect("fit file");
    let report = fit::fit(&spec, 2, &mut |_, _| {}).expect("fit");
    let shipped: toml::Table = toml::from_str(
        &std::fs::read_to_string(repo().join("scenarios/servo/servo_003.cal.toml"))
            .expect("calibration"),
    )
    .expect("toml");
    let params = shipped["plant_params"].as_table().expect("plant_params");
    for (f, x) in spec.free.iter().zip(&report.values) {
        let v = params[&f.name].as_float().expect("a float");
        assert_eq!(
            v.to_bits(),
            x.to_bits(),
            "{}: shipped {v}, fit gives {x}",
            f.name
        );
    }
    // The fit improves on the datasheet on the data it saw and on the step data it did not.
    let (b, a) = report.fit_cost();
    assert!(a < b, "fit cost {b} -> {a}");
    let held = &report.validate[0];
    assert!(held.after.cost() < held.before.cost());
}

#[test]
fn the_elbow_s_forearm_mass_and_a_cable_spring_are_recovered_from_a_noisy_recording() {
    let dir = scratch("elbow");
    let scenario = repo().join("scenarios/elbow/table5_ps_m90.toml");
    // The brachialis positioner pulls in and pays out at 0.2 in/s, 1.5 s each way, twice: the
    // forearm flexes against the triceps' preload and the brachialis load follows its spring.
    let commands = |t: f64| -> Vec<(&'static str, f64)> {
        let phase = ((t / 1.5) as usize) % 2;
        let moving = t >= 0.5;
        vec![
            ("jog_velocity_brachialis", if moving { 0.2 } else { 0.0 }),
            (
                "jog_back_brachialis",
                if moving && phase == 0 { 1.0 } else { 0.0 },
            ),
            (
                "jog_fwd_brachialis",
                if moving && phase == 1 { 1.0 } else { 0.0 },
            ),
        ]
    };
    let truth = [
        ("forearm_mass_scale", 1.25),
        ("brachialis_spring_lbf_per_in", 180.0),
    ];
    let rec = record(
        &scenario,
        &truth,
        &commands,
        &[("fe_deg", 0.1), ("tension_brachialis_lbf", 0.05)],
        0.01,
        6.5,
    );
    let path = write_fit(
        &dir,
        &scenario,
        &rec,
        "forearm_mass_scale = { min = 0.6, max = 1.6, start = 1.0 }\n\
         brachialis_spring_lbf_per_in = { min = 40.0, max = 400.0, start = 240.0 }",
    );
    let spec = FitSpec::load(&path).expect("fit file");
    let report = fit::fit(&spec, 2, &mut |_, _| {}).expect("fit");
    let mass = fitted(&spec, &report, "forearm_mass_scale");
    let spring = fitted(&spec, &report, "brachialis_spring_lbf_per_in");
    // Tolerance: 5 % of the true values, against 0.1 deg and 0.05 lb of sensor noise.
    assert!(
        (mass / 1.25 - 1.0).abs() < 0.05,
        "forearm_mass_scale {mass}"
    );
    assert!(
        (spring / 180.0 - 1.0).abs() < 0.05,
        "brachialis_spring_lbf_per_in {spring}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn points_the_plant_refuses_are_avoided_not_fatal_but_a_refused_start_is_an_error() {
    // spike_min_deg and spike_max_deg each within their bounds, but the servo refuses a minimum
    // above the maximum: the search meets such points (its Halton set covers the box) and must
    // step around them.
    let dir = scratch("refused");
    let table = repo().join("scenarios/servo/data/003_table8_i05.csv");
    let sc = repo().join("scenarios/servo/step_datasheet.toml");
    let write = |name: &str, free: &str| {
        let path = dir.join(name);
        std::fs::write(
            &path,
            format!(
                "[fit]\nscenario = {:?}\noutput = \"c.toml\"\nmax_evaluations = 24\ntrials = 2\n\
                 [fit.free]\n{free}\n[[fit.data]]\nfile = {:?}\n",
                sc.display().to_string(),
                table.display().to_string()
            ),
        )
        .expect("write");
        path
    };
    let ok = write(
        "ok.toml",
        "spike_min_deg = { min = 0.0, max = 3.0, start = 0.27 }\n\
         spike_max_deg = { min = 0.0, max = 3.0, start = 2.0 }",
    );
    let spec = FitSpec::load(&ok).expect("loads");
    let report = fit::fit(&spec, 2, &mut |_, _| {}).expect("the fit goes on");
    let (min, max) = (
        fitted(&spec, &report, "spike_min_deg"),
        fitted(&spec, &report, "spike_max_deg"),
    );
    assert!(
        min <= max,
        "the fitted point is one the plant takes: {min} > {max}"
    );
    // A start the plant refuses is a set-up error, named.
    let bad = write(
        "bad.toml",
        "spike_min_deg = { min = 0.0, max = 3.0, start = 2.5 }\n\
         spike_max_deg = { min = 0.0, max = 3.0, start = 1.0 }",
    );
    let e = FitSpec::load(&bad).expect_err("refused at load");
    assert!(e.to_string().contains("spike_max_deg"), "{e}");
}

/// The F/E precision (000 section 4.1: the spread across trials) of `scenario` with the pass
/// variation `max_s` and seed `seed`.
fn elbow_precision(scenario: &Path, max_s: f64, seed: u64) -> f64 {
    let mut sc = Scenario::load(scenario).expect("scenario");
    sc.pass_variation = Some(hilbench_core::scenario::PassVariation::Uniform { max_s });
    sc.seed = seed;
    let out = compose(sc)
        .expect("compose")
        .run(false, &mut |_, _| {})
        .expect("runs");
    let case = &out.result.cases[0];
    case.case_metrics
        .iter()
        .find(|m| m.name == "fe_displacement_deg.precision")
        .and_then(|m| m.value)
        .expect("a precision")
}

#[test]
fn the_elbow_loop_s_pass_variation_is_recovered_from_the_precision_across_trials() {
    // 000 Figure 46: the passes of a loop without a timer interrupt vary in length, and the
    // reference follows the pass counter, so trials drift apart. Three trials simulated with a
    // known variation give a "published" precision; the fit, with only that figure, must find
    // the variation again. Same seed as the fit's (the scenario's), as the recordings above
    // share the plant's draws: the precision of three random walks is itself a wide sample
    // (seeds 1-8 at 12 ms: see the check below), so another seed would test the draws, not
    // the fit.
    let dir = scratch("pass-variation");
    let scenario = repo().join("scenarios/elbow/table5_ps_m90.toml");
    let truth = 0.012;
    let seed = Scenario::load(&scenario).expect("scenario").seed;
    let published = elbow_precision(&scenario, truth, seed);
    // The figure moves with the variation (else the test could not fail).
    let none = elbow_precision(&scenario, 0.0, seed);
    assert!(published > 1.5 * none, "precision {none} -> {published}");
    // And other draws scatter it: other seeds give other figures.
    let other = elbow_precision(&scenario, truth, seed + 1);
    assert!(other != published);
    let table = dir.join("precision.csv");
    std::fs::write(
        &table,
        format!("metric,mean,sd\nfe_displacement_deg.precision,{published},\n"),
    )
    .expect("write");
    let path = dir.join("pv.fit.toml");
    std::fs::write(
        &path,
        format!(
            "[fit]\nscenario = {:?}\noutput = \"c.toml\"\nmax_evaluations = 40\n\
             [fit.free]\n\"loop_period.pass_variation_max_s\" = {{ min = 0.0, max = 0.03, start = 0.004 }}\n\
             [fit.scale]\nprecision = 0.01\n[[fit.data]]\nfile = \"precision.csv\"\n",
            scenario.display().to_string()
        ),
    )
    .expect("write");
    let spec = FitSpec::load(&path).expect("fit file");
    let report = fit::fit(&spec, 2, &mut |_, _| {}).expect("fit");
    let got = fitted(&spec, &report, "loop_period.pass_variation_max_s");
    // Tolerance 5 %: one figure, no noise but the search's resolution.
    assert!((got / truth - 1.0).abs() < 0.05, "pass variation {got} s");
    // The calibration puts it under [loop_period], and a scenario naming it runs with it.
    let cal = fit::overlay::calibration_file(&spec, &report, "test", "pv.fit.toml");
    let doc: toml::Table = toml::from_str(&cal).expect("the calibration is TOML");
    let pv = doc["loop_period"]["pass_variation"]["max_s"]
        .as_float()
        .expect("max_s");
    assert_eq!(pv.to_bits(), got.to_bits());
    assert!(doc["plant_params"].as_table().expect("table").is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn only_the_pass_variation_of_the_loop_can_be_freed_and_below_the_period() {
    let dir = scratch("loop-free");
    let sc = repo()
        .join("scenarios/elbow/table5_ps_m90.toml")
        .display()
        .to_string();
    let table = repo()
        .join("scenarios/elbow/data/fit/table5_ps_m90.csv")
        .display()
        .to_string();
    let head = format!("[fit]\nscenario = {sc:?}\noutput = \"c.toml\"\n[fit.free]\n");
    let data = format!("\n[[fit.data]]\nfile = {table:?}\n");
    let e = load_err(
        &dir,
        &format!("{head}\"loop_period.jitter_max_s\" = [0, 0.01]\n{data}"),
    );
    assert!(
        e.contains("bad.toml")
            && e.contains("fit.free.loop_period.jitter_max_s")
            && e.contains("loop_period.pass_variation_max_s"),
        "{e}"
    );
    // The scenario's loop period is 0.04 s: a pass cannot vary by that much.
    let e = load_err(
        &dir,
        &format!("{head}\"loop_period.pass_variation_max_s\" = [0, 0.05]\n{data}"),
    );
    assert!(
        e.contains("fit.free.loop_period.pass_variation_max_s") && e.contains("0.04"),
        "{e}"
    );
    let e = load_err(
        &dir,
        &format!("{head}\"loop_period.pass_variation_max_s\" = [-0.01, 0.01]\n{data}"),
    );
    assert!(e.contains("0 s or more"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_fit_reads_its_own_output_as_empty_so_it_runs_before_that_file_exists() {
    // The elbow's scenarios name the calibration their fit writes: the fit must not need it
    // (nor depend on an earlier result), while any other missing calibration is an error.
    let dir = scratch("own-output");
    let scenario = |cal: &str| {
        format!(
            "name = \"t\"\nplant = \"servo\"\ncalibration = \"{cal}\"\nduration_s = 3.0\n\
             trials = 2\n[reference]\nkind = \"step\"\nt_s = 0.5\nfrom = 0.0\nto = 90.0\n"
        )
    };
    std::fs::write(dir.join("own.toml"), scenario("out.cal.toml")).expect("write");
    std::fs::write(dir.join("other.toml"), scenario("missing.cal.toml")).expect("write");
    std::fs::write(dir.join("t.csv"), "metric,mean,sd\nrise_time_s,0.1,0.01\n").expect("write");
    let fit_file = |sc: &str| {
        let path = dir.join(format!("{sc}.fit.toml"));
        std::fs::write(
            &path,
            format!(
                "[fit]\nscenario = \"{sc}.toml\"\noutput = \"out.cal.toml\"\n\
                 [fit.free]\nspeed_factor = [1, 6]\n[[fit.data]]\nfile = \"t.csv\"\n"
            ),
        )
        .expect("write");
        path
    };
    assert!(!dir.join("out.cal.toml").exists());
    FitSpec::load(&fit_file("own")).expect("its own output is not needed");
    let e = FitSpec::load(&fit_file("other")).expect_err("another calibration is");
    assert!(e.to_string().contains("missing.cal.toml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_data_set_with_seeds_is_fitted_on_the_mean_of_its_seeds_runs() {
    // 000's precision across three trials scatters from seed to seed (above); `seeds` makes
    // each model figure the mean over several base seeds' runs.
    let dir = scratch("seeds");
    let scenario = repo().join("scenarios/elbow/table5_ps_m90.toml");
    let seed = Scenario::load(&scenario).expect("scenario").seed;
    std::fs::write(
        dir.join("precision.csv"),
        "metric,mean,sd\nfe_displacement_deg.precision,1.0,\n",
    )
    .expect("write");
    let write = |seeds: &str| {
        let path = dir.join("seeds.fit.toml");
        std::fs::write(
            &path,
            format!(
                "[fit]\nscenario = {:?}\noutput = \"c.toml\"\n\
                 [fit.free]\n\"loop_period.pass_variation_max_s\" = [0.0, 0.03]\n\
                 [[fit.data]]\nfile = \"precision.csv\"\n{seeds}",
                scenario.display().to_string()
            ),
        )
        .expect("write");
        path
    };
    let model = |path: &Path| {
        let spec = FitSpec::load(path).expect("fit file");
        let out = fit::objective::evaluate(&spec.fit, &spec.free, &[0.012], &spec.scale, 2)
            .expect("evaluates");
        match &out[0] {
            fit::objective::Outcome::Summary(cells) => cells[0].model.expect("a figure"),
            fit::objective::Outcome::Recording(_) => panic!("a summary set"),
        }
    };
    let seeds = [seed, seed + 7, seed + 100];
    let each: Vec<f64> = seeds
        .iter()
        .map(|&s| elbow_precision(&scenario, 0.012, s))
        .collect();
    // Without seeds: the scenario's own, once.
    assert_eq!(model(&write("")).to_bits(), each[0].to_bits());
    // With them: the mean of the three, which is none of them (the draws differ).
    let mean = each.iter().sum::<f64>() / 3.0;
    let got = model(&write(&format!(
        "seeds = [{}, {}, {}]\n",
        seeds[0], seeds[1], seeds[2]
    )));
    assert!(
        (got - mean).abs() < 1e-12,
        "{got} against {mean} of {each:?}"
    );
    assert!(each.iter().all(|&x| x != got), "{each:?} {got}");
    // Bad seeds name the field.
    for (bad, why) in [
        ("seeds = []\n", "1 to 64 seeds"),
        ("seeds = [3, -1]\n", "seeds of 0 or more"),
        ("seeds = [3, 3]\n", "each seed once"),
    ] {
        let e = FitSpec::load(&write(bad)).expect_err(bad).to_string();
        assert!(
            e.contains("seeds.fit.toml") && e.contains("fit.data[0].seeds") && e.contains(why),
            "{bad}: {e}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
