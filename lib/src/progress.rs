//! How a long job tells its caller what it does: a count of finished units (runs, steps, points)
//! and a line now and then. The library never prints; the command line turns this into a bar
//! and messages on stderr, Python and the tests pass [`Quiet`].
//!
//! ```
//! use granvdf::progress::Progress;
//! use std::sync::Mutex;
//! /// Keeps the notes, counts the units.
//! struct Log(Mutex<(u64, Vec<String>)>);
//! impl Progress for Log {
//!     fn advance(&self, n: u64) { self.0.lock().unwrap().0 += n; }
//!     fn note(&self, line: &str) { self.0.lock().unwrap().1.push(line.into()); }
//! }
//! let log = Log(Mutex::new((0, Vec::new())));
//! log.start(2, "runs");
//! log.advance(1);
//! log.advance(1);
//! log.note("2 runs done");
//! assert_eq!(log.0.lock().unwrap().0, 2);
//! ```

/// The observer of a long job; every method has a do-nothing default. Called from worker
/// threads, so it is `Sync`.
pub trait Progress: Sync {
    /// `total` units named `unit` (plural, e.g. "runs") are about to be done.
    fn start(&self, _total: u64, _unit: &str) {}
    /// `n` more units are done.
    fn advance(&self, _n: u64) {}
    /// The units of the last `start` are all done (a bar goes away).
    fn finish(&self) {}
    /// A line for the user: what is being done, what was written, what was skipped.
    fn note(&self, _line: &str) {}
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Quiet;

impl Progress for Quiet {}
