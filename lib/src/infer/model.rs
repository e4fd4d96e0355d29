//! The verdict on one bed: the Kramers-Moyal coefficients at zero lag define a speed model
//! (drift a(s) along the velocity, noise D(s) = (D2_par + (d - 1) D2_perp)/d); its stationary
//! speed law is set against the bed's own speed histogram and moments, beside the letter's
//! Coulomb model with constant gamma and D fitted to the same coefficients. Where the Coulomb
//! constants fail their chi^2 the drift or the noise is not Coulomb-like; where the inferred model
//! misses the histogram, no speed-only Markov model with Gaussian noise describes the bed; and
//! where the Chapman-Kolmogorov test fails ([`super::markov`]), no Markov model of the speed does.

use super::correct::Correction;
use super::jumps::{jumps_and_sizes, JumpBin};
use super::km::{sem, KmBin, KmEstimate, KmSettings};
use super::markov::{chapman_kolmogorov, CkTest};
use super::rest::{rest, Rest};
use super::vacf::{max_lag, vacf, VacfTest};
use crate::analysis::MOVING_SPEED;
use crate::Result;
use granvdf_langevin::markov_paths::VelocityModel;
use granvdf_langevin::speed_model::{SpeedModel, StationaryLaw};
use granvdf_langevin::stats::chi_square_p_value;
use serde::Serialize;

/// A coefficient taken as constant over the speed bins: its weighted fit (value, err, and the
/// chi^2 that tests constancy), and its mean over the bed's increments (each bin weighted by its
/// count: the effective gamma or D an average over all speeds gives, used for the Coulomb law).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Constant {
    pub value: f64,
    pub err: f64,
    pub bed_mean: f64,
    pub chi2: f64,
    pub dof: usize,
    /// P(chi^2 >= the value) for a constant coefficient.
    pub p_value: f64,
}

/// Temperature <u_x^2> (per component) and flatness <u_x^4>/<u_x^2>^2.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Moments {
    pub t: f64,
    pub t_err: f64,
    pub k: f64,
    pub k_err: f64,
}

/// The speed density in one histogram bin: the bed's (error from particle sets) and two models'.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LawBin {
    pub s_lo: f64,
    pub s_hi: f64,
    pub p_bed: f64,
    pub p_bed_err: f64,
    pub p_inferred: f64,
    pub p_coulomb: f64,
}

/// The model read off the bed and how it compares.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// The table of the inferred model: speed, drift a(s), noise D(s) (zero-lag values, or the
    /// finite-lag corrected ones).
    pub speeds: Vec<f64>,
    pub drift: Vec<f64>,
    pub noise: Vec<f64>,
    /// Constant fits; the Coulomb model has gamma = -drift_constant.bed_mean and
    /// D = noise_constant.bed_mean.
    pub drift_constant: Constant,
    pub noise_constant: Constant,
    pub bed: Moments,
    /// T and K of the inferred model and of the Coulomb model (errors 0: exact laws).
    pub inferred: Moments,
    pub coulomb: Moments,
    pub law: Vec<LawBin>,
    /// chi^2 of the inferred law against the bed's histogram (bed errors only), and the bins in
    /// it. The model was read off the same data, so where it holds the chi^2 falls below the
    /// bins; far above them, no speed-only Markov model with Gaussian noise gives the bed's law.
    pub law_chi2: f64,
    pub law_dof: usize,
    /// The Chapman-Kolmogorov test of the speed at the shortest lag and twice it.
    pub markov: CkTest,
    /// The bed's spheres at rest (speed <= the moving threshold of the run's measurements), and
    /// the share of each model's law below that speed.
    pub rest: Rest,
    pub rest_fraction_inferred: f64,
    pub rest_fraction_coulomb: f64,
    /// The component flatness of the moving part (speed above the moving threshold) of each
    /// model's law, beside the bed's K_moving.
    pub k_moving_inferred: f64,
    pub k_moving_coulomb: f64,
    /// The velocity autocorrelation and Green-Kubo D of the bed against the inferred model's
    /// (memory that the speed bins cannot see).
    pub vacf: VacfTest,
    /// The kicks by speed: frame-to-frame jumps above each of the kick thresholds
    /// ([`crate::analysis::kicks::KICK_THRESHOLDS`]), their rate, sizes and direction per speed
    /// bin of the law.
    pub jumps: Vec<JumpBin>,
    /// The model with a resting state, for a bed with spheres at rest (None below
    /// [`REST_MODEL`] at rest, or without launches or stops to measure).
    pub resting: Option<RestingVerdict>,
    /// The model with the bed's kicks by speed (None without kicks above the threshold).
    pub kicked: Option<KickedVerdict>,
}

/// The kicked model read off the bed: the kicks above `threshold` between frames carried as a
/// jump kernel by speed bin (rate, the measured sizes, the mean cosine with the velocity), the
/// rest of the drift and noise as the continuous part (the inferred a(s) and D(s) less the
/// kicks' lambda along <|J|> and lambda <|J|^2> / (2 d)); its ensemble's T, K, K_moving and
/// share at rest, and the kurtosis ratio of its frame-to-frame increments by speed bin against
/// the bed's (1 for Gaussian noise; the bed's kicks put it at 3-30).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KickedVerdict {
    /// |dv| between frames above which a change is a kick, \[u\]: the smallest kick threshold
    /// at or above three times the Gaussian spread sqrt(2 d D dt) of the bed's mean noise.
    pub threshold: f64,
    /// The continuous part's table (the inferred model's speeds).
    pub speeds: Vec<f64>,
    pub drift: Vec<f64>,
    pub noise: Vec<f64>,
    /// Speed bins where the kicks' share exceeded the noise, so the continuous noise was held at
    /// [`KICKED_NOISE_FLOOR`] of the inferred one.
    pub noise_floored: usize,
    /// Per speed bin of the law: the kick rate, 1/\[t\], and the mean cosine with the velocity.
    pub rate: Vec<f64>,
    pub along: Vec<f64>,
    pub t: f64,
    pub t_err: f64,
    pub k: f64,
    pub k_moving: f64,
    pub at_rest: f64,
    pub at_rest_err: f64,
    /// Per speed bin (those with [`MIN_COUNT`] increments in both): the centre, and the
    /// frame-to-frame increments' kurtosis ratio of the bed and of the model.
    pub kurtosis_speeds: Vec<f64>,
    pub kurtosis_bed: Vec<f64>,
    pub kurtosis_model: Vec<f64>,
}

/// The continuous noise of the kicked model is kept at least this share of the inferred one.
pub const KICKED_NOISE_FLOOR: f64 = 0.05;

/// The resting model read off the bed: the moving spheres' drift and noise (increments whose
/// two ends both move), their stopping rate by speed, the launch rate and the launch speeds;
/// its ensemble's T, K, K_moving and share at rest against the bed's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RestingVerdict {
    pub speeds: Vec<f64>,
    pub drift: Vec<f64>,
    pub noise: Vec<f64>,
    /// kappa(s) at the stop bins' centres, 1/\[t\], and lambda.
    pub stop_speeds: Vec<f64>,
    pub stop_rate: Vec<f64>,
    pub launch_rate: f64,
    pub t: f64,
    pub t_err: f64,
    pub k: f64,
    pub k_moving: f64,
    /// Share of the model's samples at or below the moving threshold, and its error.
    pub at_rest: f64,
    pub at_rest_err: f64,
}

/// A bed with at least this share of sphere-frames at rest gets the resting model too.
pub const REST_MODEL: f64 = 0.01;

/// The p-value above which a constant fit passes (the drift is Coulomb-like, the noise
/// constant).
pub const CONSTANT_P: f64 = 0.01;

/// The model's particles and steps per sampling interval when its autocorrelation is measured.
const VACF_PARTICLES: usize = 2000;
const VACF_SUBSTEPS: usize = 20;

impl Verdict {
    /// Whether the drift is Coulomb-like (a constant -gamma at every speed) and the noise
    /// constant, by their chi^2 (p > [`CONSTANT_P`]).
    pub fn coulomb_like(&self) -> (bool, bool) {
        (
            self.drift_constant.p_value > CONSTANT_P,
            self.noise_constant.p_value > CONSTANT_P,
        )
    }

    /// Whether the speed is Markov at the shortest lag by Chapman-Kolmogorov
    /// ([`super::markov::MARKOV_RATIO`]).
    pub fn markov(&self) -> bool {
        self.markov.chi2 / (self.markov.dof as f64) < super::markov::MARKOV_RATIO
    }
}

/// Above this share of sphere-frames at rest the bed is dead and no model is made.
pub const DEAD: f64 = 0.99;

/// Bins with fewer increments are left out of the model and the fits.
pub const MIN_COUNT: u64 = 200;

/// The zero-lag bins (or the shortest lag's) with enough data and finite coefficients.
fn usable(est: &KmEstimate) -> Vec<&KmBin> {
    let bins = est.zero_lag.as_ref().unwrap_or(&est.lags[0].bins);
    bins.iter()
        .filter(|b| b.count >= MIN_COUNT)
        .filter(|b| {
            let perp_ok = est.dim == 1 || b.d2_perp.is_finite() && b.d2_perp_err > 0.0;
            b.d1_par.is_finite()
                && b.d2_par.is_finite()
                && b.d1_par_err > 0.0
                && b.d2_par_err > 0.0
                && perp_ok
        })
        .collect()
}

fn constant(y: &[(f64, f64)], counts: &[u64]) -> Constant {
    let n: f64 = counts.iter().map(|&c| c as f64).sum();
    let bed_mean = y
        .iter()
        .zip(counts)
        .map(|((v, _), &c)| v * c as f64)
        .sum::<f64>()
        / n;
    let w: f64 = y.iter().map(|(_, e)| e.powi(-2)).sum();
    let value = y.iter().map(|(v, e)| v / (e * e)).sum::<f64>() / w;
    let chi2 = y
        .iter()
        .map(|(v, e)| ((v - value) / e).powi(2))
        .sum::<f64>();
    let dof = y.len().saturating_sub(1);
    Constant {
        value,
        err: w.powf(-0.5),
        bed_mean,
        chi2,
        dof,
        p_value: chi_square_p_value(chi2, dof),
    }
}

/// Moments and speed histogram of velocities `v` (frames x particles x dim), errors from the
/// spread over `groups` particle sets.
fn bed_law(v: &[f64], est: &KmEstimate, edges: &[f64]) -> (Moments, Vec<(f64, f64)>) {
    let (dim, n, g) = (est.dim, est.particles, est.groups);
    let bins = edges.len() - 1;
    let width = edges[1] - edges[0];
    // per set: samples, sum u_x^2, sum u_x^4 (components), histogram
    let mut m = vec![(0.0f64, 0.0f64, 0.0f64); g];
    let mut h = vec![vec![0.0f64; bins]; g];
    for (i, u) in v.chunks_exact(dim).enumerate() {
        let set = (i % n) % g;
        let s2: f64 = u.iter().map(|x| x * x).sum();
        for x in u {
            m[set].0 += 1.0;
            m[set].1 += x * x;
            m[set].2 += x.powi(4);
        }
        let b = (s2.sqrt() / width) as usize;
        if b < bins {
            h[set][b] += 1.0;
        }
    }
    let spread = |vals: &[f64], total: f64| -> (f64, f64) { (total, sem(vals)) };
    let (c, s2, s4) = m
        .iter()
        .fold((0.0, 0.0, 0.0), |a, x| (a.0 + x.0, a.1 + x.1, a.2 + x.2));
    let t = spread(&m.iter().map(|x| x.1 / x.0).collect::<Vec<_>>(), s2 / c);
    let k = spread(
        &m.iter()
            .map(|x| x.2 / x.0 / (x.1 / x.0).powi(2))
            .collect::<Vec<_>>(),
        (s4 / c) / (s2 / c).powi(2),
    );
    let per_sample = c / dim as f64;
    let hist = (0..bins)
        .map(|b| {
            let set: Vec<f64> = (0..g)
                .map(|s| h[s][b] / (m[s].0 / dim as f64) / width)
                .collect();
            let total = (0..g).map(|s| h[s][b]).sum::<f64>() / per_sample / width;
            spread(&set, total)
        })
        .collect();
    (
        Moments {
            t: t.0,
            t_err: t.1,
            k: k.0,
            k_err: k.1,
        },
        hist,
    )
}

fn moments_of(law: &StationaryLaw, dim: usize) -> Moments {
    let (t, k) = law.temperature_and_flatness(dim);
    Moments {
        t,
        t_err: 0.0,
        k,
        k_err: 0.0,
    }
}

/// The spheres at rest (refused when nearly all rest: nothing to model) and the speed bins with
/// enough increments and finite coefficients (at least 3 needed).
fn living_rows<'a>(est: &'a KmEstimate, v: &[f64]) -> Result<(Rest, Vec<&'a KmBin>)> {
    let rest = rest(
        v,
        est.frames,
        est.particles,
        est.dim,
        est.dt,
        MOVING_SPEED,
        &edges_of(est),
    )?;
    if rest.fraction > DEAD {
        return Err(format!(
            "the bed is at rest: {:.2} % of the sphere-frames of the window have |v_h| <= {MOVING_SPEED}; there is no motion to model (a living reading of the scene, or an earlier window)",
            100.0 * rest.fraction
        )
        .into());
    }
    let rows = usable(est);
    if rows.len() < 3 {
        return Err(format!(
            "{} speed bins have {MIN_COUNT} increments or more with finite coefficients; a model needs 3 (a longer window, more spheres or fewer --bins)",
            rows.len()
        )
        .into());
    }
    Ok((rest, rows))
}

/// The ensemble of a model read off the bed: [`VACF_PARTICLES`] trajectories at a
/// [`VACF_SUBSTEPS`]th of the sampling interval, `burn` time units of burn-in and 50 of samples
/// (one a sampling interval); its moments, and its T, K and K_moving above the moving threshold.
fn ensemble<M: VelocityModel>(
    model: &M,
    est: &KmEstimate,
    burn: f64,
) -> Result<(granvdf_langevin::rest_model::RestingSample, [f64; 3])> {
    let dt = est.dt / VACF_SUBSTEPS as f64;
    let got = model.moments(
        dt,
        VACF_PARTICLES,
        (burn / dt) as usize,
        (50.0 / dt) as usize,
        VACF_SUBSTEPS,
        MOVING_SPEED,
        1,
    )?;
    let law = got.temperature_and_flatness(est.dim);
    Ok((got, law))
}

/// The resting model of a bed with spheres at rest (see [`RestingVerdict`]), simulated at a
/// twentieth of the sampling interval for 10 launch times (20 time units at least, 400 at most)
/// of burn-in and 50 time units of samples.
fn resting_model(est: &KmEstimate, v: &[f64], rest: &Rest) -> Result<Option<RestingVerdict>> {
    let stops: Vec<&super::rest::StopBin> = rest
        .stops
        .iter()
        .filter(|b| b.frames >= MIN_COUNT && b.rate.is_finite())
        .collect();
    let lambda = rest.launch_rate;
    if rest.fraction < REST_MODEL
        || stops.is_empty()
        || !(lambda > 0.0)
        || rest.launch_speeds.is_empty()
    {
        return Ok(None);
    }
    let k = KmSettings {
        lags: est.lags.iter().map(|l| l.steps).collect(),
        bins: est.lags[0].bins.len(),
        groups: est.groups,
        s_max: Some(est.s_max),
        moving_above: Some(MOVING_SPEED),
        ..Default::default()
    };
    let moving = super::km::estimate(v, est.frames, est.particles, est.dim, est.dt, &k)?;
    let rows = usable(&moving);
    if rows.len() < 3 {
        return Ok(None);
    }
    let dim = est.dim;
    let speeds: Vec<f64> = rows.iter().map(|b| b.s_mean).collect();
    let drift: Vec<f64> = rows.iter().map(|b| b.d1_par).collect();
    let noise: Vec<f64> = rows.iter().map(|b| b.noise(dim).0).collect();
    let model = granvdf_langevin::rest_model::RestingModel::new(
        SpeedModel::new(dim, speeds.clone(), drift.clone(), noise.clone())?,
        stops.iter().map(|b| 0.5 * (b.s_lo + b.s_hi)).collect(),
        stops.iter().map(|b| b.rate).collect(),
        lambda,
        rest.launch_speeds.clone(),
    )?;
    let (got, [t, k, k_moving]) = ensemble(&model, est, (10.0 / lambda).clamp(20.0, 400.0))?;
    Ok(Some(RestingVerdict {
        stop_speeds: model.stop_speeds.clone(),
        stop_rate: model.stop_rate.clone(),
        launch_rate: lambda,
        speeds,
        drift,
        noise,
        t,
        t_err: got.mean_s2.1 / dim as f64,
        k,
        k_moving,
        at_rest: got.at_rest.0,
        at_rest_err: got.at_rest.1,
    }))
}

/// The kicked model of a bed (see [`KickedVerdict`]) from the inferred model's table and the
/// bed's kicks (`jumps`, their sizes bin-major over `thresholds`), simulated as the resting
/// model is, and sampled at the bed's interval for its increments.
#[allow(clippy::too_many_arguments)] // the bed, its model and its kicks
fn kicked_model(
    est: &KmEstimate,
    table: (&[f64], &[f64], &[f64]),
    mean_noise: f64,
    edges: &[f64],
    jumps: &[JumpBin],
    sizes: &[Vec<f64>],
    thresholds: &[f64],
) -> Result<Option<KickedVerdict>> {
    let dim = est.dim;
    let spread = 3.0 * (2.0 * dim as f64 * mean_noise * est.dt).sqrt();
    let Some(ti) = thresholds
        .iter()
        .position(|&x| x >= spread)
        .or(thresholds.len().checked_sub(1))
    else {
        return Ok(None);
    };
    let nt = thresholds.len();
    let nb = edges.len() - 1;
    let stat = |b: usize| &jumps[b].by_threshold[ti];
    let rate: Vec<f64> = (0..nb)
        .map(|b| {
            let s = stat(b);
            if s.count > 0 && s.rate.is_finite() {
                s.rate
            } else {
                0.0
            }
        })
        .collect();
    if rate.iter().all(|&r| r <= 0.0) {
        return Ok(None);
    }
    let along: Vec<f64> = (0..nb)
        .map(|b| {
            let a = stat(b).along;
            if a.is_finite() {
                a.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        })
        .collect();
    let kick_sizes: Vec<Vec<f64>> = (0..nb).map(|b| sizes[b * nt + ti].clone()).collect();
    // the continuous part: the inferred table less the kicks of each speed's bin
    let (speeds, drift, noise) = table;
    let mut floored = 0;
    let (mut a_c, mut d_c) = (Vec::new(), Vec::new());
    for ((&s, &a), &d) in speeds.iter().zip(drift).zip(noise) {
        let b = granvdf_langevin::jump_model::bin_of(edges, s);
        let st = stat(b);
        let (push, spread) = if rate[b] > 0.0 {
            (
                rate[b] * along[b] * st.size_mean,
                rate[b] * st.size_sq_mean / (2.0 * dim as f64),
            )
        } else {
            (0.0, 0.0)
        };
        a_c.push(a - push);
        let left = d - spread;
        if left < KICKED_NOISE_FLOOR * d {
            floored += 1;
            d_c.push(KICKED_NOISE_FLOOR * d);
        } else {
            d_c.push(left);
        }
    }
    let model = granvdf_langevin::jump_model::JumpModel::new(
        SpeedModel::new(dim, speeds.to_vec(), a_c.clone(), d_c.clone())?,
        edges.to_vec(),
        rate.clone(),
        kick_sizes,
        along.clone(),
    )?;
    let (got, [t, k, k_moving]) = ensemble(&model, est, 20.0)?;
    // its increments between frames, estimated as the bed's were
    let dt = est.dt / VACF_SUBSTEPS as f64;
    let frames = est.frames.clamp(50, 400);
    let sim = model.sample(
        dt,
        VACF_SUBSTEPS,
        (20.0 / dt) as usize,
        frames,
        VACF_PARTICLES,
        2,
    )?;
    let settings = KmSettings {
        lags: vec![1],
        bins: nb,
        groups: est.groups.min(VACF_PARTICLES),
        s_max: Some(est.s_max),
        ..Default::default()
    };
    let bed_lag = est
        .lags
        .iter()
        .find(|l| l.steps == 1)
        .unwrap_or(&est.lags[0]);
    let sim_est = super::km::estimate(&sim, frames, VACF_PARTICLES, dim, est.dt, &settings)?;
    let (mut ks, mut kb, mut km) = (Vec::new(), Vec::new(), Vec::new());
    for (b, m) in bed_lag.bins.iter().zip(&sim_est.lags[0].bins) {
        if b.count >= MIN_COUNT
            && m.count >= MIN_COUNT
            && b.kurtosis_ratio.is_finite()
            && m.kurtosis_ratio.is_finite()
        {
            ks.push(0.5 * (b.s_lo + b.s_hi));
            kb.push(b.kurtosis_ratio);
            km.push(m.kurtosis_ratio);
        }
    }
    Ok(Some(KickedVerdict {
        threshold: thresholds[ti],
        speeds: speeds.to_vec(),
        drift: a_c,
        noise: d_c,
        noise_floored: floored,
        rate,
        along,
        t,
        t_err: got.mean_s2.1 / dim as f64,
        k,
        k_moving,
        at_rest: got.at_rest.0,
        at_rest_err: got.at_rest.1,
        kurtosis_speeds: ks,
        kurtosis_bed: kb,
        kurtosis_model: km,
    }))
}

/// The edges of the estimate's speed bins, 0 to s_max.
fn edges_of(est: &KmEstimate) -> Vec<f64> {
    let bins = est.lags[0].bins.len();
    (0..=bins)
        .map(|b| b as f64 * est.s_max / bins as f64)
        .collect()
}

/// The speed law per bin of `edges`: the bed's histogram `hist` against the inferred law `li`
/// and the Coulomb law `lc`.
fn law_bins(
    edges: &[f64],
    hist: &[(f64, f64)],
    li: &StationaryLaw,
    lc: &StationaryLaw,
) -> Vec<LawBin> {
    (0..edges.len() - 1)
        .map(|b| {
            let w = edges[b + 1] - edges[b];
            LawBin {
                s_lo: edges[b],
                s_hi: edges[b + 1],
                p_bed: hist[b].0,
                p_bed_err: hist[b].1,
                p_inferred: li.probability(edges[b], edges[b + 1]) / w,
                p_coulomb: lc.probability(edges[b], edges[b + 1]) / w,
            }
        })
        .collect()
}

/// The component flatness of the part of `law` above the moving threshold (an isotropic law
/// stays isotropic when its speed is cut): 3 d <s^4> / ((d + 2) <s^2>^2) over s > MOVING_SPEED.
fn moving_flatness(law: &StationaryLaw, dim: usize) -> f64 {
    let (mut m2, mut m4) = (0.0, 0.0);
    for i in 1..law.s.len() {
        let (a, b) = (law.s[i - 1], law.s[i]);
        if b <= MOVING_SPEED {
            continue;
        }
        // trapezoid over the part of the cell above the threshold
        let lo = a.max(MOVING_SPEED);
        let t = |x: f64| law.p[i - 1] + (law.p[i] - law.p[i - 1]) * (x - a) / (b - a);
        let h = b - lo;
        let (pl, pb) = (t(lo), law.p[i]);
        m2 += 0.5 * h * (pl * lo.powi(2) + pb * b.powi(2));
        m4 += 0.5 * h * (pl * lo.powi(4) + pb * b.powi(4));
    }
    let d = dim as f64;
    3.0 * d * m4 / ((d + 2.0) * m2 * m2) * (1.0 - law.probability(0.0, MOVING_SPEED))
}

/// The verdict on the bed whose velocities `v` (frames x particles x dim, as estimated) gave `est`.
/// With `corrected`, the inferred model is the finite-lag corrected one ([`mod@super::correct`]).
pub fn verdict(est: &KmEstimate, v: &[f64], corrected: Option<&Correction>) -> Result<Verdict> {
    let (rest, rows) = living_rows(est, v)?;
    let dim = est.dim;
    let speeds: Vec<f64> = rows.iter().map(|b| b.s_mean).collect();
    let drift: Vec<f64> = rows.iter().map(|b| b.d1_par).collect();
    let noise_pairs: Vec<(f64, f64)> = rows.iter().map(|b| b.noise(dim)).collect();
    let noise: Vec<f64> = noise_pairs.iter().map(|x| x.0).collect();
    let counts: Vec<u64> = rows.iter().map(|b| b.count).collect();
    let drift_constant = constant(
        &rows
            .iter()
            .map(|b| (b.d1_par, b.d1_par_err))
            .collect::<Vec<_>>(),
        &counts,
    );
    let noise_constant = constant(&noise_pairs, &counts);
    let (speeds, drift, noise) = match corrected {
        Some(c) => (c.speeds.clone(), c.drift.clone(), c.noise.clone()),
        None => (speeds, drift, noise),
    };
    let inferred = SpeedModel::new(dim, speeds.clone(), drift.clone(), noise.clone())?;
    let (gamma, d) = (-drift_constant.bed_mean, noise_constant.bed_mean);
    if !(gamma > 0.0 && d > 0.0) {
        return Err(format!(
            "the constant fits give gamma = {gamma} and D = {d}: a Coulomb model needs both > 0"
        )
        .into());
    }
    let coulomb = SpeedModel::new(dim, vec![0.0, 1.0], vec![-gamma; 2], vec![d; 2])?;
    // both laws far past the histogram: the slowest decay is exp(-|a|/D s)
    let extent = 40.0 * est.s_max;
    let (li, lc) = (
        inferred.stationary(extent, 40_000),
        coulomb.stationary(extent, 40_000),
    );
    let edges = edges_of(est);
    let (bed, hist) = bed_law(v, est, &edges);
    let law = law_bins(&edges, &hist, &li, &lc);
    let used: Vec<&LawBin> = law.iter().filter(|b| b.p_bed_err > 0.0).collect();
    let law_chi2 = used
        .iter()
        .map(|b| ((b.p_bed - b.p_inferred) / b.p_bed_err).powi(2))
        .sum();
    let markov = chapman_kolmogorov(
        v,
        est.frames,
        est.particles,
        dim,
        &edges,
        est.groups,
        est.lags[0].steps,
    )?;
    // the model's ensemble at the bed's interval, at least as long as the bed's series
    let lag = max_lag(est.frames);
    let frames_sim = (4 * lag + 1).max(est.frames);
    let sim = inferred.sample(
        est.dt / VACF_SUBSTEPS as f64,
        VACF_SUBSTEPS,
        frames_sim,
        VACF_PARTICLES,
        1,
    )?;
    let vacf_test = super::vacf::test(
        vacf(v, est.frames, est.particles, dim, est.dt, lag, est.groups)?,
        vacf(
            &sim,
            frames_sim,
            VACF_PARTICLES,
            dim,
            est.dt,
            lag,
            est.groups,
        )?,
    );
    let thresholds = crate::analysis::kicks::KICK_THRESHOLDS;
    let (jumps, sizes) = jumps_and_sizes(
        v,
        est.frames,
        est.particles,
        dim,
        est.dt,
        &edges,
        &thresholds,
        est.groups,
    )?;
    let resting = resting_model(est, v, &rest)?;
    let kicked = kicked_model(
        est,
        (&speeds, &drift, &noise),
        d,
        &edges,
        &jumps,
        &sizes,
        &thresholds,
    )?;
    Ok(Verdict {
        resting,
        kicked,
        jumps,
        k_moving_inferred: moving_flatness(&li, dim),
        k_moving_coulomb: moving_flatness(&lc, dim),
        vacf: vacf_test,
        rest_fraction_inferred: li.probability(0.0, MOVING_SPEED),
        rest_fraction_coulomb: lc.probability(0.0, MOVING_SPEED),
        rest,
        markov,
        speeds,
        drift,
        noise,
        drift_constant,
        noise_constant,
        bed,
        inferred: moments_of(&li, dim),
        coulomb: moments_of(&lc, dim),
        law_dof: used.len(),
        law,
        law_chi2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::infer::km::{estimate, KmSettings};

    /// The verdict on a synthetic 2D bed sampled every 0.05, with errors over 20 sets of particles.
    fn verdict_of_bed(v: &[f64], frames: usize, particles: usize) -> Verdict {
        let set = KmSettings {
            groups: 20,
            ..Default::default()
        };
        let est = estimate(v, frames, particles, 2, 0.05, &set).unwrap();
        verdict(&est, v, None).unwrap()
    }

    /// The exact 2D Ornstein-Uhlenbeck bed of [`crate::infer::bench::ornstein_uhlenbeck`].
    fn ou(k: f64, d: f64, dt: f64, frames: usize, particles: usize, seed: u64) -> Vec<f64> {
        crate::infer::bench::ornstein_uhlenbeck(k, d, dt, frames, particles, 2, seed)
    }

    #[test]
    fn an_ornstein_uhlenbeck_bed_has_a_constant_noise_no_coulomb_drift_and_its_model_gives_its_law()
    {
        let (k, d, dt) = (1.0, 0.5, 0.01);
        let (frames, particles) = (2000, 400);
        let v = ou(k, d, dt, frames, particles, 9);
        let set = KmSettings {
            bins: 12,
            groups: 20,
            s_max: Some(3.0),
            ..Default::default()
        };
        let est = estimate(&v, frames, particles, 2, dt, &set).unwrap();
        let got = verdict(&est, &v, None).unwrap();
        // the drift -k s is far from constant; the noise is constant (its chi^2 uses errors from 20
        // sets, so its tail is heavier than chi^2's: p > 1e-3 rather than 0.01) and meets D
        assert!(
            got.drift_constant.p_value < 1e-10,
            "{:?}",
            got.drift_constant
        );
        let n = &got.noise_constant;
        assert!(n.p_value > 1e-3, "{n:?}");
        assert!((n.value - d).abs() < 5.0 * n.err, "{n:?}");
        // the bed is Gaussian with T = D/k; the inferred model gives that law within the bed's error
        let (b, i) = (&got.bed, &got.inferred);
        assert!((b.t - d / k).abs() < 4.0 * b.t_err, "{b:?}");
        assert!((i.t - d / k).abs() < 4.0 * b.t_err, "{i:?} against {b:?}");
        assert!((i.k - 3.0).abs() < 4.0 * b.k_err, "{i:?} against {b:?}");
        // the Coulomb model at the bed's mean gamma and D misses it by far
        assert!(
            (got.coulomb.t - b.t).abs() > 20.0 * b.t_err,
            "{:?}",
            got.coulomb
        );
        // the model was read off these data, so its law meets their histogram better than chance
        assert!(
            got.law_chi2 < got.law_dof as f64,
            "{} for {}",
            got.law_chi2,
            got.law_dof
        );
    }

    /// A synthetic bed of moving and resting particles (Coulomb friction gamma = 1, D = 0.5 in
    /// 2D while moving; stopping at kappa = 0.6, launched at lambda = 1 to speeds 0.5-1.5),
    /// sampled every 0.05: the resting model read off it gives back its share at rest and T
    /// within 4 errors (the model's over chunks, the bed's over 20 sets of particles), where the
    /// model without rest holds under a tenth of the atom; its K comes nearer the bed's (the lag
    /// bias of the drift at the slowest speeds keeps it 5 % low).
    #[test]
    fn a_resting_bed_gives_back_its_rest() {
        let moving = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.5, 0.5]).unwrap();
        let truth = granvdf_langevin::rest_model::RestingModel::new(
            moving,
            vec![0.0],
            vec![0.6],
            1.0,
            vec![0.5, 1.0, 1.5],
        )
        .unwrap();
        let (frames, particles) = (1500, 400);
        let v = truth
            .sample(0.0025, 20, 4000, frames, particles, 3)
            .unwrap();
        let got = verdict_of_bed(&v, frames, particles);
        let r = got.resting.as_ref().expect("a resting model");
        // the bed's share at rest and its error over 20 sets of particles
        let share = |g: usize| {
            let (mut n, mut at) = (0.0, 0.0);
            for f in 0..frames {
                for p in (g..particles).step_by(20) {
                    let o = (f * particles + p) * 2;
                    n += 1.0;
                    if v[o].hypot(v[o + 1]) <= MOVING_SPEED {
                        at += 1.0;
                    }
                }
            }
            at / n
        };
        let bed_err = sem(&(0..20).map(share).collect::<Vec<_>>());
        let at = got.rest.fraction;
        assert!(
            (r.at_rest - at).abs() < 4.0 * r.at_rest_err.hypot(bed_err),
            "at rest {} ± {} against the bed's {at} ± {bed_err}",
            r.at_rest,
            r.at_rest_err
        );
        assert!(
            (r.t - got.bed.t).abs() < 4.0 * r.t_err.hypot(got.bed.t_err),
            "T {} ± {} against {:?}",
            r.t,
            r.t_err,
            got.bed
        );
        // the model without rest misses the atom, and its K is further from the bed's
        assert!(
            got.rest_fraction_inferred < 0.1 * at,
            "{}",
            got.rest_fraction_inferred
        );
        assert!(
            (r.k - got.bed.k).abs() < (got.inferred.k - got.bed.k).abs(),
            "{r:?}"
        );
    }

    /// A bed that is a kicked speed model (Coulomb friction, weak noise, kicks of 0.6 and 0.9
    /// at rate 2 braking with mean cosine -0.5): the kicked model read off it has the bed's T
    /// within 4 combined errors, and its increments' kurtosis ratio (the bed's 4-5) closes at
    /// least half the gap between the bed's and the 1 of the speed model's Gaussian noise in
    /// every bin.
    #[test]
    fn a_kicked_bed_gives_back_its_kicks() {
        let between =
            SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.05, 0.05]).unwrap();
        let truth = granvdf_langevin::jump_model::JumpModel::new(
            between,
            vec![0.0, 10.0],
            vec![2.0],
            vec![vec![0.6, 0.9]],
            vec![-0.5],
        )
        .unwrap();
        let (frames, particles) = (1500, 400);
        let v = truth
            .sample(0.0025, 20, 4000, frames, particles, 5)
            .unwrap();
        let got = verdict_of_bed(&v, frames, particles);
        let k = got.kicked.as_ref().expect("a kicked model");
        assert_eq!(
            k.threshold, 0.4,
            "3 sqrt(2 d D dt) of the bed's noise: {k:?}"
        );
        assert!(
            (k.t - got.bed.t).abs() < 4.0 * k.t_err.hypot(got.bed.t_err),
            "T {} ± {} against {:?}",
            k.t,
            k.t_err,
            got.bed
        );
        assert!(k.kurtosis_bed.len() >= 4, "{k:?}");
        for (b, m) in k.kurtosis_bed.iter().zip(&k.kurtosis_model) {
            assert!(*b > 3.0, "the bed's increments are not Gaussian: {k:?}");
            assert!((m - b).abs() < 0.5 * (b - 1.0), "bed {b}, model {m}: {k:?}");
        }
    }
}
