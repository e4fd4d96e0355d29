//! Kramers-Moyal coefficients of a velocity process, conditioned on speed: what drift and noise
//! the data obey, with no model assumed. From the velocities of many particles sampled every
//! `dt`, the increments dv = v(t + tau) - v(t) of each particle's own series (never across
//! particles), at the lags tau = k dt asked, give in each speed bin s = |v(t)|
//! - the drift along the velocity, D1_par(s) = <dv . e>/tau (e = v/|v|; -gamma for Coulomb
//!   friction, -k s for an Ornstein-Uhlenbeck process);
//! - the diffusion along and across it, D2_par(s) = <(dv . e)^2>/(2 tau) and
//!   D2_perp(s) = <|dv - (dv . e) e|^2>/(2 tau (d - 1)) (the noise strength D of
//!   `du/dt = a(u) + eta`, `<eta eta> = 2 D delta`, as tau -> 0);
//! - the fourth moment D4_par(s) = <(dv . e)^4>/(24 tau), and the increment's kurtosis ratio
//!   <(dv . e)^4> / (3 <(dv . e)^2>^2): 1 for Gaussian increments (a diffusion, where the
//!   Pawula theorem lets the expansion stop at D2), far above 1 where jumps carry the motion.
//!
//! Errors come from the spread over `groups` disjoint sets of particles (particle p in set
//! p mod groups). The zero-lag values are a straight-line extrapolation in tau through the lags,
//! weighted by those errors; its error is the spread of the same extrapolation made in each set
//! alone, so the correlation between lags (they share increments) is counted.
//!
//! ```
//! use granvdf::infer::km::{estimate, KmSettings};
//! // one particle at rest in 1D would have no speed; two moving ones, four frames
//! let v = [1.0, -1.0, 0.9, -0.9, 0.8, -0.8, 0.7, -0.7];
//! let est = estimate(&v, 4, 2, 1, 0.1, &KmSettings { lags: vec![1], bins: 1, groups: 2, s_max: Some(2.0), ..Default::default() })?;
//! // each particle slows by 0.1 per 0.1 time: D1_par = -1 in the one bin
//! assert!((est.lags[0].bins[0].d1_par + 1.0).abs() < 1e-12);
//! # Ok::<(), granvdf::Error>(())
//! ```

use crate::Result;
use rayon::prelude::*;
use serde::Serialize;

/// How to estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct KmSettings {
    /// Lags in sampling intervals (e.g. 1, 2, 4, 8).
    pub lags: Vec<usize>,
    /// Speed bins from 0 to `s_max`.
    pub bins: usize,
    /// Disjoint particle sets for the errors (at least 2).
    pub groups: usize,
    /// Upper end of the speed bins (None: the 99th percentile of the speeds).
    pub s_max: Option<f64>,
    /// Also a kernel estimate at the bins' centres: each increment weighted by the Epanechnikov
    /// kernel 1 - ((s - c)/h)^2 of its start's speed s about the centre c, of bandwidth h (in
    /// speed, \[u\]); None: the bins alone.
    pub kernel: Option<f64>,
    /// The frames an increment may start at (one flag per frame; None: every frame): a drive
    /// phase, a part of the window. The speed bins' top is then taken over these frames alone.
    pub starts: Option<Vec<bool>>,
    /// The drive-phase bin `[i, n]` (bin i of n equal bins of the cycle, from phase 0) the
    /// increments start in: [`crate::infer::infer`] turns it into `starts` from a dump's times
    /// and its scene's drive.
    pub phase_bin: Option<[usize; 2]>,
    /// Only the increments whose start and end speeds are both above this (\[u\]): the moving
    /// part of a bed with resting spheres, whose stops and launches a resting model takes apart
    /// (None: every increment).
    pub moving_above: Option<f64>,
}

impl Default for KmSettings {
    fn default() -> Self {
        KmSettings {
            lags: vec![1, 2, 4, 8],
            bins: 16,
            groups: 8,
            s_max: None,
            kernel: None,
            starts: None,
            phase_bin: None,
            moving_above: None,
        }
    }
}

/// The coefficients in one speed bin, each with its error (NaN where a set had no increment).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KmBin {
    /// Bin edges and the mean speed of its increments' starts, in \[u\].
    pub s_lo: f64,
    pub s_hi: f64,
    pub s_mean: f64,
    /// Increments that start in the bin.
    pub count: u64,
    /// Drift along the velocity, \[u\]/\[t\].
    pub d1_par: f64,
    pub d1_par_err: f64,
    /// Diffusion along the velocity, \[u\]^2/\[t\].
    pub d2_par: f64,
    pub d2_par_err: f64,
    /// Diffusion across it (per perpendicular direction; NaN in 1D), \[u\]^2/\[t\].
    pub d2_perp: f64,
    pub d2_perp_err: f64,
    /// Fourth coefficient along the velocity, \[u\]^4/\[t\].
    pub d4_par: f64,
    pub d4_par_err: f64,
    /// <(dv . e)^4> / (3 <(dv . e)^2>^2): 1 for Gaussian increments.
    pub kurtosis_ratio: f64,
}

impl KmBin {
    /// The noise the coefficient figure and table show: across the velocity (D2_perp), or
    /// along it in 1D, where there is no direction across; with its error.
    pub fn shown_noise(&self, dim: usize) -> (f64, f64) {
        if dim == 1 {
            (self.d2_par, self.d2_par_err)
        } else {
            (self.d2_perp, self.d2_perp_err)
        }
    }

    /// The isotropic noise (D2_par + (d - 1) D2_perp)/d and its error (D2_par in 1D): the D of a
    /// model whose noise does not depend on direction.
    pub fn noise(&self, dim: usize) -> (f64, f64) {
        if dim == 1 {
            return (self.d2_par, self.d2_par_err);
        }
        let (p, d) = ((dim - 1) as f64, dim as f64);
        (
            (self.d2_par + p * self.d2_perp) / d,
            (self.d2_par_err.powi(2) + (p * self.d2_perp_err).powi(2)).sqrt() / d,
        )
    }
}

/// The bins at one lag.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KmLag {
    /// The lag tau, \[t\], and in sampling intervals.
    pub tau: f64,
    pub steps: usize,
    pub bins: Vec<KmBin>,
}

/// The estimate: every lag, and the zero-lag extrapolation (with two lags or more).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KmEstimate {
    pub dim: usize,
    pub particles: usize,
    pub frames: usize,
    /// Sampling interval, \[t\].
    pub dt: f64,
    pub s_max: f64,
    /// Disjoint sets of particles the errors come from.
    pub groups: usize,
    pub lags: Vec<KmLag>,
    /// D1_par, D2_par, D2_perp and D4_par extrapolated to tau = 0 per bin (counts and speeds of the
    /// shortest lag; kurtosis ratio NaN).
    pub zero_lag: Option<Vec<KmBin>>,
    /// The kernel estimate ([`KmSettings::kernel`]), when asked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kernel: Option<KmKernel>,
    /// The drive-phase bin `[i, n]` the increments start in, and how many frames they may start
    /// at, when restricted ([`KmSettings::starts`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_bin: Option<[usize; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_frames: Option<usize>,
    /// In 1D, the coefficients at the velocity v itself (not its size): a drift or noise that
    /// differs between v and -v shows here, and is averaged away by the speed bins.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by_velocity: Option<KmByVelocity>,
}

/// The 1D estimate at v: 2 `bins` bins of the same width over [-s_max, s_max]; in each, `s_lo`,
/// `s_hi` and `s_mean` are in v, `d1_par` = `<dv>/tau` (along +x, not along the velocity),
/// `d2_par` = `<dv^2>/(2 tau)`, `d4_par` = `<dv^4>/(24 tau)`; the same errors over particle sets
/// and zero-lag extrapolation as the speed bins.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KmByVelocity {
    pub lags: Vec<KmLag>,
    pub zero_lag: Option<Vec<KmBin>>,
}

/// The kernel estimate at the bins' centres: a "bin" per centre c, its edges c -+ h, its count
/// the increments of positive weight, its speed the weighted mean, its coefficients weighted
/// means (the same errors over particle sets, the same zero-lag extrapolation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KmKernel {
    /// The Epanechnikov bandwidth h, \[u\].
    pub bandwidth: f64,
    pub lags: Vec<KmLag>,
    pub zero_lag: Option<Vec<KmBin>>,
}

/// Sums of one (set, bin): `w` the summed weights (1 per increment in a bin, the kernel's
/// weight in a kernel estimate), the moments weighted alike.
#[derive(Clone, Copy, Default)]
struct Acc {
    n: u64,
    w: f64,
    s: f64,
    m1: f64,
    m2: f64,
    p2: f64,
    m4: f64,
}

/// Refuses a dimension outside 1-3, velocities whose length is not frames x particles x dim or
/// that are not finite, a sampling interval `dt` <= 0, and bins, groups or lags out of range.
fn check_input(
    v: &[f64],
    (frames, particles, dim): (usize, usize, usize),
    dt: f64,
    k: &KmSettings,
) -> Result {
    if !(1..=3).contains(&dim) {
        return Err(format!("dim = {dim} is out of range: must be 1, 2 or 3").into());
    }
    if v.len() != frames * particles * dim {
        return Err(format!(
            "velocities: {} numbers for {frames} frames x {particles} particles x {dim} components",
            v.len()
        )
        .into());
    }
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(
            format!("lag = {dt} is out of range: the sampling interval must be > 0").into(),
        );
    }
    if k.bins == 0 || k.groups < 2 || k.groups > particles.max(2) {
        return Err(format!(
            "bins = {} and groups = {}: need bins >= 1 and 2 <= groups <= particles ({particles})",
            k.bins, k.groups
        )
        .into());
    }
    if let Some(&bad) = k.lags.iter().find(|&&l| l == 0 || l >= frames) {
        return Err(format!(
            "lag {bad} is out of range: lags must be in [1, {}] sampling intervals (frames - 1)",
            frames.saturating_sub(1)
        )
        .into());
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err("velocities: a value is not finite".into());
    }
    let longest = k.lags.iter().max().copied().unwrap_or(1);
    match (&k.starts, k.phase_bin) {
        (None, Some([i, n])) => {
            return Err(format!("phase bin {i}/{n}: the frames' drive phases are not known here: infer a dump of a driven scene, or give the frames increments may start at").into())
        }
        (Some(st), _) if st.len() != frames => {
            return Err(format!(
                "starts: {} flags for {frames} frames: one per frame",
                st.len()
            )
            .into())
        }
        (Some(st), _) if !st[..frames.saturating_sub(longest)]
            .iter()
            .any(|&b| b) =>
        {
            return Err(format!(
                "{}: no increment can start in it (no allowed frame before the last {} frames)",
                k.phase_bin.map_or("starts".to_string(), |[i, n]| format!("phase bin {i}/{n}")),
                longest
            )
            .into())
        }
        _ => {}
    }
    if let Some(h) = k.kernel {
        if !(h > 0.0 && h.is_finite()) {
            return Err(format!(
                "kernel bandwidth = {h} is out of range: must be > 0 (in speed, like s_max)"
            )
            .into());
        }
    }
    Ok(())
}

/// The top of the speed bins: `s_max` when given, else the 99th percentile of every speed of
/// `v` (refused when every speed is 0).
fn top_speed(
    v: &[f64],
    (frames, particles, dim): (usize, usize, usize),
    s_max: Option<f64>,
    starts: Option<&[bool]>,
) -> Result<f64> {
    let speed = |f: usize, p: usize| -> f64 {
        let o = (f * particles + p) * dim;
        v[o..o + dim].iter().map(|x| x * x).sum::<f64>().sqrt()
    };
    match s_max {
        Some(s) if s > 0.0 && s.is_finite() => Ok(s),
        Some(s) => Err(format!("s_max = {s} is out of range: must be > 0").into()),
        None => {
            let mut all: Vec<f64> = (0..frames)
                .filter(|&f| starts.is_none_or(|st| st[f]))
                .flat_map(|f| (0..particles).map(move |p| (f, p)))
                .map(|(f, p)| speed(f, p))
                .collect();
            all.sort_by(f64::total_cmp);
            let q = all[((all.len() as f64 * 0.99) as usize).min(all.len() - 1)];
            if q > 0.0 {
                Ok(q)
            } else {
                Err("every speed is 0: nothing moves, no drift to estimate".into())
            }
        }
    }
}

/// Estimates the coefficients of `v`, laid out as frames x particles x dim (row-major), sampled
/// every `dt`.
pub fn estimate(
    v: &[f64],
    frames: usize,
    particles: usize,
    dim: usize,
    dt: f64,
    k: &KmSettings,
) -> Result<KmEstimate> {
    check_input(v, (frames, particles, dim), dt, k)?;
    let s_max = top_speed(v, (frames, particles, dim), k.s_max, k.starts.as_deref())?;
    let width = s_max / k.bins as f64;
    // one pass per particle set, in parallel; within a set the sums run over its particles and
    // frames in order, so the result does not depend on the thread count
    let per_set: Vec<Vec<Acc>> = (0..k.groups)
        .into_par_iter()
        .map(|g| match dim {
            1 => set_sums::<1>(v, frames, particles, g, k, s_max),
            2 => set_sums::<2>(v, frames, particles, g, k, s_max),
            _ => set_sums::<3>(v, frames, particles, g, k, s_max),
        })
        .collect();
    let edges = |b: usize| (b as f64 * width, (b + 1) as f64 * width);
    let (lags, zero_lag) = assemble(&per_set, k, dt, dim, &edges);
    let kernel = k.kernel.map(|h| {
        let per_set: Vec<Vec<Acc>> = (0..k.groups)
            .into_par_iter()
            .map(|g| match dim {
                1 => kernel_sums::<1>(v, frames, particles, g, k, (width, h)),
                2 => kernel_sums::<2>(v, frames, particles, g, k, (width, h)),
                _ => kernel_sums::<3>(v, frames, particles, g, k, (width, h)),
            })
            .collect();
        let window = |b: usize| {
            let c = (b as f64 + 0.5) * width;
            (c - h, c + h)
        };
        let (lags, zero_lag) = assemble(&per_set, k, dt, dim, &window);
        KmKernel {
            bandwidth: h,
            lags,
            zero_lag,
        }
    });
    let by_velocity = (dim == 1).then(|| {
        // twice the bins over [-s_max, s_max], the same width as the speed bins
        let kv = KmSettings {
            bins: 2 * k.bins,
            kernel: None,
            ..k.clone()
        };
        let per_set: Vec<Vec<Acc>> = (0..k.groups)
            .into_par_iter()
            .map(|g| velocity_sums(v, frames, particles, g, &kv, s_max))
            .collect();
        let edges = |b: usize| (-s_max + b as f64 * width, -s_max + (b + 1) as f64 * width);
        let (lags, zero_lag) = assemble(&per_set, &kv, dt, 1, &edges);
        KmByVelocity { lags, zero_lag }
    });
    Ok(KmEstimate {
        dim,
        particles,
        frames,
        dt,
        s_max,
        groups: k.groups,
        lags,
        zero_lag,
        kernel,
        phase_bin: k.phase_bin,
        start_frames: k
            .starts
            .as_ref()
            .map(|st| st.iter().filter(|&&b| b).count()),
        by_velocity,
    })
}

/// The 1D sums of particle set `g` by the velocity v at the increment's start: `k.bins` bins over
/// [-s_max, s_max] (those of [`KmByVelocity`]), `s` summing v, `m1`, `m2`, `m4` the powers of
/// dv itself.
fn velocity_sums(
    v: &[f64],
    frames: usize,
    particles: usize,
    g: usize,
    k: &KmSettings,
    s_max: f64,
) -> Vec<Acc> {
    let width = 2.0 * s_max / k.bins as f64;
    let mut acc = vec![Acc::default(); k.lags.len() * k.bins];
    let mut series = vec![[0.0f64; 1]; frames];
    for p in (g..particles).step_by(k.groups) {
        gather(v, particles, p, &mut series);
        for (li, &l) in k.lags.iter().enumerate() {
            let acc = &mut acc[li * k.bins..(li + 1) * k.bins];
            for f in 0..frames - l {
                let u = series[f][0];
                let ends_moving = moving(k, u.abs()) && moving(k, series[f + l][0].abs());
                if !(u.abs() < s_max) || !may_start(k, f) || !ends_moving {
                    continue;
                }
                let b = (((u + s_max) / width) as usize).min(k.bins - 1);
                let dv = series[f + l][0] - u;
                // dv itself, nothing across it
                acc[b].add(1.0, u, dv, dv * dv);
            }
        }
    }
    acc
}

/// The coefficients at every lag from the sums of each particle set (`per_set[g][lag * bins +
/// bin]`), the bins' edges from `edges`, and their zero-lag extrapolation (two lags or more).
fn assemble(
    per_set: &[Vec<Acc>],
    k: &KmSettings,
    dt: f64,
    dim: usize,
    edges: &dyn Fn(usize) -> (f64, f64),
) -> (Vec<KmLag>, Option<Vec<KmBin>>) {
    let lags = k
        .lags
        .iter()
        .enumerate()
        .map(|(li, &l)| {
            let tau = l as f64 * dt;
            // acc[g * bins + b] of this lag
            let acc: Vec<Acc> = per_set
                .iter()
                .flat_map(|set| set[li * k.bins..(li + 1) * k.bins].iter().copied())
                .collect();
            let lag = KmLag {
                tau,
                steps: l,
                bins: (0..k.bins)
                    .map(|b| bin_of(&acc, b, k, tau, dim, edges(b)))
                    .collect(),
            };
            (lag, acc)
        })
        .collect::<Vec<_>>();
    let zero_lag = (lags.len() >= 2).then(|| extrapolate(&lags, k, dim));
    (lags.into_iter().map(|(l, _)| l).collect(), zero_lag)
}

/// The kernel sums of particle set `g` at every lag, laid out as [`set_sums`]' with a point per
/// bin centre: each increment whose start's speed s lies within h of a centre c adds its
/// moments with the Epanechnikov weight 1 - ((s - c)/h)^2 (`(width, h)`: the bins' width, the
/// bandwidth).
fn kernel_sums<const D: usize>(
    v: &[f64],
    frames: usize,
    particles: usize,
    g: usize,
    k: &KmSettings,
    (width, h): (f64, f64),
) -> Vec<Acc> {
    let mut acc = vec![Acc::default(); k.lags.len() * k.bins];
    let mut series = vec![[0.0f64; D]; frames];
    for p in (g..particles).step_by(k.groups) {
        gather(v, particles, p, &mut series);
        for (li, &l) in k.lags.iter().enumerate() {
            let acc = &mut acc[li * k.bins..(li + 1) * k.bins];
            for f in 0..frames - l {
                let (u0, u1) = (&series[f], &series[f + l]);
                let s = u0.iter().map(|x| x * x).sum::<f64>().sqrt();
                let s1 = u1.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !(s > 0.0) || !may_start(k, f) || !moving(k, s) || !moving(k, s1) {
                    continue;
                }
                let (par, sq) = increment(u0, u1);
                let par = par / s;
                // the centres (b + 1/2) width within h of s
                let lo = ((s - h) / width - 0.5).ceil().max(0.0) as usize;
                let hi = (((s + h) / width - 0.5).floor().max(-1.0) + 1.0) as usize;
                for (b, a) in acc.iter_mut().enumerate().take(hi.min(k.bins)).skip(lo) {
                    let x = (s - (b as f64 + 0.5) * width) / h;
                    let w = 1.0 - x * x;
                    if w <= 0.0 {
                        continue;
                    }
                    a.add(w, s, par, sq);
                }
            }
        }
    }
    acc
}

/// The sums of particle set `g` (particles g, g + groups, ...) at every lag, laid out as
/// acc[lag * bins + bin]: each particle's series is gathered once, its speeds and bins computed
/// once for all lags.
fn set_sums<const D: usize>(
    v: &[f64],
    frames: usize,
    particles: usize,
    g: usize,
    k: &KmSettings,
    s_max: f64,
) -> Vec<Acc> {
    let width = s_max / k.bins as f64;
    let mut acc = vec![Acc::default(); k.lags.len() * k.bins];
    let mut series = vec![[0.0f64; D]; frames];
    // speed, 1/speed and bin of each frame (bin = bins: outside (0, s_max))
    let mut speed = vec![(0.0f64, 0.0f64, 0usize); frames];
    for p in (g..particles).step_by(k.groups) {
        gather(v, particles, p, &mut series);
        for (f, (sp, u)) in speed.iter_mut().zip(&series).enumerate() {
            let s = u.iter().map(|x| x * x).sum::<f64>().sqrt();
            *sp = if s > 0.0 && s < s_max && may_start(k, f) && moving(k, s) {
                (s, 1.0 / s, ((s / width) as usize).min(k.bins - 1))
            } else {
                (s, 0.0, k.bins)
            };
        }
        for (li, &l) in k.lags.iter().enumerate() {
            let acc = &mut acc[li * k.bins..(li + 1) * k.bins];
            for f in 0..frames - l {
                let (s, inv, b) = speed[f];
                if b == k.bins || !moving(k, speed[f + l].0) {
                    continue;
                }
                let (par, sq) = increment(&series[f], &series[f + l]);
                acc[b].add(1.0, s, par * inv, sq);
            }
        }
    }
    acc
}

impl Acc {
    /// Adds an increment of weight `w` starting at speed `s` (or v, in the 1D estimate at v), with
    /// its part `par` along the velocity and its squared length `sq`.
    #[inline(always)]
    fn add(&mut self, w: f64, s: f64, par: f64, sq: f64) {
        let par2 = par * par;
        self.n += 1;
        self.w += w;
        self.s += w * s;
        self.m1 += w * par;
        self.m2 += w * par2;
        self.p2 += w * (sq - par2).max(0.0);
        self.m4 += w * par2 * par2;
    }
}

/// Whether an increment may start at frame `f` ([`KmSettings::starts`]).
#[inline(always)]
fn may_start(k: &KmSettings, f: usize) -> bool {
    k.starts.as_ref().is_none_or(|st| st[f])
}

/// Whether speed `s` counts as moving ([`KmSettings::moving_above`]).
#[inline(always)]
fn moving(k: &KmSettings, s: f64) -> bool {
    k.moving_above.is_none_or(|t| s > t)
}

/// Particle `p`'s series from `v` (frames x particles x D, row-major) into `series`.
#[inline(always)]
fn gather<const D: usize>(v: &[f64], particles: usize, p: usize, series: &mut [[f64; D]]) {
    for (f, u) in series.iter_mut().enumerate() {
        let o = (f * particles + p) * D;
        u.copy_from_slice(&v[o..o + D]);
    }
}

/// The increment from `u0` to `u1`: (dv . u0, |dv|^2), the first still to be divided by |u0|.
#[inline(always)]
fn increment<const D: usize>(u0: &[f64; D], u1: &[f64; D]) -> (f64, f64) {
    let (mut par, mut sq) = (0.0, 0.0);
    for c in 0..D {
        let dv = u1[c] - u0[c];
        par += dv * u0[c];
        sq += dv * dv;
    }
    (par, sq)
}

/// Coefficient `i` (D1_par, D2_par, D2_perp, D4_par) of the sums `a` at lag `tau`.
fn coefficient(a: &Acc, i: usize, tau: f64, dim: usize) -> f64 {
    let perp = if dim > 1 { (dim - 1) as f64 } else { f64::NAN };
    let (sum, scale) = match i {
        0 => (a.m1, 1.0 / tau),
        1 => (a.m2, 1.0 / (2.0 * tau)),
        2 => (a.p2, 1.0 / (2.0 * tau * perp)),
        _ => (a.m4, 1.0 / (24.0 * tau)),
    };
    scale * sum / a.w
}

/// The standard error of the mean of `x` from its spread (NaN for fewer than 2 values).
pub(crate) fn sem(x: &[f64]) -> f64 {
    crate::study::sweep::spread(x).2.unwrap_or(f64::NAN)
}

/// Mean over all increments, error from the spread of the per-set means.
fn bin_of(acc: &[Acc], b: usize, k: &KmSettings, tau: f64, dim: usize, edges: (f64, f64)) -> KmBin {
    let sets: Vec<&Acc> = (0..k.groups).map(|g| &acc[g * k.bins + b]).collect();
    let n: u64 = sets.iter().map(|a| a.n).sum();
    let total = |f: &dyn Fn(&Acc) -> f64| sets.iter().map(|a| f(a)).sum::<f64>();
    let w = total(&|a| a.w);
    let all = Acc {
        n,
        w,
        s: total(&|a| a.s),
        m1: total(&|a| a.m1),
        m2: total(&|a| a.m2),
        p2: total(&|a| a.p2),
        m4: total(&|a| a.m4),
    };
    let value = |i: usize| coefficient(&all, i, tau, dim);
    let error = |i: usize| {
        if sets.iter().any(|a| a.n == 0) {
            return f64::NAN;
        }
        sem(&sets
            .iter()
            .map(|a| coefficient(a, i, tau, dim))
            .collect::<Vec<_>>())
    };
    let (m2, m4) = (total(&|a| a.m2), total(&|a| a.m4));
    KmBin {
        s_lo: edges.0,
        s_hi: edges.1,
        s_mean: total(&|a| a.s) / w,
        count: n,
        d1_par: value(0),
        d1_par_err: error(0),
        d2_par: value(1),
        d2_par_err: error(1),
        d2_perp: value(2),
        d2_perp_err: error(2),
        d4_par: value(3),
        d4_par_err: error(3),
        kurtosis_ratio: m4 * w / (3.0 * m2 * m2),
    }
}

/// Each coefficient of each bin extrapolated linearly in tau to tau = 0: the weighted straight
/// line through the lags (weights from their errors), fitted to all increments for the value and
/// to each particle set alone for the error (the spread of the sets' intercepts, which counts the
/// correlation between lags that share increments).
fn extrapolate(lags: &[(KmLag, Vec<Acc>)], k: &KmSettings, dim: usize) -> Vec<KmBin> {
    let taus: Vec<f64> = lags.iter().map(|l| l.0.tau).collect();
    let at = |b: usize, i: usize, get: &dyn Fn(&KmBin) -> (f64, f64)| -> (f64, f64) {
        let (y, e): (Vec<f64>, Vec<f64>) = lags.iter().map(|l| get(&l.0.bins[b])).unzip();
        if y.iter().chain(&e).any(|x| !x.is_finite()) || e.iter().any(|x| *x <= 0.0) {
            return (f64::NAN, f64::NAN);
        }
        // the intercept of the weighted fit is sum c_l y_l
        let w: Vec<f64> = e.iter().map(|x| x.powi(-2)).collect();
        let (sw, sx, sxx) = w.iter().zip(&taus).fold((0.0, 0.0, 0.0), |a, (w, x)| {
            (a.0 + w, a.1 + w * x, a.2 + w * x * x)
        });
        let det = sw * sxx - sx * sx;
        let c: Vec<f64> = w
            .iter()
            .zip(&taus)
            .map(|(w, x)| w * (sxx - sx * x) / det)
            .collect();
        let value = c.iter().zip(&y).map(|(c, y)| c * y).sum::<f64>();
        let per_set: Vec<f64> = (0..k.groups)
            .map(|g| {
                lags.iter()
                    .zip(&c)
                    .map(|((l, acc), c)| c * coefficient(&acc[g * k.bins + b], i, l.tau, dim))
                    .sum()
            })
            .collect();
        (value, sem(&per_set))
    };
    (0..lags[0].0.bins.len())
        .map(|b| {
            let first = &lags[0].0.bins[b];
            let (d1, d1e) = at(b, 0, &|x| (x.d1_par, x.d1_par_err));
            let (d2, d2e) = at(b, 1, &|x| (x.d2_par, x.d2_par_err));
            let (dp, dpe) = at(b, 2, &|x| (x.d2_perp, x.d2_perp_err));
            let (d4, d4e) = at(b, 3, &|x| (x.d4_par, x.d4_par_err));
            KmBin {
                d1_par: d1,
                d1_par_err: d1e,
                d2_par: d2,
                d2_par_err: d2e,
                d2_perp: dp,
                d2_perp_err: dpe,
                d4_par: d4,
                d4_par_err: d4e,
                kurtosis_ratio: f64::NAN,
                ..first.clone()
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pawula: Gaussian increments have a kurtosis ratio of 1; a velocity that jumps has far
    /// more. Coulomb friction (gamma = 1) with Poisson kicks (rate 0.5, Gaussian sizes of 0.8 per
    /// component) sampled every 0.05: a frame holds a kick with probability 0.025, so the ratio is
    /// near 1/0.025, lowered by friction's share of the increments (measured 28-34); it stays
    /// above 10 in every bin with data, where an exact Ornstein-Uhlenbeck velocity at the same
    /// interval gives 1 within 0.05.
    #[test]
    fn kicks_have_a_kurtosis_ratio_far_above_gaussian_noise() {
        use granvdf_langevin::normal::standard_normal;
        use granvdf_langevin::rng::Xoshiro256pp;
        let (frames, particles, dt, sub) = (1000, 400, 0.05, 10);
        let (gamma, rate, size) = (1.0, 0.5, 0.8);
        let h = dt / sub as f64;
        let mut v = vec![0.0; frames * particles * 2];
        for p in 0..particles {
            let mut rng = Xoshiro256pp::stream(7, p as u64);
            let mut u = [0.5f64, 0.0];
            for f in 0..frames {
                v[(f * particles + p) * 2..(f * particles + p) * 2 + 2].copy_from_slice(&u);
                for _ in 0..sub {
                    let s = u[0].hypot(u[1]);
                    // friction stops at 0 within a step instead of reversing the velocity
                    let cut = if s > 0.0 {
                        (1.0 - gamma * h / s).max(0.0)
                    } else {
                        0.0
                    };
                    u = [u[0] * cut, u[1] * cut];
                    if rng.uniform() < rate * h {
                        u[0] += size * standard_normal(&mut rng);
                        u[1] += size * standard_normal(&mut rng);
                    }
                }
            }
        }
        let set = KmSettings {
            lags: vec![1],
            bins: 6,
            groups: 8,
            s_max: Some(1.5),
            ..Default::default()
        };
        let kicked = estimate(&v, frames, particles, 2, dt, &set).unwrap();
        let with_data: Vec<&KmBin> = kicked.lags[0]
            .bins
            .iter()
            .filter(|b| b.count > 5000)
            .collect();
        assert!(with_data.len() >= 3);
        for b in with_data {
            assert!(b.kurtosis_ratio > 10.0, "{b:?}");
        }
        let ou = crate::infer::bench::ornstein_uhlenbeck(1.0, 0.5, dt, frames, particles, 2, 3);
        let gauss = estimate(&ou, frames, particles, 2, dt, &set).unwrap();
        for b in gauss.lags[0].bins.iter().filter(|b| b.count > 20_000) {
            assert!((b.kurtosis_ratio - 1.0).abs() < 0.05, "{b:?}");
        }
    }

    /// Spheres that slow by 0.1 after even frames and speed up by 0.05 after odd ones: the
    /// increments from even frames alone give D1 = -0.1/dt, from odd ones +0.05/dt, from all
    /// the mean of the two; the speed bins' top comes from the allowed frames.
    #[test]
    fn increments_start_only_at_the_frames_allowed() {
        let (frames, particles, dt) = (9, 4, 0.1);
        let mut v = vec![0.0; frames * particles];
        for p in 0..particles {
            let mut u = 2.0 + 0.1 * p as f64;
            for f in 0..frames {
                v[f * particles + p] = u;
                u += if f % 2 == 0 { -0.1 } else { 0.05 };
            }
        }
        let base = KmSettings {
            lags: vec![1],
            bins: 1,
            groups: 2,
            s_max: Some(5.0),
            ..Default::default()
        };
        let with = |parity: usize| KmSettings {
            starts: Some((0..frames).map(|f| f % 2 == parity).collect()),
            ..base.clone()
        };
        let d1 = |k: &KmSettings| {
            estimate(&v, frames, particles, 1, dt, k).unwrap().lags[0].bins[0].d1_par
        };
        assert!((d1(&with(0)) + 1.0).abs() < 1e-9, "{}", d1(&with(0)));
        assert!((d1(&with(1)) - 0.5).abs() < 1e-9, "{}", d1(&with(1)));
        assert!((d1(&base) + 0.25).abs() < 1e-9, "{}", d1(&base));
        let got = estimate(&v, frames, particles, 1, dt, &with(1)).unwrap();
        assert_eq!(got.start_frames, Some(4));
        assert_eq!(got.lags[0].bins[0].count, 4 * 4);
        // no flag, or the wrong number of flags, is refused with what is wrong
        let none = KmSettings {
            starts: Some(vec![false; frames]),
            ..base.clone()
        };
        let e = estimate(&v, frames, particles, 1, dt, &none)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no increment can start"), "{e}");
        let short = KmSettings {
            starts: Some(vec![true; 3]),
            ..base.clone()
        };
        let e = estimate(&v, frames, particles, 1, dt, &short)
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 flags for 9 frames"), "{e}");
        let phase = KmSettings {
            phase_bin: Some([1, 4]),
            ..base
        };
        let e = estimate(&v, frames, particles, 1, dt, &phase)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("phase bin 1/4") && e.contains("driven scene"),
            "{e}"
        );
    }

    /// Asserts `got` within 5 of its errors `err` (> 0) of `exact`: the errors come from 20
    /// particle sets, so (got - exact)/err follows Student's t with 19 degrees of freedom.
    fn near(what: &str, got: f64, err: f64, exact: f64) {
        assert!(
            err > 0.0 && (got - exact).abs() < 5.0 * err,
            "{what}: {got} ± {err}, exact {exact}"
        );
    }

    /// The exact 2D Ornstein-Uhlenbeck bed of [`crate::infer::bench::ornstein_uhlenbeck`].
    fn ou(k: f64, d: f64, dt: f64, frames: usize, particles: usize, seed: u64) -> Vec<f64> {
        crate::infer::bench::ornstein_uhlenbeck(k, d, dt, frames, particles, 2, seed)
    }

    /// Every coefficient at every lag meets the exact finite-lag value of the OU process within
    /// 5 of its errors, and the zero-lag extrapolation meets the drift -k s and the noise D.
    /// The errors come from 20 particle sets, so (coefficient - exact)/error follows Student's t
    /// with 19 degrees of freedom: P(|t| > 5) = 8e-5 per check, under 1 % over the ~100 checks.
    #[test]
    fn an_ornstein_uhlenbeck_process_gives_back_its_drift_and_noise_at_every_lag() {
        let (k, d, dt) = (1.0, 0.5, 0.01);
        let (frames, particles) = (2000, 400);
        let v = ou(k, d, dt, frames, particles, 7);
        let set = KmSettings {
            bins: 8,
            groups: 20,
            s_max: Some(1.5),
            ..Default::default()
        };
        let est = estimate(&v, frames, particles, 2, dt, &set).unwrap();
        for lag in &est.lags {
            let t = lag.tau;
            let shrink = 1.0 - (-k * t).exp();
            let var = d / k * (1.0 - (-2.0 * k * t).exp());
            for b in lag.bins.iter().filter(|b| b.count > 10_000) {
                let s = b.s_mean;
                near("D1_par", b.d1_par, b.d1_par_err, -shrink * s / t);
                near("D2_perp", b.d2_perp, b.d2_perp_err, var / (2.0 * t));
                // <(dv . e)^2> = var + (shrink s)^2 (the bin's spread of s adds a hair)
                near(
                    "D2_par",
                    b.d2_par,
                    b.d2_par_err,
                    (var + (shrink * s).powi(2)) / (2.0 * t),
                );
                // Gaussian increments: the kurtosis ratio is 1 up to the drift's share
                assert!(
                    (b.kurtosis_ratio - 1.0).abs() < 0.05,
                    "{}",
                    b.kurtosis_ratio
                );
            }
        }
        for b in est.zero_lag.unwrap().iter().filter(|b| b.count > 10_000) {
            near("D1_par(0)", b.d1_par, b.d1_par_err, -k * b.s_mean);
            near("D2_perp(0)", b.d2_perp, b.d2_perp_err, d);
        }
    }

    /// The kernel estimate of the same OU velocity meets the exact finite-lag drift at each
    /// centre's weighted mean speed (the drift is linear in s, so the kernel's weighting leaves it
    /// exact there) and the noise across the velocity (constant), within 5 errors; it leaves the
    /// binned estimate as it was, and its weights are Epanechnikov's (a centre's count is the
    /// increments within h of it).
    #[test]
    fn a_kernel_estimate_of_an_ornstein_uhlenbeck_process_meets_its_drift_and_noise() {
        let (k, d, dt) = (1.0, 0.5, 0.01);
        let (frames, particles) = (2000, 400);
        let v = ou(k, d, dt, frames, particles, 11);
        let bins = KmSettings {
            bins: 8,
            groups: 20,
            s_max: Some(1.5),
            ..Default::default()
        };
        let with = KmSettings {
            kernel: Some(0.25),
            ..bins.clone()
        };
        let (plain, est) = (
            estimate(&v, frames, particles, 2, dt, &bins).unwrap(),
            estimate(&v, frames, particles, 2, dt, &with).unwrap(),
        );
        assert_eq!(plain.lags, est.lags);
        assert!(plain.kernel.is_none());
        let kern = est.kernel.unwrap();
        assert_eq!(kern.bandwidth, 0.25);
        for lag in &kern.lags {
            let t = lag.tau;
            let shrink = 1.0 - (-k * t).exp();
            let var = d / k * (1.0 - (-2.0 * k * t).exp());
            for (j, b) in lag.bins.iter().enumerate() {
                let c = (j as f64 + 0.5) * 1.5 / 8.0;
                assert!((b.s_lo - (c - 0.25)).abs() < 1e-12 && (b.s_hi - (c + 0.25)).abs() < 1e-12);
                if b.count < 10_000 {
                    continue;
                }
                near(
                    "kernel D1_par",
                    b.d1_par,
                    b.d1_par_err,
                    -shrink * b.s_mean / t,
                );
                near("kernel D2_perp", b.d2_perp, b.d2_perp_err, var / (2.0 * t));
            }
        }
        // the increments of the first lag within h of the fourth centre, counted directly
        let (c, l) = (3.5 * 1.5 / 8.0, kern.lags[0].steps);
        let within = (0..frames - l)
            .flat_map(|f| (0..particles).map(move |p| (f * particles + p) * 2))
            .filter(|&o| ((v[o].hypot(v[o + 1]) - c) / 0.25).abs() < 1.0)
            .count() as u64;
        assert_eq!(kern.lags[0].bins[3].count, within);
        for b in kern.zero_lag.unwrap().iter().filter(|b| b.count > 10_000) {
            near("kernel D1_par(0)", b.d1_par, b.d1_par_err, -k * b.s_mean);
            near("kernel D2_perp(0)", b.d2_perp, b.d2_perp_err, d);
        }
        // a bandwidth of 0 is refused by name
        let e = estimate(
            &v,
            frames,
            particles,
            2,
            dt,
            &KmSettings {
                kernel: Some(0.0),
                ..bins
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("kernel bandwidth = 0 is out of range"), "{e}");
    }

    /// In 1D the estimate at v sees a drift that is not odd in v: an OU velocity about a mean m
    /// (a constant force) has E[dv | v] = -(v - m)(1 - e^(-k tau)), met within 5 errors in every
    /// well-filled bin of v at the bin's mean v, at every lag and at zero lag, where the speed bins
    /// cannot tell v from -v. The 2D estimate has no estimate at v.
    #[test]
    fn a_1d_estimate_at_v_meets_the_drift_of_an_ornstein_uhlenbeck_velocity_about_a_mean() {
        let (k, d, dt, m) = (1.0, 0.5, 0.01, 0.3);
        let (frames, particles) = (2000, 400);
        let v: Vec<f64> =
            crate::infer::bench::ornstein_uhlenbeck(k, d, dt, frames, particles, 1, 9)
                .into_iter()
                .map(|x| x + m)
                .collect();
        let set = KmSettings {
            bins: 6,
            groups: 20,
            s_max: Some(1.5),
            ..Default::default()
        };
        let est = estimate(&v, frames, particles, 1, dt, &set).unwrap();
        let by_v = est.by_velocity.unwrap();
        assert_eq!(by_v.lags[0].bins.len(), 12);
        assert!((by_v.lags[0].bins[0].s_lo + 1.5).abs() < 1e-12);
        let mut checked = 0;
        for lag in &by_v.lags {
            let t = lag.tau;
            let shrink = 1.0 - (-k * t).exp();
            for b in lag.bins.iter().filter(|b| b.count > 10_000) {
                near(
                    "D1(v)",
                    b.d1_par,
                    b.d1_par_err,
                    -shrink * (b.s_mean - m) / t,
                );
                assert!(b.d2_perp.is_nan());
                checked += 1;
            }
        }
        for b in by_v.zero_lag.unwrap().iter().filter(|b| b.count > 10_000) {
            near("D1(v, 0)", b.d1_par, b.d1_par_err, -k * (b.s_mean - m));
            near("D2(v, 0)", b.d2_par, b.d2_par_err, d);
            checked += 1;
        }
        assert!(checked >= 30, "{checked}");
        let two = ou(k, d, dt, 100, 20, 9);
        let e2 = estimate(&two, 100, 20, 2, dt, &KmSettings { groups: 4, ..set }).unwrap();
        assert!(e2.by_velocity.is_none());
    }

    #[test]
    fn the_estimate_does_not_depend_on_the_thread_count() {
        let v = ou(1.0, 0.5, 0.01, 300, 64, 2);
        let set = KmSettings::default();
        let on = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| estimate(&v, 300, 64, 2, 0.01, &set).unwrap())
        };
        // compared through JSON: NaN entries (empty bins) are equal there
        let json = |e: &KmEstimate| serde_json::to_string(e).unwrap();
        assert_eq!(json(&on(1)), json(&on(2)));
    }

    #[test]
    fn bad_shapes_and_lags_are_refused_by_name() {
        let v = vec![0.5; 2 * 3 * 2];
        let e = |k: &KmSettings, dim| estimate(&v, 2, 3, dim, 0.1, k).unwrap_err().to_string();
        let base = KmSettings {
            lags: vec![1],
            groups: 2,
            ..Default::default()
        };
        assert!(e(&base, 3).contains("12 numbers for 2 frames x 3 particles x 3"));
        assert!(e(
            &KmSettings {
                lags: vec![2],
                ..base.clone()
            },
            2
        )
        .contains("lag 2 is out of range"));
        assert!(e(
            &KmSettings {
                groups: 1,
                ..base.clone()
            },
            2
        )
        .contains("groups = 1"));
        assert!(estimate(&v, 2, 3, 2, 0.0, &base)
            .unwrap_err()
            .to_string()
            .contains("lag = 0"));
    }
}
