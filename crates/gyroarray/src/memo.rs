//! Plan once, use many times: a small process-wide cache of costly, pure setup results.
//!
//! Some filter plans are expensive to build and depend only on a few numbers: a ladder's
//! gains and rest statistics (tens of thousands of frequency responses), the fault screen's
//! level quantiles (an eigenvalue problem and nested saddlepoint searches). `compare` builds
//! the same ones dozens of times (every method on every signal, each with its guard's
//! fallback). A [`Memo`] keeps the last few results by the exact bits of their inputs, so a
//! rebuild returns the very same numbers (not a near neighbour's) and the output bytes do not
//! depend on what was built before. Concurrent requests for one key build it once: the others
//! wait for it.

use std::sync::{Arc, Mutex, OnceLock, PoisonError};

/// A key made of the exact bits of f64 inputs (so -0.0 and 0.0 differ, and NaN payloads too:
/// a miss, never a wrong hit).
pub(crate) fn bits<const N: usize>(values: [f64; N]) -> [u64; N] {
    values.map(f64::to_bits)
}

/// The last `cap` results of a pure function, by key (oldest evicted first).
pub(crate) struct Memo<K, V> {
    slots: Mutex<Vec<(K, Arc<OnceLock<V>>)>>,
    cap: usize,
}

impl<K: PartialEq, V: Clone> Memo<K, V> {
    /// An empty memo keeping at most `cap` results.
    pub(crate) const fn new(cap: usize) -> Self {
        Self { slots: Mutex::new(Vec::new()), cap }
    }

    /// The result for `key`: the kept one, else `make()` (kept for next time).
    pub(crate) fn get_or(&self, key: K, make: impl FnOnce() -> V) -> V {
        let cell = {
            // A panic elsewhere cannot leave the list inconsistent (each change is one push
            // or remove), so a poisoned lock is taken as it is.
            let mut slots = self.slots.lock().unwrap_or_else(PoisonError::into_inner);
            match slots.iter().position(|(k, _)| *k == key) {
                Some(i) => Arc::clone(&slots[i].1),
                None => {
                    let cell = Arc::new(OnceLock::new());
                    if slots.len() >= self.cap.max(1) {
                        slots.remove(0);
                    }
                    slots.push((key, Arc::clone(&cell)));
                    cell
                }
            }
        };
        cell.get_or_init(make).clone()
    }
}

/// `f` of each item, in order: on every core, unless this runs inside a rayon task. A plan
/// is built inside [`Memo`]'s once-cell; a rayon task that waited there for its
/// own parallel parts could pick up another task needing this very plan and wait for itself.
/// `compare` builds its plans (and its probes' tables, in `std::sync::OnceLock`s) in
/// parallel tasks already; the command line builds its one filter's plan on the main thread.
pub(crate) fn outside_tasks<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
    if rayon::current_thread_index().is_none() {
        use rayon::prelude::*;
        items.par_iter().map(f).collect()
    } else {
        items.iter().map(f).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn a_result_is_made_once_per_key_and_the_oldest_goes_first() {
        let memo: Memo<[u64; 1], f64> = Memo::new(2);
        let made = AtomicUsize::new(0);
        let get = |x: f64| {
            memo.get_or(bits([x]), || {
                made.fetch_add(1, Ordering::Relaxed);
                x * 2.0
            })
        };
        assert_eq!(get(1.0), 2.0);
        assert_eq!(get(1.0), 2.0);
        assert_eq!(made.load(Ordering::Relaxed), 1);
        assert_eq!(get(2.0), 4.0);
        assert_eq!(get(3.0), 6.0); // evicts 1.0
        assert_eq!(made.load(Ordering::Relaxed), 3);
        assert_eq!(get(2.0), 4.0);
        assert_eq!(made.load(Ordering::Relaxed), 3);
        assert_eq!(get(1.0), 2.0);
        assert_eq!(made.load(Ordering::Relaxed), 4);
        // -0.0 and 0.0 are different inputs.
        assert_ne!(bits([0.0]), bits([-0.0]));
    }

    #[test]
    fn concurrent_requests_for_one_key_build_it_once() {
        let memo: Memo<[u64; 1], u64> = Memo::new(4);
        let made = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    let v = memo.get_or(bits([5.0]), || {
                        made.fetch_add(1, Ordering::Relaxed);
                        std::thread::sleep(std::time::Duration::from_millis(20));
                        7
                    });
                    assert_eq!(v, 7);
                });
            }
        });
        assert_eq!(made.load(Ordering::Relaxed), 1);
    }
}
