//! The signals that end a run cleanly: SIGINT (Ctrl-C), SIGTERM (CI runners, `kill`) and SIGHUP
//! (a closed terminal).
//!
//! The first one sets the stop flag the run loop polls: the trial in progress ends as
//! interrupted, no other starts, and the command goes on to finalise its recordings and write
//! its results, then exits with 128 + the signal's number (130, 143, 129), as a shell reports a
//! process that the signal ended. A second signal, of any of the three kinds, exits at once with
//! 128 + its own number: the way out when finishing takes too long.

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The signals handled, in the order they are registered.
const SIGNALS: [i32; 3] = [SIGINT, SIGTERM, SIGHUP];

/// The stop flag and the signal that set it.
#[derive(Debug)]
pub struct Stop {
    flag: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

impl Stop {
    /// Installs the handlers. A signal that cannot be registered keeps its default action
    /// (ending the process at once), as before any handler existed; that is said on stderr.
    pub fn install() -> Stop {
        let stop = Stop {
            flag: Arc::new(AtomicBool::new(false)),
            signal: Arc::new(AtomicUsize::new(0)),
        };
        for sig in SIGNALS {
            // Actions run in registration order: the conditional shutdown sees the flag as it was
            // before this signal, so only a signal after the first one exits at once.
            let registered = signal_hook::flag::register_conditional_shutdown(
                sig,
                exit_code(sig),
                Arc::clone(&stop.flag),
            )
            .and_then(|_| {
                signal_hook::flag::register_usize(sig, Arc::clone(&stop.signal), sig as usize)
            })
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop.flag)));
            if let Err(e) = registered {
                eprintln!(
                    "warning: cannot handle signal {sig}: {e}; it will end the process at once"
                );
            }
        }
        stop
    }

    /// The flag the run loop polls.
    pub fn flag(&self) -> &AtomicBool {
        &self.flag
    }

    /// The flag, shared: for the waits on external controllers, which outlive a borrow.
    pub fn shared(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.flag)
    }

    /// Whether a signal has asked the run to stop.
    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }

    /// The signal that stopped the run (SIGINT when none is recorded: a run marked interrupted
    /// without one, such as a merged result, is reported as Ctrl-C was before).
    pub fn signal(&self) -> i32 {
        match self.signal.load(Ordering::SeqCst) {
            0 => SIGINT,
            s => i32::try_from(s).unwrap_or(SIGINT),
        }
    }
}

/// 128 + `sig`, as shells report a process that `sig` ended.
pub fn exit_code(sig: i32) -> i32 {
    128 + sig
}

/// SIGINT, for results that say `interrupted` without the signal (merged shards).
pub const DEFAULT_SIGNAL: i32 = SIGINT;
