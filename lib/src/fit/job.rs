//! The `granvdf fit` job: a table of T and D from a CSV file to fit.json (both fits, gamma from the
//! letter's reading, the Langevin comparison), langevin.csv and fig4.png in a folder. `reproduce`
//! fits the points of its own runs with the same [`fit_all`] and figure.

use crate::fit::report::{fit_all, FitReport};
use crate::fit::table::{read_table_with, ColumnNames};
use crate::fit::{ErrorScale, FitOptions};
use crate::output::{claim_dir, write_atomic, write_json};
use crate::plot::figures::{fig_diffusion, DiffusionCurves, DIFFUSION_SIZE};
use crate::Result;
use std::path::PathBuf;

/// What `granvdf fit` was asked.
#[derive(Clone, Debug)]
pub struct FitJob {
    /// The CSV table (a header naming at least T and D).
    pub table: PathBuf,
    /// Column names other than T, T_err, D, D_err, group.
    pub columns: ColumnNames,
    /// Sphere mass m, for gamma = a sqrt(3m).
    pub mass: f64,
    /// Fold the T errors into the weights (when the table has them).
    pub effective_variance: bool,
    /// Scale the parameter errors by chi^2/dof even when D has errors.
    pub scale_errors: bool,
    /// Draw the letter's curves beside the fits.
    pub letter: bool,
    /// Output folder.
    pub out: PathBuf,
}

/// The fits, whether they were weighted (the table had a D error column), and the rows left out.
#[derive(Clone, Debug)]
pub struct FitOutcome {
    pub report: FitReport,
    pub weighted: bool,
    pub dropped: Vec<crate::fit::table::Dropped>,
}

/// langevin.csv: the measured D beside the Coulomb-Langevin D_x at each T of the fit.
fn langevin_csv(rep: &FitReport) -> String {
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
    crate::output::csv_head(
        "granvdf langevin.csv: the measured D beside the Coulomb-Langevin D_x = 10.5 (T/3m)^(3/2)/gamma\nat each T, with the gamma of the letter's reading D = gamma sqrt(T/3m).",
        &[],
    ) + &crate::output::csv::write_rows(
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
    )
}

/// Reads the table, fits, and writes fit.json, langevin.csv and fig4.png into `job.out`.
pub fn fit_table(job: &FitJob) -> Result<FitOutcome> {
    if !(job.mass > 0.0 && job.mass.is_finite()) {
        return Err(format!("--mass must be a positive number, got {}", job.mass).into());
    }
    let path = &job.table;
    let table =
        read_table_with(path, &job.columns).map_err(|e| format!("{}: {e}", path.display()))?;
    let pts = table.points;
    // without errors on D the points weigh alike and the scatter gives the parameter errors
    let opts = FitOptions {
        effective_variance: job.effective_variance && table.has_t_err,
        error_scale: if job.scale_errors || !table.has_d_err {
            ErrorScale::ReducedChi2
        } else {
            ErrorScale::Absolute
        },
    };
    let rep = fit_all(&pts, &opts, job.mass).map_err(|e| format!("{}: {e}", path.display()))?;
    let _lock = claim_dir(&job.out)?;
    let mut v = serde_json::to_value(&rep)?;
    v["table"] = serde_json::Value::String(path.display().to_string());
    v["weighted"] = serde_json::Value::Bool(table.has_d_err);
    v["dropped"] = serde_json::to_value(&table.dropped)?;
    write_json(&job.out.join("fit.json"), &v)?;
    write_atomic(&job.out.join("langevin.csv"), langevin_csv(&rep).as_bytes())?;
    let s = &rep.sqrt_fit;
    let curves = DiffusionCurves {
        sqrt_fit: Some([s.params[0], s.params[1]]),
        power_fit: rep
            .power_fit
            .as_ref()
            .map(|f| [f.params[0], f.params[1], f.params[2]]),
        letter: job.letter,
        langevin_gamma: Some(rep.gamma.gamma),
        mass: job.mass,
        // a user's table: its groups by their own names, not as "DEM" runs
        data_prefix: Some(String::new()),
        ..Default::default()
    };
    // unweighted: no error bars (the D_err of 1 is a weight, not an error)
    let shown: Vec<crate::fit::Point> = pts
        .iter()
        .map(|p| crate::fit::Point {
            d_err: if table.has_d_err { p.d_err } else { 0.0 },
            ..p.clone()
        })
        .collect();
    fig_diffusion(&job.out.join("fig4.png"), &shown, &curves, DIFFUSION_SIZE)?;
    Ok(FitOutcome {
        report: rep,
        weighted: table.has_d_err,
        dropped: table.dropped,
    })
}
