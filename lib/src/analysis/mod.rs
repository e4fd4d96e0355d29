//! The letter's measurements, streaming: the horizontal VDF, T, the flatness K with a
//! jackknife error over cycles, the 2D speed flatness, the moving fraction, per-cycle and
//! phase-resolved series, the vertical VDF, the MSD and D, and a verdict on steadiness. Fed by
//! frames (time, positions, velocities, masses), so DEM runs and external dumps share it.
//!
//! [`Measure`] is the run's measurement: it cuts the run into blocks (drive cycles) and a
//! statistics window and hands every frame, and every velocity increment between consecutive
//! frames of the window, to its parts, each a [`FrameObserver`] in a file of its own with its own
//! report: [`flatness::Flatness`] (T, the flatness definitions, the VDFs, the per-cycle series),
//! [`strobe::Stroboscope`] (K by drive phase), [`msd::Msd`] (D),
//! [`velocity_space::PhasedVelocitySpace`] (the friction and noise of the moving spheres),
//! [`kicks::KickCounter`] (the kicks) and [`stream::SeriesCsv`] (series.csv). The spatial
//! structure is an observer of the run beside it ([`structure::StructureObserver`]).
//!
//! ```
//! use granvdf::analysis::{Measure, MeasureConfig};
//! use granvdf_dem::V3;
//! use rand::SeedableRng;
//! use rand_distr::{Distribution, Normal};
//! # fn main() -> granvdf::Result {
//! // 20 time units of a still box in blocks of 2, every frame in the window
//! let cfg = MeasureConfig::still_box(0.0, 20.0);
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-measure-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let mut m = Measure::new(cfg, 1, &dir)?;
//! let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(1);
//! let normal = Normal::new(0.0, 1.0).unwrap();
//! let (n, x) = (400, vec![V3::ZERO; 400]);
//! for k in 0..=40 {
//!     let mut g = || normal.sample(&mut rng);
//!     let v: Vec<V3> = (0..n).map(|_| V3::new(g(), g(), g())).collect();
//!     m.sample(k as f64 * 0.5, &x, &v, &vec![1.0; n])?;
//! }
//! let r = m.finish_outputs()?;
//! // Gaussian velocities: T = m <v_x^2> = 1 and the flatness K = <c^4>/<c^2>^2 = 3
//! assert!((r.flatness - 3.0).abs() < 5.0 * r.flatness_err, "{} ± {}", r.flatness, r.flatness_err);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

pub mod flatness;
pub mod histogram;
pub mod kicks;
mod measure;
pub mod moments;
pub mod msd;
pub mod stream;
pub mod strobe;
pub mod structure;
pub mod survival;
pub mod vdf_shape;
pub mod velocity_space;
mod verdict;

pub use flatness::frame_sums;
pub use measure::{Measure, MeasureConfig, MeasureReport};
pub use strobe::STROBE_BINS;
pub use verdict::{Life, Verdict, ABSORBED_CYCLES, ABSORBED_FRACTION};

use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::DemError;
use granvdf_dem::{Real, V3};
use moments::Sums;

pub use granvdf_dem::math::nan_null;

/// Horizontal speed above which a sphere counts as moving (sqrt(g d)).
pub const MOVING_SPEED: Real = 0.05;

/// Whether `t` lies in the statistics window (lo, hi), with 1e-9 of slack at its start for a
/// frame time that rounds just below it: the one window test of every stream and dump sink.
pub fn within((lo, hi): (Real, Real), t: Real) -> bool {
    t + 1e-9 >= lo && t <= hi
}

/// The block (drive cycle, or 2 time units without drive) that time `t` falls in, counted from
/// t = 0; a time a rounding error short of a block's start counts in that block.
pub fn block_index(t: Real, block: Real) -> usize {
    (t / block + 1e-9).floor().max(0.0) as usize
}

/// One frame as [`Measure`] hands it to its parts.
pub struct Frame<'a> {
    /// Time (sqrt(d/g)), positions and velocities (lab frame) in sphere order.
    pub t: Real,
    pub x: &'a [V3],
    pub v: &'a [V3],
    /// The frame's moment sums ([`frame_sums`]).
    pub sums: &'a Sums,
    /// The block from t = 0, and from the window's first block (None before the window).
    pub block: usize,
    pub window_block: Option<usize>,
    /// The drive's phase in cycles, in [0, 1) (None without drive or after it stops).
    pub phase: Option<Real>,
}

/// The velocities' change between two consecutive frames of the window, `lag` apart (the run's
/// one lag: frames at another are not paired).
pub struct Increment<'a> {
    /// The window block of the first frame, and the drive's phase there (as in [`Frame`]).
    pub block: usize,
    pub phase: Option<Real>,
    pub v0: &'a [V3],
    pub v1: &'a [V3],
    pub lag: Real,
}

/// A part of [`Measure`]: fed the frames and the increments of a run, saved in its checkpoint.
pub trait FrameObserver {
    /// Takes a frame (every frame of the run; before the window `window_block` is None).
    fn frame(&mut self, _f: &Frame) -> Result<(), DemError> {
        Ok(())
    }
    /// Takes an increment between consecutive frames of the window.
    fn increment(&mut self, _i: &Increment) {}
    /// Appends the state for a checkpoint.
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError>;
    /// Restores the state of [`FrameObserver::save`].
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError>;
}

/// The bin of `n` that the drive phase `phase` in [0, 1) falls in.
pub(crate) fn phase_bin(phase: Real, n: usize) -> usize {
    ((phase * n as Real) as usize).min(n - 1)
}

/// `blocks` as reported: with `fold` (the last block holds only the sample at the window's end,
/// [`Measure`]'s rule), the last folded into the one before it.
fn folded<T: Clone>(blocks: &[T], fold: bool, add: impl Fn(&mut T, &T)) -> Vec<T> {
    let mut v = blocks.to_vec();
    if fold && v.len() >= 2 {
        let last = v.pop().expect("two blocks");
        add(v.last_mut().expect("one block"), &last);
    }
    v
}

fn save_blocks(w: &mut Writer, b: &[Sums]) {
    w.u64(b.len() as u64);
    b.iter().for_each(|s| s.save(w));
}

fn restore_blocks(r: &mut Reader) -> Result<Vec<Sums>, DemError> {
    let n = r.count(Sums::SAVED_BYTES)?;
    (0..n).map(|_| Sums::restore(r)).collect()
}

/// [`restore_blocks`] of a list whose length the settings fix (phase or strobe bins).
fn restore_blocks_of(r: &mut Reader, len: usize, what: &str) -> Result<Vec<Sums>, DemError> {
    let b = restore_blocks(r)?;
    if b.len() != len {
        return Err(DemError::Checkpoint(format!(
            "{} {what} where the settings give {len}: the file is damaged",
            b.len()
        )));
    }
    Ok(b)
}
