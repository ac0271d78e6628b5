//! Real-time pacing: each event waits for its wall-clock time (the only place the trial reads
//! the wall clock).

use super::Pacing;
use hilbench_core::result::{Latency, RealtimeStats};
use hilbench_core::SimTime;
use std::time::{Duration, Instant};

/// A stall forced on the harness for tests: `HILBENCH_TEST_HARNESS_STALL="T_S,STALL_S"` makes a
/// real-time trial sleep STALL_S seconds of wall time when it reaches virtual time T_S, as a
/// loaded host would stall it. Read only in real time; malformed values are ignored.
const TEST_STALL_VAR: &str = "HILBENCH_TEST_HARNESS_STALL";

fn test_stall() -> Option<(SimTime, Duration)> {
    let v = std::env::var(TEST_STALL_VAR).ok()?;
    let (t, d) = v.split_once(',')?;
    let t = SimTime::from_secs_f64(t.trim().parse().ok()?)?;
    let d: f64 = d.trim().parse().ok()?;
    (d.is_finite() && (0.0..=60.0).contains(&d)).then(|| (t, Duration::from_secs_f64(d)))
}

/// Sleeps, then spins, until `deadline`.
fn pace_until(deadline: Instant, spin: Duration) {
    let now = Instant::now();
    if deadline <= now {
        return;
    }
    let left = deadline - now;
    if left > spin {
        std::thread::sleep(left - spin);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

/// The wall clock of a real-time trial: when it started, and how late the harness reached its
/// events.
#[derive(Debug)]
pub(super) struct WallClock {
    start: Instant,
    spin: Duration,
    max_stall: Duration,
    stall: Option<(SimTime, Duration)>,
    /// How late each controller wake-up was reached, ns.
    lateness_ns: Vec<u64>,
    /// Wake-ups reached a whole wake period or more late.
    overruns: u64,
}

/// The harness reached an event later than the trial's tolerance.
#[derive(Copy, Clone, Debug)]
pub(super) struct Stalled {
    pub late: Duration,
    pub tolerance: Duration,
}

impl WallClock {
    /// The wall clock of a trial paced by `pacing`, started now; `None` in virtual time.
    pub(super) fn start(pacing: &Pacing) -> Option<WallClock> {
        match *pacing {
            Pacing::Virtual => None,
            Pacing::WallClock {
                spin, max_stall, ..
            } => Some(WallClock {
                start: Instant::now(),
                spin,
                max_stall,
                stall: test_stall(),
                lateness_ns: Vec::new(),
                overruns: 0,
            }),
        }
    }

    /// Waits until the wall-clock time of the event at `now`. `wake_period` is `Some` for a
    /// controller wake-up: its lateness is kept, and counted as an overrun from one period on.
    /// Beyond the tolerance the harness has stalled: whatever happens next (a watchdog that sees
    /// no command, a controller answering "late") would be the host's doing.
    pub(super) fn wait(
        &mut self,
        now: SimTime,
        wake_period: Option<SimTime>,
    ) -> Result<(), Stalled> {
        let deadline = self.start + Duration::from_nanos(now.as_nanos());
        if let Some((at, d)) = self.stall {
            if now >= at {
                std::thread::sleep(d);
                self.stall = None;
            }
        }
        pace_until(deadline, self.spin);
        let late = Instant::now().saturating_duration_since(deadline);
        if late > self.max_stall {
            return Err(Stalled {
                late,
                tolerance: self.max_stall,
            });
        }
        if let Some(period) = wake_period {
            let late_ns = u64::try_from(late.as_nanos()).unwrap_or(u64::MAX);
            if late_ns >= period.as_nanos() {
                self.overruns += 1;
            }
            self.lateness_ns.push(late_ns);
        }
        Ok(())
    }

    /// How the wall clock kept pace, for the result; `poll` is the poll period of a controller
    /// on its own clock.
    pub(super) fn stats(mut self, pacing: &Pacing, poll: Option<SimTime>) -> RealtimeStats {
        let scheduling = match pacing {
            Pacing::WallClock { scheduling, .. } => Some(scheduling.clone()),
            Pacing::Virtual => None,
        };
        RealtimeStats {
            period_error: Latency::of(&mut self.lateness_ns).unwrap_or_default(),
            overruns: self.overruns,
            pacer: if self.spin.is_zero() {
                "sleep".into()
            } else {
                format!("sleep+spin ({} µs)", self.spin.as_micros())
            },
            poll_us: poll.map(|p| p.as_nanos() as f64 / 1000.0),
            scheduling,
        }
    }
}
