//! Injected CAN bus faults, as a scenario writes them under `[[bus.faults]]`.
//!
//! This is the schema only; the engine's bus (`hilbench_engine::bus::faults`) resolves ids and
//! node names and applies the faults. Each entry has a `kind`:
//!
//! ```toml
//! [[bus.faults]]
//! kind = "drop"        # transmitted, but receivers discard it (e.g. a receive overrun)
//! id = 0x100           # raw id; standard unless `extended = true`
//! probability = 0.01   # per frame, or:
//! # at_s = [2.0, 2.5]  # the first matching frame at or after each of these times
//!
//! [[bus.faults]]
//! kind = "corrupt"     # a bit error: error frame, TEC += 8, automatic retransmission
//! id = 0x20
//! probability = 0.001
//!
//! [[bus.faults]]
//! kind = "delay"       # the frame enters arbitration `delay_s` after it was submitted
//! id = 0x100
//! delay_s = 0.003
//! probability = 1.0
//!
//! [[bus.faults]]
//! kind = "duplicate"   # receivers get the frame twice (a retransmission after a missed ACK)
//! id = 0x110
//! at_s = [1.0]
//!
//! [[bus.faults]]
//! kind = "bus_off"     # the node goes bus-off at `at_s`, recovers after `recover_s` if given
//! node = "DUT"         # PLANT | HARNESS | DUT
//! at_s = 3.0
//! recover_s = 0.5
//! ```
//!
//! Every struct refuses unknown fields (so `delay_s` on a `drop` is an error). [`FaultSpec::validate`]
//! checks the ranges and names the offending field and what it allows.

use crate::can::Id;
use crate::time::SimTime;
use serde::{Deserialize, Serialize};

/// Node names a `bus_off` fault may name.
pub const NODE_NAMES: &[&str] = &["PLANT", "HARNESS", "DUT"];

/// Longest `delay_s` accepted, s.
pub const MAX_DELAY_S: f64 = 10.0;

/// Largest standard (11-bit) and extended (29-bit) raw id.
pub const MAX_STANDARD_ID: u32 = 0x7FF;
/// See [`MAX_STANDARD_ID`].
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;

/// One `[[bus.faults]]` entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultSpec {
    /// The frame occupies the bus normally, but receivers discard it.
    Drop(FrameFault),
    /// The transmission is destroyed by a bit error and retransmitted.
    Corrupt(FrameFault),
    /// The frame enters arbitration `delay_s` after its submission.
    Delay(DelayFault),
    /// Receivers get the frame twice, back to back.
    Duplicate(FrameFault),
    /// A node goes bus-off at a time.
    BusOff(BusOffFault),
}

/// Which frames a `drop`, `corrupt` or `duplicate` fault hits, and when.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameFault {
    /// Raw identifier.
    pub id: u32,
    /// `id` is a 29-bit extended id.
    #[serde(default, skip_serializing_if = "is_false")]
    pub extended: bool,
    /// Probability per matching frame (exclusive with `at_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability: Option<f64>,
    /// The first matching frame at or after each of these times, s (exclusive with
    /// `probability`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_s: Option<Vec<f64>>,
}

/// A `delay` fault: as [`FrameFault`], plus the delay.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelayFault {
    /// Raw identifier.
    pub id: u32,
    /// `id` is a 29-bit extended id.
    #[serde(default, skip_serializing_if = "is_false")]
    pub extended: bool,
    /// How long after its submission the frame enters arbitration, s (0..=10).
    pub delay_s: f64,
    /// Probability per matching frame (exclusive with `at_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability: Option<f64>,
    /// The first matching frame submitted at or after each of these times, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_s: Option<Vec<f64>>,
}

/// A `bus_off` fault.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusOffFault {
    /// `PLANT`, `HARNESS` or `DUT`.
    pub node: String,
    /// When the node goes bus-off, s.
    pub at_s: f64,
    /// How long until it recovers, s; never if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recover_s: Option<f64>,
}

/// When a frame fault fires, validated and converted to virtual time.
#[derive(Clone, Debug, PartialEq)]
pub enum Trigger {
    /// Independently per matching frame with this probability (0..=1).
    Probability(f64),
    /// On the first matching frame at or after each of these times (sorted ascending).
    At(Vec<SimTime>),
}

fn is_false(b: &bool) -> bool {
    !*b
}

type Invalid = (String, String);

fn invalid(field: &str, allowed: &str) -> Invalid {
    (field.to_string(), allowed.to_string())
}

/// A time in seconds that is finite, not negative and representable.
fn secs(field: &str, s: f64) -> Result<SimTime, Invalid> {
    if s.is_finite() && s >= 0.0 {
        if let Some(t) = SimTime::from_secs_f64(s) {
            return Ok(t);
        }
    }
    Err(invalid(field, "a finite time >= 0 s"))
}

fn check_id(id: u32, extended: bool) -> Result<(), Invalid> {
    let ok = if extended {
        id <= MAX_EXTENDED_ID
    } else {
        id <= MAX_STANDARD_ID
    };
    if ok {
        Ok(())
    } else if extended {
        Err(invalid("id", "0..=0x1FFFFFFF (extended)"))
    } else {
        Err(invalid(
            "id",
            "0..=0x7FF (standard; set `extended = true` for a 29-bit id)",
        ))
    }
}

fn trigger(probability: Option<f64>, at_s: Option<&[f64]>) -> Result<Trigger, Invalid> {
    match (probability, at_s) {
        (Some(p), None) => {
            if (0.0..=1.0).contains(&p) {
                Ok(Trigger::Probability(p))
            } else {
                Err(invalid("probability", "0..=1"))
            }
        }
        (None, Some(times)) => {
            if times.is_empty() {
                return Err(invalid("at_s", "a non-empty list of finite times >= 0 s"));
            }
            let mut out = times
                .iter()
                .map(|&s| secs("at_s", s))
                .collect::<Result<Vec<_>, _>>()?;
            out.sort_unstable();
            Ok(Trigger::At(out))
        }
        _ => Err(invalid(
            "probability",
            "exactly one of `probability` and `at_s`",
        )),
    }
}

impl FrameFault {
    /// The validated trigger; `Err((field, allowed))` as [`FaultSpec::validate`].
    pub fn trigger(&self) -> Result<Trigger, (String, String)> {
        check_id(self.id, self.extended)?;
        trigger(self.probability, self.at_s.as_deref())
    }
}

impl DelayFault {
    /// The validated trigger and delay; `Err((field, allowed))` as [`FaultSpec::validate`].
    pub fn trigger(&self) -> Result<(Trigger, SimTime), (String, String)> {
        check_id(self.id, self.extended)?;
        let t = trigger(self.probability, self.at_s.as_deref())?;
        if !(0.0..=MAX_DELAY_S).contains(&self.delay_s) {
            return Err(invalid("delay_s", "0..=10 s"));
        }
        Ok((t, secs("delay_s", self.delay_s)?))
    }
}

impl BusOffFault {
    /// The validated bus-off time and recovery delay.
    pub fn times(&self) -> Result<(SimTime, Option<SimTime>), (String, String)> {
        if !NODE_NAMES.contains(&self.node.as_str()) {
            return Err(invalid("node", "PLANT | HARNESS | DUT"));
        }
        let at = secs("at_s", self.at_s)?;
        let recover = self.recover_s.map(|s| secs("recover_s", s)).transpose()?;
        Ok((at, recover))
    }
}

impl FaultSpec {
    /// The `kind` as written.
    pub fn kind(&self) -> &'static str {
        match self {
            FaultSpec::Drop(_) => "drop",
            FaultSpec::Corrupt(_) => "corrupt",
            FaultSpec::Delay(_) => "delay",
            FaultSpec::Duplicate(_) => "duplicate",
            FaultSpec::BusOff(_) => "bus_off",
        }
    }

    /// Checks the ranges: ids fit their width; exactly one of `probability` (0..=1, so NaN
    /// fails) and `at_s` (a non-empty list); times finite and >= 0; `delay_s` in 0..=10 s;
    /// `node` one of [`NODE_NAMES`]. `Err((field, allowed))` names the first bad field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        match self {
            FaultSpec::Drop(f) | FaultSpec::Corrupt(f) | FaultSpec::Duplicate(f) => {
                f.trigger().map(drop)
            }
            FaultSpec::Delay(f) => f.trigger().map(drop),
            FaultSpec::BusOff(f) => f.times().map(drop),
        }
    }
}

/// A fault with its id and node resolved for one bus (`node` is the bus's node index); see
/// [`resolve`]. The engine's `SimBus::with_faults` takes these.
#[derive(Clone, Debug, PartialEq)]
pub enum ResolvedFault {
    /// Receivers discard matching frames.
    Drop { id: Id, trigger: Trigger },
    /// Matching transmissions are destroyed by a bit error.
    Corrupt { id: Id, trigger: Trigger },
    /// Matching frames enter arbitration `delay` after their submission.
    Delay {
        id: Id,
        trigger: Trigger,
        delay: SimTime,
    },
    /// Matching frames are received twice.
    Duplicate { id: Id, trigger: Trigger },
    /// `node` goes bus-off at `at`, recovering `recover` later if given.
    BusOff {
        node: usize,
        at: SimTime,
        recover: Option<SimTime>,
    },
}

/// One fault applied, as the simulated bus logs it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FaultEvent {
    /// When it took effect (for `corrupt`, the bit error).
    pub t: SimTime,
    /// `drop`, `corrupt`, `delay`, `duplicate`, `bus_off` or `recover`.
    pub kind: &'static str,
    /// The transmitting (or bus-off) node's index on the bus.
    pub node: usize,
    /// Raw id of the frame (0 for `bus_off` and `recover`).
    pub id: u32,
    /// What happened, for people.
    pub detail: String,
}

/// Validates `spec` and resolves its id and node name (`node_of` maps the engine's names).
/// `Err` is `"field: allowed"`, or `"node: ..."` for a name `node_of` does not know.
pub fn resolve(
    spec: &FaultSpec,
    node_of: impl Fn(&str) -> Option<usize>,
) -> Result<ResolvedFault, String> {
    let bad = |(field, allowed): (String, String)| format!("{field}: allowed {allowed}");
    let id = |raw: u32, extended: bool| -> Result<Id, String> {
        crate::can::id_from_raw(raw, extended).map_err(|_| format!("id: {raw:#x} does not fit"))
    };
    Ok(match spec {
        FaultSpec::Drop(f) | FaultSpec::Corrupt(f) | FaultSpec::Duplicate(f) => {
            let trigger = f.trigger().map_err(bad)?;
            let id = id(f.id, f.extended)?;
            match spec {
                FaultSpec::Drop(_) => ResolvedFault::Drop { id, trigger },
                FaultSpec::Corrupt(_) => ResolvedFault::Corrupt { id, trigger },
                _ => ResolvedFault::Duplicate { id, trigger },
            }
        }
        FaultSpec::Delay(f) => {
            let (trigger, delay) = f.trigger().map_err(bad)?;
            let id = id(f.id, f.extended)?;
            ResolvedFault::Delay { id, trigger, delay }
        }
        FaultSpec::BusOff(f) => {
            let (at, recover) = f.times().map_err(bad)?;
            let node = node_of(&f.node).ok_or_else(|| format!("node: unknown `{}`", f.node))?;
            ResolvedFault::BusOff { node, at, recover }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::{ExtendedId, StandardId};

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        bus: Bus,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Bus {
        faults: Vec<FaultSpec>,
    }

    fn parse(text: &str) -> Result<Vec<FaultSpec>, String> {
        toml::from_str::<File>(text)
            .map(|f| f.bus.faults)
            .map_err(|e| e.to_string())
    }

    fn one(body: &str) -> Result<FaultSpec, String> {
        parse(&format!("[[bus.faults]]\n{body}\n")).map(|mut v| v.remove(0))
    }

    fn field_of(body: &str) -> String {
        let spec = one(body).expect("parses");
        spec.validate().expect_err("invalid").0
    }

    const ALL: &str = r#"
[[bus.faults]]
kind = "drop"
id = 0x100
probability = 0.01
[[bus.faults]]
kind = "corrupt"
id = 0x20
probability = 0.001
[[bus.faults]]
kind = "delay"
id = 0x100
delay_s = 0.003
probability = 1.0
[[bus.faults]]
kind = "duplicate"
id = 0x110
at_s = [1.0]
[[bus.faults]]
kind = "bus_off"
node = "DUT"
at_s = 3.0
recover_s = 0.5
[[bus.faults]]
kind = "drop"
id = 0x1234567
extended = true
at_s = [2.5, 2.0]
"#;

    #[test]
    fn faults_parse_validate_and_round_trip() {
        let faults = parse(ALL).expect("valid");
        let kinds: Vec<_> = faults.iter().map(FaultSpec::kind).collect();
        let want = ["drop", "corrupt", "delay", "duplicate", "bus_off", "drop"];
        assert_eq!(kinds, want);
        for f in &faults {
            assert_eq!(f.validate(), Ok(()), "{f:?}");
        }
        let FaultSpec::Delay(d) = &faults[2] else {
            panic!("delay expected")
        };
        let (t, delay) = d.trigger().expect("valid");
        assert_eq!(
            (t, delay),
            (Trigger::Probability(1.0), SimTime::from_millis(3))
        );
        let FaultSpec::Drop(x) = &faults[5] else {
            panic!("drop expected")
        };
        let at = vec![SimTime::from_secs(2), SimTime::from_millis(2_500)];
        assert_eq!(x.trigger(), Ok(Trigger::At(at)));
        let FaultSpec::BusOff(b) = &faults[4] else {
            panic!("bus_off expected")
        };
        assert_eq!(
            b.times(),
            Ok((SimTime::from_secs(3), Some(SimTime::from_millis(500))))
        );
        // Serialisation writes the same `kind` tag back.
        for f in &faults {
            let text = toml::to_string(f).expect("serialises");
            assert_eq!(&toml::from_str::<FaultSpec>(&text).expect("parses"), f);
        }
    }

    #[test]
    fn faults_refuse_unknown_fields_and_kinds() {
        let e =
            one("kind = \"drop\"\nid = 1\nprobability = 0.5\ndelay_s = 1.0").expect_err("delay_s");
        assert!(e.contains("delay_s"), "{e}");
        let e = one("kind = \"stall\"\nid = 1\nprobability = 0.5").expect_err("kind");
        assert!(e.contains("stall"), "{e}");
        let e = one("kind = \"bus_off\"\nnode = \"DUT\"\nat_s = [1.0]").expect_err("list");
        assert!(e.contains("expected f64"), "{e}");
        assert!(one("id = 1\nprobability = 0.5").is_err());
    }

    #[test]
    fn faults_validate_names_the_field() {
        for p in ["nan", "-0.1", "1.0000001", "inf"] {
            let body = format!("kind = \"corrupt\"\nid = 1\nprobability = {p}");
            assert_eq!(field_of(&body), "probability", "{p}");
        }
        let both = "kind = \"drop\"\nid = 1\nprobability = 0.5\nat_s = [1.0]";
        let spec = one(both).expect("parses");
        let (field, allowed) = spec.validate().expect_err("both");
        assert_eq!(field, "probability");
        assert!(allowed.contains("exactly one"), "{allowed}");
        assert_eq!(field_of("kind = \"drop\"\nid = 1"), "probability");
        for at in ["[]", "[-1.0]", "[1.0, nan]", "[inf]", "[1e300]"] {
            let body = format!("kind = \"duplicate\"\nid = 1\nat_s = {at}");
            assert_eq!(field_of(&body), "at_s", "{at}");
        }
        assert_eq!(
            field_of("kind = \"drop\"\nid = 0x800\nprobability = 1.0"),
            "id"
        );
        let ext = "kind = \"drop\"\nid = 0x20000000\nextended = true\nprobability = 1.0";
        assert_eq!(field_of(ext), "id");
        let ok = "kind = \"drop\"\nid = 0x800\nextended = true\nprobability = 1.0";
        assert_eq!(one(ok).expect("parses").validate(), Ok(()));
        for d in ["-0.001", "10.001", "nan"] {
            let body = format!("kind = \"delay\"\nid = 1\ndelay_s = {d}\nprobability = 1.0");
            assert_eq!(field_of(&body), "delay_s", "{d}");
        }
        let ok = "kind = \"delay\"\nid = 1\ndelay_s = 10.0\nat_s = [0.0]";
        assert_eq!(one(ok).expect("parses").validate(), Ok(()));
        assert_eq!(
            field_of("kind = \"bus_off\"\nnode = \"dut\"\nat_s = 1.0"),
            "node"
        );
        assert_eq!(
            field_of("kind = \"bus_off\"\nnode = \"DUT\"\nat_s = -1.0"),
            "at_s"
        );
        let body = "kind = \"bus_off\"\nnode = \"PLANT\"\nat_s = 1.0\nrecover_s = nan";
        assert_eq!(field_of(body), "recover_s");
    }

    #[test]
    fn resolve_maps_ids_and_nodes() {
        let node_of = |n: &str| NODE_NAMES.iter().position(|x| *x == n);
        let spec = one("kind = \"drop\"\nid = 0x100\nextended = true\nat_s = [2.0, 1.0]");
        let want = ResolvedFault::Drop {
            id: ExtendedId::new(0x100).expect("id").into(),
            trigger: Trigger::At(vec![SimTime::from_secs(1), SimTime::from_secs(2)]),
        };
        assert_eq!(resolve(&spec.expect("parses"), node_of), Ok(want));
        let spec = one("kind = \"delay\"\nid = 0x7FF\ndelay_s = 0.5\nprobability = 0.25");
        let want = ResolvedFault::Delay {
            id: StandardId::new(0x7FF).expect("id").into(),
            trigger: Trigger::Probability(0.25),
            delay: SimTime::from_millis(500),
        };
        assert_eq!(resolve(&spec.expect("parses"), node_of), Ok(want));
        let spec = one("kind = \"bus_off\"\nnode = \"DUT\"\nat_s = 3.0").expect("parses");
        let want = ResolvedFault::BusOff {
            node: 2,
            at: SimTime::from_secs(3),
            recover: None,
        };
        assert_eq!(resolve(&spec, node_of), Ok(want));
        let e = resolve(&spec, |_| None).expect_err("unknown node");
        assert_eq!(e, "node: unknown `DUT`");
        let spec = one("kind = \"corrupt\"\nid = 1\nprobability = 2.0").expect("parses");
        let e = resolve(&spec, node_of).expect_err("range");
        assert_eq!(e, "probability: allowed 0..=1");
    }
}
