//! A team of threads for a block of time steps: one parallel region per block (between list
//! rebuilds) instead of a fork-join per pass, the stages separated by a spinning barrier. Each
//! thread owns a fixed contiguous range of spheres (split by their work) and their pairs, so the result does not depend on the
//! thread count: every pair and every sphere is computed by the same code from the same inputs.

use std::sync::atomic::{AtomicUsize, Ordering};

/// A reusable barrier for `n` threads that spins, then yields: a stage of a 1000-sphere step
/// lasts microseconds, less than a futex wake-up on a virtual machine.
pub(crate) struct SpinBarrier {
    n: usize,
    count: Padded,
    generation: Padded,
}

/// An atomic alone on its cache lines, so that the threads spinning on the generation do not
/// steal the line of the count from the thread that arrives (two lines: adjacent-line prefetch).
#[repr(align(128))]
struct Padded(AtomicUsize);

impl std::ops::Deref for Padded {
    type Target = AtomicUsize;
    fn deref(&self) -> &AtomicUsize {
        &self.0
    }
}

impl SpinBarrier {
    pub fn new(n: usize) -> Self {
        SpinBarrier {
            n,
            count: Padded(AtomicUsize::new(0)),
            generation: Padded(AtomicUsize::new(0)),
        }
    }

    /// Waits until all `n` threads have called `wait` (for this round); the writes of each
    /// before its call are visible to all after theirs.
    pub fn wait(&self) {
        if self.n == 1 {
            return;
        }
        let g = self.generation.load(Ordering::Acquire);
        if self.count.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.count.store(0, Ordering::Relaxed);
            self.generation.store(g.wrapping_add(1), Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == g {
            if spins < 2_000 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// Least spheres per thread: below, the barriers cost more than the work they share.
pub(crate) const MIN_PER_THREAD: usize = 256;

/// Threads for a block: the current rayon pool's size (what `--threads` set), fewer when the
/// spheres are too few to share.
pub(crate) fn team_size(spheres: usize) -> usize {
    rayon::current_num_threads()
        .min(spheres / MIN_PER_THREAD)
        .max(1)
}

/// Runs `body(k)` for k = 0..threads, k = 0 on the calling thread, the others on scoped threads;
/// returns thread 0's value.
pub(crate) fn run_team<R: Send>(threads: usize, body: impl Fn(usize) -> R + Sync) -> R {
    if threads == 1 {
        return body(0);
    }
    std::thread::scope(|s| {
        let others: Vec<_> = (1..threads)
            .map(|k| {
                let body = &body;
                s.spawn(move || body(k))
            })
            .collect();
        let r = body(0);
        for h in others {
            h.join().expect("a team thread panicked");
        }
        r
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn the_barrier_orders_the_rounds() {
        // every thread adds its index in round r and checks, after the barrier, that all did
        let threads = 3;
        let b = SpinBarrier::new(threads);
        let sums: Vec<AtomicU64> = (0..200).map(|_| AtomicU64::new(0)).collect();
        let bad = AtomicU64::new(0);
        run_team(threads, |k| {
            for s in &sums {
                s.fetch_add(k as u64 + 1, Ordering::Relaxed);
                b.wait();
                if s.load(Ordering::Relaxed) != 6 {
                    bad.fetch_add(1, Ordering::Relaxed);
                }
                b.wait();
            }
        });
        assert_eq!(bad.load(Ordering::Relaxed), 0);
    }
}
