//! `granvdf fit`: the fits of D(T) from a table (the letter's fit of D(T)): fit.json with both fits, gamma
//! from the letter's reading and the Langevin comparison, langevin.csv, and fig4.png.

use clap::Args;
use granvdf::fit::job::{fit_table, FitJob};
use granvdf::fit::table::ColumnNames;
use granvdf::Result;
use std::path::PathBuf;

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct FitArgs {
    /// CSV table with a header naming at least T and D (T_err, D_err, group where known; a sweep's
    /// table.csv works as it is), T in m g d, D in d^3/2 g^1/2 (an MSD slope); lines starting with '#' are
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
    /// Replace an earlier fit in the output folder.
    #[arg(long)]
    force: bool,
}

/// Runs the fits and writes the outputs; prints a short summary.
pub fn run(a: FitArgs) -> Result {
    let table = a
        .table
        .clone()
        .or(a.table_flag.clone())
        .ok_or("give the table (a CSV file)")?;
    granvdf::output::refuse_existing(&a.out, "fit.json", a.force)?;
    let job = FitJob {
        table: table.clone(),
        columns: ColumnNames {
            t: a.t_col.clone(),
            t_err: a.t_err_col.clone(),
            d: a.d_col.clone(),
            d_err: a.d_err_col.clone(),
            group: a.group_col.clone(),
        },
        mass: a.mass,
        effective_variance: a.effective_variance,
        scale_errors: a.scale_errors,
        letter: !a.no_letter,
        out: a.out.clone(),
    };
    let done = fit_table(&job)?;
    if !done.weighted {
        eprintln!("granvdf: {} has no D error column: unweighted fit (every point weighs the same), parameter errors from the residual scatter (chi^2/dof scaling)", table.display());
    }
    if !done.dropped.is_empty() {
        eprintln!(
            "granvdf: {} rows of {} left out of the fit (listed in fit.json under \"dropped\"):",
            done.dropped.len(),
            table.display()
        );
        for d in &done.dropped {
            eprintln!("  line {} ({}): {}", d.line, d.row, d.reason);
        }
    }
    print_summary(&done.report, done.weighted);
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
    println!("{} points fitted", rep.points);
    if let Some(why) = &rep.undetermined {
        println!("D = a sqrt(T) + b is undetermined: {why}");
    }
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
