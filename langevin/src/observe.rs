//! Observables accumulated while an ensemble runs (no paths stored unless asked): moments,
//! histograms of components and of |u|, the velocity autocorrelation and the mean square
//! displacement. Each chunk of trajectories fills its own [`Accum`]; chunks are merged in index
//! order, and their spread gives the jackknife error bars.

use crate::state::{Lane, Lanes, LANES};

/// What to measure and how often.
#[derive(Clone, Debug, PartialEq)]
pub struct ObserveConfig {
    /// Moments and histograms every this many steps (after the burn-in), >= 1.
    pub sample_every: usize,
    /// Histograms every this many steps (after the burn-in), >= 1. Consecutive steps are strongly
    /// correlated for small dt, so sparser histogram samples lose little and cost much less.
    pub hist_every: usize,
    /// Number of histogram bins (components over [-range, range], speed over [0, range]).
    pub hist_bins: usize,
    /// Histogram range, in \[u\].
    pub hist_range: f64,
    /// Lags of the velocity autocorrelation and MSD (0 switches them off).
    pub corr_lags: usize,
    /// Steps between two correlation samples, >= 1.
    pub corr_every: usize,
    /// Number of trajectories (indices 0..paths) whose sampled path is stored.
    pub paths: usize,
    /// Steps between two stored path points, >= 1.
    pub path_every: usize,
    /// Keep every trajectory's final velocity ([`crate::ensemble::Outcome::final_velocities`]).
    pub keep_final: bool,
}

impl Default for ObserveConfig {
    fn default() -> Self {
        Self {
            sample_every: 1,
            hist_every: 10,
            hist_bins: 200,
            hist_range: 10.0,
            corr_lags: 0,
            corr_every: 1,
            paths: 0,
            path_every: 1,
            keep_final: false,
        }
    }
}

/// Indices into [`Accum::sums`].
pub(crate) mod idx {
    /// Number of particle samples.
    pub const N: usize = 0;
    /// Sum of u_c^2, c = 0, 1, 2.
    pub const U2: usize = 1;
    /// Sum of u_c^4, pooled over components (the flatness is pooled).
    pub const U4: usize = 4;
    /// Sum of |u|^n, n = 1..=4.
    pub const SPEED: usize = 5;
    /// Number of samples with u = 0 exactly.
    pub const ZERO: usize = 9;
    /// Sum of u_c, pooled over components.
    pub const U1: usize = 10;
    /// Start of the correlation sums (VACF sums, then MSD sums, then counts, `lags` each).
    pub const CORR: usize = 11;
}

/// Sums accumulated over a set of trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct Accum {
    /// Scalar sums (see `idx`), then correlation sums.
    pub sums: Vec<f64>,
    /// Histogram of components, pooled: `hist_bins` bins over [-range, range] between an
    /// underflow count (first entry) and an overflow count (last entry).
    pub hist_component: Vec<u64>,
    /// Histogram of the speed |u|: `hist_bins` bins over [0, range], then the overflow count.
    pub hist_speed: Vec<u64>,
    /// Lags of the correlation sums.
    pub lags: usize,
}

impl Accum {
    /// Empty sums for the configuration `o`.
    pub fn new(o: &ObserveConfig) -> Self {
        Self {
            sums: vec![0.0; idx::CORR + 3 * o.corr_lags],
            hist_component: vec![0; o.hist_bins + 2],
            hist_speed: vec![0; o.hist_bins + 1],
            lags: o.corr_lags,
        }
    }

    /// Adds `other` into `self`.
    pub fn merge(&mut self, other: &Accum) {
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            *a += b;
        }
        for (a, b) in self.hist_component.iter_mut().zip(&other.hist_component) {
            *a += b;
        }
        for (a, b) in self.hist_speed.iter_mut().zip(&other.hist_speed) {
            *a += b;
        }
    }

    /// Adds the first `active` lanes of `s` to the histograms.
    #[inline]
    pub(crate) fn record_histograms<const D: usize>(
        &mut self,
        s: &Lanes<D>,
        speed: Option<&Lane>,
        active: usize,
        o: &ObserveConfig,
    ) {
        // bins 1..=nb, with 0 and nb + 1 the underflow and the overflow; speed bins 0..nb and nb
        let nb = self.hist_component.len() - 2;
        let top = (nb + 1) as f64;
        let inv_w = nb as f64 / (2.0 * o.hist_range);
        let inv_ws = nb as f64 / o.hist_range;
        // Bin indices of all lanes first (vector loops), then the scattered increments: 7 %
        // faster on the 2D bench than binning lane by lane.
        let mut r2 = [0.0; LANES];
        let mut bins = [[0u32; LANES]; D];
        for c in 0..D {
            for k in 0..LANES {
                let v = s.u[c][k];
                r2[k] += v * v;
                bins[c][k] = ((v + o.hist_range) * inv_w + 1.0).clamp(0.0, top) as u32;
            }
        }
        let r: Lane = match speed {
            Some(sp) => *sp,
            None => std::array::from_fn(|k| r2[k].sqrt()),
        };
        let speed: [u32; LANES] = std::array::from_fn(|k| (r[k] * inv_ws).min(nb as f64) as u32);
        for k in 0..active {
            for b in &bins {
                self.hist_component[b[k] as usize] += 1;
            }
            self.hist_speed[speed[k] as usize] += 1;
        }
    }
}

/// Per-lane moment sums of one group: accumulated every sample without horizontal reductions
/// (the loop over lanes vectorises), added into an [`Accum`] when the group ends.
#[derive(Clone, Debug)]
pub(crate) struct LaneMoments {
    u2: [[f64; LANES]; 3],
    /// Pooled over the components, like [`idx::U4`].
    u4: [f64; LANES],
    /// Sums of |u|, |u|^3 and |u|^4 (that of |u|^2 is the sum of `u2`).
    sp: [[f64; LANES]; 3],
    zero: [f64; LANES],
    u1: [f64; LANES],
    n: f64,
    /// Lanes 0..active are trajectories; the rest is padding, summed but dropped at the flush.
    active: usize,
}

impl LaneMoments {
    /// Empty sums; lanes `active..` get weight 0.
    pub(crate) fn new(active: usize) -> Self {
        Self {
            u2: [[0.0; LANES]; 3],
            u4: [0.0; LANES],
            sp: [[0.0; LANES]; 3],
            zero: [0.0; LANES],
            u1: [0.0; LANES],
            n: 0.0,
            active,
        }
    }

    /// Adds one sample of every lane; `speed` gives |u| per lane when the step left it (see
    /// [`crate::scheme::Carry`]), saving a square root. The lanes past `active` are summed too
    /// and dropped by [`LaneMoments::flush`]: no weight per sample.
    #[inline(always)]
    pub(crate) fn record<const D: usize>(&mut self, s: &Lanes<D>, speed: Option<&Lane>) {
        let mut r2 = [0.0; LANES];
        for c in 0..D {
            for k in 0..LANES {
                let v = s.u[c][k];
                let v2 = v * v;
                r2[k] = if c == 0 { v2 } else { r2[k] + v2 };
                self.u1[k] += v;
                self.u2[c][k] += v2;
                self.u4[k] += v2 * v2;
            }
        }
        let mut rs = [0.0; LANES];
        match speed {
            Some(sp) => rs = *sp,
            None => (0..LANES).for_each(|k| rs[k] = r2[k].sqrt()),
        }
        for k in 0..LANES {
            let r = rs[k];
            // sum |u|^2 is the sum of the u2 over the components (flush)
            self.sp[0][k] += r;
            self.sp[1][k] += r2[k] * r;
            self.sp[2][k] += r2[k] * r2[k];
            self.zero[k] += if r2[k] == 0.0 { 1.0 } else { 0.0 };
        }
        self.n += 1.0;
    }

    /// Adds the sums of the active lanes into `acc`.
    pub(crate) fn flush(&self, acc: &mut Accum) {
        let s = &mut acc.sums;
        // the padding lanes' sums are dropped whatever they hold
        let tot = |a: &[f64; LANES]| a[..self.active].iter().sum::<f64>();
        s[idx::N] += self.n * self.active as f64;
        let mut speed2 = 0.0;
        for c in 0..3 {
            let u2 = tot(&self.u2[c]);
            s[idx::U2 + c] += u2;
            speed2 += u2;
        }
        s[idx::U4] += tot(&self.u4);
        s[idx::SPEED] += tot(&self.sp[0]);
        s[idx::SPEED + 1] += speed2;
        s[idx::SPEED + 2] += tot(&self.sp[1]);
        s[idx::SPEED + 3] += tot(&self.sp[2]);
        s[idx::ZERO] += tot(&self.zero);
        s[idx::U1] += tot(&self.u1);
    }
}

/// Ring buffers of past velocities and positions of one group, for the correlations.
pub(crate) struct CorrRing<const D: usize> {
    lags: usize,
    filled: usize,
    head: usize,
    u: Vec<[[f64; D]; LANES]>,
    x: Vec<[[f64; D]; LANES]>,
}

impl<const D: usize> CorrRing<D> {
    pub(crate) fn new(lags: usize) -> Self {
        Self {
            lags,
            filled: 0,
            head: 0,
            u: vec![[[0.0; D]; LANES]; lags],
            x: vec![[[0.0; D]; LANES]; lags],
        }
    }

    pub(crate) fn reset(&mut self) {
        self.filled = 0;
        self.head = 0;
    }

    /// Pushes the current state and adds u(t).u(t - k tau) and |x(t) - x(t - k tau)|^2 for every
    /// available lag k into `acc`.
    pub(crate) fn record(&mut self, s: &Lanes<D>, active: usize, acc: &mut Accum) {
        let l = self.lags;
        let now_u: [[f64; D]; LANES] = std::array::from_fn(|k| s.velocity(k));
        let now_x: [[f64; D]; LANES] = std::array::from_fn(|k| s.position(k));
        self.u[self.head] = now_u;
        self.x[self.head] = now_x;
        self.filled = (self.filled + 1).min(l);
        let base = idx::CORR;
        for lag in 0..self.filled {
            let j = (self.head + l - lag) % l;
            let (pu, px) = (&self.u[j], &self.x[j]);
            let (mut cu, mut cx) = (0.0, 0.0);
            for k in 0..active {
                for c in 0..D {
                    cu += now_u[k][c] * pu[k][c];
                    let dx = now_x[k][c] - px[k][c];
                    cx += dx * dx;
                }
            }
            acc.sums[base + lag] += cu;
            acc.sums[base + l + lag] += cx;
            acc.sums[base + 2 * l + lag] += active as f64;
        }
        self.head = (self.head + 1) % l;
    }
}

/// A stored path: times, velocities and positions of one trajectory (components padded to 3).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Path {
    /// Trajectory index.
    pub index: usize,
    /// Times, in \[t\], counted from the start of the burn-in.
    pub t: Vec<f64>,
    /// Velocities, in \[u\].
    pub u: Vec<[f64; 3]>,
    /// Positions, in \[u\]\[t\].
    pub x: Vec<[f64; 3]>,
}

impl Path {
    /// Empty paths for the stored trajectories (index < `stored`) of the lane group starting at
    /// trajectory `first` with `active` lanes.
    pub(crate) fn for_group(first: usize, active: usize, stored: usize) -> Vec<Path> {
        (first..first + active)
            .filter(|&i| i < stored)
            .map(|index| Path {
                index,
                ..Default::default()
            })
            .collect()
    }

    /// Appends lane `k` of `s` at time `t` (components padded to 3).
    pub(crate) fn push_lane<const D: usize>(&mut self, s: &Lanes<D>, k: usize, t: f64) {
        self.t.push(t);
        self.u
            .push(std::array::from_fn(|c| if c < D { s.u[c][k] } else { 0.0 }));
        self.x
            .push(std::array::from_fn(|c| if c < D { s.x[c][k] } else { 0.0 }));
    }
}
