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
    /// Labels of the folders, comma separated (default: the folder names, with as many parent
    /// folders as it takes to tell them apart).
    #[arg(long, value_delimiter = ',')]
    labels: Option<Vec<String>>,
    /// Output folder (vdf.png, temperature.png, flatness.png, msd.png, compare.md); default
    /// DIR/plots for one folder, out/compare for several.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace earlier figures in the output folder.
    #[arg(long)]
    force: bool,
    /// Pool the seeds of a sweep point: folders named NAME_seed=K become one curve NAME (the
    /// VDF from their summed counts, with the seeds' spread as its error; T, K and D their mean
    /// with its standard error over the seeds).
    #[arg(long)]
    pool: bool,
    /// Title of vdf.png (default: what it shows).
    #[arg(long)]
    title: Option<String>,
}

pub fn run(a: PlotArgs) -> Result {
    let (groups, names): (Vec<Vec<PathBuf>>, Vec<PathBuf>) = if a.pool {
        granvdf::plot::runs::seed_groups(&a.dirs)
            .into_iter()
            .map(|(name, g)| (g, PathBuf::from(name)))
            .unzip()
    } else {
        a.dirs.iter().map(|d| (vec![d.clone()], d.clone())).unzip()
    };
    let labels = a.labels.clone().unwrap_or_else(|| {
        distinct_labels(&names)
            .into_iter()
            .zip(&groups)
            .map(|(l, g)| match g.len() {
                1 => l,
                n => format!("{l} ({n} seeds)"),
            })
            .collect()
    });
    let out = a.out.clone().unwrap_or_else(|| match a.dirs.as_slice() {
        [one] => one.join("plots"),
        _ => PathBuf::from("out").join("compare"),
    });
    granvdf::output::refuse_existing(&out, "compare.md", a.force)?;
    let rep = plot_runs(&groups, &labels, a.title.as_deref(), &out)?;
    print!("{}", rep.table());
    eprintln!(
        "granvdf: wrote {}/{{{}, compare.md}}",
        out.display(),
        rep.figures.join(", ")
    );
    Ok(())
}

/// The folders' names, each with as many of its parent folders as it takes to tell them apart
/// (out/a/run and out/b/run: a/run and b/run).
fn distinct_labels(dirs: &[PathBuf]) -> Vec<String> {
    let parts: Vec<Vec<String>> = dirs
        .iter()
        .map(|d| {
            d.components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .filter(|c| c != "." && c != "/")
                .collect()
        })
        .collect();
    let deepest = parts.iter().map(Vec::len).max().unwrap_or(1).max(1);
    let tail = |p: &Vec<String>, k: usize| p[p.len().saturating_sub(k)..].join("/");
    (1..=deepest)
        .map(|k| parts.iter().map(|p| tail(p, k)).collect::<Vec<_>>())
        .find(|l| {
            let mut seen = std::collections::HashSet::new();
            l.iter().all(|x| seen.insert(x.clone()))
        })
        .unwrap_or_else(|| dirs.iter().map(|d| d.display().to_string()).collect())
}

#[cfg(test)]
mod tests {
    use super::distinct_labels;
    use std::path::PathBuf;

    #[test]
    fn labels_take_parent_folders_only_where_names_collide() {
        let p = |v: &[&str]| v.iter().map(PathBuf::from).collect::<Vec<_>>();
        assert_eq!(distinct_labels(&p(&["out/a", "out/b"])), ["a", "b"]);
        assert_eq!(
            distinct_labels(&p(&["out/x/run", "out/y/run", "z/run"])),
            ["x/run", "y/run", "z/run"]
        );
        assert_eq!(distinct_labels(&p(&["./bed/"])), ["bed"]);
    }
}
