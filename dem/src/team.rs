//! A team of threads for a block of time steps: one parallel region per block (between list
//! rebuilds) instead of a fork-join per pass, the stages separated by a spinning barrier, on
//! workers that persist from block to block (and also build the lists' chunks). Each thread owns
//! a contiguous range of spheres (split by their work) and their pairs, so the result does not
//! depend on the thread count: every pair and every sphere is computed by the same code from the
//! same inputs.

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

/// How a thread waits a few microseconds for another: it re-reads at first (a few microseconds),
/// then yields the core at each try (to the thread it waits for, or to a rayon worker). The first
/// tries do not `pause`: on this project's VM a vCPU spinning on `pause` left a barrier late,
/// and two threads then took turns waiting for each other (1-2 us per barrier instead of 0.3).
/// Without it the 1000-sphere bed ran 8-14 % faster on two threads (docs/performance.md).
#[derive(Default)]
struct Backoff {
    tries: u32,
}

impl Backoff {
    /// Re-reads that come before the first yield.
    const SPINS: u32 = 2_000;

    /// One more wait.
    #[inline]
    fn snooze(&mut self) {
        if self.tries < Self::SPINS {
            // a plain re-read: the caller's atomic load is the whole try
        } else {
            std::thread::yield_now();
        }
        self.tries = self.tries.saturating_add(1);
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
        let mut b = Backoff::default();
        while self.generation.load(Ordering::Acquire) == g {
            b.snooze();
        }
    }
}

/// Which team size the AB2 blocks take: the largest allowed or one thread, whichever stepped
/// faster in its last few blocks. Two threads can be slower than one when a stage lasts a few
/// microseconds and the cores are far apart (a VM's two vCPUs on distant host cores); either
/// size gives the same bytes, so the choice changes only the time.
#[derive(Clone, Debug, Default)]
pub(crate) struct TeamChoice {
    /// Seconds per step of the last `KEPT` timed blocks on one thread ([0]) and on the team ([1]),
    /// oldest first overwritten.
    per_step: [[Option<f64>; TeamChoice::KEPT]; 2],
    /// Where the next sample of each size goes.
    next: [usize; 2],
    /// Blocks run since the size not chosen was last tried.
    since_trial: u32,
    /// Whether a team block has run: the first one also starts the team's threads (about 100
    /// us), so it is not timed.
    team_started: bool,
}

impl TeamChoice {
    /// Samples kept per size; a size's speed is its best of them (one slow block, a hiccup of
    /// the host, does not decide).
    const KEPT: usize = 3;
    /// Blocks between trials of the size not chosen: often while the two are close, less often
    /// once one is clearly faster (a trial block costs up to its slowdown once).
    const RETRY_CLOSE: u32 = 32;
    const RETRY_CLEAR: u32 = 128;
    /// Shortest block that is timed: below, the block's set-up dominates its time.
    const MIN_TIMED_STEPS: u64 = 16;
    /// Most spheres per thread at which one thread is tried: above, the team's stages last long
    /// enough that its barriers cost little (N = 10000 on two threads runs 1.6x one).
    const TRY_ONE_BELOW: usize = 2048;

    /// The best time per step of a size, once it has two samples.
    fn best(&self, k: usize) -> Option<f64> {
        let s = self.per_step[k].iter().flatten();
        (s.clone().count() >= 2).then(|| s.fold(f64::INFINITY, |a, &b| a.min(b)))
    }

    /// The team size for the next block of `spheres` spheres when `max` threads are allowed.
    pub fn size(&mut self, spheres: usize, max: usize) -> usize {
        if max == 1 || spheres / max > Self::TRY_ONE_BELOW {
            return max;
        }
        self.since_trial += 1;
        let (one, team) = match (self.best(0), self.best(1)) {
            (_, None) => return max,
            (None, _) => return 1,
            (Some(a), Some(b)) => (a, b),
        };
        let best_is_team = team <= one;
        let retry = if (one / team).max(team / one) < 1.3 {
            Self::RETRY_CLOSE
        } else {
            Self::RETRY_CLEAR
        };
        let try_other = self.since_trial > retry;
        if try_other {
            self.since_trial = 0;
        }
        if best_is_team != try_other {
            max
        } else {
            1
        }
    }

    /// Records a block of `steps` steps that took `secs` on `threads` threads.
    pub fn record(&mut self, threads: usize, steps: u64, secs: f64) {
        if threads > 1 && !std::mem::replace(&mut self.team_started, true) {
            return;
        }
        if steps >= Self::MIN_TIMED_STEPS {
            let k = (threads > 1) as usize;
            self.per_step[k][self.next[k]] = Some(secs / steps as f64);
            self.next[k] = (self.next[k] + 1) % Self::KEPT;
        }
    }
}

#[cfg(test)]
mod choice_tests {
    use super::TeamChoice;

    /// Runs `blocks` blocks of 100 steps with the given seconds per step of one thread and of
    /// the team; returns the share of blocks the team ran.
    fn run(c: &mut TeamChoice, blocks: usize, one: f64, team: f64) -> f64 {
        let mut on_team = 0;
        for _ in 0..blocks {
            let t = c.size(1000, 2);
            on_team += (t == 2) as usize;
            c.record(t, 100, 100.0 * if t == 2 { team } else { one });
        }
        on_team as f64 / blocks as f64
    }

    #[test]
    fn the_faster_size_runs_most_blocks_and_a_change_of_speed_is_followed() {
        let mut c = TeamChoice::default();
        // the team 1.4x faster: it runs all but the trials of one thread
        assert!(run(&mut c, 1000, 1.4, 1.0) > 0.98);
        // the team turns 1.2x slower (the host moved a vCPU): one thread takes over
        assert!(run(&mut c, 1000, 1.0, 1.2) < 0.05);
        // and back
        assert!(run(&mut c, 1000, 1.3, 1.0) > 0.95);
        // a large bed is never tried on one thread; one thread allowed is one thread
        let mut c = TeamChoice::default();
        assert!((0..100).all(|_| c.size(10_000, 2) == 2));
        assert!((0..100).all(|_| c.size(1000, 1) == 1));
    }

    #[test]
    fn one_slow_block_does_not_decide() {
        let mut c = TeamChoice::default();
        run(&mut c, 50, 1.4, 1.0);
        // a hiccup: one team block three times as slow
        let t = c.size(1000, 2);
        assert_eq!(t, 2);
        c.record(t, 100, 300.0);
        assert_eq!(c.size(1000, 2), 2);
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

/// Runs `body(k)` for k = 0..threads, k = 0 on the calling thread, the others on the calling
/// thread's persistent team (started on first use, kept for the next block: a thread start costs
/// about 100 us on this kind of machine, as much as ten steps of a 1000-sphere bed); returns
/// thread 0's value. Every `body(k)` runs at the same time as the others, so they may wait for
/// each other at a [`SpinBarrier`].
pub(crate) fn run_team<R: Send>(threads: usize, body: impl Fn(usize) -> R + Sync) -> R {
    if threads == 1 {
        return body(0);
    }
    TEAM.with(|cell| {
        let mut team = cell.borrow_mut();
        if team.as_ref().is_none_or(|t| t.workers.len() + 1 != threads) {
            *team = None; // the old team stops and is joined first
            *team = Some(Team::start(threads));
        }
        team.as_ref().expect("started").run(&body)
    })
}

/// Chunks a pass over the spheres (a list rebuild) is cut into, so that it runs the same way on
/// any thread count, and the fewest spheres in a chunk (below, a chunk costs more to hand out
/// than to compute).
const CHUNKS: usize = 16;
const MIN_CHUNK: usize = 256;

/// `f(range)` for the chunks of the spheres 0..n (see [`CHUNKS`]), on the calling thread's team,
/// in sphere order: the same values for any thread count.
pub(crate) fn map_sphere_chunks<T: Send>(
    n: usize,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync,
) -> Vec<T> {
    map_sphere_chunks_of(n, 1, |_, r| f(r))
        .into_iter()
        .flatten()
        .collect()
}

/// Spheres in each chunk of [`map_sphere_chunks`] (the last may hold fewer).
pub(crate) fn sphere_chunk(n: usize) -> usize {
    n.div_ceil(CHUNKS).max(MIN_CHUNK)
}

/// `f(pass, range)` for `passes` independent passes over the chunks of the spheres 0..n, all in
/// one job on the team (one wake-up for several passes of a list rebuild); the values come back
/// per pass, in sphere order, the same for any thread count.
pub(crate) fn map_sphere_chunks_of<T: Send>(
    n: usize,
    passes: usize,
    f: impl Fn(usize, std::ops::Range<usize>) -> T + Sync,
) -> Vec<Vec<T>> {
    let chunk = sphere_chunk(n);
    let nc = n.div_ceil(chunk);
    let mut all = map_chunks(team_size(n), nc * passes, |c| {
        let k = c % nc;
        f(c / nc, k * chunk..((k + 1) * chunk).min(n))
    })
    .into_iter();
    (0..passes)
        .map(|_| all.by_ref().take(nc).collect())
        .collect()
}

/// `f(c)` for the chunks c = 0..chunks, on a team of `threads` (thread k takes the chunks
/// k, k + threads, ...), in chunk order: the same values for any thread count.
pub(crate) fn map_chunks<T: Send>(
    threads: usize,
    chunks: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let threads = threads.clamp(1, chunks.max(1));
    if threads == 1 {
        return (0..chunks).map(f).collect();
    }
    let out: Vec<std::sync::Mutex<Option<T>>> =
        (0..chunks).map(|_| std::sync::Mutex::new(None)).collect();
    run_team(threads, |k| {
        for c in (k..chunks).step_by(threads) {
            *out[c].lock().expect("chunk lock") = Some(f(c));
        }
    });
    out.into_iter()
        .map(|m| {
            m.into_inner()
                .expect("chunk lock")
                .expect("every chunk ran")
        })
        .collect()
}

thread_local! {
    /// The team of the calling thread (each caller its own: two runs on two threads never
    /// share workers, so neither can wait on the other's).
    static TEAM: std::cell::RefCell<Option<Team>> = const { std::cell::RefCell::new(None) };
}

/// A job as the workers see it: the caller's closure with its lifetime erased.
type Job = *const (dyn Fn(usize) + Sync);

/// Workers 1..n of a team, waiting for a job: they spin a little after each job (the next
/// block follows within a list rebuild), then sleep on a condition variable.
struct Team {
    shared: std::sync::Arc<Shared>,
    workers: Vec<std::thread::JoinHandle<()>>,
}

struct Shared {
    /// The current job; written by the caller before it bumps `generation`.
    job: std::sync::Mutex<Option<SendJob>>,
    generation: Padded,
    done: Padded,
    panicked: std::sync::atomic::AtomicBool,
    stop: std::sync::atomic::AtomicBool,
    sleep: std::sync::Condvar,
}

#[derive(Clone, Copy)]
struct SendJob(Job);
// SAFETY: the job is a `Sync` closure that the caller keeps alive until every worker is done.
unsafe impl Send for SendJob {}

/// Tries of a worker waiting for its next job before it sleeps (about a millisecond: the first
/// [`Backoff::SPINS`] re-read, the others yield the core).
const IDLE_SPINS: u32 = 5_000;

impl Team {
    fn start(threads: usize) -> Team {
        let shared = std::sync::Arc::new(Shared {
            job: std::sync::Mutex::new(None),
            generation: Padded(AtomicUsize::new(0)),
            done: Padded(AtomicUsize::new(0)),
            panicked: std::sync::atomic::AtomicBool::new(false),
            stop: std::sync::atomic::AtomicBool::new(false),
            sleep: std::sync::Condvar::new(),
        });
        let workers = (1..threads)
            .map(|k| {
                let sh = shared.clone();
                std::thread::Builder::new()
                    .name(format!("granvdf-dem-{k}"))
                    .spawn(move || worker(&sh, k))
                    .expect("a DEM team thread could not start")
            })
            .collect();
        Team { shared, workers }
    }

    /// Runs `body` on the team and the caller; returns the caller's value once all are done.
    fn run<R>(&self, body: &(dyn Fn(usize) -> R + Sync)) -> R {
        let sh = &*self.shared;
        // the workers run the unit-valued wrapper; thread 0's value is kept here
        let wrapped = |k: usize| {
            if k != 0 {
                body(k);
            }
        };
        let dynjob: &(dyn Fn(usize) + Sync) = &wrapped;
        // SAFETY: the lifetime is erased for the workers; this function does not return (nor
        // unwind, see the guard) before every worker has finished the job.
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(dynjob) };
        sh.done.store(0, Ordering::Relaxed);
        {
            // the job and its generation under one lock: a waking worker sees both
            let mut g = sh.job.lock().expect("team lock");
            *g = Some(SendJob(job));
            sh.generation.fetch_add(1, Ordering::Release);
            sh.sleep.notify_all();
        }
        struct WaitAll<'a>(&'a Shared, usize);
        impl Drop for WaitAll<'_> {
            fn drop(&mut self) {
                let mut b = Backoff::default();
                while self.0.done.load(Ordering::Acquire) < self.1 {
                    b.snooze();
                }
            }
        }
        let mine = {
            let _wait = WaitAll(sh, self.workers.len());
            body(0)
        };
        if sh.panicked.swap(false, Ordering::Relaxed) {
            panic!("a DEM team thread panicked");
        }
        mine
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        {
            let _g = self.shared.job.lock();
            self.shared.stop.store(true, Ordering::Release);
            self.shared.generation.fetch_add(1, Ordering::Release);
            self.shared.sleep.notify_all();
        }
        for h in self.workers.drain(..) {
            let _ = h.join();
        }
    }
}

/// A worker's life: wait for a new generation (spin, then sleep), run the job as thread `k`,
/// report done.
fn worker(sh: &Shared, k: usize) {
    let mut seen = 0usize;
    loop {
        // spin, then spin yielding the core (to a rayon worker, say), then sleep
        let mut b = Backoff::default();
        while sh.generation.load(Ordering::Acquire) == seen && b.tries < IDLE_SPINS {
            b.snooze();
        }
        let mut g = sh.job.lock().expect("team lock");
        while sh.generation.load(Ordering::Acquire) == seen {
            g = sh.sleep.wait(g).expect("team lock");
        }
        seen = sh.generation.load(Ordering::Acquire);
        if sh.stop.load(Ordering::Acquire) {
            return;
        }
        let job = g.expect("a job comes with its generation").0;
        drop(g);
        // SAFETY: the caller keeps the closure alive until `done` counts this worker.
        let f = unsafe { &*job };
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(k))).is_err() {
            sh.panicked.store(true, Ordering::Relaxed);
        }
        sh.done.fetch_add(1, Ordering::Release);
    }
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

    #[test]
    fn the_team_is_kept_between_jobs_and_resized_on_demand() {
        // many short jobs on one team, then a larger team, then a smaller one: every thread
        // index runs once per job
        for threads in [2, 2, 3, 2] {
            for _ in 0..200 {
                let seen: Vec<AtomicU64> = (0..threads).map(|_| AtomicU64::new(0)).collect();
                let r = run_team(threads, |k| {
                    seen[k].fetch_add(1, Ordering::Relaxed);
                    k + 10
                });
                assert_eq!(r, 10, "thread 0's value is returned");
                assert!(seen.iter().all(|s| s.load(Ordering::Relaxed) == 1));
            }
        }
    }

    #[test]
    fn passes_of_sphere_chunks_come_back_per_pass_in_order() {
        // two passes over 1000 spheres (4 chunks each) and over 5000 (16 chunks): each pass gives
        // its chunks' ranges in order, covering every sphere once, on any team
        for n in [1000, 5000] {
            for threads in 1..=3 {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("pool");
                let v = pool.install(|| map_sphere_chunks_of(n, 2, |p, r| (p, r.start, r.end)));
                assert_eq!(v.len(), 2);
                for (p, chunks) in v.iter().enumerate() {
                    assert!(
                        chunks.iter().all(|c| c.0 == p),
                        "pass {p} on {threads} threads"
                    );
                    let mut at = 0;
                    for c in chunks {
                        assert_eq!(c.1, at, "pass {p}: chunks in sphere order");
                        at = c.2;
                    }
                    assert_eq!(at, n, "pass {p}: every sphere once");
                }
            }
        }
    }

    #[test]
    fn chunks_come_back_in_order_for_any_team() {
        for threads in 1..=3 {
            let v = map_chunks(threads, 7, |c| c * c);
            assert_eq!(v, vec![0, 1, 4, 9, 16, 25, 36]);
        }
    }

    #[test]
    #[should_panic(expected = "a DEM team thread panicked")]
    fn a_worker_panic_reaches_the_caller() {
        run_team(2, |k| {
            if k == 1 {
                panic!("worker 1 fails");
            }
        });
    }
}
