//! A client's bounded outgoing queue: the DUT's waits, an observer's oldest frames dropped.

use super::*;

/// One item of a client's outgoing queue.
#[derive(Clone, Debug)]
pub(super) enum Out {
    Frame(CanFrame, Stamp),
    Text(String),
}

/// A client's bounded outgoing queue.
#[derive(Debug)]
pub(super) struct OutQueue {
    pub(super) inner: Mutex<QueueInner>,
    pub(super) ready: Condvar,
    pub(super) cap: usize,
}

#[derive(Debug, Default)]
pub(super) struct QueueInner {
    items: VecDeque<Out>,
    closed: bool,
    /// The writer has written everything it took and left (or never ran).
    written: bool,
}

pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panicking client thread cannot leave these structures inconsistent (each update is one
    // push or pop), so a poisoned lock is still usable.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl OutQueue {
    pub(super) fn new(cap: usize) -> Self {
        OutQueue {
            inner: Mutex::new(QueueInner::default()),
            ready: Condvar::new(),
            cap: cap.max(1),
        }
    }

    /// Queues `items`, dropping the oldest when full; returns how many were dropped.
    pub(super) fn push_lossy(&self, items: &[Out]) -> u64 {
        let mut q = lock(&self.inner);
        let mut dropped = 0;
        for it in items {
            if q.items.len() >= self.cap {
                q.items.pop_front();
                dropped += 1;
            }
            q.items.push_back(it.clone());
        }
        drop(q);
        self.ready.notify_one();
        dropped
    }

    /// Queues all of `items` or none; `Err(queued)` when they do not fit.
    pub(super) fn push_all(&self, items: &[Out]) -> Result<(), usize> {
        let mut q = lock(&self.inner);
        if q.items.len() + items.len() > self.cap {
            return Err(q.items.len());
        }
        q.items.extend(items.iter().cloned());
        drop(q);
        self.ready.notify_one();
        Ok(())
    }

    pub(super) fn close(&self) {
        lock(&self.inner).closed = true;
        self.ready.notify_all();
    }

    /// The writer is done: it wrote what it took and will take no more.
    pub(super) fn mark_written(&self) {
        lock(&self.inner).written = true;
        self.ready.notify_all();
    }

    /// Waits until the writer is done or `deadline` passes; `true` when it is done. With the
    /// queue closed first, the writer writes what is queued, then leaves.
    pub(super) fn wait_written(&self, deadline: Instant) -> bool {
        let mut q = lock(&self.inner);
        while !q.written {
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            q = self
                .ready
                .wait_timeout(q, deadline - now)
                .map_or_else(|p| p.into_inner().0, |(g, _)| g);
        }
        true
    }

    /// Waits for items and moves them all into `into`; `false` once closed and empty.
    pub(super) fn pop_all(&self, into: &mut Vec<Out>) -> bool {
        let mut q = lock(&self.inner);
        loop {
            if !q.items.is_empty() {
                into.extend(q.items.drain(..));
                return true;
            }
            if q.closed {
                return false;
            }
            q = self.ready.wait(q).unwrap_or_else(|p| p.into_inner());
        }
    }
}
