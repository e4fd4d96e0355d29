//! `granvdf`, the command line of the toolkit: parses arguments, calls the library (the crate
//! `granvdf`, which prints nothing) and prints. One module a command group.

mod calibrate;
mod compare;
mod dem;
mod fit;
mod fp;
mod infer;
mod interop;
mod langevin;
mod plot;
mod progress;
mod reproduce;
mod sweep;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{CommandFactory, Parser, Subcommand};
use std::path::PathBuf;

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
    Dem(dem::DemCmd),
    /// Scenes: print a preset as an editable TOML file.
    #[command(subcommand)]
    Scene(dem::SceneCmd),
    /// Benchmarks: steps per second and particle-steps per second.
    #[command(subcommand)]
    Bench(BenchCmd),
    /// The Coulomb-friction Langevin equation: ensembles and the speed-accuracy study.
    #[command(subcommand)]
    Langevin(langevin::LangevinCmd),
    /// The velocity-space Fokker-Planck equation: steady state and relaxation.
    #[command(subcommand)]
    Fp(fp::FpCmd),
    /// Sweeps: many DEM runs over option values, in parallel, resumable, shardable, merged.
    #[command(subcommand)]
    Sweep(sweep::SweepCmd),
    /// The Coulomb-Langevin models (Gaussian noise, Poisson kicks) at a run's measured
    /// coefficients against the run: T, K, K_moving, moving fraction, D, the VDFs.
    Compare(compare::CompareArgs),
    /// A fitted reading: Nelder-Mead over scene parameters against the letter's Table 1 rows.
    Calibrate(calibrate::CalibrateArgs),
    /// Reproduce the letter: Table 1, Figs. 2-4, the Langevin and Fokker-Planck checks, a report.
    Reproduce(reproduce::ReproduceArgs),
    /// Export a scene to another engine (LAMMPS data file and input deck).
    #[command(subcommand)]
    Export(interop::ExportCmd),
    /// Measurements (T, K, D, VDFs) on a dump: a LAMMPS run, or a granvdf run folder re-analysed.
    Analyze(interop::AnalyzeArgs),
    /// Quick-look figures of run folders (VDF, T and K per cycle, MSD) and their comparison.
    Plot(plot::PlotArgs),
    /// The model a bed obeys, read from its dump: Kramers-Moyal drift and noise by speed, at
    /// several lags and extrapolated to zero lag, against the Coulomb law.
    Infer(infer::InferArgs),
    /// Fits of D(T) from a table: D = a sqrt(T) + b, D = a T^b + c, gamma, Langevin comparison, fig4.png.
    Fit(fit::FitArgs),
    /// The finished run folders under DIR (default out/), up to three levels down: scene, N,
    /// cycles, T, K and the steady and life verdicts.
    Runs {
        /// The folder to look in.
        #[arg(default_value = "out")]
        dir: PathBuf,
    },
    /// Shell completions on stdout, e.g. `granvdf completions bash > ~/.local/share/bash-completion/completions/granvdf`.
    Completions {
        /// bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
    /// The man page (roff) on stdout, e.g. `granvdf man > granvdf.1 && man ./granvdf.1`.
    Man,
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Benchmark the DEM on the letter's bed.
    Dem(dem::BenchDemArgs),
    /// Benchmark the Langevin ensemble.
    Langevin(langevin::BenchLangevinArgs),
    /// Benchmark the Kramers-Moyal estimator of `granvdf infer` (increments per second).
    Infer(infer::BenchInferArgs),
    /// Time the DEM's update pass alone, in its body layout and as a structure of arrays, per
    /// bed size (what the pass's bytes cost on this machine).
    Traffic(dem::BenchTrafficArgs),
}

/// A flag that takes one of `names` (listed in `--help`), parsed into its library type.
fn choice<T>(names: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: std::fmt::Debug,
{
    PossibleValuesParser::new(names).map(|s| s.parse::<T>().expect("a listed name parses"))
}

fn execute(command: Option<Command>) -> granvdf::Result {
    match command {
        None => {
            eprintln!("granvdf: no command given; running `granvdf reproduce --quick` (`granvdf --help` lists the commands)");
            reproduce::run(reproduce::ReproduceArgs::quick_default())
        }
        Some(Command::Dem(c)) => dem::run(c),
        Some(Command::Export(c)) => interop::export(c),
        Some(Command::Analyze(a)) => interop::analyze(a),
        Some(Command::Plot(a)) => plot::run(a),
        Some(Command::Scene(c)) => dem::scene(c),
        Some(Command::Bench(BenchCmd::Dem(a))) => dem::bench(a),
        Some(Command::Bench(BenchCmd::Langevin(a))) => langevin::bench(a),
        Some(Command::Bench(BenchCmd::Infer(a))) => infer::bench(a),
        Some(Command::Bench(BenchCmd::Traffic(a))) => dem::bench_traffic(a),
        Some(Command::Langevin(c)) => langevin::run(c),
        Some(Command::Fp(c)) => fp::run(c),
        Some(Command::Fit(a)) => fit::run(a),
        Some(Command::Infer(a)) => infer::run(a),
        Some(Command::Sweep(c)) => sweep::run(c),
        Some(Command::Compare(a)) => compare::run(a),
        Some(Command::Runs { dir }) => runs(&dir),
        Some(Command::Completions { shell }) => {
            let mut text = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "granvdf", &mut text);
            emit(&text)
        }
        Some(Command::Man) => {
            let mut text = Vec::new();
            clap_mangen::Man::new(Cli::command()).render(&mut text)?;
            emit(&text)
        }
        Some(Command::Calibrate(a)) => calibrate::run(a),
        Some(Command::Reproduce(a)) => reproduce::run(a),
    }
}

/// The program: parses the command line, runs it, prints an error and exits 1 on failure.
/// Writes `bytes` to stdout; a reader that stops early (`| head`) is no error.
fn emit(bytes: &[u8]) -> granvdf::Result {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// `granvdf runs DIR`: one line per finished run folder.
fn runs(dir: &std::path::Path) -> granvdf::Result {
    use std::fmt::Write;
    let rows = granvdf::output::runs::list(dir)?;
    if rows.is_empty() {
        eprintln!("granvdf: no finished run folder under {}", dir.display());
        return Ok(());
    }
    let w = rows
        .iter()
        .map(|r| r.dir.display().to_string().len())
        .max()
        .unwrap_or(3)
        .max(3);
    let ws = rows.iter().map(|r| r.scene.len()).max().unwrap_or(5).max(5);
    let mut text = format!(
        "{:w$}  {:ws$}  {:>6}  {:>6}  {:>9}  {:>16}  {:12}  life\n",
        "run", "scene", "N", "cycles", "T", "K", "steady"
    );
    for r in rows {
        let _ = writeln!(
            text,
            "{:w$}  {:ws$}  {:>6}  {:>6.1}  {:>9.4}  {:>16}  {:12}  {}",
            r.dir.display(),
            r.scene,
            r.particles,
            r.cycles,
            r.temperature,
            format!("{:.3} ± {:.3}", r.flatness, r.flatness_err),
            r.steady,
            r.life
        );
    }
    emit(text.as_bytes())
}

/// A count flag (`--particles`): a whole number >= 1, said so when it is not.
pub fn count(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i128>() {
        Ok(n) if n >= 1 && n <= usize::MAX as i128 => Ok(n as usize),
        Ok(n) => Err(format!("{n} is out of range: must be a whole number >= 1")),
        Err(_) => Err(format!(
            "`{s}` is not a whole number: must be a whole number >= 1"
        )),
    }
}

fn main() {
    // Rust ignores SIGPIPE, so `granvdf scene show ... | head` would panic in println! once head
    // has gone; the default action ends the program quietly instead, as any Unix tool.
    #[cfg(unix)]
    // SAFETY: set before any thread starts; SIG_DFL is a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    granvdf::output::provenance::set_command(std::env::args().collect());
    let cli = Cli::parse();
    if let Err(e) = execute(cli.command) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
