//! `granvdf langevin run|study` and `granvdf bench langevin`: Coulomb-friction Langevin ensembles,
//! the scheme speed-accuracy study, and the particle-steps benchmark.

use crate::progress::progress_bar;
use clap::{Args, Subcommand};
use granvdf::jobs::ensemble::{run_ensemble, EnsembleSettings, Interacting, InteractingSummary};
use granvdf::jobs::scheme_study::{self, StudySettings};
use granvdf::output::{refuse_existing, replace_existing};
use granvdf::Result;
use granvdf_langevin::cells::{Boundary, BoxGeom};
use granvdf_langevin::ensemble::EnsembleConfig;
use granvdf_langevin::interact::InteractConfig;
use granvdf_langevin::kicks::{KickSize, Kicks};
use granvdf_langevin::normal::NoiseLaw;
use granvdf_langevin::scheme::SchemeKind;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum LangevinCmd {
    /// Run an ensemble and write summary.json and histograms.
    Run(RunArgs),
    /// For each scheme and dt: bias of <u_x^2> and flatness, wall time to a target error (CSV + PNG).
    Study(StudyArgs),
}

/// Physical and numerical parameters shared by `run` and `bench`.
#[derive(Args, Clone)]
pub struct ModelArgs {
    /// Dimension d (1, 2 or 3).
    #[arg(long, default_value_t = 2)]
    dim: usize,
    /// Coulomb friction gamma, [u]/[t].
    #[arg(long, default_value_t = 1.0)]
    gamma: f64,
    /// Noise strength D (<eta eta> = 2 D delta), [u]^2/[t].
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Time step, [t].
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Scheme: em, exact or strang (the recommended one: exact friction on both sides of the
    /// noise, ten times less bias; see the crate docs).
    #[arg(long, default_value = "strang")]
    scheme: SchemeKind,
    /// Noise law: gaussian (default), three-point (weak-order option, faster), or kicks
    /// (Coulomb friction driven by Poisson kicks, with --kick-rate and --kick-size, in place of
    /// the Gaussian noise, or beside it with --kick-noise; exact kick times, --scheme and --noise
    /// are then not used).
    #[arg(long, default_value = "gaussian", value_parser = parse_law)]
    noise_law: LawArg,
    /// Kicks per unit time per trajectory, lambda [1/t] (with --noise-law kicks).
    #[arg(long)]
    kick_rate: Option<f64>,
    /// Kick sizes |J| [u]: exp:MEAN, fixed:SIZE, or a file of sizes (one per line, or the first
    /// column of a CSV with a header), e.g. the DEM's own velocity jumps (with --noise-law kicks).
    #[arg(long)]
    kick_size: Option<String>,
    /// Gaussian noise D on top of the kicks, [u]^2/[t] (with --noise-law kicks; default 0, the
    /// kicks alone). Between kicks each piece of a step is then a Strang step.
    #[arg(long)]
    kick_noise: Option<f64>,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Moments and histograms every this many steps.
    #[arg(long, default_value_t = 1)]
    sample_every: usize,
    /// Histograms every this many steps.
    #[arg(long, default_value_t = 10)]
    hist_every: usize,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct RunArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Number of independent trajectories.
    #[arg(long, default_value_t = 10_000, value_parser = crate::count)]
    particles: usize,
    /// Measured steps per trajectory.
    #[arg(long, default_value_t = 10_000)]
    steps: usize,
    /// Steps before measuring (the start is drawn from P_st, so little is needed).
    #[arg(long, default_value_t = 1_000)]
    burn_in: usize,
    /// Longest lag of the VACF and MSD, in relaxation times D/gamma^2.
    #[arg(long, default_value_t = 40.0)]
    corr_time: f64,
    /// Number of VACF/MSD lags.
    #[arg(long, default_value_t = 80)]
    corr_lags: usize,
    /// Histogram bins.
    #[arg(long, default_value_t = 200)]
    hist_bins: usize,
    /// Histogram range, in units of D/gamma (default 12).
    #[arg(long, default_value_t = 12.0)]
    hist_range: f64,
    /// Store the paths of this many trajectories (paths.csv).
    #[arg(long, default_value_t = 0)]
    paths: usize,
    /// Steps between stored path points.
    #[arg(long, default_value_t = 10)]
    path_every: usize,
    /// Worker threads (default: every core); the results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder.
    #[arg(long, default_value = "out/lv")]
    out: PathBuf,
    /// Replace the results already in the output folder (after the inputs are checked).
    #[arg(long)]
    force: bool,
    /// Error bars from this many blocks in time (1: from chunks of trajectories; interacting
    /// runs need >= 2, default 64 there; a blocking analysis merges them until they are
    /// independent, and warns when they never are).
    #[arg(long)]
    time_blocks: Option<usize>,
    /// Soft-sphere diameter sigma: makes the particles interact (harmonic soft spheres in one box).
    #[arg(long)]
    pair_sigma: Option<f64>,
    /// Soft-sphere strength eps (energy eps/2 at full overlap), with --pair-sigma.
    #[arg(long, default_value_t = 1.0)]
    pair_eps: f64,
    /// Side L of the box [0, L]^d of an interacting run.
    #[arg(long = "box", default_value_t = 32.0)]
    box_length: f64,
    /// Boundary of the box: periodic, reflecting, or soft (harmonic walls of range sigma/2, strength --pair-eps).
    #[arg(long, default_value = "periodic")]
    boundary: String,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct StudyArgs {
    /// Dimension d (1, 2 or 3).
    #[arg(long, default_value_t = 2)]
    dim: usize,
    /// Coulomb friction gamma.
    #[arg(long, default_value_t = 1.0)]
    gamma: f64,
    /// Noise strength D.
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Steps, comma separated, in relaxation times D/gamma^2.
    #[arg(long, default_value = "0.8,0.4,0.2,0.1,0.05,0.025")]
    dts: String,
    /// Schemes, comma separated.
    #[arg(long, default_value = "em,exact,strang")]
    schemes: String,
    /// Trajectories per point.
    #[arg(long, default_value_t = 8192, value_parser = crate::count)]
    particles: usize,
    /// Measured time per trajectory, in relaxation times.
    #[arg(long, default_value_t = 400.0)]
    duration: f64,
    /// Target relative error of <u_x^2> for the time-to-error column.
    #[arg(long, default_value_t = 0.01)]
    target: f64,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long, default_value = "out/lv-study")]
    out: PathBuf,
    /// Replace the results already in the output folder (after the inputs are checked).
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct BenchLangevinArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Number of independent trajectories.
    #[arg(long, default_value_t = 1_000_000, value_parser = crate::count)]
    particles: usize,
    /// Steps per trajectory.
    #[arg(long, default_value_t = 200)]
    steps: usize,
    /// Worker threads (default: every core); the results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

pub fn run(c: LangevinCmd) -> Result {
    match c {
        LangevinCmd::Run(a) => run_cmd(a),
        LangevinCmd::Study(a) => study_cmd(a),
    }
}

/// The --noise-law flag: a law of the Gaussian-noise increments, or kicks in their place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LawArg {
    Noise(NoiseLaw),
    Kicks,
}

fn parse_law(s: &str) -> std::result::Result<LawArg, String> {
    if s == "kicks" {
        return Ok(LawArg::Kicks);
    }
    s.parse::<NoiseLaw>()
        .map(LawArg::Noise)
        .map_err(|e| format!("{e}, or kicks"))
}

/// The kicks of the model flags (None unless --noise-law kicks).
fn kicks_of(m: &ModelArgs) -> Result<Option<Kicks>> {
    if m.noise_law != LawArg::Kicks {
        if m.kick_rate.is_some() || m.kick_size.is_some() || m.kick_noise.is_some() {
            return Err("--kick-rate, --kick-size and --kick-noise need --noise-law kicks".into());
        }
        return Ok(None);
    }
    let rate = m
        .kick_rate
        .ok_or("--noise-law kicks needs --kick-rate (kicks per unit time, > 0)")?;
    let size = m
        .kick_size
        .as_deref()
        .ok_or("--noise-law kicks needs --kick-size (exp:MEAN, fixed:SIZE or a file of sizes)")?;
    let size = if size.starts_with("exp:") || size.starts_with("fixed:") {
        size.parse::<KickSize>()?
    } else {
        let text = std::fs::read_to_string(size).map_err(|e| format!("--kick-size {size}: {e}"))?;
        let mut v = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let cell = line.split(',').next().unwrap_or("").trim();
            if cell.is_empty() || cell.starts_with('#') {
                continue;
            }
            match cell.parse::<f64>() {
                Ok(x) => v.push(x),
                Err(_) if v.is_empty() => {} // a header
                Err(_) => {
                    return Err(format!(
                        "--kick-size {size}: line {}: `{cell}` is not a number",
                        n + 1
                    )
                    .into())
                }
            }
        }
        KickSize::Empirical(v)
    };
    let k = Kicks { rate, size };
    k.validate()?;
    Ok(Some(k))
}

impl RunArgs {
    /// The library settings of the model flags, the rest at their defaults.
    fn model_settings(m: &ModelArgs) -> Result<EnsembleSettings> {
        let kicks = kicks_of(m)?;
        Ok(EnsembleSettings {
            dim: m.dim,
            gamma: m.gamma,
            noise: if kicks.is_some() {
                m.kick_noise.unwrap_or(0.0)
            } else {
                m.noise
            },
            dt: m.dt,
            scheme: m.scheme,
            noise_law: match m.noise_law {
                LawArg::Noise(l) => l,
                LawArg::Kicks => NoiseLaw::Gaussian,
            },
            kicks,
            seed: m.seed,
            sample_every: m.sample_every,
            hist_every: m.hist_every,
            ..EnsembleSettings::default()
        })
    }

    /// The library settings of these flags.
    fn settings(&self) -> Result<EnsembleSettings> {
        Ok(EnsembleSettings {
            particles: self.particles,
            steps: self.steps,
            burn_in: self.burn_in,
            corr_time: self.corr_time,
            corr_lags: self.corr_lags,
            hist_bins: self.hist_bins,
            hist_range: self.hist_range,
            paths: self.paths,
            path_every: self.path_every,
            time_blocks: self.time_blocks,
            threads: self.threads.unwrap_or(0),
            ..Self::model_settings(&self.model)?
        })
    }
}

fn run_cmd(a: RunArgs) -> Result {
    refuse_existing(&a.out, "summary.json", a.force)?;
    let settings = a.settings()?;
    let base = settings.config(a.pair_sigma.is_some());
    let interacting = a
        .pair_sigma
        .map(|sigma| interact_config(&a, &base, sigma))
        .transpose()?;
    let mut job = settings.job(interacting, a.out.clone());
    // every input is checked before the output folder is made
    job.validate()?;
    let _held = replace_existing(&a.out, &["summary.json"], a.force)?;
    let pb = progress_bar(job.cfg.particle_steps(), "particle-steps");
    let (s, _) = run_ensemble(job, &|n| pb.inc(n))?;
    pb.finish_and_clear();
    if let Some(x) = s.dt_relax {
        let bias = s.expected_var_bias.map_or_else(
            || "no measured bias there (the table is for d = 2, dt <= 0.8)".to_string(),
            |b| format!("{}'s expected bias of <u_x^2> there {:+.2e}", s.scheme, b),
        );
        eprintln!("granvdf: dt = {x:.3e} relaxation times D/gamma^2; {bias}");
    }
    for w in &s.warnings {
        eprintln!("granvdf: warning: {w}");
    }
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

/// The box of an interacting run from the flags (the ensemble settings are filled in later).
fn interact_config(a: &RunArgs, cfg: &EnsembleConfig, sigma: f64) -> Result<Interacting> {
    let boundary = match a.boundary.as_str() {
        "periodic" => Boundary::Periodic,
        "reflecting" => Boundary::Reflecting,
        "soft" => Boundary::Soft {
            eps: a.pair_eps,
            range: 0.5 * sigma,
        },
        other => {
            return Err(
                format!("unknown boundary '{other}': use periodic, reflecting or soft").into(),
            )
        }
    };
    let config = InteractConfig {
        base: cfg.clone(),
        geom: BoxGeom {
            length: a.box_length,
            boundary,
        },
        ..Default::default()
    };
    let summary = InteractingSummary {
        pair_eps: a.pair_eps,
        pair_sigma: sigma,
        box_length: a.box_length,
        boundary: a.boundary.clone(),
    };
    Ok(Interacting {
        config,
        pair_sigma: sigma,
        pair_eps: a.pair_eps,
        summary,
    })
}

impl StudyArgs {
    /// The library settings of these flags (the lists parsed, each bad item named).
    fn settings(&self) -> Result<StudySettings> {
        let dts = self
            .dts
            .split(',')
            .map(|s| {
                s.trim().parse::<f64>().map_err(|_| {
                    format!(
                        "--dts: `{}` is not a number (give dt/tau values separated by commas)",
                        s.trim()
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let schemes = self
            .schemes
            .split(',')
            .map(|s| s.trim().parse::<SchemeKind>())
            .collect::<Result<Vec<_>, _>>()?;
        Ok(StudySettings {
            dim: self.dim,
            gamma: self.gamma,
            noise: self.noise,
            dts,
            schemes,
            particles: self.particles,
            duration: self.duration,
            target: self.target,
            seed: self.seed,
        })
    }
}

fn study_cmd(a: StudyArgs) -> Result {
    refuse_existing(&a.out, "study.json", a.force)?;
    let settings = a.settings()?;
    // every input is checked before the output folder is made
    settings.config()?;
    let _held = replace_existing(&a.out, &["study.json"], a.force)?;
    let points = settings.dts.len() * settings.schemes.len();
    let pb = progress_bar(points as u64, "points");
    let rep = scheme_study::write(&settings, &a.out, &|_, _| pb.inc(1))?;
    pb.finish_and_clear();
    match &rep.recommended {
        Some(r) => eprintln!(
            "granvdf: cheapest to {:.2} % on <u_x^2>: {} at dt = {} tau ({} [t]), {:.3} s of this machine",
            100.0 * rep.target,
            r.scheme,
            r.dt_over_tau,
            r.dt,
            r.time_to_target_s
        ),
        None => eprintln!(
            "granvdf: no step reaches {:.2} % on <u_x^2>: every bias is above it; try smaller --dts",
            100.0 * rep.target
        ),
    }
    eprintln!(
        "wrote {}/{{study.csv, study.json, study.png}}",
        a.out.display()
    );
    Ok(())
}

pub fn bench(a: BenchLangevinArgs) -> Result {
    let settings = EnsembleSettings {
        particles: a.particles,
        steps: a.steps,
        threads: a.threads.unwrap_or(0),
        ..RunArgs::model_settings(&a.model)?
    };
    println!(
        "{}",
        serde_json::to_string(&granvdf::jobs::ensemble::bench(&settings)?)?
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
        c: LangevinCmd,
    }

    #[test]
    fn the_run_flags_default_to_the_library_settings() {
        let Wrap {
            c: LangevinCmd::Run(a),
        } = Wrap::try_parse_from(["x", "run"]).unwrap()
        else {
            panic!("run")
        };
        assert_eq!(a.settings().unwrap(), EnsembleSettings::default());
        let Ok(Wrap {
            c: LangevinCmd::Study(a),
        }) = Wrap::try_parse_from(["x", "study"])
        else {
            panic!("study")
        };
        assert_eq!(a.settings().unwrap(), StudySettings::default());
    }
}
