//! `granvdf sweep`: run, list, merge and plot sweeps (see [`granvdf::study::sweep`]); parses the flags
//! and prints.

use crate::progress::Reporter;
use clap::{Args, Subcommand};
use granvdf::study::sweep::plot::SweepPlot;
use granvdf::study::sweep::{self, SweepRun};
use granvdf::Result;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum SweepCmd {
    /// Run every point of a sweep file (skipping finished ones).
    Run(SweepRunArgs),
    /// List the runs of a sweep file.
    List {
        file: PathBuf,
        /// As `sweep run --seeds`.
        #[arg(long)]
        seeds: Option<u64>,
        #[command(flatten)]
        set: crate::dem::SetArgs,
    },
    /// Collect DIR/*/summary.json into DIR/table.csv and DIR/table.json, and the runs that differ
    /// only in their seed into DIR/groups.csv and DIR/groups.json (mean, spread, count).
    Merge { dir: PathBuf },
    /// Plot a summary column of a merged sweep against an option, one series per group (PNG).
    Plot(SweepPlotArgs),
}

#[derive(Args)]
pub struct SweepRunArgs {
    /// The sweep file (TOML).
    file: PathBuf,
    /// Output folder (default out/sweep-NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs at once (default: the number of cores); each run uses one thread.
    #[arg(long)]
    jobs: Option<usize>,
    /// Only the runs k with k mod n == i, written i/n (for cluster job arrays).
    #[arg(long)]
    shard: Option<String>,
    /// Run every point with the seeds 1 to K (folders NAME_seed=k); overrides the file's
    /// `seeds`. `sweep merge` then gives each point's mean and spread over its seeds.
    #[arg(long)]
    seeds: Option<u64>,
    #[command(flatten)]
    set: crate::dem::SetArgs,
}

#[derive(Args)]
pub struct SweepPlotArgs {
    /// The sweep's output folder (holding table.json from `granvdf sweep merge`); several
    /// folders draw their series side by side, each label led by its sweep's name.
    #[arg(required = true, num_args = 1..)]
    dirs: Vec<PathBuf>,
    /// The option on the x axis: a key set by the sweep (e.g. contact.bottom.mu) or a summary
    /// column.
    #[arg(long)]
    x: String,
    /// The summary column on the y axis (its `_err` column, if any, gives the error bars).
    #[arg(long, default_value = "flatness")]
    y: String,
    /// One series per value of this key (a sweep key, `base`, or a summary column).
    #[arg(long, default_value = "base")]
    group: String,
    /// Keep only the runs where KEY has VALUE (repeatable), e.g. --where contact.bottom.mu=0.8;
    /// a VALUE ending in `*` keeps the values that start with the rest, e.g. --where run=steady-*.
    #[arg(long = "where", value_name = "KEY=VALUE")]
    filters: Vec<String>,
    /// Leave out the runs whose summary says they are not steady.
    #[arg(long)]
    steady_only: bool,
    /// Logarithmic y axis.
    #[arg(long)]
    log_y: bool,
    /// Dashed horizontal reference lines, LABEL=VALUE (repeatable), e.g. --hline "letter 6.5 %=8.00".
    #[arg(long = "hline", value_name = "LABEL=VALUE")]
    hlines: Vec<String>,
    /// Figure title (default: "Y against X").
    #[arg(long)]
    title: Option<String>,
    /// Label of the x axis (default: the --x key).
    #[arg(long)]
    x_label: Option<String>,
    /// Label of the y axis (default: the --y column).
    #[arg(long)]
    y_label: Option<String>,
    /// A reference curve LABEL=X:Y,X:Y,... drawn beside the sweep's series (repeatable), e.g.
    /// --series "letter=0.065:8.00,0.2:6.90,0.4:5.67".
    #[arg(long = "series", value_name = "LABEL=X:Y,...")]
    references: Vec<String>,
    /// Plot the seed groups (DIR/groups.json: means over seeds, error bars from their spread)
    /// instead of every run.
    #[arg(long)]
    seed_means: bool,
    /// Output PNG (default DIR/plot-Y-X.png, in the first folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Rename a legend label, FROM=>TO (repeatable; FROM the whole label as drawn without it),
    /// e.g. --rename "literal-table: particles=1000=>literal, N = 1000".
    #[arg(long = "rename", value_name = "FROM=>TO")]
    renames: Vec<String>,
    /// A lower panel of the series whose label contains PATTERN over the --series curve named
    /// REFERENCE at the same x, PATTERN=REFERENCE split at the first `=` (repeatable), e.g.
    /// --ratio "1000=letter, N = 1000".
    #[arg(long = "ratio", value_name = "PATTERN=REFERENCE")]
    ratios: Vec<String>,
}

/// `--shard i/n`, checked.
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').ok_or("--shard takes i/n, e.g. 0/4")?;
    let num = |x: &str| {
        x.trim()
            .parse::<usize>()
            .map_err(|_| format!("--shard {s}: `{x}` is not a whole number (give i/n, e.g. 0/4)"))
    };
    let (i, n): (usize, usize) = (num(i)?, num(n)?);
    if n == 0 || i >= n {
        return Err(format!("--shard {s}: need 0 <= i < n").into());
    }
    Ok((i, n))
}

pub fn run(c: SweepCmd) -> Result {
    match c {
        SweepCmd::List { file, seeds, set } => {
            for line in sweep::list(&file, seeds, &set.set)? {
                println!("{line}");
            }
            Ok(())
        }
        SweepCmd::Merge { dir } => {
            eprintln!("{}", sweep::merge(&dir)?);
            Ok(())
        }
        SweepCmd::Plot(a) => {
            let out = sweep::plot::plot(&SweepPlot {
                dirs: a.dirs,
                x: a.x,
                y: a.y,
                group: a.group,
                filters: a.filters,
                steady_only: a.steady_only,
                log_y: a.log_y,
                hlines: a.hlines,
                title: a.title,
                x_label: a.x_label,
                y_label: a.y_label,
                references: a.references,
                seed_means: a.seed_means,
                out: a.out,
                renames: a.renames,
                ratios: a.ratios,
            })?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        SweepCmd::Run(a) => {
            let shard = a.shard.as_deref().map(parse_shard).transpose()?;
            let run = SweepRun {
                file: a.file,
                out: a.out,
                jobs: a.jobs,
                shard,
                seeds: a.seeds,
                set: a.set.set,
            };
            sweep::run_sweep(&run, &Reporter::default())
        }
    }
}
