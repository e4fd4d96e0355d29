//! `granvdf calibrate FILE`: the fitted reading of Table 1 (see [`granvdf::study::calibrate`]); prints each
//! evaluation as it lands and the best reading at the end.

use clap::Args;
use granvdf::study::calibrate::{calibrate, markdown, CalibrationFile};
use granvdf::Result;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct CalibrateArgs {
    /// The calibration file (TOML): rows, parameters with start, range and step, sizes, seeds.
    file: PathBuf,
    /// Output folder (default out/calibrate-NAME); a restart in it replays what was done.
    #[arg(long)]
    out: Option<PathBuf>,
    /// DEM runs at once (default: the number of cores); each run uses one thread.
    #[arg(long)]
    jobs: Option<usize>,
}

pub fn run(a: CalibrateArgs) -> Result {
    let f: CalibrationFile = granvdf::study::calibrate::load(&a.file)?;
    let rel = a.file.parent().unwrap_or(Path::new(".")).to_path_buf();
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("calibrate-{}", f.name)));
    if a.jobs == Some(0) {
        return Err(
            "--jobs = 0 is out of range: must be >= 1 (omit it for one run per core)".into(),
        );
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    eprintln!(
        "granvdf calibrate `{}`: {} parameters, {} rows x {} seeds per evaluation, {} runs at a time, into {}",
        f.name,
        f.parameter.len(),
        granvdf::study::calibrate::rows_of(&f)?.len(),
        f.seeds,
        jobs,
        dir.display()
    );
    let labels: Vec<String> = f.parameter.iter().map(|p| p.key.clone()).collect();
    let r = calibrate(
        &f,
        &rel,
        &dir,
        jobs,
        Box::new(move |e, replayed| {
            let x: Vec<String> = labels
                .iter()
                .zip(&e.x)
                .map(|(k, v)| format!("{k}={v:.4}"))
                .collect();
            let worst = e
                .rows
                .iter()
                .max_by(|a, b| a.chi2.total_cmp(&b.chi2))
                .map(|r| format!("worst {} K {:.2} vs {:.2}", r.label, r.k, r.k_letter))
                .unwrap_or_default();
            eprintln!(
                "eval {:3}{} chi2 {:9.1} ± {:5.1}  {}  ({worst}, {:.0} s)",
                e.index,
                if replayed { " (from the log)" } else { "" },
                e.chi2,
                e.chi2_noise,
                x.join(" "),
                e.seconds
            );
        }),
        &crate::progress::Reporter::default(),
    )?;
    println!("{}", markdown(&r));
    eprintln!(
        "wrote {}/calibration.json and calibration.md",
        dir.display()
    );
    Ok(())
}
