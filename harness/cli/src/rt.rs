//! `--rt-priority N`: the real-time pacer's thread under SCHED_FIFO at priority N, and the
//! process's memory locked (no page fault stalls a wake-up), where the kernel permits both.
//! Where it does not, the run is refused before it starts, saying what is missing: a real-time
//! result that silently ran without what was asked for would misstate its period error.

use nix::sys::mman::{mlockall, MlockAllFlags};
use thread_priority::{
    set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy, ThreadPriority,
    ThreadPriorityValue, ThreadSchedulePolicy,
};

/// Asks for SCHED_FIFO at `priority` (1..=99) for the calling thread and locks the process's
/// current and future memory. Returns what was granted, in words, for the result.
pub fn request(priority: u8) -> Result<String, String> {
    let value = ThreadPriorityValue::try_from(priority)
        .map_err(|e| format!("--rt-priority {priority}: {e}"))?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| {
        let e = match e {
            thread_priority::Error::OS(code) => std::io::Error::from_raw_os_error(code).to_string(),
            other => format!("{other:?}"),
        };
        format!(
            "--rt-priority {priority}: SCHED_FIFO refused ({e}): it needs root, the \
             CAP_SYS_NICE capability, or a real-time priority limit of at least {priority} \
             (`ulimit -r`, /etc/security/limits.conf `rtprio`); run without --rt-priority to \
             pace under the normal scheduler"
        )
    })?;
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE).map_err(|e| {
        format!(
            "--rt-priority {priority}: locking memory refused ({e}): it needs CAP_IPC_LOCK or a \
             locked-memory limit covering the process (`ulimit -l`, limits.conf `memlock`)"
        )
    })?;
    Ok(format!("SCHED_FIFO priority {priority}, memory locked"))
}
