//! `granvdf`: the command line of the toolkit (DEM runs, Langevin ensembles, Fokker-Planck, fits, figures).

use clap::{Parser, Subcommand};

mod cmd_dem;
mod cmd_fit;
mod cmd_fp;
mod cmd_langevin;
mod cmd_sweep;
mod csvio;
mod figures;
mod fit;
mod lammps;
mod output;
mod plot;
mod reproduce;
mod sweep_plot;

/// granvdf: non-Gaussian velocity distributions of a vibrated granular bed, and the
/// Coulomb-friction Langevin model that explains them.
#[derive(Parser)]
#[command(name = "granvdf", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// DEM simulations of a scene (file or preset).
    #[command(subcommand)]
    Dem(cmd_dem::DemCmd),
    /// Scenes: print a preset as an editable TOML file.
    #[command(subcommand)]
    Scene(cmd_dem::SceneCmd),
    /// Benchmarks: steps per second and particle-steps per second.
    #[command(subcommand)]
    Bench(BenchCmd),
    /// The Coulomb-friction Langevin equation: ensembles and the speed-accuracy study.
    #[command(subcommand)]
    Langevin(cmd_langevin::LangevinCmd),
    /// The velocity-space Fokker-Planck equation: steady state and relaxation.
    #[command(subcommand)]
    Fp(cmd_fp::FpCmd),
    /// Sweeps: many DEM runs over option values, in parallel, resumable, shardable, merged.
    #[command(subcommand)]
    Sweep(cmd_sweep::SweepCmd),
    /// Reproduce the letter: Table 1, Figs. 2-4, the Langevin and Fokker-Planck checks, a report.
    Reproduce(reproduce::ReproduceArgs),
    /// Export a scene to another engine (LAMMPS data file and input deck).
    #[command(subcommand)]
    Export(lammps::ExportCmd),
    /// Measurements (T, K, D, VDFs) on a trajectory from another engine (a LAMMPS dump).
    Analyze(lammps::AnalyzeArgs),
    /// Fits of D(T) from a table: D = a sqrt(T) + b, D = a T^b + c, gamma, Langevin comparison, fig4.png.
    Fit(cmd_fit::FitArgs),
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Benchmark the DEM on the letter's bed.
    Dem(cmd_dem::BenchDemArgs),
    /// Benchmark the Langevin ensemble.
    Langevin(cmd_langevin::BenchLangevinArgs),
}

/// Runs one command line (without the program name) in this process: how `reproduce` calls the
/// other commands, so that each job has one implementation.
pub fn dispatch(args: &[&str]) -> output::CliResult {
    let cli = Cli::try_parse_from(std::iter::once("granvdf").chain(args.iter().copied()))?;
    execute(cli.command)
}

fn execute(command: Option<Command>) -> output::CliResult {
    match command {
        None => {
            eprintln!("granvdf: no command given; running `granvdf reproduce --quick` (`granvdf --help` lists the commands)");
            reproduce::run(reproduce::ReproduceArgs::quick_default())
        }
        Some(Command::Dem(c)) => cmd_dem::run(c),
        Some(Command::Export(c)) => lammps::export(c),
        Some(Command::Analyze(a)) => lammps::analyze(a),
        Some(Command::Scene(c)) => cmd_dem::scene(c),
        Some(Command::Bench(BenchCmd::Dem(a))) => cmd_dem::bench(a),
        Some(Command::Bench(BenchCmd::Langevin(a))) => cmd_langevin::bench(a),
        Some(Command::Langevin(c)) => cmd_langevin::run(c),
        Some(Command::Fp(c)) => cmd_fp::run(c),
        Some(Command::Fit(a)) => cmd_fit::run(a),
        Some(Command::Sweep(c)) => cmd_sweep::run(c),
        Some(Command::Reproduce(a)) => reproduce::run(a),
    }
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = execute(cli.command) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
