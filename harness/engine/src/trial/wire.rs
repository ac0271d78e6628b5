//! Where the trial meets the bus and the DBC: queueing frames, decoding the controller's
//! commands into the plant's inputs, the bus load of the trace.

use super::slots::{Slot, Slots};
use super::TrialError;
use crate::binding::{Bindings, Target};
use crate::bus::{BusError, NodeId, SimBus};
use hilbench_core::dbc::Dbc;
use hilbench_core::result::BusSummary;
use hilbench_core::{CanFrame, Frame, Plant, SimTime};

/// Queues `batch` on the bus at `now` and reschedules the bus. Frames of a node that is bus-off
/// are refused and counted, as are frames that find their node's queue full (a controller's
/// full mailbox): both are bus conditions the trial survives, never harness faults.
///
/// Returns whether every frame of the batch was queued.
pub(super) fn submit(
    bus: &mut SimBus,
    slots: &mut Slots,
    now: SimTime,
    batch: &mut Vec<(NodeId, CanFrame)>,
    summary: &mut BusSummary,
) -> Result<bool, TrialError> {
    let before = batch.len();
    batch.retain(|(node, _)| !bus.is_bus_off(*node));
    summary.refused_bus_off += (before - batch.len()) as u64;
    let mut all = batch.len() == before;
    if batch.is_empty() {
        return Ok(all);
    }
    match bus.submit_batch(now, batch) {
        Ok(_) => {}
        Err(BusError::QueueFull { .. }) => {
            summary.queue_overflows += batch.len() as u64;
            all = false;
        }
        Err(BusError::BusOff { .. }) => {
            summary.refused_bus_off += batch.len() as u64;
            all = false;
        }
        Err(e) => return Err(e.into()),
    }
    batch.clear();
    schedule_bus(bus, slots);
    Ok(all)
}

/// Points the bus's calendar slot at the next time the bus needs attention.
#[inline]
pub(super) fn schedule_bus(bus: &SimBus, slots: &mut Slots) {
    match bus.next_event() {
        Some(t) => slots.set(Slot::Bus, t),
        None => slots.clear(Slot::Bus),
    }
}

/// What a frame from the controller carried.
#[derive(Copy, Clone, Debug, Default)]
pub(super) struct Got {
    /// The frame decoded: its DBC message index (its values are in the scratch buffer).
    pub(super) decoded: Option<usize>,
    /// A valid command reached the plant.
    pub(super) command: bool,
    /// The controller's heartbeat.
    pub(super) heartbeat: bool,
}

/// Decodes a frame from the controller and hands its commands to the plant. Unknown ids, wrong
/// lengths and values outside their DBC range are counted and not applied (as a drive rejects
/// a bad command frame).
#[allow(clippy::too_many_arguments)] // the frame, its decode scratch and where each kind of signal goes
pub(super) fn deliver_command<P: Plant + ?Sized>(
    plant: &mut P,
    dbc: &Dbc,
    bindings: &Bindings,
    frame: &CanFrame,
    now: SimTime,
    values: &mut [f64],
    reports: &mut [f64],
    summary: &mut BusSummary,
) -> Got {
    let mut got = Got::default();
    let Some(i) = dbc.message_index_by_id(frame.id()) else {
        summary.unknown_frames += 1;
        return got;
    };
    let Some(Some(targets)) = bindings.commands.get(i) else {
        summary.unknown_frames += 1; // a rig-side id sent by the controller
        return got;
    };
    let m = &dbc.messages()[i];
    let values = &mut values[..m.signals.len()];
    if m.decode(frame, values).is_err() {
        summary.bad_frames += 1;
        return got;
    }
    got.decoded = Some(i);
    let in_range = m
        .signals
        .iter()
        .zip(values.iter())
        .all(|(s, v)| s.min >= s.max || (s.min..=s.max).contains(v));
    if !in_range {
        summary.out_of_range_commands += 1;
        return got;
    }
    for (v, target) in values.iter().zip(targets) {
        match *target {
            Target::PlantInput(input) => {
                plant.command(now, input, *v);
                got.command = true;
            }
            Target::Heartbeat => got.heartbeat = true,
            Target::Report(k) => reports[k] = *v,
            Target::Ignore => {}
        }
    }
    got
}

/// The window of the trace's bus load ([`Trace::bus_load`](crate::trace::Trace::bus_load)): long enough to hold several frames
/// of every periodic message, so the load does not flicker with which frames happened to
/// complete in one trace interval.
pub const BUS_LOAD_WINDOW: SimTime = SimTime::from_millis(100);

/// The bus load over the last [`BUS_LOAD_WINDOW`] (from the latest trace sample at or before
/// its start, or from the first), %, given the busy time `busy` at `now`; `history` holds the
/// earlier samples' (time, busy time) and is updated.
pub(super) fn bus_load_pct(
    history: &mut std::collections::VecDeque<(SimTime, SimTime)>,
    now: SimTime,
    busy: SimTime,
) -> f64 {
    history.push_back((now, busy));
    let start = now.saturating_sub(BUS_LOAD_WINDOW);
    while history.len() > 1 && history.get(1).is_some_and(|s| s.0 <= start) {
        history.pop_front();
    }
    let Some(&(t0, b0)) = history.front() else {
        return 0.0;
    };
    match now.saturating_sub(t0).as_nanos() {
        0 => 0.0,
        dt => (busy.saturating_sub(b0).as_nanos() as f64 / dt as f64 * 100.0).min(100.0),
    }
}
