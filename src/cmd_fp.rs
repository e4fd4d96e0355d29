//! `granvdf fp ...`: owned by the Fokker-Planck work (issue 5).

use crate::output::CliResult;
use clap::Subcommand;

#[derive(Subcommand)]
pub enum FpCmd {
    /// Steady state of the velocity-space Fokker-Planck equation.
    Steady,
}

pub fn run(_c: FpCmd) -> CliResult {
    Err("not implemented yet".into())
}
