//! `granvdf langevin ...` and `granvdf bench langevin`: owned by the Langevin toolkit work (issue 4).

use crate::output::CliResult;
use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum LangevinCmd {
    /// Run an ensemble and write summary.json and histograms.
    Run,
}

#[derive(Args)]
pub struct BenchLangevinArgs {}

pub fn run(_c: LangevinCmd) -> CliResult {
    Err("not implemented yet".into())
}

pub fn bench(_a: BenchLangevinArgs) -> CliResult {
    Err("not implemented yet".into())
}
