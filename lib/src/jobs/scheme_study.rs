//! The Langevin scheme study as a library call: the bias of <u_x^2> and of the flatness against
//! the step dt for each scheme, the wall time to a target error, and the cheapest choice, in
//! study.csv, study.json and study.png (what `granvdf langevin study` writes).
//!
//! ```
//! use granvdf::jobs::scheme_study::{run, StudySettings};
//! use granvdf_langevin::scheme::SchemeKind;
//! # fn main() -> granvdf::Result {
//! let s = StudySettings { dts: vec![0.2, 0.05], schemes: vec![SchemeKind::Strang],
//!     particles: 1024, duration: 40.0, ..Default::default() };
//! let r = run(&s, &|_, _| {})?;
//! assert_eq!(r.rows.len(), 2); // one row a (scheme, dt)
//! # Ok(())
//! # }
//! ```

use crate::output::{claim_dir, write_atomic, write_json};
use crate::plot::figures::{fig_loglog_panels, LogLogPanel};
use crate::Result;
use granvdf_langevin::ensemble::EnsembleConfig;
use granvdf_langevin::scheme::SchemeKind;
use granvdf_langevin::study::{run_study, StudyConfig, StudyPoint};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// A study in the model's own time unit tau = D/gamma^2.
#[derive(Clone, Debug, PartialEq)]
pub struct StudySettings {
    /// Dimension d (1, 2 or 3).
    pub dim: usize,
    /// Coulomb friction gamma, \[u\]/\[t\].
    pub gamma: f64,
    /// Noise strength D, \[u\]^2/\[t\].
    pub noise: f64,
    /// The steps, in units of tau.
    pub dts: Vec<f64>,
    pub schemes: Vec<SchemeKind>,
    /// Trajectories per point.
    pub particles: usize,
    /// Measured time per trajectory, in units of tau (after a burn-in of 10 tau).
    pub duration: f64,
    /// Target relative error of <u_x^2> for the time-to-target column.
    pub target: f64,
    pub seed: u64,
}

impl Default for StudySettings {
    fn default() -> Self {
        StudySettings {
            dim: 2,
            gamma: 1.0,
            noise: 1.0,
            dts: vec![0.8, 0.4, 0.2, 0.1, 0.05, 0.025],
            schemes: vec![SchemeKind::Em, SchemeKind::Exact, SchemeKind::Strang],
            particles: 8192,
            duration: 400.0,
            target: 0.01,
            seed: 1,
        }
    }
}

impl StudySettings {
    /// The relaxation time tau = D/gamma^2, \[t\].
    pub fn tau(&self) -> f64 {
        self.noise / (self.gamma * self.gamma)
    }

    /// The engine's study configuration, every input checked (by flag name) before any work.
    pub fn config(&self) -> Result<StudyConfig> {
        if !(self.gamma > 0.0
            && self.noise > 0.0
            && self.gamma.is_finite()
            && self.noise.is_finite())
        {
            return Err(format!("--gamma = {} and --noise = {} must both be > 0 and finite (the study is in units of tau = D/gamma^2)", self.gamma, self.noise).into());
        }
        if !(self.duration > 0.0 && self.duration.is_finite()) {
            return Err(format!(
                "--duration = {} is out of range: must be > 0 (in units of tau)",
                self.duration
            )
            .into());
        }
        if self.dts.is_empty() || self.schemes.is_empty() {
            return Err("--dts and --schemes need at least one value each".into());
        }
        let tau = self.tau();
        let base = EnsembleConfig {
            dim: self.dim,
            gamma: self.gamma,
            noise: self.noise,
            particles: self.particles,
            seed: self.seed,
            ..Default::default()
        };
        let cfg = StudyConfig {
            base,
            dts: self.dts.iter().map(|d| d * tau).collect(),
            schemes: self.schemes.clone(),
            duration: self.duration * tau,
            burn_in_time: 10.0 * tau,
            target_rel_error: self.target,
        };
        for &dt in &cfg.dts {
            EnsembleConfig {
                dt,
                ..cfg.base.clone()
            }
            .validate()
            .map_err(|e| format!("--dts: {e}"))?;
        }
        Ok(cfg)
    }
}

/// One (scheme, dt) point: the measured <u_x^2> and flatness with their standard errors, their
/// errors against the exact values, the wall time and the time to reach the target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyRow {
    pub scheme: String,
    /// The step, \[t\], and in units of tau.
    pub dt: f64,
    pub dt_over_tau: f64,
    pub var: f64,
    pub var_err: f64,
    pub var_rel_error: f64,
    pub flatness: f64,
    pub flatness_err: f64,
    pub flatness_error: f64,
    pub wall_s: f64,
    /// Infinite when the bias alone exceeds the target.
    pub time_to_target_s: f64,
}

/// The cheapest point that reaches the target error (bias within it, the statistics scaled).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recommendation {
    pub scheme: String,
    pub dt: f64,
    pub dt_over_tau: f64,
    pub time_to_target_s: f64,
}

/// What the study returns and writes to study.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyReport {
    pub tau: f64,
    pub target: f64,
    pub rows: Vec<StudyRow>,
    /// None when no point's bias is below the target.
    pub recommended: Option<Recommendation>,
}

impl StudyReport {
    fn of(s: &StudySettings, points: &[StudyPoint]) -> StudyReport {
        let tau = s.tau();
        let rows: Vec<StudyRow> = points
            .iter()
            .map(|p| StudyRow {
                scheme: p.scheme.name().to_string(),
                dt: p.dt,
                dt_over_tau: p.dt / tau,
                var: p.var.value,
                var_err: p.var.se,
                var_rel_error: p.var_rel_error,
                flatness: p.flatness.value,
                flatness_err: p.flatness.se,
                flatness_error: p.flatness_error,
                wall_s: p.wall,
                time_to_target_s: p.time_to_target,
            })
            .collect();
        let recommended = rows
            .iter()
            .filter(|r| r.time_to_target_s.is_finite())
            .min_by(|a, b| a.time_to_target_s.total_cmp(&b.time_to_target_s))
            .map(|r| Recommendation {
                scheme: r.scheme.clone(),
                dt: r.dt,
                dt_over_tau: r.dt_over_tau,
                time_to_target_s: r.time_to_target_s,
            });
        StudyReport {
            tau,
            target: s.target,
            rows,
            recommended,
        }
    }
}

/// Runs the study (`progress` after each point) and returns the report; nothing written.
pub fn run(s: &StudySettings, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<StudyReport> {
    let cfg = s.config()?;
    let points = run_study(&cfg, progress)?;
    Ok(StudyReport::of(s, &points))
}

/// Runs the study and writes study.csv, study.png and study.json (last) into `out`.
pub fn write(
    s: &StudySettings,
    out: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<StudyReport> {
    s.config()?;
    let _lock = claim_dir(out)?;
    let rep = run(s, progress)?;
    let mut csv = crate::output::csv_head(
        "granvdf study.csv: bias and cost of each scheme against the step (tau = D/gamma^2).",
        &[
            ("scheme", "em, exact or strang"),
            ("dt", "time step, [t]"),
            ("var", "measured <u_x^2>, [u]^2"),
            (
                "var_err",
                "its standard error (jackknife over trajectories)",
            ),
            ("var_rel_error", "<u_x^2>/exact - 1"),
            ("flatness", "measured <u_x^4>/<u_x^2>^2"),
            ("flatness_err", "its standard error"),
            ("flatness_error", "flatness - 3(d+3)/(d+1)"),
            ("wall_s", "wall time of the point, s"),
            (
                "time_to_target_s",
                "wall time to the target relative error (inf: the bias exceeds it)",
            ),
            ("dt_over_tau", "dt / tau"),
        ],
    );
    for p in &rep.rows {
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            p.scheme,
            p.dt,
            p.var,
            p.var_err,
            p.var_rel_error,
            p.flatness,
            p.flatness_err,
            p.flatness_error,
            p.wall_s,
            p.time_to_target_s,
            p.dt_over_tau
        )?;
    }
    write_atomic(&out.join("study.csv"), csv.as_bytes())?;
    figure(&rep, &s.schemes, &out.join("study.png"))?;
    write_json(&out.join("study.json"), &serde_json::to_value(&rep)?)?;
    Ok(rep)
}

/// Three log-log panels against dt/tau: the bias of <u_x^2> and of the flatness, each beside its
/// statistical error (1 SE of the first scheme), and the wall time to the target.
fn figure(rep: &StudyReport, schemes: &[SchemeKind], path: &Path) -> Result {
    let per = |f: &dyn Fn(&StudyRow) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
        schemes
            .iter()
            .map(|k| {
                let rows = rep.rows.iter().filter(|r| r.scheme == k.name());
                (
                    k.name().to_string(),
                    rows.map(|r| (r.dt_over_tau, f(r))).collect(),
                )
            })
            .collect()
    };
    let first = schemes[0].name();
    let se = |f: &dyn Fn(&StudyRow) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
        let pts = rep.rows.iter().filter(|r| r.scheme == first);
        vec![(
            "statistical error (1 SE)".to_string(),
            pts.map(|r| (r.dt_over_tau, f(r))).collect(),
        )]
    };
    let panel = |title: &str, y: &str, curves, references| LogLogPanel {
        title: title.into(),
        x_label: "dt / tau  (tau = D/γ²)".into(),
        y_label: y.into(),
        curves,
        references,
    };
    let panels = [
        panel(
            "|relative error of <u_x^2>|",
            "|<u_x^2>/exact - 1|",
            per(&|r| r.var_rel_error.abs()),
            se(&|r| r.var_err / r.var),
        ),
        panel(
            "|error of the flatness|",
            "|F - 3(d+3)/(d+1)|",
            per(&|r| r.flatness_error.abs()),
            se(&|r| r.flatness_err),
        ),
        panel(
            &format!("wall time to {} relative error", rep.target),
            "seconds",
            per(&|r| r.time_to_target_s),
            vec![],
        ),
    ];
    fig_loglog_panels(path, &panels, (620, 520))?;
    Ok(())
}
