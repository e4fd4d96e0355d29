//! `granvdf fp ...`: the velocity-space Fokker-Planck solver (steady state, relaxation, benchmark).

use clap::{Args, Subcommand};
use granvdf::jobs::fokker_planck::{
    solve_steady, write_relax, FrictionKind, GridKind, Problem, RelaxSettings, RuleKind, TimeKind,
};
use granvdf::output::{refuse_existing, replace_existing};
use granvdf::Result;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum FpCmd {
    /// Steady state of the velocity-space Fokker-Planck equation (summary.json, density.csv).
    Steady(SteadyArgs),
    /// Relaxation from an initial density (moments.csv, summary.json with the fitted decay rate).
    Relax(RelaxArgs),
    /// Timings: 1D line with 1e5 cells, 2D square with 512 x 512 cells (one JSON line).
    Bench(BenchArgs),
}

#[derive(Args, Clone)]
pub struct ProblemArgs {
    /// Dimension of velocity space (1 on the line, 2 on the square, 1-3 radial).
    #[arg(long, default_value_t = 2)]
    dim: usize,
    /// Friction gamma (g).
    #[arg(long, default_value_t = 1.0)]
    gamma: f64,
    /// Noise strength D.
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Intervals per axis.
    #[arg(long, default_value_t = 400)]
    cells: usize,
    /// Half-width / outer radius of the domain; default 40 D / gamma (cartesian: 30 D / gamma).
    #[arg(long)]
    extent: Option<f64>,
    /// Grid: line (d = 1), radial (isotropic, d = 1..3), cartesian (d = 2).
    #[arg(long, default_value = "radial", value_parser = crate::choice::<GridKind>(GridKind::NAMES))]
    grid: GridKind,
    /// Friction law.
    #[arg(long, default_value = "coulomb", value_parser = crate::choice::<FrictionKind>(FrictionKind::NAMES))]
    friction: FrictionKind,
    /// Smoothing speed eps of the smoothed friction gamma tanh(|u|/eps).
    #[arg(long, default_value_t = 0.1)]
    eps: f64,
    /// Edge drift rule.
    #[arg(long, default_value = "edge-mean", value_parser = crate::choice::<RuleKind>(RuleKind::NAMES))]
    rule: RuleKind,
    /// External acceleration (x, y) (Cartesian grid; line uses x).
    #[arg(long, num_args = 2, default_values_t = [0.0, 0.0])]
    external: Vec<f64>,
    /// Output folder.
    #[arg(long, default_value = "out/fp")]
    out: PathBuf,
    /// Replace the results already in the output folder (after the inputs are checked).
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct SteadyArgs {
    #[command(flatten)]
    p: ProblemArgs,
    /// Start the square's iterative solve from a flat density (no Gibbs guess).
    #[arg(long)]
    flat_start: bool,
    /// Do not print the summary (it is in DIR/summary.json).
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct RelaxArgs {
    #[command(flatten)]
    p: ProblemArgs,
    /// Final time.
    #[arg(long, default_value_t = 30.0)]
    until: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Time scheme.
    #[arg(long, default_value = "cn", value_parser = crate::choice::<TimeKind>(TimeKind::NAMES))]
    scheme: TimeKind,
    /// Centre (x, y) of the Gaussian initial density.
    #[arg(long, num_args = 2, default_values_t = [0.0, 0.0])]
    centre: Vec<f64>,
    /// Width of the Gaussian initial density.
    #[arg(long, default_value_t = 0.5)]
    width: f64,
    /// Record every this many steps.
    #[arg(long, default_value_t = 10)]
    every: usize,
}

#[derive(Args)]
pub struct BenchArgs {
    /// Repetitions (the best is reported).
    #[arg(long, default_value_t = 5)]
    repeat: usize,
}

pub fn run(c: FpCmd) -> Result {
    match c {
        FpCmd::Steady(a) => steady(a),
        FpCmd::Relax(a) => relax(a),
        FpCmd::Bench(a) => bench(a),
    }
}

impl ProblemArgs {
    /// The library problem of these flags.
    fn problem(&self) -> Problem {
        Problem {
            dim: self.dim,
            gamma: self.gamma,
            noise: self.noise,
            cells: self.cells,
            extent: self.extent,
            grid: self.grid,
            friction: self.friction,
            eps: self.eps,
            rule: self.rule,
            external: [self.external[0], self.external[1]],
        }
    }
}

impl RelaxArgs {
    /// The library settings of these flags.
    fn settings(&self) -> RelaxSettings {
        RelaxSettings {
            until: self.until,
            dt: self.dt,
            scheme: self.scheme,
            centre: [self.centre[0], self.centre[1]],
            width: self.width,
            every: self.every,
        }
    }
}

fn steady(a: SteadyArgs) -> Result {
    refuse_existing(&a.p.out, "summary.json", a.p.force)?;
    let (grid, model) = a.p.problem().build()?;
    let _held = replace_existing(&a.p.out, &["summary.json"], a.p.force)?;
    let (summary, _) = solve_steady(grid, &model, a.flat_start, &a.p.out)?;
    if !a.quiet {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    for w in summary.grid_advice.iter().flat_map(|g| &g.warnings) {
        eprintln!("granvdf: warning: {w}");
    }
    Ok(())
}

fn relax(a: RelaxArgs) -> Result {
    refuse_existing(&a.p.out, "summary.json", a.p.force)?;
    let (grid, model) = a.p.problem().build()?;
    a.settings().validate()?;
    let _held = replace_existing(&a.p.out, &["summary.json"], a.p.force)?;
    let summary = write_relax(grid, &model, &a.settings(), &a.p.out)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}

fn bench(a: BenchArgs) -> Result {
    println!(
        "{}",
        serde_json::to_string(&granvdf::jobs::fokker_planck::bench(a.repeat)?)?
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(subcommand)]
        c: FpCmd,
    }

    #[test]
    fn the_flags_default_to_the_library_settings() {
        let Ok(Wrap { c: FpCmd::Relax(a) }) = Wrap::try_parse_from(["x", "relax"]) else {
            panic!("relax")
        };
        assert_eq!(a.p.problem(), Problem::default());
        assert_eq!(a.settings(), RelaxSettings::default());
    }
}
