//! `granvdf fit`: the fits of D(T) from a table (SPEC section 6): fit.json with both fits, gamma
//! from the letter's reading and the Langevin comparison, langevin.csv, and fig4.png.

use crate::fit::report::fit_all;
use crate::fit::table::read_table;
use crate::fit::{ErrorScale, FitOptions};
use crate::output::{ensure_dir, write_atomic, write_json};
use crate::plot::figures::{fig_diffusion, DiffusionCurves, DIFFUSION_SIZE};
use crate::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct FitArgs {
    /// CSV table with a header naming at least T,T_err,D,D_err (optional group), T in m g d, D in
    /// d^1/2 g^3/2; lines starting with '#' are skipped.
    #[arg(long)]
    table: PathBuf,
    /// Output folder (fit.json, langevin.csv, fig4.png).
    #[arg(long, default_value = "out/fit")]
    out: PathBuf,
    /// Carry the error of T through the model's slope (effective variance, iterated).
    #[arg(long)]
    effective_variance: bool,
    /// Scale the parameter covariance by chi^2/dof (take the error bars as relative weights only).
    #[arg(long)]
    scale_errors: bool,
    /// Particle mass m in gamma = a sqrt(3m) and D_v = gamma sqrt(T/3m).
    #[arg(long, default_value_t = 1.0)]
    mass: f64,
}

/// Runs the fits and writes the outputs; prints a short summary.
pub fn run(a: FitArgs) -> Result {
    if !(a.mass > 0.0 && a.mass.is_finite()) {
        return Err(format!("--mass must be a positive number, got {}", a.mass).into());
    }
    let pts = read_table(&a.table)?;
    let opts = FitOptions {
        effective_variance: a.effective_variance,
        error_scale: if a.scale_errors {
            ErrorScale::ReducedChi2
        } else {
            ErrorScale::Absolute
        },
    };
    let rep = fit_all(&pts, &opts, a.mass).map_err(|e| format!("{}: {e}", a.table.display()))?;
    ensure_dir(&a.out)?;
    let mut v = serde_json::to_value(&rep)?;
    v["table"] = serde_json::Value::String(a.table.display().to_string());
    write_json(&a.out.join("fit.json"), &v)?;
    let rows = rep.langevin.iter().map(|r| {
        let gm = r.gamma_matching.map(|g| g.to_string()).unwrap_or_default();
        [
            r.t.to_string(),
            r.d_measured.to_string(),
            r.d_measured_err.to_string(),
            r.d_langevin.to_string(),
            r.d_langevin_err.to_string(),
            r.ratio.to_string(),
            gm,
            r.group.clone(),
        ]
    });
    let csv = crate::output::csv_head(
        "granvdf langevin.csv: the measured D beside the Coulomb-Langevin D_x = 10.5 (T/3m)^(3/2)/gamma\nat each T, with the gamma of the letter's reading (SPEC section 4).",
        &[],
    ) + &crate::interop::csv::write_rows(
        &[
            "T",
            "D_measured",
            "D_measured_err",
            "D_langevin",
            "D_langevin_err",
            "ratio",
            "gamma_matching",
            "group",
        ],
        rows,
    );
    write_atomic(&a.out.join("langevin.csv"), csv.as_bytes())?;
    let s = &rep.sqrt_fit;
    let curves = DiffusionCurves {
        sqrt_fit: Some([s.params[0], s.params[1]]),
        power_fit: rep
            .power_fit
            .as_ref()
            .map(|f| [f.params[0], f.params[1], f.params[2]]),
        letter: true,
        langevin_gamma: Some(rep.gamma.gamma),
        mass: a.mass,
    };
    fig_diffusion(&a.out.join("fig4.png"), &pts, &curves, DIFFUSION_SIZE)?;
    print_summary(&rep);
    println!("wrote {}", a.out.display());
    Ok(())
}

fn print_summary(rep: &crate::fit::report::FitReport) {
    let s = &rep.sqrt_fit;
    let pv = |p: Option<f64>| p.map(|p| format!("{p:.3}")).unwrap_or_else(|| "-".into());
    println!("{} points", rep.points);
    println!(
        "D = a sqrt(T) + b: a = {:.5} +- {:.5}, b = {:.5} +- {:.5}, chi2/dof = {:.2}/{}, p = {}",
        s.params[0],
        s.stderr[0],
        s.params[1],
        s.stderr[1],
        s.chi2,
        s.dof,
        pv(s.p_value)
    );
    match (&rep.power_fit, &rep.power_fit_error) {
        (Some(f), _) => println!(
            "D = a T^b + c: a = {:.5} +- {:.5}, b = {:.4} +- {:.4}, c = {:.5} +- {:.5}, chi2/dof = {:.2}/{}, p = {}",
            f.params[0], f.stderr[0], f.params[1], f.stderr[1], f.params[2], f.stderr[2], f.chi2, f.dof, pv(f.p_value)
        ),
        (None, Some(e)) => println!("D = a T^b + c: not fitted ({e})"),
        _ => {}
    }
    println!(
        "gamma = a sqrt(3m) = {:.4} +- {:.4} g (letter: 0.129)",
        rep.gamma.gamma, rep.gamma.gamma_err
    );
    let l = &rep.langevin_summary;
    println!(
        "measured D / Langevin D_x at that gamma: {:.3e} .. {:.3e}",
        l.ratio_min, l.ratio_max
    );
}
