//! The trial's event handlers: one per [`Slot`], each returning whether the trial goes on.

use super::pacing::Stalled;
use super::wire::{bus_load_pct, deliver_command, schedule_bus, submit};
use super::{Slot, Trial, TrialError, AWAITING_MAX};
use crate::binding::{Source, NODE_DUT, NODE_NAMES};
use crate::trace::BUS_LOAD_COLUMN;
use hilbench_core::record::RecordSink;
use hilbench_core::result::EndReason;
use hilbench_core::{Controller, ControllerError, Frame, Plant, PlantEvent, SimTime, TimedFrame};
use std::sync::atomic::{AtomicBool, Ordering};

impl<P, C, R> Trial<'_, P, C, R>
where
    P: Plant + ?Sized,
    C: Controller + ?Sized,
    R: RecordSink + ?Sized,
{
    /// The bus's event: completed frames go to the plant (the controller's, decoded) or to the
    /// controller's inbox (everyone else's).
    #[inline]
    pub(super) fn on_bus(&mut self, now: SimTime) -> Result<bool, TrialError> {
        self.bus.advance(now, &mut self.delivered);
        schedule_bus(&self.bus, &mut self.slots);
        // By index: the handler needs `self` whole, and a frame is a copy.
        let mut i = 0;
        while let Some(&done) = self.delivered.get(i) {
            i += 1;
            if let Err(e) = self.on_delivered(now, done) {
                self.delivered.clear();
                return Err(e);
            }
        }
        self.delivered.clear();
        Ok(true)
    }

    #[inline]
    fn on_delivered(
        &mut self,
        now: SimTime,
        done: crate::bus::Delivered,
    ) -> Result<(), TrialError> {
        let mut sent_at = None;
        if done.from == NODE_DUT && !done.duplicate {
            let id = done.frame.raw_id();
            if let Some(k) = self.in_transit.iter().position(|(i, _)| *i == id) {
                let (_, sent) = self.in_transit.remove(k);
                self.latencies_ns.push((done.t_end - sent).as_nanos());
                sent_at = Some(sent);
            }
        }
        // On the wire either way; a dropped frame never reaches the receivers.
        self.rec
            .frame(done.t_end, NODE_NAMES[done.from], &done.frame)?;
        if done.dropped {
            return Ok(());
        }
        if done.from == NODE_DUT {
            self.on_command(now, &done.frame, sent_at)
        } else {
            // The decoded channel holds what the receivers got: the values decoded from the
            // frame that went on the wire, at its wire time.
            if self.rec.records_values() {
                if let Some(i) = self.dbc.message_index_by_id(done.frame.id()) {
                    let names = &self.signal_names[i];
                    let out = &mut self.values[..names.len()];
                    if self.dbc.messages()[i].decode(&done.frame, out).is_ok() {
                        self.rec
                            .values(done.t_end, &self.dbc.messages()[i].name, names, out)?;
                    }
                }
            }
            self.inbox.push(TimedFrame {
                t: done.t_end,
                frame: done.frame,
            });
            Ok(())
        }
    }

    /// A frame from the controller came off the wire at `now` (sent at `sent_at` when it was
    /// one the trial was timing): its commands go to the plant, and a valid one feeds the
    /// watchdog, a heartbeat the heartbeat monitor.
    #[inline]
    fn on_command(
        &mut self,
        now: SimTime,
        frame: &hilbench_core::CanFrame,
        sent_at: Option<SimTime>,
    ) -> Result<(), TrialError> {
        let got = deliver_command(
            &mut *self.plant,
            self.dbc,
            self.bindings,
            frame,
            now,
            &mut self.values,
            &mut self.reports,
            &mut self.summary,
        );
        if let Some(i) = got.decoded {
            let names = &self.signal_names[i];
            self.rec.values(
                now,
                &self.dbc.messages()[i].name,
                names,
                &self.values[..names.len()],
            )?;
        }
        if got.command {
            if let Some(sent) = sent_at {
                // Bounded: a plant that never reports actuations (or a stopped one) must not
                // grow it with the run.
                if self.awaiting.len() == AWAITING_MAX {
                    self.awaiting.pop_front();
                }
                self.awaiting.push_back((now, sent));
            }
            self.last_command = Some(now);
            if let Some(timeout) = self.cfg.watchdog {
                self.slots.set(Slot::Watchdog, now + timeout);
            }
        }
        if let (true, Some(timeout)) = (got.heartbeat, self.bindings.heartbeat_timeout) {
            self.slots.set(Slot::Heartbeat, now + timeout);
        }
        Ok(())
    }

    /// Publication `k` is due: its sources are sampled and its frame queued (with the other
    /// publications of the same instant, which arbitrate together).
    #[inline]
    pub(super) fn on_publication(&mut self, k: usize, now: SimTime) -> Result<bool, TrialError> {
        let p = &self.bindings.publications[k];
        let m = &self.dbc.messages()[p.message];
        let now_s = now.as_secs_f64();
        for (v, src) in self.values.iter_mut().zip(&p.sources) {
            *v = match *src {
                Source::PlantOutput(o) => self.plant.sample(now, o),
                Source::Reference => self.reference.value(now_s),
                Source::Harness(h) => self.cfg.harness_signals[h].1.value(now_s),
                Source::Counter { max } => {
                    f64::from(self.counters[k] % max.saturating_add(1).max(1))
                }
            };
        }
        self.counters[k] = self.counters[k].wrapping_add(1);
        let frame = m
            .encode(&self.values[..p.sources.len()])
            .map_err(|source| TrialError::Encode {
                message: m.name.clone(),
                t: now,
                source,
            })?;
        self.batch.push((p.node, frame));
        self.slots.set(Slot::Publication(k), now + p.period);
        // Publications due at the same instant arbitrate together.
        let more = matches!(
            self.slots.peek(),
            Some((Slot::Bus | Slot::Publication(_), t)) if t == now
        );
        if !more {
            submit(
                &mut self.bus,
                &mut self.slots,
                now,
                &mut self.batch,
                &mut self.summary,
            )?;
        }
        Ok(true)
    }

    /// The controller wakes: it gets its inbox, its frames go on the bus stamped as it sent
    /// them, and the next wake-up is scheduled. A controller that fails ends the trial.
    #[inline]
    pub(super) fn on_wakeup(
        &mut self,
        now: SimTime,
        stop: &AtomicBool,
    ) -> Result<bool, TrialError> {
        self.wakeups += 1;
        self.outbox.begin(now);
        let result = self.dut.step(now, &self.inbox, &mut self.outbox);
        self.inbox.clear();
        self.dut.drain_events(&mut self.events);
        let step = match result {
            Ok(step) => step,
            Err(e) => {
                self.on_controller_failed(now, e, stop);
                return Ok(false);
            }
        };
        self.batch
            .extend(self.outbox.sent().iter().map(|(f, _)| (NODE_DUT, *f)));
        let before = self.in_transit.len();
        self.in_transit.extend(
            self.outbox
                .sent()
                .iter()
                .map(|(f, sent)| (f.raw_id(), *sent)),
        );
        if !submit(
            &mut self.bus,
            &mut self.slots,
            now,
            &mut self.batch,
            &mut self.summary,
        )? {
            self.in_transit.truncate(before);
        }
        self.slots.set(Slot::Wakeup, self.wakes.next(now, step));
        Ok(true)
    }

    /// The controller failed its step at `now`: the trial ends with its reason.
    #[cold]
    fn on_controller_failed(&mut self, now: SimTime, e: ControllerError, stop: &AtomicBool) {
        let t_s = now.as_secs_f64();
        self.end = match e {
            // A signal came while the harness waited on the controller, or the controller died
            // of the terminal's Ctrl-C with the harness: the user stopped the trial, the
            // controller did not fail it.
            _ if stop.load(Ordering::Relaxed) => EndReason::Interrupted,
            ControllerError::Interrupted(_) => EndReason::Interrupted,
            ControllerError::Flood(message) => EndReason::ControllerFlood { message, t_s },
            ControllerError::Exited {
                status,
                stderr_tail,
            } => EndReason::DutExited {
                status,
                stderr_tail,
                t_s,
            },
            ControllerError::TimedOut(message) => EndReason::DutTimedOut { message, t_s },
            e => EndReason::ControllerFailed {
                message: e.to_string(),
            },
        };
        // The controller is gone: the actuators go to their safe state, as the watchdog would
        // put them.
        self.plant.safe_stop(now);
    }

    /// The trace samples the reference, every probe, the harness signals, the controller's
    /// reports and the bus load.
    #[inline]
    pub(super) fn on_trace(&mut self, now: SimTime) -> Result<bool, TrialError> {
        for (i, v) in self.probes.iter_mut().enumerate() {
            *v = self.plant.probe(i);
        }
        let r = self.reference.value(now.as_secs_f64());
        self.trace.push(now.as_secs_f64(), r, &self.probes);
        for (v, (_, h)) in self.harness_now.iter_mut().zip(&self.cfg.harness_signals) {
            *v = h.value(now.as_secs_f64());
        }
        self.trace.push_extra(&self.harness_now, &self.reports);
        let busy = self.bus.stats().busy;
        let load_pct = bus_load_pct(&mut self.busy_before, now, busy);
        self.trace.push_bus_load(load_pct);
        self.rec
            .values(now, "truth", &self.probe_names, &self.probes)?;
        self.rec.values(now, "reference", &["reference"], &[r])?;
        if !self.harness_now.is_empty() {
            self.rec
                .values(now, "harness", &self.harness_names, &self.harness_now)?;
        }
        if !self.reports.is_empty() {
            self.rec
                .values(now, "reports", &self.report_names, &self.reports)?;
        }
        self.rec
            .values(now, "bus", &[BUS_LOAD_COLUMN], &[load_pct])?;
        self.slots.set(Slot::Trace, now + self.cfg.trace_period);
        Ok(true)
    }

    /// No valid command for the watchdog's timeout: the actuators stop and the trial ends.
    #[cold]
    pub(super) fn on_watchdog(&mut self, now: SimTime) -> bool {
        let timeout = self.cfg.watchdog.unwrap_or(SimTime::ZERO);
        self.plant.safe_stop(now);
        let last_s = self.last_command.map_or(0.0, SimTime::as_secs_f64);
        self.events.push(PlantEvent {
            t: now,
            kind: "watchdog",
            detail: match self.last_command {
                Some(t) => format!(
                    "no valid command since {:.3} s (timeout {:.3} s): actuators stopped",
                    t.as_secs_f64(),
                    timeout.as_secs_f64()
                ),
                None => format!(
                    "no valid command within the first {:.3} s: actuators stopped",
                    timeout.as_secs_f64()
                ),
            },
        });
        self.end = EndReason::WatchdogExpired {
            last_command_s: last_s,
            timeout_s: timeout.as_secs_f64(),
        };
        false
    }

    /// The controller's heartbeat is missing for three of its cycles: counted, and the monitor
    /// waits for the next one.
    #[cold]
    pub(super) fn on_heartbeat(&mut self, now: SimTime) -> bool {
        self.lapses += 1;
        self.events.push(PlantEvent {
            t: now,
            kind: "dut_heartbeat_lost",
            detail: "the controller's heartbeat is missing for three of its cycles".into(),
        });
        // Re-armed when the next heartbeat arrives.
        self.slots.clear(Slot::Heartbeat);
        true
    }

    /// The harness reached the event at `now` too late (real time): the actuators stop and the
    /// trial ends as the host's fault, before anything that follows is graded as the
    /// controller's.
    #[cold]
    pub(super) fn on_harness_overrun(&mut self, now: SimTime, s: Stalled) {
        self.plant.safe_stop(now);
        self.events.push(PlantEvent {
            t: now,
            kind: "harness_overrun",
            detail: format!(
                "the harness reached t = {:.3} s {:.1} ms late (tolerance {:.1} ms): \
                 actuators stopped, the trial ends as the host's fault",
                now.as_secs_f64(),
                s.late.as_secs_f64() * 1e3,
                s.tolerance.as_secs_f64() * 1e3
            ),
        });
        self.end = EndReason::HarnessOverrun {
            t_s: now.as_secs_f64(),
            late_s: s.late.as_secs_f64(),
            tolerance_s: s.tolerance.as_secs_f64(),
        };
    }

    /// After every event that does not end the trial: the plant's events and actuations (each
    /// actuation closes the command-to-motion latency of the commands it acts on) and the bus's
    /// fault events.
    #[inline]
    pub(super) fn after_event(&mut self) {
        self.plant.drain_events(&mut self.events);
        self.plant.drain_actuations(&mut self.actuations);
        for a in self.actuations.drain(..) {
            while let Some(&(received, sent)) = self.awaiting.front() {
                if received > a.received {
                    break;
                }
                self.awaiting.pop_front();
                self.motion_ns
                    .push(a.applied.saturating_sub(sent).as_nanos());
            }
        }
        self.bus.drain_fault_events(&mut self.fault_events);
        for f in self.fault_events.drain(..) {
            if f.kind == "bus_off" && f.node == NODE_DUT {
                self.in_transit.clear(); // flushed: never delivered
            }
            let node = NODE_NAMES.get(f.node).copied().unwrap_or("?");
            self.events.push(PlantEvent {
                t: f.t,
                kind: "bus_fault",
                detail: format!("{} (id 0x{:X}, node {node}): {}", f.kind, f.id, f.detail),
            });
        }
    }
}
