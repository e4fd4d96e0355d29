//! `granvdf plot`: quick-look figures of run folders and their comparison.

use clap::Args;
use granvdf::plot::runs::plot_runs;
use granvdf::Result;
use std::path::PathBuf;

#[derive(Args)]
pub struct PlotArgs {
    /// Run folders (of `dem run`, `analyze` or a sweep point); two or more are compared, the
    /// first being the reference.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Labels of the folders, comma separated (default: the folder names).
    #[arg(long, value_delimiter = ',')]
    labels: Option<Vec<String>>,
    /// Output folder (vdf.png, temperature.png, flatness.png, msd.png, compare.md); default
    /// DIR/plots for one folder, out/compare for several.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace earlier figures in the output folder.
    #[arg(long)]
    force: bool,
}

pub fn run(a: PlotArgs) -> Result {
    let labels = a.labels.clone().unwrap_or_else(|| {
        a.dirs
            .iter()
            .map(|d| {
                d.file_name().map_or_else(
                    || d.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                )
            })
            .collect()
    });
    let out = a.out.clone().unwrap_or_else(|| match a.dirs.as_slice() {
        [one] => one.join("plots"),
        _ => PathBuf::from("out").join("compare"),
    });
    granvdf::output::refuse_existing(&out, "compare.md", a.force)?;
    let rep = plot_runs(&a.dirs, &labels, &out)?;
    print!("{}", rep.table());
    eprintln!(
        "granvdf: wrote {}/{{{}, compare.md}}",
        out.display(),
        rep.figures.join(", ")
    );
    Ok(())
}
