//! `granvdf compare RUN_DIR`: does the Coulomb-Langevin model describe this DEM run (issue
//! 13)? From the run's dump it measures the model's coefficients in velocity space
//! (gamma_eff, D_v) and the horizontal kicks, then sets against the bed, with no free parameter,
//! (a) the Gaussian-noise model at (gamma_eff, D_v), whose 2D stationary law is exact, and (b) the
//! kicked Coulomb model at gamma_eff with the measured kick rate and sizes (an ensemble): T, K,
//! K_moving, the moving fraction, and D_x against the MSD's D; the scaled VDFs on log-y axes.
//!
//! ```
//! use granvdf::fit::compare::markdown;
//! use granvdf::jobs::dem::{apply_overrides, load_scene, run_scene, RunOptions};
//! use granvdf::interop::analyze::AnalyzeSettings;
//! # fn main() -> granvdf::Result {
//! // a short dense bed that keeps its dump, then the models at its own coefficients
//! let mut scene = load_scene("paper/steady-1000-40")?;
//! apply_overrides(&mut scene, Some(60), Some(3.0), None)?;
//! scene.output.get_or_insert_with(Default::default).dump_interval = Some(0.05);
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-compare-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! run_scene(&dir, &scene, true, RunOptions { threads: Some(1), ..Default::default() }, &mut |_| {}, &mut |_, _| {})?;
//! let r = granvdf::fit::compare::compare(&AnalyzeSettings::of_run(&dir)?, &dir.join("compare"), 0.1)?;
//! assert!(r.gamma_eff > 0.0 && markdown(&r).contains("Gaussian"));
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

use crate::analysis::kicks::{predict_with_samples, KickReport, KickedPrediction, KICK_THRESHOLDS};
use crate::analysis::MeasureReport;
use crate::analysis::MOVING_SPEED;
use crate::infer::km::{estimate, KmSettings};
use crate::infer::model::{verdict, Verdict};
use crate::infer::WindowSink;
use crate::interop::analyze::{analyze_dump_with, AnalyzeSettings, DumpClock, VelocitySpaceSink};
use crate::output::{write_atomic, write_json};
use crate::plot::figures::{fig_vdf, VdfOverlays, VDF_SIZE};
use crate::Result;
use granvdf_langevin::exact::{self, Stationary};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One quantity: the bed's value and each model's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    pub quantity: String,
    pub dem: f64,
    pub dem_err: f64,
    pub gaussian_noise: Option<f64>,
    pub kicked: Option<f64>,
    /// The speed model read off the bed ([`crate::infer`]).
    #[serde(default)]
    pub inferred: Option<f64>,
}

/// The speed model read off the bed (drift a(s), noise D(s) by speed at zero lag), and its
/// answers: which parts of the letter's du/dt = -gamma u/|u| + eta hold in the bed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InferredModel {
    /// The drift a constant -gamma at every speed, the noise a constant D (chi^2 p > 0.01).
    pub drift_coulomb_like: bool,
    pub noise_constant: bool,
    pub drift_p: f64,
    pub noise_p: f64,
    /// The Chapman-Kolmogorov chi^2/dof at the shortest lag (Markov below 3).
    pub ck_ratio: f64,
    pub markov: bool,
    /// The bed's most negative C(t)/C(0), and whether the model's Green-Kubo D is within 10 %
    /// of the bed's with no such dip.
    pub vacf_dip: f64,
    pub vacf_holds: bool,
    /// The model's stationary law against the bed's speed histogram.
    pub law_chi2: f64,
    pub law_bins: usize,
}

/// What `compare` finds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareReport {
    pub dump: String,
    /// Lag of the velocity-space estimators (the dump interval), sqrt(d/g).
    pub lag: f64,
    pub gamma_eff: f64,
    pub gamma_eff_err: f64,
    pub noise_v: f64,
    pub noise_v_err: f64,
    /// The kicks used by the kicked model (threshold, rate, sizes).
    pub kicks: Option<KickReport>,
    /// The kicks at every threshold (their predictions show how much the threshold matters).
    pub kicks_by_threshold: Vec<KickReport>,
    pub rows: Vec<CompareRow>,
    /// The model read off the bed, or why there is none.
    #[serde(default)]
    pub inferred: Option<InferredModel>,
    #[serde(default)]
    pub inferred_error: Option<String>,
    /// One line per model: whether it describes the bed (T and K within 10 %).
    pub verdict: Vec<String>,
}

/// Within 10 %: the tolerance of "describes" (the models have no free parameter; a 10 % match
/// on T and K is what the letter's own comparison claims).
const DESCRIBES: f64 = 0.10;

/// Runs the comparison on a dump (a run folder's, or LAMMPS's with its scene) into `out`
/// (summary.json and the VDF of the analysis, compare.json, compare.md, compare_vdf.png);
/// `threshold` picks the kicks (one of [`KICK_THRESHOLDS`]).
pub fn compare(s: &AnalyzeSettings, out: &Path, threshold: f64) -> Result<CompareReport> {
    let q = KICK_THRESHOLDS
        .iter()
        .position(|&t| (t - threshold).abs() < 1e-12)
        .ok_or_else(|| {
            format!("--threshold {threshold}: must be one of {KICK_THRESHOLDS:?} (sqrt(g d))")
        })?;
    // one pass over the dump for the measurements and the velocity-space estimators
    let clock = DumpClock::of(s)?;
    clock.require_window(&s.dump)?;
    let _lock = crate::output::claim_dir(out)?;
    let mut lags = VelocitySpaceSink::new(&clock);
    // the window's velocities for the model read off the bed, taken in the same pass
    let mut window = WindowSink::new(&clock);
    let a = analyze_dump_with(s, &clock, out, &mut [&mut lags, &mut window])?;
    let vs = lags.finish(s)?;
    crate::interop::analyze::write_summary(out, &a)?;
    let v = &vs.by_lag[0];
    let m = &a.measure;
    let (g, d) = (v.gamma_eff, v.noise_v);
    // (a) the Gaussian-noise model: the exact 2D stationary law at (gamma_eff, D_v)
    let st = Stationary::new(2, g, d).ok();
    // (b) the kicked model at the chosen threshold
    let kick = vs.kicks.iter().find(|k| k.threshold == threshold).cloned();
    let mut kicked = None;
    let mut kicked_vdf = Vec::new();
    if let Some(k) = &kick {
        if g > 0.0 && k.rate > 0.0 {
            let (p, samples) = predict_with_samples(g, k.rate, &vs.kick_sizes[q], MOVING_SPEED, 1)?;
            kicked_vdf = scaled_histogram(&samples, p.var_component);
            kicked = Some(p);
        }
    }
    // (c) the speed model read off the same dump, with no Coulomb form assumed
    let read = read_off(window, &s.dump);
    let mut rows = compare_rows(m, st.as_ref(), kicked.as_ref(), (g, d));
    if let Ok(v) = &read {
        add_inferred(&mut rows, v, st.is_some());
    }
    let mut verdict = verdicts(&rows, m);
    let (line, inferred) = match &read {
        Ok(v) => {
            let s = summary(v);
            (inferred_verdict(&rows, m, v, &s), Some(s))
        }
        Err(e) => (
            format!("speed model read off the bed: not available ({e})"),
            None,
        ),
    };
    verdict.push(line);
    if let Some(r) = read.as_ref().ok().and_then(|v| v.resting.as_ref()) {
        verdict.push(with_state(
            &format!("a resting state (the moving spheres' drift and noise, their stops by speed, launches at {:.3} per unit rest time)", r.launch_rate),
            [r.t, r.k, r.k_moving, r.at_rest],
            m,
        ));
    }
    if let Some(k) = read.as_ref().ok().and_then(|v| v.kicked.as_ref()) {
        verdict.push(with_state(
            &format!("the kicks by speed (|dv| > {} as a jump kernel of the measured rates, sizes and directions)", k.threshold),
            [k.t, k.k, k.k_moving, k.at_rest],
            m,
        ));
    }
    let report = CompareReport {
        dump: s.dump.display().to_string(),
        lag: v.lag,
        gamma_eff: g,
        gamma_eff_err: v.gamma_eff_err,
        noise_v: d,
        noise_v_err: v.noise_v_err,
        kicks: kick,
        kicks_by_threshold: vs.kicks.clone(),
        rows,
        inferred,
        inferred_error: read.as_ref().err().map(|e| e.to_string()),
        verdict,
    };
    write_json(&out.join("compare.json"), &serde_json::to_value(&report)?)?;
    write_atomic(&out.join("compare.md"), markdown(&report).as_bytes())?;
    draw_vdf(out, &kicked_vdf, threshold)?;
    Ok(report)
}

/// The speed model read off the window's velocities of `dump` at the estimator's defaults (lags
/// 1, 2, 4, 8 dump intervals, 16 speed bins, 8 sets of spheres), uncorrected for the lag.
fn read_off(window: WindowSink, dump: &Path) -> Result<Verdict> {
    let k = KmSettings::default();
    let w = window.finish(dump, k.lags.iter().max().copied().unwrap_or(1))?;
    let est = estimate(&w.v, w.frames, w.spheres, 2, w.dt, &k)?;
    verdict(&est, &w.v, None)
}

/// The inferred model's column: its T, K, K_moving and moving fraction from its stationary law,
/// its Green-Kubo D against the MSD's; and a row of the bed's own Green-Kubo D (against the
/// Gaussian-noise model's D_x of the row above, where that model has a law: `gaussian`).
fn add_inferred(rows: &mut Vec<CompareRow>, v: &Verdict, gaussian: bool) {
    let col = [
        v.inferred.t,
        v.inferred.k,
        v.k_moving_inferred,
        1.0 - v.rest_fraction_inferred,
        v.vacf.model.green_kubo,
    ];
    for (r, x) in rows.iter_mut().zip(col) {
        r.inferred = Some(x);
    }
    rows.push(CompareRow {
        quantity: "D_GK (the bed's velocity autocorrelation) against the model's".into(),
        dem: v.vacf.bed.green_kubo,
        dem_err: v.vacf.bed.green_kubo_err,
        gaussian_noise: rows[4].gaussian_noise.filter(|_| gaussian),
        kicked: None,
        inferred: Some(v.vacf.model.green_kubo),
    });
}

/// What compare.json keeps of the verdict on the inferred model.
fn summary(v: &Verdict) -> InferredModel {
    let (drift_coulomb_like, noise_constant) = v.coulomb_like();
    InferredModel {
        drift_coulomb_like,
        noise_constant,
        drift_p: v.drift_constant.p_value,
        noise_p: v.noise_constant.p_value,
        ck_ratio: v.markov.chi2 / v.markov.dof as f64,
        markov: v.markov(),
        vacf_dip: v.vacf.bed_dip,
        vacf_holds: v.vacf.holds,
        law_chi2: v.law_chi2,
        law_bins: v.law_dof,
    }
}

/// The inferred model's line: T and K against the bed's, and which parts of the letter's model
/// hold.
fn inferred_verdict(
    rows: &[CompareRow],
    m: &MeasureReport,
    v: &Verdict,
    s: &InferredModel,
) -> String {
    let (rt, rk, says) = describes(
        rows[0].inferred.unwrap_or(f64::NAN),
        rows[1].inferred.unwrap_or(f64::NAN),
        m,
    );
    let yes = |b: bool| if b { "yes" } else { "no" };
    format!(
        "speed model read off the bed: T {rt:.2}x and K {rk:.2}x the bed's: it {} the bed; drift Coulomb-like (constant)? {} (p = {:.1e}); noise constant? {} (p = {:.1e}); speed Markov at the dump interval? {} (Chapman-Kolmogorov chi2/dof {:.1}); memory held (Green-Kubo D {:.2}x the bed's, the bed's VACF dips to {:.3})? {}",
        says,
        yes(s.drift_coulomb_like),
        s.drift_p,
        yes(s.noise_constant),
        s.noise_p,
        yes(s.markov),
        s.ck_ratio,
        v.vacf.green_kubo_ratio,
        s.vacf_dip,
        yes(s.vacf_holds)
    )
}

/// The rows of the comparison: T, K, K_moving, the moving fraction and D of the bed against the
/// Gaussian-noise model's exact law `st` and the kicked model's prediction, at (gamma_eff, D_v).
fn compare_rows(
    m: &MeasureReport,
    st: Option<&Stationary>,
    kicked: Option<&KickedPrediction>,
    (g, d): (f64, f64),
) -> Vec<CompareRow> {
    let row = |q: &str, dem: f64, dem_err: f64, gn: Option<f64>, kk: Option<f64>| CompareRow {
        quantity: q.into(),
        dem,
        dem_err,
        gaussian_noise: gn,
        kicked: kk,
        inferred: None,
    };
    vec![
        row(
            "T = <v_x^2> (m = 1)",
            m.temperature,
            m.temperature_err,
            st.map(|p| p.component_variance()),
            kicked.map(|p| p.var_component),
        ),
        row(
            "K (pooled component flatness)",
            m.flatness,
            m.flatness_err,
            st.map(|p| p.flatness()),
            kicked.map(|p| p.flatness),
        ),
        row(
            "K_moving",
            m.flatness_moving,
            m.flatness_moving_err,
            st.map(|p| p.flatness()),
            kicked.map(|p| p.flatness_moving),
        ),
        row(
            &format!("moving fraction (|v_h| > {MOVING_SPEED})"),
            m.moving_fraction,
            f64::NAN,
            st.map(|p| 1.0 - p.speed_cdf(MOVING_SPEED)),
            kicked.map(|p| p.moving_fraction),
        ),
        row(
            "D (MSD) against D_x of the model",
            m.diffusion,
            m.diffusion_err,
            (g > 0.0).then(|| exact::diffusion_x(2, g, d)),
            None,
        ),
    ]
}

/// The verdict line of the speed model read off the bed with `what` added: its T and K against
/// the bed's (`[t, k, k_moving, at_rest]` of its ensemble), K_moving and the share at rest.
fn with_state(what: &str, [t, k, k_moving, at_rest]: [f64; 4], m: &MeasureReport) -> String {
    let (rt, rk, says) = describes(t, k, m);
    format!(
        "the same with {what}: T {rt:.2}x and K {rk:.2}x the bed's, K_moving {k_moving:.2} (bed {:.2}), at rest {at_rest:.3} (bed {:.3}): it {says} the bed",
        m.flatness_moving,
        1.0 - m.moving_fraction,
    )
}

/// A model's T and K over the bed's, and whether it "describes" the bed (both within
/// [`DESCRIBES`]) or "does not describe" it.
fn describes(t: f64, k: f64, m: &MeasureReport) -> (f64, f64, &'static str) {
    let (rt, rk) = (t / m.temperature, k / m.flatness);
    let ok = (rt - 1.0).abs() <= DESCRIBES && (rk - 1.0).abs() <= DESCRIBES;
    (rt, rk, if ok { "describes" } else { "does not describe" })
}

/// One line per model: whether it describes the bed (T and K within 10 % of the bed's).
fn verdicts(rows: &[CompareRow], m: &MeasureReport) -> Vec<String> {
    ["Gaussian-noise Coulomb-Langevin", "kicked Coulomb"]
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let pick = |r: &CompareRow| if i == 0 { r.gaussian_noise } else { r.kicked };
            let (t, k) = (pick(&rows[0]), pick(&rows[1]));
            match (t, k) {
                (Some(t), Some(k)) => {
                    let (rt, rk, says) = describes(t, k, m);
                    format!(
                        "{name} model: T {rt:.2}x and K {rk:.2}x the bed's: it {says} the bed (both within 10 % needed)"
                    )
                }
                _ => format!("{name} model: not available (no friction or no kicks measured)"),
            }
        })
        .collect()
}

/// compare_vdf.png: the bed's scaled VDF (from the analysis in `out`) against the kicked
/// model's samples at the kick threshold.
fn draw_vdf(out: &Path, kicked_vdf: &[(f64, f64)], threshold: f64) -> Result {
    let mut series = vec![crate::plot::runs::vdf_series(out, "DEM")?];
    if !kicked_vdf.is_empty() {
        series.push((
            format!("kicked Coulomb model (|dv_h| > {threshold})"),
            kicked_vdf.iter().map(|&(c, y)| (c, y, 0.0)).collect(),
        ));
    }
    fig_vdf(
        &out.join("compare_vdf.png"),
        "Scaled horizontal VDF: the bed against the models at its measured coefficients",
        &series,
        &VdfOverlays::letter(),
        VDF_SIZE,
    )?;
    Ok(())
}

/// The density of c = v_x / sqrt(<v_x^2>) from (x, y) pairs, both components, bins of 0.2, with
/// at least 5 counts.
fn scaled_histogram(v: &[f64], var: f64) -> Vec<(f64, f64)> {
    const W: f64 = 0.2;
    let s = var.sqrt();
    let mut bins: std::collections::BTreeMap<i64, f64> = std::collections::BTreeMap::new();
    for &c in v {
        *bins.entry((c / s / W).floor() as i64).or_default() += 1.0;
    }
    let n = v.len() as f64;
    bins.into_iter()
        .filter(|(_, c)| *c >= 5.0)
        .map(|(b, c)| ((b as f64 + 0.5) * W, c / (n * W)))
        .collect()
}

/// The table of the bed against the three models, numbers to `digits` decimals.
pub fn table(r: &CompareReport, digits: usize) -> String {
    use std::fmt::Write as _;
    let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.digits$}"));
    let mut s = String::from(
        "| quantity | DEM | Gaussian-noise model | kicked model | model read off the bed |\n|---|---|---|---|---|\n",
    );
    for row in &r.rows {
        let e = if row.dem_err.is_finite() {
            format!(" ± {:.digits$}", row.dem_err)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "| {} | {:.digits$}{e} | {} | {} | {} |",
            row.quantity,
            row.dem,
            f(row.gaussian_noise),
            f(row.kicked),
            f(row.inferred)
        );
    }
    s
}

/// compare.md: the table and the verdicts.
pub fn markdown(r: &CompareReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "# The Coulomb-Langevin models against `{}`\n", r.dump);
    let _ = writeln!(
        s,
        "Measured in velocity space at a lag of {:.3}: gamma_eff = {:.4} ± {:.4}, D_v = {:.4} ± {:.4}.",
        r.lag, r.gamma_eff, r.gamma_eff_err, r.noise_v, r.noise_v_err
    );
    if let Some(k) = &r.kicks {
        let _ = writeln!(
            s,
            "Kicks |dv_h| > {}: {:.3} ± {:.3} per sphere per unit time, sizes {:.3} / {:.3} / {:.3} (10/50/90 %).",
            k.threshold, k.rate, k.rate_err, k.size_quantiles[0], k.size_quantiles[1], k.size_quantiles[2]
        );
    }
    let _ = write!(s, "\n{}", table(r, 4));
    let _ = writeln!(
        s,
        "\nThe kicked model at each threshold (how much the definition of a kick matters):\n"
    );
    let _ = writeln!(
        s,
        "| threshold | rate | median size | T | K | K_moving | moving fraction |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for k in &r.kicks_by_threshold {
        if let Some(p) = &k.predicted {
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.3} | {:.4} | {:.2} | {:.2} | {:.3} |",
                k.threshold,
                k.rate,
                k.size_quantiles[1],
                p.var_component,
                p.flatness,
                p.flatness_moving,
                p.moving_fraction
            );
        }
    }
    let _ = writeln!(s);
    for v in &r.verdict {
        let _ = writeln!(s, "- {v}");
    }
    s
}
