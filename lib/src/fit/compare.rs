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
    let a = analyze_dump_with(s, &clock, out, &mut [&mut lags])?;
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
    let rows = compare_rows(m, st.as_ref(), kicked.as_ref(), (g, d));
    let verdict = verdicts(&rows, m);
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
        verdict,
    };
    write_json(&out.join("compare.json"), &serde_json::to_value(&report)?)?;
    write_atomic(&out.join("compare.md"), markdown(&report).as_bytes())?;
    draw_vdf(out, &kicked_vdf, threshold)?;
    Ok(report)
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
                    let (rt, rk) = (t / m.temperature, k / m.flatness);
                    let ok = (rt - 1.0).abs() <= DESCRIBES && (rk - 1.0).abs() <= DESCRIBES;
                    format!(
                        "{name} model: T {:.2}x and K {:.2}x the bed's: it {} the bed (both within 10 % needed)",
                        rt,
                        rk,
                        if ok { "describes" } else { "does not describe" }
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
    let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.4}"));
    let _ = writeln!(
        s,
        "\n| quantity | DEM | Gaussian-noise model | kicked model |"
    );
    let _ = writeln!(s, "|---|---|---|---|");
    for row in &r.rows {
        let _ = writeln!(
            s,
            "| {} | {:.4}{} | {} | {} |",
            row.quantity,
            row.dem,
            if row.dem_err.is_finite() {
                format!(" ± {:.4}", row.dem_err)
            } else {
                String::new()
            },
            f(row.gaussian_noise),
            f(row.kicked)
        );
    }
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
