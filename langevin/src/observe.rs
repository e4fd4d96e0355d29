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
        let mut bins = [[0u32; LANES]; D];
        for c in 0..D {
            for k in 0..LANES {
                let v = s.u[c][k];
                bins[c][k] = ((v + o.hist_range) * inv_w + 1.0).clamp(0.0, top) as u32;
            }
        }
        let r: Lane = match speed {
            Some(sp) => *sp,
            None => crate::scheme::norm2(&s.u).map(f64::sqrt),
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

/// Lanes of the moment sums: the 16 lanes of a sample are folded into 4 (one AVX2 register per
/// sum) before they are added, so the 8 sums stay a quarter of the memory traffic per step.
const FOLD: usize = 4;
const _: () = assert!(LANES.is_multiple_of(FOLD));
type Folded = [f64; FOLD];

/// Adds the lanes k, k + FOLD, k + 2 FOLD, ... of `t` into `acc[k]`.
#[inline(always)]
fn fold_add(acc: &mut Folded, t: &Lane) {
    let mut f = [0.0; FOLD];
    f.copy_from_slice(&t[..FOLD]);
    for j in 1..LANES / FOLD {
        for k in 0..FOLD {
            f[k] += t[j * FOLD + k];
        }
    }
    for k in 0..FOLD {
        acc[k] += f[k];
    }
}

/// Moment sums of one group: accumulated every sample without horizontal reductions (the loops
/// over lanes vectorise), added into an [`Accum`] when the group ends.
#[derive(Clone, Debug)]
pub(crate) struct LaneMoments {
    u2: [Folded; 3],
    /// Pooled over the components, like [`idx::U4`].
    u4: Folded,
    /// Sums of |u|, |u|^3 and |u|^4 (that of |u|^2 is the sum of `u2`).
    sp: [Folded; 3],
    zero: Folded,
    u1: Folded,
    n: f64,
    /// Lanes 0..active are trajectories, the rest padding that is never summed.
    active: usize,
}

impl LaneMoments {
    /// Empty sums of a group whose lanes `active..` are padding.
    pub(crate) fn new(active: usize) -> Self {
        Self {
            u2: [[0.0; FOLD]; 3],
            u4: [0.0; FOLD],
            sp: [[0.0; FOLD]; 3],
            zero: [0.0; FOLD],
            u1: [0.0; FOLD],
            n: 0.0,
            active,
        }
    }

    /// Adds one sample of every lane; `speed` gives |u| per lane when the step left it (see
    /// [`crate::scheme::Carry`]), saving a square root. A group with padding lanes (at most one
    /// per chunk) takes the masked path, out of line so that the full groups' loop stays one.
    #[inline(always)]
    pub(crate) fn record<const D: usize>(&mut self, s: &Lanes<D>, speed: Option<&Lane>) {
        if self.active < LANES {
            self.record_partial(s, speed);
            return;
        }
        let mut r2 = [0.0; LANES];
        let (mut u1, mut u4) = ([0.0; LANES], [0.0; LANES]);
        for c in 0..D {
            let mut u2 = [0.0; LANES];
            for k in 0..LANES {
                let v = s.u[c][k];
                let v2 = v * v;
                r2[k] = if c == 0 { v2 } else { r2[k] + v2 };
                u1[k] = if c == 0 { v } else { u1[k] + v };
                u4[k] = if c == 0 { v2 * v2 } else { u4[k] + v2 * v2 };
                u2[k] = v2;
            }
            fold_add(&mut self.u2[c], &u2);
        }
        fold_add(&mut self.u1, &u1);
        fold_add(&mut self.u4, &u4);
        let mut rs = [0.0; LANES];
        match speed {
            Some(sp) => rs = *sp,
            None => (0..LANES).for_each(|k| rs[k] = r2[k].sqrt()),
        }
        let (mut s1, mut s3, mut s4, mut z) =
            ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for k in 0..LANES {
            let r = rs[k];
            // sum |u|^2 is the sum of the u2 over the components (flush)
            s1[k] = r;
            s3[k] = r2[k] * r;
            s4[k] = r2[k] * r2[k];
            z[k] = if r2[k] == 0.0 { 1.0 } else { 0.0 };
        }
        fold_add(&mut self.sp[0], &s1);
        fold_add(&mut self.sp[1], &s3);
        fold_add(&mut self.sp[2], &s4);
        fold_add(&mut self.zero, &z);
        self.n += 1.0;
    }

    /// [`LaneMoments::record`] for the lanes `0..active` only.
    #[cold]
    #[inline(never)]
    fn record_partial<const D: usize>(&mut self, s: &Lanes<D>, speed: Option<&Lane>) {
        for k in 0..self.active {
            let f = k % FOLD;
            let mut r2 = 0.0;
            for c in 0..D {
                let v = s.u[c][k];
                let v2 = v * v;
                r2 += v2;
                self.u1[f] += v;
                self.u2[c][f] += v2;
                self.u4[f] += v2 * v2;
            }
            let r = speed.map_or_else(|| r2.sqrt(), |sp| sp[k]);
            self.sp[0][f] += r;
            self.sp[1][f] += r2 * r;
            self.sp[2][f] += r2 * r2;
            self.zero[f] += if r2 == 0.0 { 1.0 } else { 0.0 };
        }
        self.n += 1.0;
    }

    /// Adds the sums into `acc`.
    pub(crate) fn flush(&self, acc: &mut Accum) {
        let s = &mut acc.sums;
        let tot = |a: &Folded| a.iter().sum::<f64>();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The sums of lanes 0..active computed one sample at a time, in the order of `idx`.
    fn direct(samples: &[Lanes<2>], active: usize) -> Vec<f64> {
        let mut s = vec![0.0; idx::CORR];
        for st in samples {
            for k in 0..active {
                let (a, b) = (st.u[0][k], st.u[1][k]);
                let r2 = a * a + b * b;
                let r = r2.sqrt();
                s[idx::N] += 1.0;
                s[idx::U2] += a * a;
                s[idx::U2 + 1] += b * b;
                s[idx::U4] += a.powi(4) + b.powi(4);
                s[idx::SPEED] += r;
                s[idx::SPEED + 1] += r2;
                s[idx::SPEED + 2] += r2 * r;
                s[idx::SPEED + 3] += r2 * r2;
                s[idx::ZERO] += (r2 == 0.0) as u8 as f64;
                s[idx::U1] += a + b;
            }
        }
        s
    }

    /// Folded lanes (a full group) and the masked path (a group with padding, whose lanes hold
    /// values that would show if they were summed: large, and exactly zero) give the direct sums
    /// of the active lanes, to rounding.
    #[test]
    fn folded_and_partial_sums_are_the_direct_sums_of_the_active_lanes() {
        let mut rng = crate::rng::Xoshiro256pp::stream(7, 0);
        let samples: Vec<Lanes<2>> = (0..50)
            .map(|t| {
                let mut s = Lanes::<2>::zero();
                for c in 0..2 {
                    for k in 0..LANES {
                        s.u[c][k] = 2.0 * rng.uniform() - 1.0;
                    }
                }
                // some stopped lanes, some padding that would dominate every sum
                s.u[0][(t % 5) as usize] = 0.0;
                s.u[1][(t % 5) as usize] = 0.0;
                for k in 9..LANES {
                    s.u[0][k] = if t % 2 == 0 { 1e6 } else { 0.0 };
                    s.u[1][k] = 0.0;
                }
                s
            })
            .collect();
        for active in [LANES, 9, 1] {
            for carried in [false, true] {
                let mut m = LaneMoments::new(active);
                for s in &samples {
                    let sp: Lane = std::array::from_fn(|k| s.u[0][k].hypot(s.u[1][k]));
                    m.record(s, carried.then_some(&sp));
                }
                let mut acc = Accum::new(&ObserveConfig::default());
                m.flush(&mut acc);
                let want = direct(&samples, active);
                for (i, (&g, &w)) in acc.sums[..idx::CORR].iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                        "active {active}, carried {carried}, sum {i}: {g} against {w}"
                    );
                }
            }
        }
    }
}
