//! How the velocity and density correlations decay with distance, for the letter's "no
//! long-range correlation": over shells 1 d wide centred at 1, 2, ..., 20 d (a shell averages out
//! the contact oscillation of g(r)), C(r) = A exp(-r / xi) fitted by weighted least squares, with
//! errors from leaving out one block (a drive cycle) at a time, and the tail's value at 5, 10 and
//! 20 d against zero. The velocity correlation is <v_i . v_j>(r) / <|v|^2>; the density one is
//! h(r) = g(r) - 1, fitted from 2 d (the shell at 1 d holds the excluded volume, h = -1 inside
//! contact), against the pairs of two different spheres in frames far apart (the pairs
//! independent spheres with the window's mean profile would give, [`super::profile`]): the
//! layers at the side walls, and the pockets of a lid that hold resting spheres, shift the uniform
//! reference by a few per cent at every distance (`density_uniform` keeps that one, to show it),
//! which is no correlation between spheres.

use super::{Structure, StructureConfig};
use granvdf_langevin::stats::jackknife_se;
use serde::{Deserialize, Serialize};

/// Shell width, d; shell k (k = 1, 2, ...) covers [k - 1/2, k + 1/2).
pub const SHELL: f64 = 1.0;
/// The largest shell centre fitted, d: r_max must reach [`FIT_TO`] + half a shell for it.
pub const FIT_TO: usize = 20;
/// The distances whose correlation is reported against zero, d.
pub const TAIL_AT: [usize; 3] = [5, 10, 20];
/// The range of decay lengths the fit searches, d.
pub const XI_RANGE: (f64, f64) = (0.05, 1e3);
/// Blocks needed for the jackknife errors.
pub const MIN_BLOCKS: usize = 3;

/// A block's sums over the shells: pairs, sum of v_i . v_j, pairs uniform points would give,
/// pairs independent points with the window's mean profile would give, and the frames' sum of
/// <|v|^2>.
#[derive(Clone, Debug, Default)]
struct Shells {
    pairs: Vec<f64>,
    vv: Vec<f64>,
    ideal: Vec<f64>,
    profiled: Vec<f64>,
    v2: f64,
    frames: f64,
    /// Per shell, its fine bins' centres with their pairs and ideal pairs: a shell's value is
    /// their mean, so the fitted form is averaged over them in the same way.
    fine: Vec<Vec<(f64, f64, f64)>>,
}

impl Shells {
    /// The shells of a block's fine bins (a fine bin counts in the shell of its centre; shells
    /// that r_max cuts are left out), `factor` per shell turning uniform pairs into the pairs
    /// of the mean profile ([`super::profile::CrossFrames::factors`]; 1: uniform).
    fn of(s: &Structure, factor: &[f64]) -> Shells {
        let c = &s.cfg;
        let n = shells_within(c);
        let mut out = Shells {
            pairs: vec![0.0; n],
            vv: vec![0.0; n],
            ideal: vec![0.0; n],
            profiled: vec![0.0; n],
            v2: s.v2,
            frames: s.frames as f64,
            fine: vec![Vec::new(); n],
        };
        for k in 0..s.pairs.pairs.len() {
            let r = s.pairs.bin_centre(c, k);
            let shell = (r / SHELL + 0.5).floor() as usize;
            if shell == 0 || shell > n {
                continue;
            }
            let ideal = s.pairs.ideal(c, k);
            out.pairs[shell - 1] += s.pairs.pairs[k];
            out.vv[shell - 1] += s.pairs.vv[k];
            out.ideal[shell - 1] += ideal;
            out.fine[shell - 1].push((r, s.pairs.pairs[k], ideal));
        }
        for k in 0..n {
            out.profiled[k] = out.ideal[k] * factor.get(k).copied().unwrap_or(1.0);
        }
        out
    }

    fn add(&mut self, o: &Shells, sign: f64) {
        for (a, b) in [
            (&mut self.pairs, &o.pairs),
            (&mut self.vv, &o.vv),
            (&mut self.ideal, &o.ideal),
            (&mut self.profiled, &o.profiled),
        ] {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += sign * y);
        }
        self.v2 += sign * o.v2;
        self.frames += sign * o.frames;
    }

    /// How each shell averages a function of r: its fine bins' centres with weights summing to
    /// 1 (pairs for the velocity's mean over pairs, ideal pairs for the density's).
    fn kernels(&self, q: Quantity) -> Vec<Vec<(f64, f64)>> {
        self.fine
            .iter()
            .map(|bins| {
                // (a shell's profile factor is one number, so it leaves the density's weights)
                let w = |b: &(f64, f64, f64)| match q {
                    Quantity::Velocity => b.1,
                    Quantity::Density | Quantity::DensityUniform => b.2,
                };
                let total: f64 = bins.iter().map(w).sum();
                bins.iter()
                    .filter(|b| w(b) > 0.0)
                    .map(|b| (b.0, w(b) / total))
                    .collect()
            })
            .collect()
    }

    /// The correlation in each shell (NaN where a shell has no pair).
    fn values(&self, q: Quantity) -> Vec<f64> {
        let v2 = self.v2 / self.frames;
        (0..self.pairs.len())
            .map(|k| {
                let n = self.pairs[k];
                if n <= 0.0 {
                    return f64::NAN;
                }
                match q {
                    Quantity::Velocity => self.vv[k] / n / v2,
                    Quantity::Density => n / self.profiled[k] - 1.0,
                    Quantity::DensityUniform => n / self.ideal[k] - 1.0,
                }
            })
            .collect()
    }
}

/// Shells whose whole width lies within r_max, at most [`FIT_TO`].
pub(super) fn shells_within(c: &StructureConfig) -> usize {
    (((c.r_max / SHELL) - 0.5 + 1e-9).floor().max(0.0) as usize).min(FIT_TO)
}

/// Which correlation a [`Decay`] is of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// <v_i . v_j>(r) / <|v|^2>.
    Velocity,
    /// h(r) = g(r) - 1 against independent spheres with the bed's mean profile.
    Density,
    /// g(r) - 1 against uniform independent spheres (it holds the mean profile's offset).
    DensityUniform,
}

impl Quantity {
    /// The first shell fitted (the density's shell at 1 d straddles contact).
    fn first_shell(self) -> usize {
        match self {
            Quantity::Velocity => 1,
            Quantity::Density | Quantity::DensityUniform => 2,
        }
    }
}

/// The correlation of one shell with its jackknife error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShellValue {
    /// Shell centre, d.
    pub r: f64,
    pub value: f64,
    pub err: f64,
}

/// The tail at a distance: its value against zero.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tail {
    pub r: f64,
    pub value: f64,
    pub err: f64,
    /// value / err: |z| < 3 is zero within the error.
    pub z: f64,
}

/// The fitted decay of one correlation over the window's blocks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decay {
    pub quantity: Quantity,
    /// The shell centres fitted, d.
    pub r_from: f64,
    pub r_to: f64,
    /// C(r) = amplitude exp(-r / length): each with its jackknife error over blocks.
    pub amplitude: f64,
    pub amplitude_err: f64,
    /// The decay length xi, d.
    pub length: f64,
    pub length_err: f64,
    /// xi ran to an end of the fit's range (0.05 or 1000 d): no decay within the shells (or
    /// none to measure), and its error means nothing.
    pub at_bound: bool,
    /// chi^2 per degree of freedom with the shells' jackknife errors (shells are correlated, so
    /// this says how well the form fits, not a probability).
    pub chi2_dof: f64,
    pub blocks: usize,
    /// The tail at 5, 10 and 20 d (those within r_max).
    pub tail: Vec<Tail>,
    pub shells: Vec<ShellValue>,
}

/// The velocity and density decays of a window, from its blocks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CorrelationDecay {
    pub velocity: Option<Decay>,
    pub density: Option<Decay>,
    /// The density's against uniform spheres, to show what the mean profile alone does.
    #[serde(default)]
    pub density_uniform: Option<Decay>,
}

/// The least-squares fit of A exp(-r / xi) to shell values y with weights w (1 / err^2), each
/// shell's form being its kernel's mean of exp(-r / xi) (points (r, weight), weights summing to
/// 1): A in closed form at each xi, xi by a scan over log xi in [0.05, 1e3] d refined by golden
/// section. Returns (A, xi, chi^2); None with fewer than three finite points.
pub fn fit_exponential(
    kernels: &[Vec<(f64, f64)>],
    y: &[f64],
    w: &[f64],
) -> Option<(f64, f64, f64)> {
    // (kernel, value, weight) of each finite shell
    type Point<'a> = (&'a [(f64, f64)], f64, f64);
    let pts: Vec<Point> = (0..y.len())
        .filter(|&i| y[i].is_finite() && w[i].is_finite() && w[i] > 0.0 && !kernels[i].is_empty())
        .map(|i| (kernels[i].as_slice(), y[i], w[i]))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let form = |kern: &[(f64, f64)], xi: f64| -> f64 {
        kern.iter().map(|&(r, q)| q * (-r / xi).exp()).sum()
    };
    let at = |ln_xi: f64| -> (f64, f64) {
        let xi = ln_xi.exp();
        let f: Vec<f64> = pts.iter().map(|p| form(p.0, xi)).collect();
        let (mut fy, mut ff) = (0.0, 0.0);
        for (p, &f) in pts.iter().zip(&f) {
            fy += p.2 * f * p.1;
            ff += p.2 * f * f;
        }
        let a = if ff > 0.0 { fy / ff } else { 0.0 };
        let chi2 = pts
            .iter()
            .zip(&f)
            .map(|(p, &f)| p.2 * (p.1 - a * f).powi(2))
            .sum();
        (a, chi2)
    };
    let (lo, hi) = (XI_RANGE.0.ln(), XI_RANGE.1.ln());
    let m = 200;
    let grid = |i: usize| lo + (hi - lo) * i as f64 / m as f64;
    let chi: Vec<f64> = (0..=m).map(|i| at(grid(i)).1).collect();
    let best = (0..=m)
        .min_by(|&i, &j| chi[i].total_cmp(&chi[j]))
        .unwrap_or(0);
    let ln_xi = crate::analysis::vdf_shape::golden_max(
        |x| -at(x).1,
        grid(best.saturating_sub(1)),
        grid((best + 1).min(m)),
    );
    let (amp, chi2) = at(ln_xi);
    Some((amp, ln_xi.exp(), chi2))
}

/// The decays over `blocks` (the window's drive cycles), the density's against the window's
/// mean profile (`factor` per shell, [`super::profile::CrossFrames::factors`]; None: no frames
/// far enough apart, and no density decay beyond the uniform one); None with fewer than
/// [`MIN_BLOCKS`] blocks holding frames.
pub fn of_blocks(blocks: &[&Structure], factor: Option<&[f64]>) -> Option<CorrelationDecay> {
    let sums: Vec<Shells> = blocks
        .iter()
        .filter(|b| b.frames > 0)
        .map(|b| Shells::of(b, factor.unwrap_or(&[])))
        .collect();
    if sums.len() < MIN_BLOCKS || sums[0].pairs.is_empty() {
        return None;
    }
    let mut all = Shells {
        pairs: vec![0.0; sums[0].pairs.len()],
        vv: vec![0.0; sums[0].pairs.len()],
        ideal: vec![0.0; sums[0].pairs.len()],
        profiled: vec![0.0; sums[0].pairs.len()],
        fine: vec![Vec::new(); sums[0].pairs.len()],
        ..Shells::default()
    };
    sums.iter().for_each(|s| all.add(s, 1.0));
    // the kernels of all blocks together (the fine bins of every block are the same)
    for (k, f) in all.fine.iter_mut().enumerate() {
        *f = sums[0].fine[k]
            .iter()
            .enumerate()
            .map(|(j, b)| {
                let (p, i) = sums.iter().fold((0.0, 0.0), |(p, i), s| {
                    (p + s.fine[k][j].1, i + s.fine[k][j].2)
                });
                (b.0, p, i)
            })
            .collect();
    }
    let loo: Vec<Shells> = sums
        .iter()
        .map(|s| {
            let mut l = all.clone();
            l.add(s, -1.0);
            l
        })
        .collect();
    let decay = |q: Quantity| -> Option<Decay> {
        let y = all.values(q);
        let yl: Vec<Vec<f64>> = loo.iter().map(|l| l.values(q)).collect();
        let n = y.len();
        let err: Vec<f64> = (0..n)
            .map(|k| jackknife_se(&yl.iter().map(|v| v[k]).collect::<Vec<_>>()))
            .collect();
        let r: Vec<f64> = (1..=n).map(|k| k as f64 * SHELL).collect();
        let from = q.first_shell() - 1;
        if from >= n {
            return None;
        }
        let kern = all.kernels(q);
        let w: Vec<f64> = err.iter().map(|e| 1.0 / (e * e)).collect();
        let (amp, xi, chi2) = fit_exponential(&kern[from..], &y[from..], &w[from..])?;
        let fits: Vec<(f64, f64)> = yl
            .iter()
            .map(|v| {
                fit_exponential(&kern[from..], &v[from..], &w[from..])
                    .map_or((f64::NAN, f64::NAN), |(a, x, _)| (a, x))
            })
            .collect();
        let used = (from..n)
            .filter(|&k| y[k].is_finite() && w[k].is_finite())
            .count();
        let tail = TAIL_AT
            .iter()
            .filter(|&&t| t <= n)
            .map(|&t| Tail {
                r: t as f64 * SHELL,
                value: y[t - 1],
                err: err[t - 1],
                z: y[t - 1] / err[t - 1],
            })
            .collect();
        Some(Decay {
            quantity: q,
            r_from: r[from],
            r_to: r[n - 1],
            amplitude: amp,
            amplitude_err: jackknife_se(&fits.iter().map(|f| f.0).collect::<Vec<_>>()),
            length: xi,
            length_err: jackknife_se(&fits.iter().map(|f| f.1).collect::<Vec<_>>()),
            at_bound: !(XI_RANGE.0 * 1.01..=XI_RANGE.1 / 1.01).contains(&xi),
            chi2_dof: chi2 / (used.saturating_sub(2)).max(1) as f64,
            blocks: sums.len(),
            tail,
            shells: (0..n)
                .map(|k| ShellValue {
                    r: r[k],
                    value: y[k],
                    err: err[k],
                })
                .collect(),
        })
    };
    Some(CorrelationDecay {
        velocity: decay(Quantity::Velocity),
        density: factor.and_then(|_| decay(Quantity::Density)),
        density_uniform: decay(Quantity::DensityUniform),
    })
}

/// One block's decay length and its value at 5 d, of the velocity and of the density (in that
/// order), for the series (no error: the shells are weighted by their pair counts; the density
/// against uniform spheres, since a block's few frames hold no mean profile of their own). NaN
/// where a length cannot be fitted or runs to a bound of [`XI_RANGE`].
pub fn of_block(s: &Structure) -> [(f64, f64); 2] {
    if s.frames == 0 {
        return [(f64::NAN, f64::NAN); 2];
    }
    let sh = Shells::of(s, &[]);
    [Quantity::Velocity, Quantity::Density].map(|q| {
        let y = sh.values(q);
        let from = q.first_shell() - 1;
        if from >= y.len() {
            return (f64::NAN, f64::NAN);
        }
        let at5 = y.get(4).copied().unwrap_or(f64::NAN);
        let kern = sh.kernels(q);
        let xi = fit_exponential(&kern[from..], &y[from..], &sh.pairs[from..])
            .map(|f| f.1)
            .filter(|xi| (XI_RANGE.0 * 1.01..=XI_RANGE.1 / 1.01).contains(xi))
            .unwrap_or(f64::NAN);
        (xi, at5)
    })
}

impl Decay {
    /// Whether the tail is zero within `z` errors at every distance reported.
    pub fn tail_is_zero(&self, z: f64) -> bool {
        self.tail.iter().all(|t| t.z.abs() < z)
    }

    /// One line: xi with its error, the amplitude, and the tail against zero.
    pub fn line(&self) -> String {
        let tail: Vec<String> = self
            .tail
            .iter()
            .map(|t| format!("{:.0} d {:.4} ± {:.4}", t.r, t.value, t.err))
            .collect();
        let xi = if self.at_bound {
            format!("xi = {:.2} d at the fit's bound", self.length)
        } else {
            format!("xi = {:.2} ± {:.2} d", self.length, self.length_err)
        };
        format!(
            "{xi} (A = {:.3} ± {:.3}, chi^2/dof {:.1} over {:.0}-{:.0} d, {} blocks); tail {}",
            self.amplitude,
            self.amplitude_err,
            self.chi2_dof,
            self.r_from,
            self.r_to,
            self.blocks,
            tail.join(", ")
        )
    }
}
