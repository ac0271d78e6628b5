//! issue 12: a rig defined entirely inside a test (a first-order plant, its P controller, its
//! DBC and one scenario), registered through the rig registry and run, checked against a
//! baseline as `suite` does, searched, recorded, replayed and drawn through the library, with
//! no edit anywhere else. Everything between the `RIG` markers is the rig. (The `hilbench`
//! subcommands live in the binary and see only the built-in rigs.)

use hilbench_cli::compose::{compose, compose_in, ComposeError};
use hilbench_cli::rigs::cases::{case_of, keep, missing};
use hilbench_cli::rigs::{Files, Registry, RigKind, RigSetup, RigSpec};
use hilbench_cli::search::{Knobs, PlantBaseline, Search, SearchOptions, SearchOutcome, Space};
use hilbench_core::can::TimedFrame;
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::plot::{PlotLine, PlotSpec, RigPlots, Style, Window};
use hilbench_core::scenario::Scenario;
use hilbench_core::{
    Controller, ControllerError, DutInfo, Frame, Outbox, Plant, PlantSpec, SignalSpec, SimTime,
    Step,
};
use hilbench_engine::CaseSpec;
use hilbench_plants::ParamError;
use std::sync::atomic::AtomicBool;

// RIG ---------------------------------------------------------------------------------------

/// The lag's bus: the controller's drive command, the plant's reading, the harness's setpoint.
const LAG_DBC: &str = r#"VERSION "lag 1"
NS_ :
BS_:
BU_: PLANT HARNESS DUT
BO_ 32 LagCommand: 2 DUT
 SG_ drive : 0|16@1- (0.01,0) [-300|300] "" PLANT
BO_ 256 LagFeedback: 2 PLANT
 SG_ y_meas : 0|16@1- (0.01,0) [-300|300] "" DUT
BO_ 272 LagSetpoint: 2 HARNESS
 SG_ setpoint_deg : 0|16@1- (0.01,0) [-300|300] "deg" DUT
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_DEF_DEF_ "GenMsgCycleTime" 0;
BA_ "GenMsgCycleTime" BO_ 256 5;
BA_ "GenMsgCycleTime" BO_ 272 5;
"#;

const IN: &[SignalSpec] = &[SignalSpec {
    name: "drive",
    unit: "",
    doc: "drive command",
}];
const OUT: &[SignalSpec] = &[SignalSpec {
    name: "y_meas",
    unit: "deg",
    doc: "the sensor",
}];
const PROBES: &[SignalSpec] = &[
    SignalSpec {
        name: "y",
        unit: "deg",
        doc: "the output (truth)",
    },
    SignalSpec {
        name: "y_meas",
        unit: "deg",
        doc: "the last reading",
    },
];

/// `tau_s · y' = gain · u − y`, `u` clamped to `±drive_limit`, read with an offset.
#[derive(Clone, Copy, Debug)]
struct LagParams {
    tau_s: f64,
    gain: f64,
    drive_limit: f64,
    sensor_offset: f64,
    y0: f64,
}

impl LagParams {
    fn from_table(t: &toml::Table) -> Result<LagParams, ParamError> {
        let mut p = LagParams {
            tau_s: 0.2,
            gain: 1.0,
            drive_limit: 100.0,
            sensor_offset: 0.0,
            y0: 0.0,
        };
        for (k, v) in t {
            let x = v.as_float().or(v.as_integer().map(|i| i as f64));
            let slot = match k.as_str() {
                "tau_s" => &mut p.tau_s,
                "gain" => &mut p.gain,
                "drive_limit" => &mut p.drive_limit,
                "sensor_offset" => &mut p.sensor_offset,
                "y0" => &mut p.y0,
                _ => return Err(ParamError::Schema(format!("unknown field `{k}`"))),
            };
            *slot = x.ok_or_else(|| ParamError::Schema(format!("`{k}` must be a number")))?;
        }
        if !(0.01..=10.0).contains(&p.tau_s) {
            let allowed = "0.01..=10";
            return Err(ParamError::OutOfRange {
                field: "tau_s",
                value: p.tau_s,
                allowed,
            });
        }
        Ok(p)
    }
}

static LAG_PLANT: PlantSpec = PlantSpec {
    name: "lag",
    inputs: IN,
    outputs: OUT,
    probes: PROBES,
    graded_probes: ("y", "y_meas"),
};

struct Lag {
    p: LagParams,
    y: f64,
    u: f64,
    read: f64,
    stopped: bool,
}

impl Plant for Lag {
    fn spec(&self) -> &'static PlantSpec {
        &LAG_PLANT
    }
    fn step_period(&self) -> SimTime {
        SimTime::from_millis(1)
    }
    fn command(&mut self, _now: SimTime, _input: usize, value: f64) {
        if !self.stopped && value.is_finite() {
            self.u = value.clamp(-self.p.drive_limit, self.p.drive_limit);
        }
    }
    fn step(&mut self, _now: SimTime) {
        self.y += 1e-3 * (self.p.gain * self.u - self.y) / self.p.tau_s;
    }
    fn sample(&mut self, _now: SimTime, _output: usize) -> f64 {
        self.read = self.y + self.p.sensor_offset;
        self.read
    }
    fn probe(&self, probe: usize) -> f64 {
        [self.y, self.read][probe]
    }
    fn safe_stop(&mut self, _now: SimTime) {
        (self.u, self.stopped) = (0.0, true);
    }
}

/// `drive = kp · (setpoint − reading)`, sent every wake-up once both have arrived.
struct LagP {
    kp: f64,
    msgs: [MessageDef; 3],
    r: Option<f64>,
    y: Option<f64>,
}

impl LagP {
    fn new(dbc: &Dbc, kp: f64) -> Result<LagP, String> {
        let m = |n: &str| dbc.message(n).cloned().ok_or(format!("the DBC has no {n}"));
        Ok(LagP {
            kp,
            msgs: [m("LagCommand")?, m("LagFeedback")?, m("LagSetpoint")?],
            r: None,
            y: None,
        })
    }
}

impl Controller for LagP {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "lag-p (test)".into(),
            transport: "in-process".into(),
            version: None,
        }
    }
    fn step(
        &mut self,
        _now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        let [cmd, fb, sp] = &self.msgs;
        let mut v = [0.0];
        for f in rx {
            if f.frame.id() == fb.id && fb.decode(&f.frame, &mut v).is_ok() {
                self.y = Some(v[0]);
            } else if f.frame.id() == sp.id && sp.decode(&f.frame, &mut v).is_ok() {
                self.r = Some(v[0]);
            }
        }
        if let (Some(r), Some(y)) = (self.r, self.y) {
            let drive = (self.kp * (r - y)).clamp(-300.0, 300.0);
            tx.push(
                cmd.encode(&[drive])
                    .map_err(|e| ControllerError::Protocol(e.to_string()))?,
            );
        }
        Ok(Step::ON_TIME)
    }
}

const LAG_PLOTS: RigPlots = RigPlots {
    plots: &[PlotSpec {
        id: "lag_output",
        title: "The lag's output against the setpoint",
        y_label: "y (deg)",
        lines: &[
            PlotLine {
                column: "reference",
                label: "setpoint",
                style: Style::Reference,
                minus: None,
            },
            PlotLine {
                column: "y",
                label: "y (truth)",
                style: Style::Truth,
                minus: None,
            },
        ],
        levels: &[],
        window: Window::Whole,
        panel: false,
    }],
    overlay: None,
};

#[derive(Debug)]
struct LagRig;

static LAG_SPEC: RigSpec = RigSpec {
    dbc_file: "(the test's LAG_DBC)",
    dbc_text: LAG_DBC,
    events: &[],
    plots: &LAG_PLOTS,
    plant: &LAG_PLANT,
};

/// Per case: its plant parameters and its `kp`.
#[derive(Debug)]
struct LagSetup {
    plants: Vec<LagParams>,
    kps: Vec<f64>,
}

impl RigKind for LagRig {
    fn spec(&self) -> &'static RigSpec {
        &LAG_SPEC
    }
    fn setup(
        &self,
        sc: &Scenario,
        dbc: &Dbc,
        at: &Files<'_>,
    ) -> Result<(Box<dyn RigSetup>, Vec<CaseSpec>), ComposeError> {
        let plant = LagParams::from_table(&sc.plant_params).map_err(|e| at.plant(e))?;
        let tables = if sc.gains.is_empty() {
            vec![toml::Table::new()]
        } else {
            sc.gains.clone()
        };
        let kps: Vec<f64> = tables
            .iter()
            .map(|t| t.get("kp").and_then(toml::Value::as_float).unwrap_or(1.0))
            .collect();
        LagP::new(dbc, kps[0]).map_err(|m| at.in_case(m))?;
        let cases = tables.iter().map(case_of).collect();
        Ok((
            Box::new(LagSetup {
                plants: vec![plant; kps.len()],
                kps,
            }),
            cases,
        ))
    }
    fn search_baseline(&self, t: &toml::Table) -> Result<PlantBaseline, ParamError> {
        let p = LagParams::from_table(t)?;
        Ok(PlantBaseline {
            knobs: Knobs {
                delay: None,
                noise: "sensor_offset",
                spikes: None,
                spread: ["tau_s", "gain", "drive_limit", "sensor_offset"],
                angle: "y0",
                command: "LagCommand",
            },
            actuation_delay_s: 0.0,
            noise_base: p.sensor_offset,
            spike_probability: 0.0,
            spread_base: [p.tau_s, p.gain, p.drive_limit, p.sensor_offset],
            initial_angle_deg: p.y0,
            angle_range: (-20.0, 20.0),
        })
    }
}

impl RigSetup for LagSetup {
    fn plant(&self, case: usize, _seed: u64) -> Result<Box<dyn Plant>, String> {
        let p = *self
            .plants
            .get(case)
            .ok_or_else(|| missing(case, self.plants.len()))?;
        Ok(Box::new(Lag {
            p,
            y: p.y0,
            u: 0.0,
            read: p.y0,
            stopped: false,
        }))
    }
    fn reference(&self, dbc: &Dbc, case: usize) -> Result<Box<dyn Controller>, String> {
        let kp = *self
            .kps
            .get(case)
            .ok_or_else(|| missing(case, self.kps.len()))?;
        Ok(Box::new(LagP::new(dbc, kp)?))
    }
    fn keep_only_case(&mut self, index: usize) {
        keep(&mut self.plants, index);
        keep(&mut self.kps, index);
    }
    fn rig_name(&self) -> &'static str {
        "lag"
    }
}

/// A 10° step at 0.5 s under `kp = 4`: P control leaves `10 / (1 + 4)` = 2° of error.
const LAG_SCENARIO: &str = r#"
name = "lag-step"
plant = "lag"
duration_s = 3.0
trials = 2
seed = 12
[reference]
kind = "step"
t_s = 0.5
from = 0.0
to = 10.0
[loop_period]
period_s = 0.005
[[dut.gains]]
kp = 4.0
[grading.pass]
max_steady_state_error_deg = 2.5
"#;

// RIG ---------------------------------------------------------------------------------------

fn registry() -> Registry {
    Registry::builtin().with(&LagRig)
}

fn scenario(dir: &std::path::Path) -> Scenario {
    Scenario::from_toml(LAG_SCENARIO, "lag-step.toml", dir).expect("the lag's scenario")
}

fn metric(case: &hilbench_core::result::CaseResult, name: &str) -> f64 {
    let t = &case.trials[0];
    t.metrics
        .iter()
        .find(|m| m.name == name)
        .and_then(|m| m.value)
        .unwrap_or_else(|| panic!("no {name} in {:?}", t.metrics))
}

#[test]
fn a_rig_defined_in_a_test_runs_searches_replays_and_draws() {
    let dir = std::env::temp_dir().join(format!("hilbench-issue12-rig-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");

    // Unknown to the built-in registry, which lists what it knows; known once registered.
    let err = compose(scenario(&dir))
        .expect_err("not a built-in rig")
        .to_string();
    assert!(err.contains(r#"allowed "servo", "elbow", "cpm""#), "{err}");
    let reg = registry();
    assert_eq!(
        reg.names().collect::<Vec<_>>(),
        ["servo", "elbow", "cpm", "lag"]
    );
    let composed = compose_in(&reg, scenario(&dir)).expect("composes");
    assert_eq!(composed.graded_probes(), ("y", "y_meas"));
    assert_eq!(composed.cases[0].label, "kp=4");

    // run: closed through the bus and the model, P control's error is r / (1 + kp·gain).
    let stop = AtomicBool::new(false);
    let out = composed
        .run_parallel(true, 2, &mut |_, _| {}, &stop)
        .expect("runs");
    let case = &out.result.cases[0];
    assert_eq!(case.trials.len(), 2);
    let sse = metric(case, "steady_state_error_deg");
    assert!(
        (sse - 2.0).abs() < 0.05,
        "steady-state error {sse}, P control gives 2.0"
    );
    assert!(out.result.passed, "{:?}", case.case_checks);

    // suite's baseline check: the run is no regression against its own baseline; half the
    // plant's gain (10 / (1 + 2) = 3.3° of error) is one, in that metric.
    use hilbench_reports::baseline::{diff, suite_verdict, Baseline};
    let runs = std::slice::from_ref(&out.result);
    let base = Baseline::from_runs(runs, None);
    let same = diff(&base, runs);
    assert!(
        suite_verdict(runs, Some((&base, &same))).passed(),
        "{same:?}"
    );
    let weak_text =
        LAG_SCENARIO.replace("[loop_period]", "[plant_params]\ngain = 0.5\n[loop_period]");
    assert_ne!(weak_text, LAG_SCENARIO);
    let weak = Scenario::from_toml(&weak_text, "lag-step.toml", &dir).expect("scenario");
    let weak = compose_in(&reg, weak).expect("composes");
    let weak = weak
        .run_parallel(false, 2, &mut |_, _| {}, &stop)
        .expect("runs")
        .result;
    let changes = diff(&base, std::slice::from_ref(&weak));
    assert!(
        changes.iter().any(
            |c| c.kind.is_regression() && c.metric.as_deref() == Some("steady_state_error_deg")
        ),
        "{changes:?}"
    );
    assert!(!suite_verdict(&[weak], Some((&base, &changes))).passed());

    let labels: Vec<&str> = composed.cases.iter().map(|c| c.label.as_str()).collect();
    let plots = hilbench_cli::plot::trial_plots(&labels, &out.traces, &out.columns);
    let page = hilbench_reports::html::render(&out.result, &plots, composed.rig().spec().plots);
    assert!(
        page.contains("The lag&#39;s output against the setpoint")
            || page.contains("The lag's output against the setpoint"),
        "the rig's plot is drawn"
    );

    // record and replay: the same controller reproduces its commands, another kp does not.
    let mcap = dir.join("lag.mcap");
    let mut sink =
        hilbench_engine::record::McapSink::create(&mcap, "lag-step.toml", LAG_SCENARIO, &[])
            .expect("create the recording");
    let recorded = composed
        .run_recorded(false, &mut |_, _| {}, &mut sink, &stop)
        .expect("records");
    hilbench_core::record::RecordSink::finish(&mut sink).expect("finish the recording");
    assert_eq!(recorded.result, out.result, "recording changes no result");
    let rec = hilbench_engine::replay::read_recording(&mcap).expect("read the recording");
    let sc = &composed.scenario;
    let replay = |t: &hilbench_engine::replay::RecordedTrial, dut: &mut dyn Controller| {
        let seed = t.seed.expect("the trial's seed");
        let schedule = hilbench_engine::loop_period::LoopPeriod::new(
            sc.loop_period,
            sc.loop_phase,
            sc.jitter,
            seed,
        )
        .with_pass_variation(sc.pass_variation);
        hilbench_engine::replay::replay_trial(
            &t.frames,
            dut,
            &composed.dbc,
            schedule,
            t.end,
            sc.bitrate,
            None,
        )
        .expect("replays")
    };
    assert_eq!(rec.trials.len(), 2);
    for t in &rec.trials {
        let report = replay(t, composed.reference(0).expect("controller").as_mut());
        assert!(report.identical(), "trial {}: {report:?}", t.trial);
        assert!(
            report.commands_compared() > 400,
            "{}",
            report.commands_compared()
        );
        let report = replay(t, &mut LagP::new(&composed.dbc, 5.0).expect("controller"));
        assert!(
            !report.identical(),
            "kp = 5 must diverge from kp = 4's recording"
        );
    }

    // search: a gain 30 % low leaves 10 / (1 + 4·0.7) = 2.6° > 2.5°: found, shrunk, written.
    let options = SearchOptions {
        cases: 16,
        seed: 3,
        case: None,
        out_dir: dir.clone(),
        space: Space::DEFAULT,
        jobs: 2,
        registry: reg.clone(),
    };
    let search = Search::new(scenario(&dir), &dir.join("lag-step.toml"), options).expect("search");
    match search.search(&mut |_| {}).expect("searches") {
        SearchOutcome::Violated(v) => {
            let what = v.minimal.describe(search.baseline()).join("\n");
            assert!(what.contains("plant_params.gain"), "{what}");
            assert!(v.reproducer.contains("plant = \"lag\""), "{}", v.reproducer);
            assert!(!v.result.passed, "the shrunk perturbation fails");
        }
        SearchOutcome::Passed { cases, .. } => panic!("{cases} perturbations passed"),
    }
}
