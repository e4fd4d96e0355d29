//! The speed-accuracy study: for each scheme and step, the bias of <u_x^2> and of the flatness
//! against the exact values, and the wall time needed to reach a given statistical error.

use crate::ensemble::{run_free, EnsembleConfig};
use crate::error::LangevinError;
use crate::exact::Stationary;
use crate::scheme::SchemeKind;
use crate::stats::Estimate;
use std::time::Instant;

/// Settings of the study.
#[derive(Clone, Debug)]
pub struct StudyConfig {
    /// Base ensemble (dim, gamma, noise, particles, seed, observe); dt, steps and burn_in are set
    /// per point.
    pub base: EnsembleConfig,
    /// Steps to study, in \[t\].
    pub dts: Vec<f64>,
    /// Schemes to study.
    pub schemes: Vec<SchemeKind>,
    /// Measured time per trajectory, in \[t\] (the same for every dt, so every point has the same
    /// statistical weight).
    pub duration: f64,
    /// Burn-in time per trajectory, in \[t\].
    pub burn_in_time: f64,
    /// Target relative statistical error of <u_x^2> for the time-to-error column.
    pub target_rel_error: f64,
}

/// One (scheme, dt) point of the study.
#[derive(Clone, Debug)]
pub struct StudyPoint {
    /// The scheme.
    pub scheme: SchemeKind,
    /// The step, in \[t\].
    pub dt: f64,
    /// Measured <u_x^2>, in \[u\]^2.
    pub var: Estimate,
    /// Measured flatness.
    pub flatness: Estimate,
    /// Relative error of <u_x^2> against the exact value.
    pub var_rel_error: f64,
    /// Error of the flatness against the exact value.
    pub flatness_error: f64,
    /// Wall time of the run, in seconds.
    pub wall: f64,
    /// Wall time, in seconds, to bring the relative SE of <u_x^2> to the target (scaling the run
    /// as SE^2 ~ 1/time); infinite when the bias alone exceeds the target.
    pub time_to_target: f64,
}

/// Runs the study; `progress` is called after each point with (points done, points total).
pub fn run_study(
    cfg: &StudyConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<StudyPoint>, LangevinError> {
    let st = Stationary::new(cfg.base.dim, cfg.base.gamma, cfg.base.noise)?;
    let total = cfg.dts.len() * cfg.schemes.len();
    let mut out = Vec::with_capacity(total);
    for &scheme in &cfg.schemes {
        for &dt in &cfg.dts {
            let mut c = cfg.base.clone();
            c.dt = dt;
            c.steps = (cfg.duration / dt).round().max(1.0) as usize;
            c.burn_in = (cfg.burn_in_time / dt).round() as usize;
            let t0 = Instant::now();
            let o = run_free(&c, scheme, &|_| {})?;
            let wall = t0.elapsed().as_secs_f64();
            let var = o.var_component();
            let flatness = o.flatness();
            let exact_var = st.component_variance();
            let var_rel_error = var.value / exact_var - 1.0;
            let rel_se = var.se / exact_var;
            let eps = cfg.target_rel_error;
            let time_to_target = if var_rel_error.abs() >= eps {
                f64::INFINITY
            } else {
                wall * (rel_se / (eps * eps - var_rel_error.powi(2)).sqrt()).powi(2)
            };
            out.push(StudyPoint {
                scheme,
                dt,
                var,
                flatness,
                var_rel_error,
                flatness_error: flatness.value - st.flatness(),
                wall,
                time_to_target,
            });
            progress(out.len(), total);
        }
    }
    Ok(out)
}
