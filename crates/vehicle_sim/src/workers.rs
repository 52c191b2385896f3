//! The threads a batch runs on: the caller's own thread and `threads − 1` pool workers,
//! taking envs one at a time from one shared queue until it is empty.
//!
//! Why the caller works too: a step is synchronous, so a caller that hands the whole
//! batch to a pool and sleeps until it is done pays two wake-ups a step (its workers',
//! then its own), 50–100 µs each on a virtual machine, and a 2-thread batch of 256 envs
//! steps in ~2.5 ms. Here the caller starts at once and only the extra workers are
//! woken (the caller sleeps only if the queue empties before a worker finishes its last
//! env). Why a queue: envs cost unequal time (an autoreset builds a new scenario), and
//! with fixed halves the thread with the dearer envs holds the step back;
//! from a queue a thread that is done early takes the next env, so at the end the
//! others wait on one env at most. Taking an env costs an uncontended lock, ~1/1000 of
//! stepping it.

use crate::error::{invalid, Result};
use rayon::prelude::*;
use std::sync::Mutex;

#[derive(Debug)]
pub(crate) enum Workers {
    /// rayon's global pool (a batch built without a thread count).
    Global,
    /// The caller and `threads − 1` workers of a pool of this batch's own.
    Own { pool: Option<rayon::ThreadPool>, threads: usize },
}

impl Workers {
    /// The caller and `threads − 1` dedicated workers.
    pub(crate) fn own(threads: usize) -> Result<Self> {
        if threads == 0 {
            return Err(invalid("threads", "must be at least 1"));
        }
        let pool = if threads == 1 {
            None
        } else {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads - 1)
                .build()
                .map_err(|e| invalid("threads", e.to_string()))?;
            Some(pool)
        };
        Ok(Self::Own { pool, threads })
    }

    /// `f` of every item, each exactly once, on these threads. Items are independent:
    /// which thread runs one never changes its result.
    pub(crate) fn for_each<T: Send>(&self, items: Vec<T>, f: impl Fn(T) + Sync + Send) {
        match self {
            Self::Global => items.into_par_iter().for_each(f),
            Self::Own { pool: Some(pool), threads } if items.len() > 1 => {
                let queue = Mutex::new(items.into_iter());
                // The lock is held only to take the next item (never while `f` runs), so
                // it cannot be poisoned; into_inner is the formality.
                let next = || queue.lock().unwrap_or_else(|e| e.into_inner()).next();
                let work = || {
                    while let Some(item) = next() {
                        f(item);
                    }
                };
                pool.in_place_scope(|scope| {
                    for _ in 1..*threads {
                        scope.spawn(|_| work());
                    }
                    work();
                });
            }
            Self::Own { .. } => items.into_iter().for_each(f),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn every_item_runs_exactly_once_on_any_thread_count() {
        for workers in [Workers::Global, Workers::own(1).unwrap(), Workers::own(2).unwrap(), Workers::own(5).unwrap()] {
            for n in [0, 1, 2, 7, 64, 257] {
                let runs: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
                workers.for_each((0..n).collect(), |i: usize| {
                    runs[i].fetch_add(1, Ordering::Relaxed);
                });
                assert!(runs.iter().all(|r| r.load(Ordering::Relaxed) == 1), "{workers:?}, {n} items");
            }
        }
        assert!(Workers::own(0).is_err());
    }
}
