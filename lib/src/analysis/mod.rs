//! The letter's measurements, streaming: the horizontal VDF, T, the flatness K with a
//! jackknife error over cycles, the 2D speed flatness, the moving fraction, per-cycle and
//! phase-resolved series, the vertical VDF, the MSD and D, and a verdict on steadiness. Fed by
//! frames (time, positions, velocities, masses), so DEM runs and external dumps share it.
//!
//! ```
//! use granvdf::analysis::{Measure, MeasureConfig};
//! use granvdf_dem::V3;
//! use rand::SeedableRng;
//! use rand_distr::{Distribution, Normal};
//! # fn main() -> granvdf::Result {
//! // 20 time units of a still box in blocks of 2, every frame in the window
//! let cfg = MeasureConfig { t_measure: 0.0, t_end: 20.0, block: 2.0, frequency: 0.0, phase: 0.0,
//!     phase_bins: 0, stop_time: f64::INFINITY, vz_range: 10.0 };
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

pub mod histogram;
pub mod kicks;
pub mod moments;
pub mod msd;
pub mod stream;
pub mod structure;
pub mod survival;
pub mod vdf_shape;
pub mod velocity_space;
mod verdict;

pub use verdict::{Life, Verdict, ABSORBED_CYCLES, ABSORBED_FRACTION};

use crate::analysis::stream::Sink;
use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::run::Observer;
use granvdf_dem::DemError;
use granvdf_dem::System;
use granvdf_dem::{Real, V3};
use histogram::{LinHist, SignedLogHist};
use moments::{jackknife, Sums, RADIAL_BINS};
use msd::Msd;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Horizontal speed above which a sphere counts as moving (sqrt(g d)).
pub const MOVING_SPEED: Real = 0.05;

/// The block (drive cycle, or 2 time units without drive) that time `t` falls in, counted from
/// t = 0; a time a rounding error short of a block's start counts in that block.
pub fn block_index(t: Real, block: Real) -> usize {
    (t / block + 1e-9).floor().max(0.0) as usize
}

/// What to measure and when (time units).
#[derive(Clone, Debug, PartialEq)]
pub struct MeasureConfig {
    /// Start of the statistics window t0 and end of the run.
    pub t_measure: Real,
    pub t_end: Real,
    /// Length of a block (the drive period; 2 time units without drive).
    pub block: Real,
    /// Drive frequency and phase for phase-resolved statistics (bins 0: off).
    pub frequency: Real,
    pub phase: Real,
    pub phase_bins: usize,
    /// Time at which the drive stops (infinity: never).
    pub stop_time: Real,
    /// Range of the vertical VDF histogram (+-).
    pub vz_range: Real,
}

fn nan() -> Real {
    Real::NAN
}

/// What a run's measurements give (the letter's measurements), with jackknife errors over cycles; written
/// into summary.json (non-finite values as null, read back as NaN).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeasureReport {
    /// The statistics window [t0, t_end] (time units).
    pub window: [Real; 2],
    /// Sphere-samples in the window.
    pub sphere_samples: u64,
    /// Horizontal granular temperature T = m <v_x^2> (m g d) and its error.
    #[serde(with = "nan_null")]
    pub temperature: Real,
    #[serde(with = "nan_null")]
    pub temperature_err: Real,
    /// m <v_z^2>.
    #[serde(with = "nan_null")]
    pub temperature_z: Real,
    /// Pooled component flatness K = <v_x^4>/<v_x^2>^2 (x and y pooled).
    #[serde(with = "nan_null")]
    pub flatness: Real,
    #[serde(with = "nan_null")]
    pub flatness_err: Real,
    /// K over the last five cycles of the window.
    #[serde(with = "nan_null")]
    pub flatness_last5: Real,
    #[serde(with = "nan_null")]
    pub flatness_last5_err: Real,
    /// K of v_x alone.
    #[serde(with = "nan_null")]
    pub flatness_x: Real,
    #[serde(with = "nan_null")]
    pub flatness_x_err: Real,
    /// K of the spheres with |v_h| > [`MOVING_SPEED`] alone.
    #[serde(with = "nan_null")]
    pub flatness_moving: Real,
    #[serde(with = "nan_null")]
    pub flatness_moving_err: Real,
    /// The snapshot-scaled component flatness: each snapshot's own K, averaged.
    #[serde(default, with = "nan_null")]
    pub flatness_scaled: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_scaled_err: Real,
    /// The radial-profile flatness K_r = `<c^3><c^-1>/<c>^2` (one of the letter's flatness definitions) from bins of
    /// `flatness_radial_bin` in c = |v_h|/sqrt(<v_x^2>) of the snapshot, and at half and twice
    /// that width (it depends on it when spheres rest: <c^-1> diverges).
    #[serde(default, with = "nan_null")]
    pub flatness_radial: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_radial_err: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_radial_bin: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_radial_half_bin: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_radial_double_bin: Real,
    /// The stroboscopic reading: the pooled K in each of 20 drive-phase bins of the
    /// window, and its min, mean and max over the bins (NaN without a moving box).
    #[serde(default, with = "nan_null")]
    pub flatness_strobe_min: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_strobe_min_err: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_strobe_mean: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_strobe_mean_err: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_strobe_max: Real,
    #[serde(default, with = "nan_null")]
    pub flatness_strobe_max_err: Real,
    /// 2D speed flatness <|v_h|^4>/<|v_h|^2>^2 (2 for a Gaussian).
    #[serde(with = "nan_null")]
    pub speed_flatness: Real,
    #[serde(with = "nan_null")]
    pub speed_flatness_err: Real,
    /// Share of sphere-samples with |v_h| > [`MOVING_SPEED`].
    #[serde(with = "nan_null")]
    pub moving_fraction: Real,
    /// D from <(r(t) - r(t0))^2> = 4 D (t - t0) (d^2 per time unit) and its error.
    #[serde(with = "nan_null")]
    pub diffusion: Real,
    #[serde(with = "nan_null")]
    pub diffusion_err: Real,
    /// Share of the horizontal components with |v| below the first bin of vdf_h.csv
    /// (1e-6 sqrt(g d), `histogram::LOG_MIN`), spheres at rest mostly: vdf_h.csv integrates to 1
    /// minus this.
    #[serde(default, with = "nan_null")]
    pub vdf_h_below_first_bin: Real,
    /// The Coulomb-Langevin friction gamma_eff = -<dv . v/|v|>/tau and noise strength
    /// D_v = <dv_perp^2>/(2 tau) of the moving spheres, from consecutive samples of the window
    /// (tau = output.sample_interval), with jackknife errors over cycles.
    #[serde(default = "nan", with = "nan_null")]
    pub gamma_eff: Real,
    #[serde(default = "nan", with = "nan_null")]
    pub gamma_eff_err: Real,
    #[serde(default = "nan", with = "nan_null")]
    pub noise_v: Real,
    #[serde(default = "nan", with = "nan_null")]
    pub noise_v_err: Real,
    /// Horizontal kicks |dv_h| > 0.1 sqrt(g d) between samples: per sphere per unit time, with
    /// the jackknife error, and the 10, 50, 90 % quantiles of their size.
    #[serde(default = "nan", with = "nan_null")]
    pub kick_rate: Real,
    #[serde(default = "nan", with = "nan_null")]
    pub kick_rate_err: Real,
    #[serde(default)]
    pub kick_size_quantiles: Option<[Real; 3]>,
    /// The velocity-space estimators in full, and the kicks at every threshold.
    #[serde(default)]
    pub velocity_space: Option<velocity_space::VelocitySpaceReport>,
    #[serde(default)]
    pub kicks: Vec<kicks::KickReport>,
    /// Whether the window was a steady state (`steady_verdict` is yes), the verdict (yes, no or
    /// undetermined) and why.
    pub steady: bool,
    #[serde(default)]
    pub steady_verdict: Verdict,
    pub steady_reason: String,
    /// Whether the bed lives through the window (alive, dying, absorbed or undetermined), from
    /// its moving fraction per cycle, and why.
    #[serde(default)]
    pub life: Life,
    #[serde(default)]
    pub life_reason: String,
    /// The cycle (block from t = 0) from which fewer than 10 % of the spheres moved until the
    /// run's end, for at least three cycles (null: the bed still moved at the end, a lifetime
    /// censored at `cycles_observed`), and the cycles the run observed.
    #[serde(default)]
    pub absorbed_at_cycle: Option<usize>,
    #[serde(default)]
    pub cycles_observed: usize,
    /// The run ended early because its bed was absorbed (`run.stop_when_absorbed`).
    #[serde(default)]
    pub stopped_absorbed: bool,
}

pub use granvdf_dem::math::nan_null;

/// The measurement observer; writes its CSVs into `dir` at the end and keeps its report
/// ([`Measure::report`]).
pub struct Measure {
    cfg: MeasureConfig,
    interval: u64,
    dir: PathBuf,
    blocks: Vec<Sums>,
    window: Vec<Sums>,
    first_window_block: Option<usize>,
    hist_h: SignedLogHist,
    hist_z: LinHist,
    phase: Vec<Sums>,
    /// Per window block, the sums in each of [`STROBE_BINS`] drive-phase bins (stroboscopic K).
    strobe: Vec<Vec<Sums>>,
    msd: Msd,
    series: Sink,
    report: Option<MeasureReport>,
    /// The Coulomb-Langevin coefficients in velocity space and the kicks, from consecutive
    /// samples of the window, and the last sample's block and velocities.
    vs: velocity_space::VelocitySpace,
    /// The same estimators by drive phase at the increment's start (with output.phase_bins).
    vs_phase: Vec<velocity_space::VelocitySpace>,
    kicks: kicks::KickCounter,
    prev: Option<(Real, usize, Vec<V3>)>,
    /// Ask the run to end once the bed is absorbed ([`Measure::stop_when_absorbed`]).
    stop_absorbed: bool,
}

/// Kick sizes kept per threshold by a run's streamed measurement (a uniform sample of them all):
/// enough for the kicked model's size law, small in a checkpoint.
const STREAMED_KICK_SIZES: usize = 20_000;

/// Drive-phase bins of the stroboscopic flatness, always on for a moving box.
pub const STROBE_BINS: usize = 20;

/// Min, mean and max over the phase bins of the pooled K of each bin's sums.
fn strobe_stats(bins: &[Sums]) -> [Real; 3] {
    let ks: Vec<Real> = bins
        .iter()
        .filter(|s| s.n > 0.0)
        .map(|s| s.flatness())
        .collect();
    if ks.is_empty() {
        return [Real::NAN; 3];
    }
    let min = ks.iter().copied().fold(Real::INFINITY, Real::min);
    let max = ks.iter().copied().fold(Real::NEG_INFINITY, Real::max);
    [min, ks.iter().sum::<Real>() / ks.len() as Real, max]
}

/// The stroboscopic min, mean and max with jackknife errors over the blocks (each left out by
/// subtracting its sums from the totals, as [`moments::jackknife`] does).
fn strobe_jackknife(blocks: &[Vec<Sums>]) -> [(Real, Real); 3] {
    let mut tot = vec![Sums::default(); STROBE_BINS];
    for b in blocks {
        for (t, s) in tot.iter_mut().zip(b) {
            t.add(s);
        }
    }
    let est = strobe_stats(&tot);
    let used: Vec<&Vec<Sums>> = blocks
        .iter()
        .filter(|b| b.iter().any(|s| s.n > 0.0))
        .collect();
    if used.len() < 2 {
        return est.map(|e| (e, Real::NAN));
    }
    let loo: Vec<[Real; 3]> = used
        .iter()
        .map(|b| {
            let rest: Vec<Sums> = tot.iter().zip(b.iter()).map(|(t, s)| t.sub(s)).collect();
            strobe_stats(&rest)
        })
        .collect();
    std::array::from_fn(|q| {
        let v: Vec<Real> = loo.iter().map(|l| l[q]).collect();
        (est[q], granvdf_langevin::stats::jackknife_se(&v))
    })
}

/// Sums of one frame.
pub fn frame_sums(v: &[V3], m: &[Real]) -> Sums {
    let mut s = Sums::default();
    for (v, &m) in v.iter().zip(m) {
        let (x2, y2) = (v.x * v.x, v.y * v.y);
        s.n += 2.0;
        s.mv2 += m * (x2 + y2);
        s.v2 += x2 + y2;
        s.v4 += x2 * x2 + y2 * y2;
        let h2 = x2 + y2;
        s.ns += 1.0;
        s.s2 += h2;
        s.s4 += h2 * h2;
        s.mvz2 += m * v.z * v.z;
        s.x2 += x2;
        s.x4 += x2 * x2;
        if h2 > MOVING_SPEED * MOVING_SPEED {
            s.moving += 1.0;
            s.nm += 2.0;
            s.v2m += x2 + y2;
            s.v4m += x2 * x2 + y2 * y2;
        }
    }
    s.add_snapshot(v);
    s
}

impl Measure {
    /// A measurement every `interval` steps writing into `dir`.
    pub fn new(cfg: MeasureConfig, interval: u64, dir: &Path) -> Result<Self, DemError> {
        let mut series = Sink::create(&dir.join("series.csv"))?;
        series.write(&crate::output::csv_head(
            "granvdf series.csv: one line per sample (every output.sample_interval), all spheres.",
            &[
                ("time", "t, sqrt(d/g)"),
                ("temperature", "T = m <v_x^2> (x and y pooled), m g d"),
                ("flatness", "K = <v_x^4>/<v_x^2>^2"),
                ("speed_flatness", "<|v_h|^4>/<|v_h|^2>^2"),
                ("moving_fraction", "share of spheres moving"),
                ("temperature_z", "m <v_z^2>, m g d"),
            ],
        ))?;
        let window_len = (cfg.t_end - cfg.t_measure).max(0.0);
        let vs_phase = (0..cfg.phase_bins)
            .map(|_| velocity_space::VelocitySpace::new(MOVING_SPEED))
            .collect();
        Ok(Measure {
            hist_z: LinHist::new(-cfg.vz_range, cfg.vz_range, 400),
            phase: vec![Sums::default(); cfg.phase_bins],
            strobe: Vec::new(),
            msd: Msd::new(
                (0.1 * window_len)
                    .max(2.0 * cfg.block)
                    .min(0.5 * window_len),
            ),
            cfg,
            interval: interval.max(1),
            dir: dir.to_path_buf(),
            blocks: Vec::new(),
            window: Vec::new(),
            first_window_block: None,
            hist_h: SignedLogHist::default(),
            series,
            report: None,
            vs: velocity_space::VelocitySpace::new(MOVING_SPEED),
            vs_phase,
            kicks: kicks::KickCounter::with_capacity(STREAMED_KICK_SIZES),
            prev: None,
            stop_absorbed: false,
        })
    }

    /// The measurement that ends its run once the bed is absorbed: [`ABSORBED_CYCLES`]
    /// whole cycles in a row with under [`ABSORBED_FRACTION`] of the spheres moving.
    pub fn stop_when_absorbed(mut self, on: bool) -> Self {
        self.stop_absorbed = on;
        self
    }

    /// The moving fraction of every whole cycle so far (the block the last sample fell in is
    /// still filling, so it is left out until the run ends).
    fn moving_per_cycle(&self, whole_only: bool) -> Vec<Real> {
        let blocks = self.reported(&self.blocks, |a, b| a.add(b));
        let n = if whole_only {
            blocks.len().saturating_sub(1)
        } else {
            blocks.len()
        };
        blocks[..n]
            .iter()
            .filter(|b| b.ns > 0.0)
            .map(|b| b.moving_fraction())
            .collect()
    }

    /// Whether the bed is absorbed by the run's own rule, on the whole cycles so far.
    fn absorbed_now(&self) -> bool {
        verdict::lifetime(&self.moving_per_cycle(true)).is_some()
    }

    /// Adds one frame: time t, positions and velocities (lab frame) and masses, in sphere order.
    pub fn sample(&mut self, t: Real, x: &[V3], v: &[V3], m: &[Real]) -> Result<(), DemError> {
        let s = frame_sums(v, m);
        let b = block_index(t, self.cfg.block);
        if self.blocks.len() <= b {
            self.blocks.resize(b + 1, Sums::default());
        }
        self.blocks[b].add(&s);
        self.series.write(&format!(
            "{:.6},{:.8e},{:.6},{:.6},{:.6},{:.8e}\n",
            t,
            s.temperature(),
            s.flatness(),
            s.speed_flatness(),
            s.moving_fraction(),
            s.temperature_z()
        ))?;
        if t + 1e-9 < self.cfg.t_measure {
            return Ok(());
        }
        let fb = *self.first_window_block.get_or_insert(b);
        let wb = b - fb;
        if self.window.len() <= wb {
            self.window.resize(wb + 1, Sums::default());
        }
        self.window[wb].add(&s);
        for p in v {
            self.hist_h.add(p.x);
            self.hist_h.add(p.y);
            self.hist_z.add(p.z);
        }
        if self.cfg.frequency > 0.0 && t < self.cfg.stop_time {
            let ph =
                (self.cfg.frequency * t + self.cfg.phase / std::f64::consts::TAU).rem_euclid(1.0);
            let k = ((ph * STROBE_BINS as Real) as usize).min(STROBE_BINS - 1);
            if self.strobe.len() <= wb {
                self.strobe
                    .resize(wb + 1, vec![Sums::default(); STROBE_BINS]);
            }
            self.strobe[wb][k].add(&s);
        }
        if self.cfg.phase_bins > 0 && self.cfg.frequency > 0.0 && t < self.cfg.stop_time {
            let ph =
                (self.cfg.frequency * t + self.cfg.phase / std::f64::consts::TAU).rem_euclid(1.0);
            let k = ((ph * self.cfg.phase_bins as Real) as usize).min(self.cfg.phase_bins - 1);
            self.phase[k].add(&s);
        }
        self.msd.sample(t, x);
        // increments between consecutive samples of the window (one lag: others are skipped)
        if let Some((tp, bp, vp)) = &self.prev {
            let lag = t - tp;
            let same = self.vs.lag().is_none_or(|l| (lag - l).abs() <= 1e-6 * l);
            if same && vp.len() == v.len() && lag > 0.0 {
                // the lags agree, so neither can refuse the increments
                let _ = self.vs.add(*bp, vp, v, lag);
                let _ = self.kicks.add(*bp, vp, v, lag);
                if !self.vs_phase.is_empty() && self.cfg.frequency > 0.0 && *tp < self.cfg.stop_time
                {
                    let ph = (self.cfg.frequency * tp + self.cfg.phase / std::f64::consts::TAU)
                        .rem_euclid(1.0);
                    let nb = self.vs_phase.len();
                    let k = ((ph * nb as Real) as usize).min(nb - 1);
                    let _ = self.vs_phase[k].add(*bp, vp, v, lag);
                }
            }
        }
        self.prev = Some((t, wb, v.to_vec()));
        Ok(())
    }

    /// Whether the last block holds nothing but the sample at the window's end (the end on a
    /// block's first instant, as when a run stops after a whole number of cycles). Reported, it
    /// is part of the block before it: alone it would be a one-sample "cycle" that the errors and
    /// the per-cycle series count as a full one. Kept apart in the state, so that a run resumed
    /// with a later end goes on exactly as an unbroken one.
    fn end_sample_alone(&self) -> bool {
        let tol = 1e-9 * self.cfg.block.max(1.0);
        let b_end = block_index(self.cfg.t_end, self.cfg.block);
        let at_end = matches!(&self.prev, Some((t, _, _)) if (t - self.cfg.t_end).abs() <= tol);
        at_end && b_end > 0 && (self.cfg.t_end - b_end as Real * self.cfg.block).abs() <= tol
    }

    /// `blocks` as reported: with [`Measure::end_sample_alone`], the last folded into the one
    /// before it.
    fn reported<T: Clone>(&self, blocks: &[T], add: impl Fn(&mut T, &T)) -> Vec<T> {
        let mut v = blocks.to_vec();
        if self.end_sample_alone() && v.len() >= 2 {
            let last = v.pop().expect("two blocks");
            add(v.last_mut().expect("one block"), &last);
        }
        v
    }

    /// Writes the CSVs and returns the report (T, K, D, ... with errors, and the verdict).
    pub fn finish_outputs(&mut self) -> Result<MeasureReport, DemError> {
        self.series.flush()?;
        let window = self.reported(&self.window, |a, b| a.add(b));
        let strobe = self.reported(&self.strobe, |a, b| {
            a.iter_mut().zip(b).for_each(|(x, y)| x.add(y))
        });
        let total = {
            let mut t = Sums::default();
            window.iter().for_each(|b| t.add(b));
            t
        };
        let (temp, temp_err) = jackknife(&window, |s| s.temperature());
        let (k, k_err) = jackknife(&window, |s| s.flatness());
        let (sk, sk_err) = jackknife(&window, |s| s.speed_flatness());
        let (km, km_err) = jackknife(&window, |s| s.flatness_moving());
        let (kx, kx_err) = jackknife(&window, |s| s.flatness_x());
        let (ks, ks_err) = jackknife(&window, |s| s.flatness_scaled());
        let (kr, kr_err) = jackknife(&window, |s| s.flatness_radial(1));
        let [strobe_min, strobe_mean, strobe_max] = strobe_jackknife(&strobe);
        let last = &window[window.len().saturating_sub(5)..];
        let (k_last, k_last_err) = jackknife(last, |s| s.flatness());
        let diff = self.msd.diffusion();
        let (steady_verdict, steady_reason) = verdict::judge(&self.cfg, &window);
        let (mut life, mut life_reason) = verdict::judge_life(&window);
        let moving = self.moving_per_cycle(false);
        // a run cut short by its absorbed bed: the rule that stopped it, on the whole cycles
        let tol = 1e-9 * self.cfg.block.max(1.0);
        let short = matches!(&self.prev, Some((t, _, _)) if *t < self.cfg.t_end - tol);
        let stopped_absorbed = self.stop_absorbed && short && self.absorbed_now();
        let absorbed_at_cycle = if stopped_absorbed {
            verdict::lifetime(&self.moving_per_cycle(true))
        } else {
            verdict::lifetime(&moving)
        };
        if let (true, Some(c)) = (stopped_absorbed, absorbed_at_cycle) {
            life = Life::Absorbed;
            life_reason = format!(
                "the run stopped after cycle {}: under {:.0} % of the spheres moved from cycle {c} on (run.stop_when_absorbed)",
                moving.len(),
                100.0 * verdict::ABSORBED_FRACTION
            );
        }
        let scale = temp.sqrt(); // c = v / sqrt(T/m), m = 1
        self.write_csvs(scale)?;
        let vs = self.vs.report();
        let kick_reports = self.kicks.reports();
        let kick = kick_reports.iter().find(|k| k.threshold == 0.1);
        let nan = Real::NAN;
        Ok(MeasureReport {
            gamma_eff: vs.as_ref().map_or(nan, |v| v.gamma_eff),
            gamma_eff_err: vs.as_ref().map_or(nan, |v| v.gamma_eff_err),
            noise_v: vs.as_ref().map_or(nan, |v| v.noise_v),
            noise_v_err: vs.as_ref().map_or(nan, |v| v.noise_v_err),
            kick_rate: kick.map_or(nan, |k| k.rate),
            kick_rate_err: kick.map_or(nan, |k| k.rate_err),
            kick_size_quantiles: kick.map(|k| k.size_quantiles),
            velocity_space: vs,
            kicks: kick_reports,
            window: [self.cfg.t_measure, self.cfg.t_end],
            sphere_samples: total.ns as u64,
            temperature: temp,
            temperature_err: temp_err,
            temperature_z: total.temperature_z(),
            flatness: k,
            flatness_err: k_err,
            flatness_last5: k_last,
            flatness_last5_err: k_last_err,
            flatness_x: kx,
            flatness_x_err: kx_err,
            flatness_moving: km,
            flatness_moving_err: km_err,
            flatness_scaled: ks,
            flatness_scaled_err: ks_err,
            flatness_radial: kr,
            flatness_radial_err: kr_err,
            flatness_radial_bin: RADIAL_BINS[1],
            flatness_strobe_min: strobe_min.0,
            flatness_strobe_min_err: strobe_min.1,
            flatness_strobe_mean: strobe_mean.0,
            flatness_strobe_mean_err: strobe_mean.1,
            flatness_strobe_max: strobe_max.0,
            flatness_strobe_max_err: strobe_max.1,
            flatness_radial_half_bin: total.flatness_radial(0),
            flatness_radial_double_bin: total.flatness_radial(2),
            speed_flatness: sk,
            speed_flatness_err: sk_err,
            moving_fraction: total.moving_fraction(),
            diffusion: diff.map_or(Real::NAN, |d| d.d),
            diffusion_err: diff.map_or(Real::NAN, |d| d.err),
            vdf_h_below_first_bin: self.hist_h.tiny as Real / self.hist_h.total.max(1) as Real,
            steady: steady_verdict == Verdict::Yes,
            steady_verdict,
            steady_reason,
            life,
            life_reason,
            absorbed_at_cycle,
            cycles_observed: moving.len(),
            stopped_absorbed,
        })
    }

    /// The report of a finished run (None before [`Observer::finish`]).
    pub fn report(&self) -> Option<&MeasureReport> {
        self.report.as_ref()
    }

    /// The kick sizes kept at threshold index `q` of [`kicks::KICK_THRESHOLDS`] (a uniform
    /// sample of at most 20000).
    pub fn kick_sizes(&self, q: usize) -> &[f64] {
        self.kicks.sizes(q)
    }

    fn write_csvs(&self, scale: Real) -> Result<(), DemError> {
        let mut s = crate::output::csv_head(
            "granvdf vdf_h.csv: the horizontal VDF in the statistics window (v_x and v_y of every sphere\nat every sample), scaled: c = v / sqrt(<v_x^2>). Logarithmic bins; the density integrates to\nthe share of samples inside the bins (1 minus summary.json's vdf_h_below_first_bin for spheres\nat rest below the smallest |c|).",
            &[
                ("c_lo", "lower edge of the bin in c (dimensionless)"),
                ("c_hi", "upper edge of the bin in c"),
                ("c", "centre of the bin"),
                ("density", "samples in the bin / (all samples x bin width): probability density of c"),
                ("count", "samples in the bin"),
            ],
        );
        for r in self.hist_h.scaled_rows(scale) {
            s.push_str(&format!(
                "{:.6e},{:.6e},{:.6e},{:.6e},{}\n",
                r[0], r[1], r[2], r[3], r[4]
            ));
        }
        granvdf_dem::checkpoint::write_atomic(&self.dir.join("vdf_h.csv"), s.as_bytes())?;
        let mut s = crate::output::csv_head(
            "granvdf vdf_z.csv: the vertical VDF in the statistics window, unscaled; the density\nintegrates to the share of samples inside the range.",
            &[
                ("vz_lo", "lower edge of the bin, sqrt(g d)"),
                ("vz_hi", "upper edge of the bin, sqrt(g d)"),
                ("density", "samples in the bin / (all samples x bin width), 1/sqrt(g d)"),
                ("count", "samples in the bin"),
            ],
        );
        for r in self.hist_z.rows() {
            s.push_str(&format!("{:.4},{:.4},{:.6e},{}\n", r[0], r[1], r[2], r[3]));
        }
        granvdf_dem::checkpoint::write_atomic(&self.dir.join("vdf_z.csv"), s.as_bytes())?;
        let mut s = crate::output::csv_head(
            "granvdf cycles.csv: statistics per block (a drive cycle; 2 time units when the box is still),\npooled over the samples in the block; the jackknife errors of summary.json are over these blocks.",
            &[
                ("block", "block index from t = 0"),
                ("t_start", "start of the block, sqrt(d/g)"),
                ("temperature", "T = m <v_x^2> (x and y pooled), m g d"),
                ("flatness", "K = <v_x^4>/<v_x^2>^2 (x and y pooled)"),
                ("speed_flatness", "<|v|^4>/<|v|^2>^2 of the horizontal speed"),
                ("moving_fraction", "share of spheres with |v_h| above the rest threshold"),
                ("temperature_z", "m <v_z^2>, m g d"),
                ("in_window", "1 if the block is in the statistics window"),
                ("flatness_moving", "K of the moving spheres only"),
                ("flatness_scaled", "mean over the block's snapshots of their own K"),
                ("flatness_radial", "radial-profile K_r = <c^3><c^-1>/<c>^2, bins of 0.1 in c"),
            ],
        );
        let fb = self.first_window_block.unwrap_or(usize::MAX);
        for (b, x) in self
            .reported(&self.blocks, |a, b| a.add(b))
            .iter()
            .enumerate()
        {
            if x.n > 0.0 {
                s.push_str(&format!(
                    "{b},{:.4},{:.6e},{:.5},{:.5},{:.4},{:.6e},{},{:.5},{:.5},{:.5}\n",
                    b as Real * self.cfg.block,
                    x.temperature(),
                    x.flatness(),
                    x.speed_flatness(),
                    x.moving_fraction(),
                    x.temperature_z(),
                    (b >= fb) as u8,
                    x.flatness_moving(),
                    x.flatness_scaled(),
                    x.flatness_radial(1)
                ));
            }
        }
        granvdf_dem::checkpoint::write_atomic(&self.dir.join("cycles.csv"), s.as_bytes())?;
        if self.cfg.phase_bins > 0 {
            let mut s = crate::output::csv_head(
                "granvdf phase.csv: stroboscopic statistics in the window, by phase of the drive (0..1).",
                &[
                    ("phase_lo", "lower edge of the phase bin (cycles)"),
                    ("phase_hi", "upper edge of the phase bin (cycles)"),
                    ("temperature", "T = m <v_x^2> at that phase, m g d"),
                    ("flatness", "K = <v_x^4>/<v_x^2>^2 at that phase"),
                    ("moving_fraction", "share of spheres moving at that phase"),
                    ("gamma_eff", "-<dv . v/|v|>/tau of the moving spheres, increments starting at that phase, g"),
                    ("gamma_eff_err", "its jackknife error over cycles"),
                    ("noise_v", "<dv_perp^2>/(2 tau), the same increments, g^2 d / sqrt(d/g)"),
                    ("noise_v_err", "its jackknife error over cycles"),
                ],
            );
            let nb = self.cfg.phase_bins as Real;
            for (k, x) in self.phase.iter().enumerate() {
                let r = self.vs_phase.get(k).and_then(|v| v.report());
                let g = |f: fn(&velocity_space::VelocitySpaceReport) -> Real| {
                    r.as_ref().map_or(Real::NAN, f)
                };
                s.push_str(&format!(
                    "{:.4},{:.4},{:.6e},{:.5},{:.4},{:.5},{:.5},{:.5},{:.5}\n",
                    k as Real / nb,
                    (k + 1) as Real / nb,
                    x.temperature(),
                    x.flatness(),
                    x.moving_fraction(),
                    g(|r| r.gamma_eff),
                    g(|r| r.gamma_eff_err),
                    g(|r| r.noise_v),
                    g(|r| r.noise_v_err)
                ));
            }
            granvdf_dem::checkpoint::write_atomic(&self.dir.join("phase.csv"), s.as_bytes())?;
        }
        let mut s = crate::output::csv_head(
            "granvdf msd.csv: horizontal mean squared displacement in the window (unwrapped), averaged\nover spheres and time origins; D of summary.json is its slope / 4 at long lags.",
            &[
                ("tau", "lag, sqrt(d/g)"),
                ("msd", "<|r_h(t + tau) - r_h(t)|^2>, d^2"),
            ],
        );
        for &(t, m) in &self.msd.curve {
            s.push_str(&format!("{t:.5},{m:.8e}\n"));
        }
        granvdf_dem::checkpoint::write_atomic(&self.dir.join("msd.csv"), s.as_bytes())
    }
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

impl Observer for Measure {
    fn name(&self) -> &'static str {
        "measure"
    }
    fn interval(&self) -> u64 {
        self.interval
    }
    fn done(&self) -> bool {
        self.stop_absorbed && self.absorbed_now()
    }
    fn observe(&mut self, sys: &System) -> Result<(), DemError> {
        let n = sys.len();
        let (mut x, mut v, mut m) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        sys.for_each_sphere(|id, xi, vi, _, _| {
            x.push(xi);
            v.push(vi);
            m.push(sys.mass(id));
        });
        self.sample(sys.time(), &x, &v, &m)
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        save_blocks(w, &self.blocks);
        save_blocks(w, &self.window);
        w.u64(self.first_window_block.map_or(u64::MAX, |b| b as u64));
        self.hist_h.save(w);
        self.hist_z.save(w);
        save_blocks(w, &self.phase);
        w.u64(self.strobe.len() as u64);
        self.strobe.iter().for_each(|b| save_blocks(w, b));
        self.msd.save(w);
        self.vs.save(w);
        w.u64(self.vs_phase.len() as u64);
        self.vs_phase.iter().for_each(|v| v.save(w));
        self.kicks.save(w);
        match &self.prev {
            None => w.f64(Real::NAN),
            Some((t, b, v)) => {
                w.f64(*t);
                w.u64(*b as u64);
                w.u64(v.len() as u64);
                for p in v {
                    w.f64(p.x);
                    w.f64(p.y);
                    w.f64(p.z);
                }
            }
        }
        self.series.save(w)
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.blocks = restore_blocks(r)?;
        self.window = restore_blocks(r)?;
        let fb = r.u64()?;
        // the window's first block is one of the blocks seen
        if fb != u64::MAX && fb >= self.blocks.len() as u64 {
            return Err(DemError::Checkpoint(format!(
                "the window starts at block {fb} of {}: the file is damaged",
                self.blocks.len()
            )));
        }
        self.first_window_block = (fb != u64::MAX).then_some(fb as usize);
        self.hist_h.restore(r)?;
        self.hist_z.restore(r)?;
        self.phase = restore_blocks_of(r, self.phase.len(), "phase bins")?;
        let ns = r.count(8)?;
        self.strobe = (0..ns)
            .map(|_| restore_blocks_of(r, STROBE_BINS, "stroboscope bins"))
            .collect::<Result<_, _>>()?;
        self.msd.restore(r)?;
        self.vs.restore(r)?;
        // as many phase bins as were saved (another count is refused by the plan tag, which
        // names the settings)
        let np = r.count(24)?;
        self.vs_phase = (0..np)
            .map(|_| {
                let mut v = velocity_space::VelocitySpace::new(MOVING_SPEED);
                v.restore(r).map(|_| v)
            })
            .collect::<Result<_, _>>()?;
        self.kicks.restore(r)?;
        let t = r.f64()?;
        self.prev = if t.is_nan() {
            None
        } else {
            let b = r.u64()?;
            if b >= self.window.len() as u64 {
                return Err(DemError::Checkpoint(format!(
                    "the last sample is in window block {b} of {}: the file is damaged",
                    self.window.len()
                )));
            }
            let b = b as usize;
            let n = r.count(24)?;
            let v = (0..n)
                .map(|_| Ok(V3::new(r.f64()?, r.f64()?, r.f64()?)))
                .collect::<Result<Vec<V3>, DemError>>()?;
            Some((t, b, v))
        };
        self.series.restore(r)
    }
    fn finish(&mut self, _sys: &System) -> Result<(), DemError> {
        self.report = Some(self.finish_outputs()?);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples every 0.5 from t = 0 to the window's end at 20 in blocks of 2: ten blocks, the last
    /// holding t = 18 to 20 inclusive, never an eleventh block of the one sample at t = 20.
    #[test]
    fn the_sample_at_the_window_end_is_reported_in_the_last_block_not_as_one_of_its_own() {
        let cfg = MeasureConfig {
            t_measure: 0.0,
            t_end: 20.0,
            block: 2.0,
            frequency: 0.0,
            phase: 0.0,
            phase_bins: 0,
            stop_time: f64::INFINITY,
            vz_range: 10.0,
        };
        let dir = std::env::temp_dir().join(format!("granvdf-test-blocks-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut m = Measure::new(cfg, 1, &dir).unwrap();
        let x = vec![V3::ZERO; 2];
        for k in 0..=40 {
            let u = 1.0 + k as f64 * 0.01;
            m.sample(
                k as f64 * 0.5,
                &x,
                &[V3::new(u, -u, 0.0), V3::new(-u, u, 0.0)],
                &[1.0; 2],
            )
            .unwrap();
        }
        // the state keeps the end's sample apart (a resume with a later end goes on from it) ...
        assert_eq!(m.window.len(), 11);
        assert!(m.end_sample_alone());
        // ... and the report folds it into the last cycle
        let w = m.reported(&m.window, |a, b| a.add(b));
        assert_eq!(w.len(), 10);
        assert_eq!(w[9].n, w[0].n * 5.0 / 4.0);
        m.finish_outputs().unwrap();
        let csv = std::fs::read_to_string(dir.join("cycles.csv")).unwrap();
        let rows: Vec<&str> = csv
            .lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .collect();
        assert_eq!(rows.len(), 10, "{csv}");
        assert!(rows[9].starts_with("9,18.0000,"), "{}", rows[9]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
