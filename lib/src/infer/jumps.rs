//! The kicks by speed: velocity jumps |dv| between consecutive frames above a threshold, counted
//! by the speed s = |v| at the jump's start. Per speed bin and threshold: the rate per sphere
//! (jumps per unit time spent at that speed, with its error over disjoint sphere sets), the size
//! law (mean, median, <J^2>) and the mean part along the velocity, <J . e>/<|J|>: 0 for the
//! isotropic kicks of the kicked Coulomb model, negative where collisions take speed away (a fast
//! sphere meeting slower ones head-on), positive where the lid or a neighbour launches it. This
//! is the jump kernel a kicked model of the bed needs, in place of one isotropic rate and size.
//!
//! ```
//! use granvdf::infer::jumps::jumps;
//! // one 1D sphere at speed 1 braked by 0.5 every other frame
//! let v = [1.0, 0.5, 1.0, 0.5, 1.0];
//! let j = jumps(&v, 5, 1, 1, 0.1, &[0.75, 2.0], &[0.3], 1)?;
//! let b = &j[0].by_threshold[0];
//! assert_eq!(b.count, 2); // the two brakings start at speed 1 (the launches at 0.5: no bin)
//! assert!((b.along - -1.0).abs() < 1e-12); // all along -e
//! # Ok::<(), granvdf::Error>(())
//! ```

use super::km::sem;
use crate::Result;
use serde::Serialize;

/// The jumps above one threshold that start in one speed bin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JumpStat {
    /// |dv| above which a frame-to-frame change counts, \[u\].
    pub threshold: f64,
    pub count: u64,
    /// Jumps per sphere per unit time at this speed, 1/\[t\], with its error over sets.
    pub rate: f64,
    pub rate_err: f64,
    /// Mean and median |J|, and <|J|^2>, \[u\], \[u\]^2 (NaN without jumps).
    pub size_mean: f64,
    pub size_median: f64,
    pub size_sq_mean: f64,
    /// <J . e> / <|J|>, e = v/|v| at the start: -1 all braking, 0 isotropic, +1 all launching.
    pub along: f64,
}

/// One speed bin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JumpBin {
    pub s_lo: f64,
    pub s_hi: f64,
    /// Frames (sphere-frames with a next frame) that start in the bin.
    pub starts: u64,
    pub by_threshold: Vec<JumpStat>,
}

/// The jumps of `v` (frames x particles x dim) sampled every `dt`, in the speed bins of `edges`
/// (increasing), at each of `thresholds`, rate errors over `groups` sets of particles.
#[allow(clippy::too_many_arguments)] // the array, its shape and sampling, the bins
pub fn jumps(
    v: &[f64],
    frames: usize,
    particles: usize,
    dim: usize,
    dt: f64,
    edges: &[f64],
    thresholds: &[f64],
    groups: usize,
) -> Result<Vec<JumpBin>> {
    jumps_and_sizes(v, frames, particles, dim, dt, edges, thresholds, groups).map(|j| j.0)
}

/// [`jumps`], and the sorted sizes |J| of each (bin, threshold), bin-major: the size law a kicked
/// model draws from.
#[allow(clippy::too_many_arguments)] // the array, its shape and sampling, the bins
pub fn jumps_and_sizes(
    v: &[f64],
    frames: usize,
    particles: usize,
    dim: usize,
    dt: f64,
    edges: &[f64],
    thresholds: &[f64],
    groups: usize,
) -> Result<(Vec<JumpBin>, Vec<Vec<f64>>)> {
    if v.len() != frames * particles * dim || dim == 0 || frames < 2 {
        return Err(format!(
            "velocities: {} numbers for {frames} frames x {particles} particles x {dim} components (2 frames or more)",
            v.len()
        )
        .into());
    }
    if edges.len() < 2 || edges.windows(2).any(|w| !(w[1] > w[0])) {
        return Err("jump speed bins: the edges must increase, two or more".into());
    }
    if groups == 0 || groups > particles {
        return Err(format!(
            "jumps: groups = {groups} is out of range: 1 to the {particles} particles"
        )
        .into());
    }
    let (nb, nt) = (edges.len() - 1, thresholds.len());
    // per set: starts per bin, and jumps per (bin, threshold)
    let mut starts = vec![vec![0u64; nb]; groups];
    let mut counts = vec![vec![0u64; nb * nt]; groups];
    // per (bin, threshold): sizes, and the sums of J . e
    let mut sizes = vec![Vec::new(); nb * nt];
    let mut along = vec![0.0; nb * nt];
    let at = |f: usize, p: usize| {
        let o = (f * particles + p) * dim;
        &v[o..o + dim]
    };
    for p in 0..particles {
        let g = p % groups;
        for f in 0..frames - 1 {
            let (u0, u1) = (at(f, p), at(f + 1, p));
            let s = u0.iter().map(|x| x * x).sum::<f64>().sqrt();
            let b = edges.partition_point(|&e| e <= s);
            if b == 0 || b > nb || !(s > 0.0) {
                continue;
            }
            let b = b - 1;
            starts[g][b] += 1;
            let (mut sq, mut par) = (0.0, 0.0);
            for (a, c) in u0.iter().zip(u1) {
                sq += (c - a) * (c - a);
                par += (c - a) * a;
            }
            let size = sq.sqrt();
            for (t, &thr) in thresholds.iter().enumerate() {
                if size > thr {
                    counts[g][b * nt + t] += 1;
                    sizes[b * nt + t].push(size);
                    along[b * nt + t] += par / s;
                }
            }
        }
    }
    for sz in sizes.iter_mut() {
        sz.sort_by(f64::total_cmp);
    }
    let bins = (0..nb)
        .map(|b| {
            let n: u64 = starts.iter().map(|st| st[b]).sum();
            let by_threshold = thresholds
                .iter()
                .enumerate()
                .map(|(t, &threshold)| {
                    let i = b * nt + t;
                    let count: u64 = counts.iter().map(|c| c[i]).sum();
                    let set_rates: Vec<f64> = (0..groups)
                        .filter(|&g| starts[g][b] > 0)
                        .map(|g| counts[g][i] as f64 / (starts[g][b] as f64 * dt))
                        .collect();
                    let sz = &sizes[i];
                    let mean = |f: &dyn Fn(f64) -> f64| {
                        if sz.is_empty() {
                            f64::NAN
                        } else {
                            sz.iter().map(|&x| f(x)).sum::<f64>() / sz.len() as f64
                        }
                    };
                    let size_mean = mean(&|x| x);
                    JumpStat {
                        threshold,
                        count,
                        rate: if n > 0 {
                            count as f64 / (n as f64 * dt)
                        } else {
                            f64::NAN
                        },
                        rate_err: if set_rates.len() == groups {
                            sem(&set_rates)
                        } else {
                            f64::NAN
                        },
                        size_mean,
                        size_median: sz.get(sz.len() / 2).copied().unwrap_or(f64::NAN),
                        size_sq_mean: mean(&|x| x * x),
                        along: along[i] / (size_mean * count as f64),
                    }
                })
                .collect();
            JumpBin {
                s_lo: edges[b],
                s_hi: edges[b + 1],
                starts: n,
                by_threshold,
            }
        })
        .collect();
    Ok((bins, sizes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use granvdf_langevin::normal::standard_normal;
    use granvdf_langevin::rng::Xoshiro256pp;

    /// A 2D velocity that takes an isotropic Gaussian kick (sigma per component) with
    /// probability p per frame and is otherwise unchanged: in every bin the rate is p/dt (within
    /// 5 errors over sets), the part along the velocity 0 (sd of J . e over <|J|>: 0.80/sqrt(n)),
    /// and the median size the Rayleigh median 1.1774 sigma (its error sigma/(1.1774 sqrt(n))).
    #[test]
    fn isotropic_kicks_have_their_rate_their_size_and_no_direction() {
        let (frames, particles, dt, sigma, p_kick) = (100, 4000, 0.05, 0.2, 0.2);
        let mut rng = Xoshiro256pp::stream(3, 0);
        let mut v = vec![0.0; frames * particles * 2];
        for p in 0..particles {
            let (mut x, mut y) = (0.2 + 1.8 * (p as f64 / particles as f64), 0.0);
            for f in 0..frames {
                let o = (f * particles + p) * 2;
                v[o] = x;
                v[o + 1] = y;
                if rng.uniform() < p_kick {
                    x += sigma * standard_normal(&mut rng);
                    y += sigma * standard_normal(&mut rng);
                }
            }
        }
        let edges = [0.0, 1.0, 2.0, 3.0];
        let got = jumps(&v, frames, particles, 2, dt, &edges, &[1e-12], 20).unwrap();
        for b in got.iter().filter(|b| b.by_threshold[0].count > 1000) {
            let j = &b.by_threshold[0];
            let n = (j.count as f64).sqrt();
            assert!((j.rate - p_kick / dt).abs() < 5.0 * j.rate_err, "{b:?}");
            assert!(j.along.abs() < 5.0 * 0.80 / n, "{b:?}");
            let median = sigma * (2.0 * 2f64.ln()).sqrt();
            assert!(
                (j.size_median - median).abs() < 5.0 * sigma / (1.1774 * n),
                "{b:?}"
            );
        }
        assert!(
            got.iter()
                .filter(|b| b.by_threshold[0].count > 1000)
                .count()
                >= 2
        );
        // a threshold above every kick sees none
        let none = jumps(&v, frames, particles, 2, dt, &edges, &[10.0], 20).unwrap();
        assert!(none
            .iter()
            .all(|b| b.by_threshold[0].count == 0 && b.by_threshold[0].rate == 0.0));
    }
}
