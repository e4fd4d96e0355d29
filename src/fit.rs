//! `granvdf fit`: the fits of D(T) from a table (SPEC section 6): fit.json with both fits, gamma
//! from the letter's reading and the Langevin comparison, langevin.csv, and fig4.png.

use clap::Args;
use granvdf::fit::report::fit_all;
use granvdf::fit::table::{read_table_with, ColumnNames};
use granvdf::fit::{ErrorScale, FitOptions};
use granvdf::output::{claim_dir, write_atomic, write_json};
use granvdf::plot::figures::{fig_diffusion, DiffusionCurves, DIFFUSION_SIZE};
use granvdf::Result;
use std::path::PathBuf;

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct FitArgs {
    /// CSV table with a header naming at least T and D (T_err, D_err, group where known; a sweep's
    /// table.csv works as it is), T in m g d, D in d^1/2 g^3/2; lines starting with '#' are
    /// skipped. Without a D error column the fit is unweighted and its errors come from the scatter.
    table: Option<PathBuf>,
    /// The table, as a flag (same as giving it first).
    #[arg(
        long = "table",
        conflicts_with = "table",
        required_unless_present = "table"
    )]
    table_flag: Option<PathBuf>,
    /// Column of T (default T or temperature).
    #[arg(long)]
    t_col: Option<String>,
    /// Column of the error of T (default T_err or temperature_err; absent: 0).
    #[arg(long)]
    t_err_col: Option<String>,
    /// Column of D (default D or diffusion).
    #[arg(long)]
    d_col: Option<String>,
    /// Column of the error of D (default D_err or diffusion_err; absent: unweighted fit).
    #[arg(long)]
    d_err_col: Option<String>,
    /// Column of the group label (default group or particles).
    #[arg(long)]
    group_col: Option<String>,
    /// Leave the letter's curves out of the figure.
    #[arg(long)]
    no_letter: bool,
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
    let path = a
        .table
        .clone()
        .or(a.table_flag.clone())
        .ok_or("give the table (a CSV file)")?;
    let spec = ColumnNames {
        t: a.t_col.clone(),
        t_err: a.t_err_col.clone(),
        d: a.d_col.clone(),
        d_err: a.d_err_col.clone(),
        group: a.group_col.clone(),
    };
    let table = read_table_with(&path, &spec).map_err(|e| format!("{}: {e}", path.display()))?;
    let pts = table.points;
    // without errors on D the points weigh alike and the scatter gives the parameter errors
    let opts = FitOptions {
        effective_variance: a.effective_variance && table.has_t_err,
        error_scale: if a.scale_errors || !table.has_d_err {
            ErrorScale::ReducedChi2
        } else {
            ErrorScale::Absolute
        },
    };
    if !table.has_d_err {
        eprintln!("granvdf: {} has no D error column: unweighted fit (every point weighs the same), parameter errors from the residual scatter (chi^2/dof scaling)", path.display());
    }
    let rep = fit_all(&pts, &opts, a.mass).map_err(|e| format!("{}: {e}", path.display()))?;
    let _lock = claim_dir(&a.out)?;
    let mut v = serde_json::to_value(&rep)?;
    v["table"] = serde_json::Value::String(path.display().to_string());
    v["weighted"] = serde_json::Value::Bool(table.has_d_err);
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
    let csv = granvdf::output::csv_head(
        "granvdf langevin.csv: the measured D beside the Coulomb-Langevin D_x = 10.5 (T/3m)^(3/2)/gamma\nat each T, with the gamma of the letter's reading (SPEC section 4).",
        &[],
    ) + &granvdf::interop::csv::write_rows(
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
        letter: !a.no_letter,
        langevin_gamma: Some(rep.gamma.gamma),
        mass: a.mass,
    };
    // unweighted: no error bars (the D_err of 1 is a weight, not an error)
    let shown: Vec<granvdf::fit::Point> = pts
        .iter()
        .map(|p| granvdf::fit::Point {
            d_err: if table.has_d_err { p.d_err } else { 0.0 },
            ..p.clone()
        })
        .collect();
    fig_diffusion(&a.out.join("fig4.png"), &shown, &curves, DIFFUSION_SIZE)?;
    print_summary(&rep, table.has_d_err);
    println!("wrote {}", a.out.display());
    Ok(())
}

fn print_summary(rep: &granvdf::fit::report::FitReport, weighted: bool) {
    let s = &rep.sqrt_fit;
    let pv = |p: Option<f64>| p.map(|p| format!("{p:.3}")).unwrap_or_else(|| "-".into());
    // unweighted: chi^2 is the sum of squared residuals; say the rms residual instead
    let quality = |f: &granvdf::fit::FitResult| match (weighted, f.reduced_chi2) {
        (true, _) => format!(
            "chi^2 = {:.2} for {} degrees of freedom (chi^2/dof = {}), p = {}",
            f.chi2,
            f.dof,
            pv(f.reduced_chi2),
            pv(f.p_value)
        ),
        (false, Some(r)) => format!(
            "unweighted: rms residual {:.3e} over {} degrees of freedom",
            r.sqrt(),
            f.dof
        ),
        (false, None) => "unweighted, no degree of freedom left".into(),
    };
    println!("{} points", rep.points);
    println!(
        "D = a sqrt(T) + b: a = {:.5} +- {:.5}, b = {:.5} +- {:.5}; {}",
        s.params[0],
        s.stderr[0],
        s.params[1],
        s.stderr[1],
        quality(s)
    );
    match (&rep.power_fit, &rep.power_fit_error) {
        (Some(f), _) => println!(
            "D = a T^b + c: a = {:.5} +- {:.5}, b = {:.4} +- {:.4}, c = {:.5} +- {:.5}; {}",
            f.params[0],
            f.stderr[0],
            f.params[1],
            f.stderr[1],
            f.params[2],
            f.stderr[2],
            quality(f)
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
