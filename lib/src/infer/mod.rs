//! The model a bed itself obeys, read from its velocities: [`km`] estimates the
//! Kramers-Moyal coefficients by speed (drift along the velocity, noise along and across it,
//! the fourth moment) at several lags and extrapolates them to zero lag; [`model`] turns the
//! zero-lag coefficients into a speed model and sets its stationary law against the bed's, beside
//! the Coulomb model fitted to the same coefficients; [`infer`] runs both on a run folder's dump
//! (or a LAMMPS dump) and writes km.csv, km.json, verdict.json, law.csv and figures; [`vacf`]
//! sets the bed's velocity autocorrelation against the model's. Where the
//! drift is a constant -gamma and the noise a constant D, the letter's du/dt = -gamma u/|u| + eta
//! holds; where they vary with speed, or the increments are far from Gaussian, it does not.
//!
//! ```
//! use granvdf::jobs::dem::{apply_overrides, load_scene, run_scene, RunOptions};
//! use granvdf::infer::{infer, km::KmSettings, Extent};
//! use granvdf::interop::analyze::AnalyzeSettings;
//! # fn main() -> granvdf::Result {
//! let mut scene = load_scene("paper/steady-1000-40")?;
//! apply_overrides(&mut scene, Some(60), Some(3.0), None)?;
//! scene.output.get_or_insert_with(Default::default).dump_interval = Some(0.05);
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-infer-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! run_scene(&dir, &scene, true, RunOptions { threads: Some(1), ..Default::default() }, &mut |_| {}, &mut |_, _| {})?;
//! let km = KmSettings { bins: 4, groups: 4, ..Default::default() };
//! let got = infer(&AnalyzeSettings::of_run(&dir)?, &km, &Extent::Model, &dir.join("infer"))?;
//! assert_eq!(got.km.lags.len(), 4);
//! // the bed's temperature against the inferred model's
//! let v = got.verdict.unwrap();
//! assert!(v.bed.t > 0.0 && v.inferred.t > 0.0);
//! assert!(dir.join("infer/km.csv").exists() && dir.join("infer/law.csv").exists());
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

pub mod bench;
pub mod correct;
pub mod jumps;
pub mod km;
pub mod markov;
pub mod model;
pub mod rest;
pub mod vacf;

use crate::interop::analyze::{AnalyzeSettings, DumpClock};
use crate::interop::dump;
use crate::output::{claim_dir, csv_head, write_atomic, write_json};
use crate::plot::figures::{fig_timeseries, ErrSeries, TIMESERIES_SIZE};
use crate::Result;
use correct::{correct, Correction, CorrectionRun};
use km::{estimate, KmBin, KmEstimate, KmLag, KmSettings};
use model::{verdict, Verdict};
use std::path::Path;

/// What [`infer`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct Inference {
    pub km: KmEstimate,
    /// The model's verdict, when asked.
    pub verdict: Option<Verdict>,
    /// The finite-lag correction, when asked.
    pub correction: Option<Correction>,
}

/// What [`infer`] adds to the coefficients.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Extent {
    /// The coefficients alone.
    #[default]
    Coefficients,
    /// And the verdict on the zero-lag model.
    Model,
    /// And the verdict on the model corrected for the finite lag by simulating it.
    Corrected(CorrectionRun),
}

/// The correction's steps unless asked otherwise: the noise's residual at the shortest lag falls
/// by about 0.88 a step on the literal 40 % bed (11.4 errors raw, 2.7 after 8 steps).
pub const CORRECTION_STEPS: usize = 8;

impl Extent {
    /// The extent the command line's `--model` and `--correct` (which implies the model) ask
    /// for; the correction takes [`CORRECTION_STEPS`] steps.
    pub fn of_flags(model: bool, correct: bool) -> Self {
        Self::with_steps(model, correct, CORRECTION_STEPS)
    }

    /// [`Extent::of_flags`] with `steps` correction steps.
    pub fn with_steps(model: bool, correct: bool, steps: usize) -> Self {
        match (model, correct) {
            (_, true) => Extent::Corrected(CorrectionRun {
                iterations: steps,
                ..Default::default()
            }),
            (true, false) => Extent::Model,
            _ => Extent::Coefficients,
        }
    }
}

/// The horizontal velocities of a dump's window: frames x spheres x 2, every `dt`, and each
/// frame's time.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowVelocities {
    pub v: Vec<f64>,
    pub frames: usize,
    pub spheres: usize,
    pub dt: f64,
    pub times: Vec<f64>,
    /// The dump's measurement settings (window, drive).
    pub cfg: crate::analysis::MeasureConfig,
}

/// Reads the horizontal velocities of the window's frames from the dump of `s`, refusing frames
/// of other spheres, uneven intervals, and windows shorter than `max_lag` + 1 frames.
pub fn window_velocities(s: &AnalyzeSettings, max_lag: usize) -> Result<WindowVelocities> {
    let clock = DumpClock::of(s)?;
    let mut w = WindowSink::new(&clock);
    crate::interop::analyze::pass(s, &clock, &mut [&mut w])?;
    w.finish(&s.dump, max_lag)
}

/// The window's horizontal velocities taken frame by frame in a pass over a dump (alone, or
/// beside the measurements of the same pass); the checks of [`window_velocities`] are made by
/// [`WindowSink::finish`].
pub struct WindowSink {
    clock: DumpClock,
    v: Vec<f64>,
    steps: Vec<u64>,
    first_ids: Option<Vec<u64>>,
    /// The first frame of other spheres, said by `finish` (the frames after it are not taken).
    bad: Option<String>,
}

impl WindowSink {
    /// The sink of `clock`'s window.
    pub fn new(clock: &DumpClock) -> WindowSink {
        WindowSink {
            clock: clock.clone(),
            v: Vec::new(),
            steps: Vec::new(),
            first_ids: None,
            bad: None,
        }
    }

    /// The velocities taken, refusing (with `dump`'s name) frames of other spheres, uneven
    /// intervals, and windows shorter than `max_lag` + 1 frames.
    pub fn finish(self, dump: &Path, max_lag: usize) -> Result<WindowVelocities> {
        let name = dump.display();
        let steps = self.steps;
        if let Some(e) = self.bad {
            return Err(format!("{name}: {e}").into());
        }
        if steps.len() < 2 {
            return Err(format!("{name}: {} frames in the window; the lags need at least 2: run the scene with a finer dump (`dump_interval = 0.05` under [output])", steps.len()).into());
        }
        let every = steps[1] - steps[0];
        if let Some(w) = steps.windows(2).find(|w| w[1] - w[0] != every) {
            return Err(format!(
                "{name}: frames at steps {} and {} are {} steps apart, the first two {every}: the lags need evenly spaced frames",
                w[0],
                w[1],
                w[1] - w[0]
            )
            .into());
        }
        let dt = every as f64 * self.clock.dt;
        if max_lag >= steps.len() {
            return Err(format!(
                "{name}: {} frames in the window, every {dt}; lag {max_lag} needs {}: run the scene with a finer dump (`dump_interval` under [output]) or ask shorter --lags",
                steps.len(),
                max_lag + 1
            )
            .into());
        }
        Ok(WindowVelocities {
            v: self.v,
            frames: steps.len(),
            spheres: self.first_ids.map_or(0, |ids| ids.len()),
            dt,
            times: steps.iter().map(|&st| self.clock.time(st)).collect(),
            cfg: self.clock.cfg,
        })
    }
}

impl crate::interop::analyze::FrameSink for WindowSink {
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()> {
        if self.bad.is_some() || !self.clock.in_window(t) {
            return Ok(());
        }
        let ids0 = self.first_ids.get_or_insert_with(|| fr.ids.clone());
        let n = ids0.len();
        if fr.ids.len() != n || fr.ids != *ids0 {
            // increments are taken along each sphere's own series: the same spheres in every frame
            self.bad = Some(format!(
                "frame at step {} has {} atoms, the first had {n}{}: increments need the same spheres in every frame",
                fr.step,
                fr.ids.len(),
                if fr.ids.len() == n { " but other ids" } else { "" }
            ));
            return Ok(());
        }
        self.steps.push(fr.step);
        self.v.extend(fr.v.iter().flat_map(|q| [q.x, q.y]));
        Ok(())
    }
}

/// Reads the horizontal velocities of the window's frames from the dump of `s`, estimates the
/// coefficients, and writes km.csv, km.json, km_drift.png and km_noise.png into `out`; with
/// `model`, also the verdict (verdict.json, law.csv, km_law.png, km_vacf.png) and the Coulomb
/// constants on the coefficient figures; with the correction, correction.json too.
pub fn infer(
    s: &AnalyzeSettings,
    k: &KmSettings,
    extent: &Extent,
    out: &Path,
) -> Result<Inference> {
    let w = window_velocities(s, k.lags.iter().max().copied().unwrap_or(1))?;
    let k = match k.phase_bin {
        Some(bin) => {
            if *extent != Extent::Coefficients {
                return Err(format!("phase bin {}/{}: the model's stationary law is the whole cycle's, not a phase's: infer the model without the phase bin, the coefficients with it", bin[0], bin[1]).into());
            }
            &KmSettings {
                starts: Some(phase_starts(
                    &w.cfg,
                    &w.times,
                    bin,
                    &s.dump.display().to_string(),
                )?),
                ..k.clone()
            }
        }
        None => k,
    };
    infer_velocities(&w.v, w.frames, w.spheres, 2, w.dt, k, extent, out)
}

/// Which frames at `times` lie in drive-phase bin `[i, n]` of the drive `cfg` (refused without
/// a drive, for i >= n, or when no frame of the window is in the bin).
pub fn phase_starts(
    cfg: &crate::analysis::MeasureConfig,
    times: &[f64],
    [i, n]: [usize; 2],
    name: &str,
) -> Result<Vec<bool>> {
    if n == 0 || i >= n {
        return Err(format!(
            "phase bin {i}/{n} is out of range: bin I of N needs N >= 1 and 0 <= I < N"
        )
        .into());
    }
    if cfg.frequency <= 0.0 {
        return Err(format!(
            "{name}: phase bin {i}/{n}, but its scene has no drive (frequency 0): no phase to bin"
        )
        .into());
    }
    let starts: Vec<bool> = times
        .iter()
        .map(|&t| {
            cfg.phase_at(t)
                .is_some_and(|p| crate::analysis::phase_bin(p, n) == i)
        })
        .collect();
    if !starts.iter().any(|&b| b) {
        return Err(format!("{name}: no frame of the window is in phase bin {i}/{n} (the dump's interval may be longer than a bin, or the drive stops before the window)").into());
    }
    Ok(starts)
}

/// [`infer`] on velocities already read: `v` laid out as frames x particles x dim (row-major),
/// sampled every `dt` (a NumPy array of a user's own simulation or experiment, say).
#[allow(clippy::too_many_arguments)] // the array, its shape and sampling, then infer's settings
pub fn infer_velocities(
    v: &[f64],
    frames: usize,
    particles: usize,
    dim: usize,
    dt: f64,
    k: &KmSettings,
    extent: &Extent,
    out: &Path,
) -> Result<Inference> {
    let est = estimate(v, frames, particles, dim, dt, k)?;
    let correction = match extent {
        Extent::Corrected(run) => Some(correct(&est, k, run)?),
        _ => None,
    };
    let verdict = match extent {
        Extent::Coefficients => None,
        _ => Some(verdict(&est, v, correction.as_ref())?),
    };
    let _lock = claim_dir(out)?;
    write_atomic(&out.join("km.csv"), km_csv(&est, Part::Speed).as_bytes())?;
    if let Some(kern) = &est.kernel {
        write_atomic(
            &out.join("km_kernel.csv"),
            km_csv(&est, Part::Kernel(kern)).as_bytes(),
        )?;
    }
    if let Some(by_v) = &est.by_velocity {
        write_atomic(
            &out.join("km_velocity.csv"),
            km_csv(&est, Part::Velocity(by_v)).as_bytes(),
        )?;
        draw_velocity(by_v, out)?;
    }
    write_json(&out.join("km.json"), &serde_json::to_value(&est)?)?;
    draw_coefficients(&est, verdict.as_ref(), dim, out)?;
    if let Some(c) = &correction {
        write_json(&out.join("correction.json"), &serde_json::to_value(c)?)?;
    }
    if let Some(v) = &verdict {
        write_json(&out.join("verdict.json"), &serde_json::to_value(v)?)?;
        write_atomic(&out.join("law.csv"), law_csv(v).as_bytes())?;
        draw_law(v, out)?;
        draw_vacf(&v.vacf, out)?;
        write_atomic(&out.join("jumps.csv"), jumps_csv(&v.jumps).as_bytes())?;
    }
    Ok(Inference {
        km: est,
        verdict,
        correction,
    })
}

/// km_drift.png and km_noise.png: the drift and the noise by speed at each lag (and at zero lag),
/// with the Coulomb model's constants when there is a verdict.
fn draw_coefficients(
    est: &KmEstimate,
    verdict: Option<&Verdict>,
    dim: usize,
    out: &Path,
) -> Result {
    let one = dim == 1;
    let series = |get: &dyn Fn(&KmBin) -> (f64, f64)| -> Vec<ErrSeries> {
        let mut v = lag_series(&est.lags, est.zero_lag.as_deref(), get);
        // the kernel estimate's shortest lag and zero lag beside the bins', when asked
        if let Some(k) = &est.kernel {
            v.push((
                format!("kernel h = {}, τ = {:.3}", k.bandwidth, k.lags[0].tau),
                bin_points(&k.lags[0].bins, get),
            ));
            if let Some(z) = &k.zero_lag {
                v.push((
                    format!("kernel h = {}, τ → 0", k.bandwidth),
                    bin_points(z, get),
                ));
            }
        }
        v
    };
    fig_timeseries(
        &out.join("km_drift.png"),
        "Drift along the velocity: Coulomb friction gives a constant -γ",
        "speed s = |v_h|",
        "D1_par(s) = <dv·e>/τ",
        &series(&|b| (b.d1_par, b.d1_par_err)),
        &verdict
            .iter()
            .map(|v| {
                (
                    format!(
                        "Coulomb: -γ = {:.3} (mean over the bed)",
                        v.drift_constant.bed_mean
                    ),
                    v.drift_constant.bed_mean,
                )
            })
            .collect::<Vec<_>>(),
        false,
        TIMESERIES_SIZE,
    )?;
    fig_timeseries(
        &out.join("km_noise.png"),
        if one {
            "Noise: the letter's model has a constant D"
        } else {
            "Noise across the velocity: the letter's model has a constant D"
        },
        "speed s = |v_h|",
        if one {
            "D2(s) = <dv²>/(2τ)"
        } else {
            "D2_perp(s) = <dv_perp²>/(2τ)"
        },
        &series(&|b| b.shown_noise(dim)),
        &verdict
            .iter()
            .map(|v| {
                (
                    format!(
                        "Coulomb: D = {:.3} (isotropic, mean over the bed)",
                        v.noise_constant.bed_mean
                    ),
                    v.noise_constant.bed_mean,
                )
            })
            .collect::<Vec<_>>(),
        false,
        TIMESERIES_SIZE,
    )?;
    Ok(())
}

/// The points (speed or v, coefficient, error) of the filled bins where `get` is finite; an
/// error that is not finite is drawn as none.
fn bin_points(bins: &[KmBin], get: &dyn Fn(&KmBin) -> (f64, f64)) -> Vec<(f64, f64, f64)> {
    bins.iter()
        .filter(|b| b.count > 0)
        .map(|b| {
            let (y, e) = get(b);
            (b.s_mean, y, if e.is_finite() { e } else { 0.0 })
        })
        .filter(|p| p.1.is_finite())
        .collect()
}

/// A series per lag (`τ = ...`) and one at zero lag (`τ → 0`) of the coefficient `get`.
fn lag_series(
    lags: &[KmLag],
    zero: Option<&[KmBin]>,
    get: &dyn Fn(&KmBin) -> (f64, f64),
) -> Vec<ErrSeries> {
    let mut v: Vec<ErrSeries> = lags
        .iter()
        .map(|l| (format!("τ = {:.3}", l.tau), bin_points(&l.bins, get)))
        .collect();
    if let Some(z) = zero {
        v.push(("τ → 0".into(), bin_points(z, get)));
    }
    v
}

/// km_velocity.png, in 1D: the drift <dv>/tau against v itself at each lag and at zero lag (a
/// force, or a drift that is not odd in v, shows here; km_velocity.csv has the noise too).
fn draw_velocity(by_v: &km::KmByVelocity, out: &Path) -> Result {
    let series = lag_series(&by_v.lags, by_v.zero_lag.as_deref(), &|b| {
        (b.d1_par, b.d1_par_err)
    });
    fig_timeseries(
        &out.join("km_velocity.png"),
        "Drift at v (1D): odd in v without a force",
        "velocity v",
        "D1(v) = <dv>/τ",
        &series,
        &[("no drift".to_string(), 0.0)],
        false,
        TIMESERIES_SIZE,
    )?;
    Ok(())
}

/// km_law.png: the bed's speed law against the inferred and the Coulomb models'.
fn draw_law(v: &Verdict, out: &Path) -> Result {
    let mid = |b: &model::LawBin| 0.5 * (b.s_lo + b.s_hi);
    let curve = |f: &dyn Fn(&model::LawBin) -> (f64, f64)| -> Vec<(f64, f64, f64)> {
        v.law
            .iter()
            .map(|b| {
                let (y, e) = f(b);
                (mid(b), y, e)
            })
            .collect()
    };
    fig_timeseries(
        &out.join("km_law.png"),
        "Speed law: the bed against the model read off it and the Coulomb model",
        "speed s = |v_h|",
        "p(s)",
        &[
            ("bed (histogram)".into(), curve(&|b| (b.p_bed, b.p_bed_err))),
            (
                "inferred a(s), D(s)".into(),
                curve(&|b| (b.p_inferred, 0.0)),
            ),
            (
                format!(
                    "Coulomb γ = {:.3}, D = {:.3}",
                    -v.drift_constant.bed_mean, v.noise_constant.bed_mean
                ),
                curve(&|b| (b.p_coulomb, 0.0)),
            ),
        ],
        &[],
        false,
        TIMESERIES_SIZE,
    )?;
    Ok(())
}

/// The table of `rows` under `head` (from [`csv_head`], which writes the header row of `cols`
/// already): the rows without a second header.
fn with_head<I, R, S>(head: String, cols: &[(&str, &str)], rows: I) -> String
where
    I: IntoIterator<Item = R>,
    R: IntoIterator<Item = S>,
    S: AsRef<[u8]>,
{
    let names: Vec<&str> = cols.iter().map(|c| c.0).collect();
    let body = crate::output::csv::write_rows(&names, rows);
    head + body.split_once('\n').map_or("", |(_, rest)| rest)
}

/// jumps.csv: the kicks by speed, a row per speed bin and threshold.
fn jumps_csv(bins: &[jumps::JumpBin]) -> String {
    let cols: [(&str, &str); 11] = [
        (
            "s_lo",
            "speed bin's lower edge at the jump's start, sqrt(g d)",
        ),
        ("s_hi", "its upper edge"),
        ("starts", "sphere-frames starting in the bin"),
        (
            "threshold",
            "|dv| between consecutive frames above which a jump counts",
        ),
        ("count", "jumps"),
        (
            "rate",
            "jumps per sphere per unit time at this speed, 1/sqrt(d/g)",
        ),
        ("rate_err", "its error (spread over sets of spheres)"),
        ("size_mean", "mean |J|, sqrt(g d)"),
        ("size_median", "median |J|"),
        ("size_sq_mean", "<|J|^2>, g d"),
        (
            "along",
            "<J . e>/<|J|>, e the velocity's direction: -1 braking, 0 isotropic",
        ),
    ];
    let head = csv_head("kicks by speed (granvdf infer --model)", &cols);
    with_head(
        head,
        &cols,
        bins.iter().flat_map(|b| {
            b.by_threshold.iter().map(move |j| {
                [
                    b.s_lo,
                    b.s_hi,
                    b.starts as f64,
                    j.threshold,
                    j.count as f64,
                    j.rate,
                    j.rate_err,
                    j.size_mean,
                    j.size_median,
                    j.size_sq_mean,
                    j.along,
                ]
                .map(|x| x.to_string())
            })
        }),
    )
}

/// km_vacf.png: C(t)/C(0) of the bed (with its errors) against the inferred model's.
fn draw_vacf(t: &vacf::VacfTest, out: &Path) -> Result {
    let curve = |c: &vacf::Vacf, err: bool| -> Vec<(f64, f64, f64)> {
        let c0 = c.c[0];
        c.c.iter()
            .zip(&c.c_err)
            .enumerate()
            .map(|(l, (x, e))| (l as f64 * c.dt, x / c0, if err { e / c0 } else { 0.0 }))
            .collect()
    };
    fig_timeseries(
        &out.join("km_vacf.png"),
        "Velocity autocorrelation: the bed against the model read off it",
        "lag t",
        "C(t) / C(0)",
        &[
            (
                format!(
                    "bed, D_GK = {:.4} ± {:.4}",
                    t.bed.green_kubo, t.bed.green_kubo_err
                ),
                curve(&t.bed, true),
            ),
            (
                format!("inferred a(s), D(s), D_GK = {:.4}", t.model.green_kubo),
                curve(&t.model, false),
            ),
        ],
        &[("0".into(), 0.0)],
        false,
        TIMESERIES_SIZE,
    )?;
    Ok(())
}

/// law.csv: the speed density per bin, the bed's against the two models'.
fn law_csv(v: &Verdict) -> String {
    let cols: [(&str, &str); 6] = [
        ("s_lo", "speed bin's lower edge, sqrt(g d)"),
        ("s_hi", "its upper edge"),
        ("p_bed", "the bed's speed density in the bin, 1/sqrt(g d)"),
        ("p_bed_err", "its error (spread over sets of spheres)"),
        (
            "p_inferred",
            "the stationary law of the model a(s), D(s) read off the bed",
        ),
        (
            "p_coulomb",
            "the stationary law of the Coulomb model at the fitted gamma and D",
        ),
    ];
    let head = csv_head(
        "granvdf law.csv: the bed's speed law against the inferred and the Coulomb model",
        &cols,
    );
    with_head(
        head,
        &cols,
        v.law.iter().map(|b| {
            [
                b.s_lo,
                b.s_hi,
                b.p_bed,
                b.p_bed_err,
                b.p_inferred,
                b.p_coulomb,
            ]
            .map(|x| x.to_string())
        }),
    )
}

/// km.csv: a row per (lag, speed bin); tau = 0 rows are the extrapolation.
/// Which estimate a coefficients table holds.
enum Part<'a> {
    /// The speed bins (km.csv).
    Speed,
    /// The kernel estimate at the bins' centres (km_kernel.csv).
    Kernel(&'a km::KmKernel),
    /// In 1D, the bins of v (km_velocity.csv).
    Velocity(&'a km::KmByVelocity),
}

fn km_csv(est: &KmEstimate, part: Part) -> String {
    let cols: [(&str, &str); 14] = [
        ("tau", "lag, sqrt(d/g) (0: extrapolated to zero lag)"),
        ("s_lo", "speed bin's lower edge, sqrt(g d)"),
        ("s_hi", "its upper edge"),
        ("s_mean", "mean speed of the increments' starts"),
        ("count", "increments starting in the bin"),
        ("d1_par", "drift along the velocity <dv.e>/tau, g"),
        ("d1_par_err", "its error (spread over particle sets)"),
        (
            "d2_par",
            "diffusion along the velocity <(dv.e)^2>/(2 tau), g^(3/2) d^(1/2)",
        ),
        ("d2_par_err", "its error"),
        (
            "d2_perp",
            "diffusion across the velocity <dv_perp^2>/(2 tau), g^(3/2) d^(1/2)",
        ),
        ("d2_perp_err", "its error"),
        ("d4_par", "fourth coefficient <(dv.e)^4>/(24 tau)"),
        ("d4_par_err", "its error"),
        (
            "kurtosis_ratio",
            "<(dv.e)^4>/(3 <(dv.e)^2>^2): 1 for Gaussian increments",
        ),
    ];
    let about = format!(
        "Kramers-Moyal coefficients of the horizontal velocity by speed, {} spheres, {} frames every {} (errors from {} disjoint sets of spheres)",
        est.particles, est.frames, est.dt, est.groups
    );
    let (about, lags, zero) = match part {
        Part::Speed => (format!("granvdf km.csv: {about}"), &est.lags, &est.zero_lag),
        Part::Kernel(k) => (
            format!(
                "granvdf km_kernel.csv: {about}; an Epanechnikov kernel of bandwidth {} about each bin's centre\n(s_lo, s_hi: centre -+ bandwidth; s_mean, the coefficients: weighted means; count: increments of positive weight)",
                k.bandwidth
            ),
            &k.lags,
            &k.zero_lag,
        ),
        Part::Velocity(b) => (
            format!(
                "granvdf km_velocity.csv: the coefficients of the 1D velocity by v itself, {} spheres, {} frames every {} (errors from {} disjoint sets of spheres)\n(s_lo, s_hi, s_mean: the bin's edges and mean in v, not in speed; d1_par = <dv>/tau along +x, d2_par = <dv^2>/(2 tau), d4_par = <dv^4>/(24 tau))",
                est.particles, est.frames, est.dt, est.groups
            ),
            &b.lags,
            &b.zero_lag,
        ),
    };
    let head = csv_head(&about, &cols);
    let mut rows: Vec<(f64, &KmBin)> = Vec::new();
    for l in lags {
        rows.extend(l.bins.iter().map(|b| (l.tau, b)));
    }
    if let Some(z) = zero {
        rows.extend(z.iter().map(|b| (0.0, b)));
    }
    with_head(
        head,
        &cols,
        rows.iter().map(|(t, b)| {
            [
                *t,
                b.s_lo,
                b.s_hi,
                b.s_mean,
                b.count as f64,
                b.d1_par,
                b.d1_par_err,
                b.d2_par,
                b.d2_par_err,
                b.d2_perp,
                b.d2_perp_err,
                b.d4_par,
                b.d4_par_err,
                b.kurtosis_ratio,
            ]
            .map(|x| x.to_string())
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::phase_starts;
    use crate::analysis::MeasureConfig;

    /// A drive of frequency 0.5 from phase 0: frames every 0.25 fall four to a quarter of the
    /// cycle, in order, until the drive stops; no drive, or a bin past N, is refused.
    #[test]
    fn phase_bins_take_the_frames_of_their_part_of_the_cycle() {
        let cfg = MeasureConfig {
            frequency: 0.5,
            stop_time: 4.0,
            ..MeasureConfig::still_box(0.0, 6.0)
        };
        let times: Vec<f64> = (0..24).map(|f| f as f64 * 0.25).collect();
        for i in 0..4 {
            let got = phase_starts(&cfg, &times, [i, 4], "d").unwrap();
            let want: Vec<bool> = (0..24).map(|f| f < 16 && (f % 8) / 2 == i).collect();
            assert_eq!(got, want, "bin {i}");
        }
        let e = phase_starts(&cfg, &times, [4, 4], "d")
            .unwrap_err()
            .to_string();
        assert!(e.contains("4/4 is out of range"), "{e}");
        let still = MeasureConfig::still_box(0.0, 6.0);
        let e = phase_starts(&still, &times, [0, 4], "d")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no drive"), "{e}");
        let late: Vec<f64> = times.iter().map(|t| t + 5.0).collect();
        let e = phase_starts(&cfg, &late, [0, 4], "d")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no frame of the window"), "{e}");
    }
}
