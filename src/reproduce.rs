//! `granvdf reproduce`: the letter's Table 1 and figures (see [`granvdf::study::reproduce`]); prints the
//! report.

use crate::progress::Reporter;
use clap::Args;
use granvdf::study::reproduce::{Reproduce, Size};
use granvdf::Result;
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct ReproduceArgs {
    /// Reduced sizes and lengths, a few minutes on 2 cores (the default).
    #[arg(long, conflicts_with_all = ["full", "smoke"])]
    quick: bool,
    /// The letter's sizes and lengths (N up to 10000, 75 cycles): the real reproduction.
    #[arg(long, conflicts_with = "smoke")]
    full: bool,
    /// A tiny end-to-end check of the pipeline (CI); its numbers mean nothing.
    #[arg(long)]
    smoke: bool,
    /// Folder for the runs and report.md (default out/reproduce-MODE).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder for the PNG figures (default figures/, or OUT/figures for --smoke).
    #[arg(long)]
    figures: Option<PathBuf>,
    /// Runs at once (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// With --full: leave out the study sweeps behind the figures at the letter's own sizes
    /// (Figs. 2 and 3 from living beds with seeds pooled, the correlation through free cooling,
    /// the undulation scan; about 4 hours on 2 cores when none has run, resumed where they
    /// stopped): the core reproduction alone, about 9 minutes.
    #[arg(long, requires = "full")]
    no_study: bool,
}

impl ReproduceArgs {
    /// What `cargo run --release` does: the quick reproduction with default folders.
    pub fn quick_default() -> Self {
        ReproduceArgs {
            quick: true,
            full: false,
            smoke: false,
            out: None,
            figures: None,
            jobs: None,
            no_study: false,
        }
    }
}

pub fn run(a: ReproduceArgs) -> Result {
    let size = if a.full {
        Size::Full
    } else if a.smoke {
        Size::Smoke
    } else {
        Size::Quick
    };
    let r = Reproduce {
        size,
        out: a.out,
        figures: a.figures,
        jobs: a.jobs,
        study: !a.no_study,
    };
    let report = granvdf::study::reproduce::run(&r, &Reporter::default())?;
    println!("{report}");
    Ok(())
}
