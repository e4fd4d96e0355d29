//! `granvdf dem ...`, `granvdf scene ...`, `granvdf bench dem`.

use crate::output::CliResult;
use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum DemCmd {
    /// Run a scene.
    Run,
}

#[derive(Subcommand)]
pub enum SceneCmd {
    /// Print a preset as TOML.
    Show,
}

#[derive(Args)]
pub struct BenchDemArgs {}

pub fn default_run() -> CliResult {
    Err("not implemented yet".into())
}
pub fn run(_c: DemCmd) -> CliResult {
    Err("not implemented yet".into())
}
pub fn scene(_c: SceneCmd) -> CliResult {
    Err("not implemented yet".into())
}
pub fn bench(_a: BenchDemArgs) -> CliResult {
    Err("not implemented yet".into())
}
