//! The run's measurement: [`Measure`] cuts a run into blocks and a statistics window, feeds its
//! parts ([`super::FrameObserver`]s) and assembles their reports and the run's verdicts into
//! [`MeasureReport`], the measurement part of summary.json.

use super::flatness::Flatness;
use super::kicks::{self, KickCounter};
use super::moments::RADIAL_BINS;
use super::msd::Msd;
use super::nan_null;
use super::stream::SeriesCsv;
use super::strobe::Stroboscope;
use super::velocity_space::{self, PhasedVelocitySpace};
use super::verdict::{self, Life, Verdict};
use super::{block_index, frame_sums, Frame, FrameObserver, Increment, MOVING_SPEED};
use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::run::Observer;
use granvdf_dem::{DemError, Real, System, V3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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

impl MeasureConfig {
    /// The drive's phase at time `t`, in cycles in [0, 1) (None without drive or after it
    /// stops).
    pub fn phase_at(&self, t: Real) -> Option<Real> {
        (self.frequency > 0.0 && t < self.stop_time)
            .then(|| (self.frequency * t + self.phase / std::f64::consts::TAU).rem_euclid(1.0))
    }

    /// A box that does not move, measured from `t_measure` to `t_end` in blocks of 2 time units,
    /// the vertical VDF over +-10 sqrt(g d): what a dump without a scene is read with.
    pub fn still_box(t_measure: Real, t_end: Real) -> MeasureConfig {
        MeasureConfig {
            t_measure,
            t_end,
            block: 2.0,
            frequency: 0.0,
            phase: 0.0,
            phase_bins: 0,
            stop_time: Real::INFINITY,
            vz_range: 10.0,
        }
    }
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

/// The measurement observer; writes its CSVs into `dir` at the end and keeps its report
/// ([`Measure::report`]).
pub struct Measure {
    cfg: MeasureConfig,
    interval: u64,
    dir: PathBuf,
    flatness: Flatness,
    strobe: Stroboscope,
    msd: Msd,
    /// The Coulomb-Langevin coefficients in velocity space and the kicks, from consecutive
    /// samples of the window.
    vs: PhasedVelocitySpace,
    kicks: KickCounter,
    /// The last sample's time, window block and velocities (the start of the next increment).
    prev: Option<(Real, usize, Vec<V3>)>,
    series: SeriesCsv,
    report: Option<MeasureReport>,
    /// Ask the run to end once the bed is absorbed ([`Measure::stop_when_absorbed`]).
    stop_absorbed: bool,
}

/// Kick sizes kept per threshold by a run's streamed measurement (a uniform sample of them all):
/// enough for the kicked model's size law, small in a checkpoint.
const STREAMED_KICK_SIZES: usize = 20_000;

impl Measure {
    /// A measurement every `interval` steps writing into `dir`.
    pub fn new(cfg: MeasureConfig, interval: u64, dir: &Path) -> Result<Self, DemError> {
        let window_len = (cfg.t_end - cfg.t_measure).max(0.0);
        Ok(Measure {
            series: SeriesCsv::new(dir)?,
            flatness: Flatness::new(cfg.block, cfg.vz_range),
            strobe: Stroboscope::new(cfg.phase_bins),
            msd: Msd::new(
                (0.1 * window_len)
                    .max(2.0 * cfg.block)
                    .min(0.5 * window_len),
            ),
            vs: PhasedVelocitySpace::new(MOVING_SPEED, cfg.phase_bins),
            kicks: KickCounter::with_capacity(STREAMED_KICK_SIZES),
            cfg,
            interval: interval.max(1),
            dir: dir.to_path_buf(),
            report: None,
            prev: None,
            stop_absorbed: false,
        })
    }

    /// The measurement that ends its run once the bed is absorbed: [`super::ABSORBED_CYCLES`]
    /// whole cycles in a row with under [`super::ABSORBED_FRACTION`] of the spheres moving.
    pub fn stop_when_absorbed(mut self, on: bool) -> Self {
        self.stop_absorbed = on;
        self
    }

    /// The moving fraction of every whole cycle so far (the block the last sample fell in is
    /// still filling, so it is left out until the run ends).
    fn moving_per_cycle(&self, whole_only: bool) -> Vec<Real> {
        let blocks = self.flatness.blocks(self.end_sample_alone());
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
        let sums = frame_sums(v, m);
        let block = block_index(t, self.cfg.block);
        let in_window = t + 1e-9 >= self.cfg.t_measure;
        let window_block = in_window.then(|| self.flatness.window_block(block));
        let f = Frame {
            t,
            x,
            v,
            sums: &sums,
            block,
            window_block,
            phase: self.cfg.phase_at(t),
        };
        self.flatness.frame(&f)?;
        self.series.frame(&f)?;
        let Some(wb) = window_block else {
            return Ok(());
        };
        self.strobe.frame(&f)?;
        self.msd.frame(&f)?;
        // increments between consecutive samples of the window (one lag: others are skipped)
        if let Some((tp, bp, vp)) = &self.prev {
            let lag = t - tp;
            let same = self.vs.lag().is_none_or(|l| (lag - l).abs() <= 1e-6 * l);
            if same && vp.len() == v.len() && lag > 0.0 {
                let i = Increment {
                    block: *bp,
                    phase: self.cfg.phase_at(*tp),
                    v0: vp,
                    v1: v,
                    lag,
                };
                self.vs.increment(&i);
                self.kicks.increment(&i);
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

    /// The life verdict, the cycle the bed was absorbed from, the cycles observed and whether
    /// the run stopped for it.
    fn life(&self, fold: bool) -> (Life, String, Option<usize>, usize, bool) {
        let (mut life, mut life_reason) = verdict::judge_life(&self.flatness.window(fold));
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
        (
            life,
            life_reason,
            absorbed_at_cycle,
            moving.len(),
            stopped_absorbed,
        )
    }

    /// Writes the CSVs and returns the report (T, K, D, ... with errors, and the verdict).
    pub fn finish_outputs(&mut self) -> Result<MeasureReport, DemError> {
        self.series.flush()?;
        let fold = self.end_sample_alone();
        let fl = self.flatness.report(fold);
        let st = self.strobe.report(fold);
        let diff = self.msd.diffusion();
        let (steady_verdict, steady_reason) =
            verdict::judge(&self.cfg, &self.flatness.window(fold));
        let (life, life_reason, absorbed_at_cycle, cycles_observed, stopped_absorbed) =
            self.life(fold);
        let scale = fl.temperature.0.sqrt(); // c = v / sqrt(T/m), m = 1
        self.flatness.write_csvs(&self.dir, fold, scale)?;
        self.strobe
            .write_csv(&self.dir, &self.vs.reports_by_phase())?;
        self.msd.write_csv(&self.dir)?;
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
            sphere_samples: fl.sphere_samples,
            temperature: fl.temperature.0,
            temperature_err: fl.temperature.1,
            temperature_z: fl.temperature_z,
            flatness: fl.flatness.0,
            flatness_err: fl.flatness.1,
            flatness_last5: fl.flatness_last5.0,
            flatness_last5_err: fl.flatness_last5.1,
            flatness_x: fl.flatness_x.0,
            flatness_x_err: fl.flatness_x.1,
            flatness_moving: fl.flatness_moving.0,
            flatness_moving_err: fl.flatness_moving.1,
            flatness_scaled: fl.flatness_scaled.0,
            flatness_scaled_err: fl.flatness_scaled.1,
            flatness_radial: fl.flatness_radial.0,
            flatness_radial_err: fl.flatness_radial.1,
            flatness_radial_bin: RADIAL_BINS[1],
            flatness_strobe_min: st.min.0,
            flatness_strobe_min_err: st.min.1,
            flatness_strobe_mean: st.mean.0,
            flatness_strobe_mean_err: st.mean.1,
            flatness_strobe_max: st.max.0,
            flatness_strobe_max_err: st.max.1,
            flatness_radial_half_bin: fl.flatness_radial_half_bin,
            flatness_radial_double_bin: fl.flatness_radial_double_bin,
            speed_flatness: fl.speed_flatness.0,
            speed_flatness_err: fl.speed_flatness.1,
            moving_fraction: fl.moving_fraction,
            diffusion: diff.map_or(nan, |d| d.d),
            diffusion_err: diff.map_or(nan, |d| d.err),
            vdf_h_below_first_bin: fl.vdf_h_below_first_bin,
            steady: steady_verdict == Verdict::Yes,
            steady_verdict,
            steady_reason,
            life,
            life_reason,
            absorbed_at_cycle,
            cycles_observed,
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
    /// The parts in a fixed order: the flatness, the stroboscope, the MSD, the velocity space,
    /// the kicks, the last sample, the series.
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        self.flatness.save(w)?;
        self.strobe.save(w)?;
        FrameObserver::save(&mut self.msd, w)?;
        self.vs.save(w)?;
        FrameObserver::save(&mut self.kicks, w)?;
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
        self.flatness.restore(r)?;
        self.strobe.restore(r)?;
        FrameObserver::restore(&mut self.msd, r)?;
        self.vs.restore(r)?;
        FrameObserver::restore(&mut self.kicks, r)?;
        let t = r.f64()?;
        self.prev = if t.is_nan() {
            None
        } else {
            let b = r.u64()?;
            if b >= self.flatness.window_len() as u64 {
                return Err(DemError::Checkpoint(format!(
                    "the last sample is in window block {b} of {}: the file is damaged",
                    self.flatness.window_len()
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
        let cfg = MeasureConfig::still_box(0.0, 20.0);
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
        assert_eq!(m.flatness.window_len(), 11);
        assert!(m.end_sample_alone());
        // ... and the report folds it into the last cycle
        let w = m.flatness.window(true);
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
