//! [`Latest`]: the hand-over of snapshots from the simulation thread to the render loop.
//!
//! One slot holds the newest value behind an `Arc`, with a sequence number. The producer
//! swaps a new `Arc` in; a consumer clones the `Arc` out. The lock is held only for that
//! pointer swap or clone (never while a snapshot is built, drawn or dropped), so a slow
//! consumer never blocks the producer and the producer never waits for a frame. A value is
//! immutable once published, so a consumer can never see a torn snapshot; it simply skips
//! the values published while it was busy.

use std::sync::{Arc, Mutex, MutexGuard};

/// The latest published value and its sequence number (1 for the first, 0 = none yet).
#[derive(Debug)]
pub struct Latest<T> {
    slot: Mutex<Slot<T>>,
}

#[derive(Debug)]
struct Slot<T> {
    sequence: u64,
    value: Option<Arc<T>>,
}

impl<T> Default for Latest<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> Latest<T> {
    /// An empty slot.
    pub fn new() -> Self {
        Self {
            slot: Mutex::new(Slot {
                sequence: 0,
                value: None,
            }),
        }
    }

    /// Publishes `value` as the newest; returns its sequence number. The previous value is
    /// dropped after the lock is released (or later, by whichever consumer still holds it).
    pub fn publish(&self, value: T) -> u64 {
        self.publish_arc(Arc::new(value))
    }

    /// Publishes an already shared value; returns its sequence number.
    pub fn publish_arc(&self, value: Arc<T>) -> u64 {
        let (sequence, previous) = {
            let mut slot = self.lock();
            slot.sequence += 1;
            (slot.sequence, slot.value.replace(value))
        };
        drop(previous);
        sequence
    }

    /// The newest value, if any was published.
    pub fn latest(&self) -> Option<Arc<T>> {
        self.lock().value.clone()
    }

    /// The newest value and its sequence number, if it is newer than `seen`.
    pub fn newer_than(&self, seen: u64) -> Option<(u64, Arc<T>)> {
        let slot = self.lock();
        match &slot.value {
            Some(v) if slot.sequence > seen => Some((slot.sequence, Arc::clone(v))),
            _ => None,
        }
    }

    /// The lock; a panic elsewhere while it was held cannot leave the slot half-written (it
    /// only ever holds a complete `Arc`), so a poisoned lock is used as is.
    fn lock(&self) -> MutexGuard<'_, Slot<T>> {
        self.slot.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}
