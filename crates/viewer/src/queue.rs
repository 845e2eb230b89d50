//! A bounded queue with a drop-oldest policy, for frames that are only displayed.
//!
//! The producer (the capture / pipeline thread) must never wait for the UI: when the queue is
//! full, [`DisplaySender::push`] drops the *oldest* queued item and counts it, so the newest frame
//! always gets through. The lock is held only for one O(1) `VecDeque` push or pop, never across
//! user code, so neither side can stall the other for longer than that. This queue is lossy by
//! design: recording is the host's job and goes through its own lossless path, not through here.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

#[derive(Debug)]
struct Shared<T> {
    queue: Mutex<VecDeque<T>>,
    capacity: usize,
    dropped: AtomicU64,
    pushed: AtomicU64,
    sender_alive: AtomicBool,
}

impl<T> Shared<T> {
    fn lock(&self) -> MutexGuard<'_, VecDeque<T>> {
        // A panic while holding the lock cannot leave a VecDeque half-updated in a way that
        // matters here; keep going with its contents.
        match self.queue.lock() {
            Ok(g) => g,
            Err(poisoned) => poisoned.into_inner(),
        }
    }
}

/// Constructor of a bounded drop-oldest queue: `DisplayQueue::bounded(capacity)`.
#[derive(Debug)]
pub struct DisplayQueue;

impl DisplayQueue {
    /// A queue holding at most `capacity` items (at least 1).
    pub fn bounded<T>(capacity: usize) -> (DisplaySender<T>, DisplayReceiver<T>) {
        let capacity = capacity.max(1);
        let shared = Arc::new(Shared {
            queue: Mutex::new(VecDeque::with_capacity(capacity)),
            capacity,
            dropped: AtomicU64::new(0),
            pushed: AtomicU64::new(0),
            sender_alive: AtomicBool::new(true),
        });
        (
            DisplaySender {
                shared: shared.clone(),
            },
            DisplayReceiver { shared },
        )
    }
}

/// Producer side (one per queue; move it to the capture thread).
#[derive(Debug)]
pub struct DisplaySender<T> {
    shared: Arc<Shared<T>>,
}

impl<T> DisplaySender<T> {
    /// Queues `item`, dropping the oldest queued item if the queue is full. Never waits for the
    /// consumer. Returns `true` if an old item was dropped.
    pub fn push(&self, item: T) -> bool {
        let evicted = {
            let mut q = self.shared.lock();
            let evicted = if q.len() >= self.shared.capacity {
                q.pop_front()
            } else {
                None
            };
            q.push_back(item);
            evicted
        };
        self.shared.pushed.fetch_add(1, Ordering::Relaxed);
        // The evicted item is dropped here, outside the lock.
        if evicted.is_some() {
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
            true
        } else {
            false
        }
    }

    /// Whether the receiver still exists.
    pub fn is_connected(&self) -> bool {
        Arc::strong_count(&self.shared) > 1
    }
}

impl<T> Drop for DisplaySender<T> {
    fn drop(&mut self) {
        self.shared.sender_alive.store(false, Ordering::Release);
    }
}

/// Consumer side (the UI).
#[derive(Debug)]
pub struct DisplayReceiver<T> {
    shared: Arc<Shared<T>>,
}

impl<T> DisplayReceiver<T> {
    /// The oldest queued item, if any (never waits).
    pub fn try_pop(&self) -> Option<T> {
        self.shared.lock().pop_front()
    }

    /// Everything queued, oldest first (never waits).
    pub fn drain(&self) -> Vec<T> {
        let mut q = self.shared.lock();
        q.drain(..).collect()
    }

    /// The newest queued item, discarding the older ones (never waits).
    pub fn latest(&self) -> Option<T> {
        let mut q = self.shared.lock();
        let last = q.pop_back();
        q.clear();
        last
    }

    /// Items queued right now.
    pub fn len(&self) -> usize {
        self.shared.lock().len()
    }

    /// Whether nothing is queued right now.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The queue's capacity.
    pub fn capacity(&self) -> usize {
        self.shared.capacity
    }

    /// Items dropped so far because the consumer was too slow.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Items pushed so far.
    pub fn pushed(&self) -> u64 {
        self.shared.pushed.load(Ordering::Relaxed)
    }

    /// Whether the sender has been dropped (no more items will come once the queue is empty).
    pub fn is_disconnected(&self) -> bool {
        !self.shared.sender_alive.load(Ordering::Acquire)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn drops_the_oldest_when_full_and_counts_it() {
        let (tx, rx) = DisplayQueue::bounded(3);
        for i in 0..5 {
            tx.push(i);
        }
        assert_eq!(rx.len(), 3);
        assert_eq!(rx.dropped(), 2);
        assert_eq!(rx.pushed(), 5);
        assert_eq!(rx.drain(), vec![2, 3, 4]);
        assert!(rx.is_empty());
    }

    #[test]
    fn latest_returns_the_newest_and_clears() {
        let (tx, rx) = DisplayQueue::bounded(8);
        for i in 0..4 {
            tx.push(i);
        }
        assert_eq!(rx.latest(), Some(3));
        assert_eq!(rx.latest(), None);
    }

    #[test]
    fn disconnect_is_seen_by_both_sides() {
        let (tx, rx) = DisplayQueue::bounded::<u8>(2);
        assert!(tx.is_connected());
        assert!(!rx.is_disconnected());
        drop(tx);
        assert!(rx.is_disconnected());
        let (tx, rx) = DisplayQueue::bounded::<u8>(2);
        drop(rx);
        assert!(!tx.is_connected());
        assert!(!tx.push(1)); // pushing into a queue nobody reads is harmless
    }

    /// A consumer that takes one item every 20 ms (a UI far slower than the capture) must not
    /// slow the producer: 100 000 pushes finish while the consumer has managed only a handful of
    /// pops, and after the producer is done the newest item is the one in the queue.
    #[test]
    fn slow_consumer_never_blocks_the_producer_and_the_newest_frame_wins() {
        const N: u64 = 100_000;
        let (tx, rx) = DisplayQueue::bounded::<u64>(4);
        let consumer = std::thread::spawn(move || {
            let mut seen = Vec::new();
            while !rx.is_disconnected() {
                if let Some(v) = rx.try_pop() {
                    seen.push(v);
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            (rx, seen)
        });
        let start = Instant::now();
        for i in 0..N {
            tx.push(i);
        }
        let produce = start.elapsed();
        drop(tx);
        let (rx, seen) = consumer.join().expect("consumer thread");
        // The producer's time is independent of the consumer's 20 ms period: if push waited for
        // pops, 100 000 items at 20 ms each would take over half an hour.
        assert!(
            produce < Duration::from_secs(5),
            "producer took {produce:?} for {N} pushes"
        );
        assert!(
            (seen.len() as u64) < N / 100,
            "consumer saw {} items",
            seen.len()
        );
        // Every item was either seen by the consumer, dropped, or is still queued.
        let left = rx.len() as u64;
        assert!(left <= 4);
        assert_eq!(rx.dropped() + seen.len() as u64 + left, N);
        assert_eq!(rx.pushed(), N);
        // Newest wins: the last item pushed is what the consumer ends with (still queued, or
        // popped in the moment between the last push and the disconnect).
        let last = rx.latest().or(seen.last().copied());
        assert_eq!(last, Some(N - 1));
        // What the consumer saw is in push order.
        assert!(seen.windows(2).all(|w| w[0] < w[1]));
    }
}
