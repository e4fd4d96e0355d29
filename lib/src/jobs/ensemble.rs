//! Coulomb-friction Langevin ensembles as library calls: run an ensemble (free or interacting)
//! described by an [`EnsembleJob`], write its histograms, correlations and figure, and get a typed
//! [`LangevinSummary`] back (also written to summary.json).
//!
//! ```
//! use granvdf::jobs::ensemble::EnsembleSettings;
//! // settings are checked before anything runs: the error names the field and its range
//! let bad = EnsembleSettings { dt: -0.01, ..Default::default() };
//! let e = bad.job(None, "out/never".into()).validate().unwrap_err().to_string();
//! assert!(e.contains("dt"), "{e}");
//! ```

use crate::output::{claim_dir, write_atomic};
use crate::plot::figures::fig_density_vs_exact;
use crate::Result;
use granvdf_langevin::ensemble::{run_free, EnsembleConfig, Init, Outcome};
use granvdf_langevin::exact::{self, Stationary};
use granvdf_langevin::interact::{run_soft, InteractConfig};
use granvdf_langevin::kicks::{KickSize, Kicks, Laplace1d};
use granvdf_langevin::normal::NoiseLaw;
use granvdf_langevin::observe::ObserveConfig;
use granvdf_langevin::scheme::SchemeKind;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// One speed moment <|u|^n>, measured and exact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeedMoment {
    pub n: usize,
    pub measured: f64,
    pub err: f64,
    pub exact: Option<f64>,
}

/// The interacting box of a run, as its summary records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InteractingSummary {
    pub pair_eps: f64,
    pub pair_sigma: f64,
    #[serde(rename = "box")]
    pub box_length: f64,
    pub boundary: String,
}

/// What `granvdf langevin run` writes to summary.json: the settings, the measured moments with
/// their jackknife errors beside the exact values (None where no closed form holds), the cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LangevinSummary {
    pub dim: usize,
    pub gamma: f64,
    pub noise: f64,
    pub dt: f64,
    pub scheme: String,
    pub noise_law: String,
    pub particles: usize,
    pub steps: usize,
    pub burn_in: usize,
    pub seed: u64,
    pub sample_every: usize,
    pub hist_every: usize,
    pub var_component: f64,
    pub var_component_err: f64,
    pub var_component_exact: Option<f64>,
    pub flatness: f64,
    pub flatness_err: f64,
    pub flatness_exact: Option<f64>,
    pub speed_moments: Vec<SpeedMoment>,
    pub zero_fraction: f64,
    pub mean_component: f64,
    pub mean_component_err: f64,
    pub diffusion_x: f64,
    pub diffusion_x_err: f64,
    pub diffusion_x_exact: Option<f64>,
    pub diffusion_x_green_kubo: f64,
    pub diffusion_x_green_kubo_err: f64,
    pub temperature_over_mass_exact: Option<f64>,
    pub particle_steps: u64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    pub threads: usize,
    pub cores: usize,
    pub steps_per_second: f64,
    /// How the errors were estimated.
    pub errors: String,
    pub interacting: Option<InteractingSummary>,
    /// The kicks of a kicked ensemble, with their exact results.
    pub kicks: Option<KickedSummary>,
    /// Component samples below -range and above +range (not in hist_component.csv, whose
    /// densities are per all samples).
    pub hist_component_outside: [u64; 2],
    /// Speed samples beyond the range (not in hist_speed.csv).
    pub hist_speed_outside: u64,
    /// The step in relaxation times, dt gamma^2 / D, and the scheme's expected relative bias of
    /// <u_x^2> there (from the table measured in d = 2; null elsewhere or beyond it).
    #[serde(default)]
    pub dt_relax: Option<f64>,
    #[serde(default)]
    pub expected_var_bias: Option<f64>,
    /// Where the run cannot give what its exact column promises, one sentence each.
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// A kicked ensemble (Coulomb friction and Poisson kicks, [`granvdf_langevin::kicks`]): the
/// rate and size law, and the exact results that hold: <|u|> in any d, <|u|^3> from the measured
/// <u^2>, and in d = 1 with exponential sizes the atom, <u_x^2> and the flatness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KickedSummary {
    /// lambda, kicks per unit time per trajectory.
    pub rate: f64,
    /// The size law (exp:MEAN, fixed:SIZE, or empirical:N for N sizes).
    pub size: String,
    pub mean_size: f64,
    /// The Gaussian-noise strength many small kicks tend to, lambda <J^2> / (2 d).
    pub noise_limit: f64,
    pub mean_speed_exact: f64,
    pub speed_cubed_exact: f64,
    /// The weight of the atom at u = 0 where it is known (d = 1, exponential sizes).
    pub zero_fraction_exact: Option<f64>,
}

/// An interacting ensemble: the box and pair law, and how the summary names them.
pub struct Interacting {
    pub config: InteractConfig,
    pub pair_sigma: f64,
    pub pair_eps: f64,
    pub summary: InteractingSummary,
}

/// An ensemble to run: the ensemble settings, the scheme, an optional interacting box, the
/// worker threads and the output folder.
pub struct EnsembleJob {
    pub cfg: EnsembleConfig,
    pub scheme: SchemeKind,
    pub interacting: Option<Interacting>,
    pub threads: usize,
    pub out: PathBuf,
}

impl EnsembleJob {
    /// Checks every setting (the output folder is not touched).
    pub fn validate(&mut self) -> Result {
        self.cfg.validate()?;
        if self.cfg.steps == 0 {
            return Err(
                "--steps = 0 is out of range: must be >= 1 (steps measured after the burn-in)"
                    .into(),
            );
        }
        if let Some(i) = self.interacting.as_mut() {
            i.config.base = self.cfg.clone();
            i.config
                .validate(i.pair_sigma)
                .map_err(|e| format!("{e} (--pair-sigma, --box, --boundary)"))?;
        }
        Ok(())
    }
}

/// The settings of `granvdf langevin run` (one field a flag), with the command's defaults: what a
/// script gives to run the ensemble the command would run.
#[derive(Clone, Debug, PartialEq)]
pub struct EnsembleSettings {
    pub dim: usize,
    /// Friction gamma and noise strength D.
    pub gamma: f64,
    pub noise: f64,
    pub dt: f64,
    pub scheme: SchemeKind,
    pub noise_law: NoiseLaw,
    pub seed: u64,
    /// Moments every this many steps, histograms every `hist_every`.
    pub sample_every: usize,
    pub hist_every: usize,
    pub particles: usize,
    pub steps: usize,
    pub burn_in: usize,
    /// Longest VACF/MSD lag in relaxation times D/gamma^2, and the number of lags.
    pub corr_time: f64,
    pub corr_lags: usize,
    /// Histogram bins and range (in D/gamma).
    pub hist_bins: usize,
    pub hist_range: f64,
    /// Stored paths and their spacing in steps.
    pub paths: usize,
    pub path_every: usize,
    /// Blocks in time for the errors (None: 1, or 64 for an interacting run), merged by a
    /// blocking analysis until they are independent.
    pub time_blocks: Option<usize>,
    /// Worker threads (0: every core).
    pub threads: usize,
    /// Keep every trajectory's final velocity in the outcome (for scripts; not written).
    pub keep_final: bool,
    /// Poisson kicks (Coulomb friction driven by them); `noise` is then the Gaussian noise on top
    /// (0: kicks alone).
    pub kicks: Option<Kicks>,
}

impl Default for EnsembleSettings {
    fn default() -> Self {
        EnsembleSettings {
            dim: 2,
            gamma: 1.0,
            noise: 1.0,
            dt: 0.01,
            scheme: SchemeKind::Strang,
            noise_law: NoiseLaw::Gaussian,
            seed: 1,
            sample_every: 1,
            hist_every: 10,
            particles: 10_000,
            steps: 10_000,
            burn_in: 1_000,
            corr_time: 40.0,
            corr_lags: 80,
            hist_bins: 200,
            hist_range: 12.0,
            paths: 0,
            path_every: 10,
            time_blocks: None,
            threads: 0,
            keep_final: false,
            kicks: None,
        }
    }
}

impl EnsembleSettings {
    /// The ensemble configuration these settings give (histogram range and correlation spacing
    /// in the model's own units).
    pub fn config(&self, interacting: bool) -> EnsembleConfig {
        // kicks scale like the Gaussian noise they tend to, D = lambda <J^2> / (2 d), added to
        // the Gaussian noise on top of them
        let noise = self.noise + self.kicks.as_ref().map_or(0.0, |k| k.noise_limit(self.dim));
        let (scale, tau) = if self.gamma > 0.0 && noise > 0.0 {
            (noise / self.gamma, noise / (self.gamma * self.gamma))
        } else {
            (1.0, 1.0)
        };
        EnsembleConfig {
            dim: self.dim,
            gamma: self.gamma,
            noise: self.noise,
            dt: self.dt,
            particles: self.particles,
            steps: self.steps,
            burn_in: self.burn_in,
            seed: self.seed,
            noise_law: self.noise_law,
            kicks: self.kicks.clone(),
            init: if self.gamma > 0.0 && self.noise > 0.0 {
                Init::Stationary
            } else {
                Init::Fixed([0.0; 3])
            },
            observe: ObserveConfig {
                sample_every: self.sample_every,
                hist_every: self.hist_every,
                hist_bins: self.hist_bins,
                hist_range: self.hist_range * scale,
                corr_lags: self.corr_lags,
                corr_every: ((self.corr_time * tau) / (self.corr_lags.max(1) as f64 * self.dt))
                    .round()
                    .max(1.0) as usize,
                paths: self.paths,
                path_every: self.path_every,
                keep_final: self.keep_final,
            },
            time_blocks: self.time_blocks.unwrap_or(if interacting { 64 } else { 1 }),
        }
    }

    /// The job of these settings, writing into `out`.
    pub fn job(&self, interacting: Option<Interacting>, out: PathBuf) -> EnsembleJob {
        EnsembleJob {
            cfg: self.config(interacting.is_some()),
            scheme: self.scheme,
            interacting,
            threads: if self.threads == 0 {
                crate::jobs::dem::cores()
            } else {
                self.threads
            },
            out,
        }
    }
}

/// Runs the ensemble and writes its outputs; `progress` is told the particle-steps done.
/// Returns the summary and the component histogram that hist_component.csv holds.
pub fn run_ensemble(
    mut job: EnsembleJob,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(LangevinSummary, Histogram)> {
    job.validate()?;
    let _lock = claim_dir(&job.out)?;
    let (summary, out) = simulate(&mut job, progress)?;
    let component = write_outputs(&job, &out, &summary)?;
    Ok((summary, component))
}

/// Runs the ensemble of `job` and returns its summary and the raw outcome (histograms,
/// correlations, paths); nothing is written (`job.out` is not used).
pub fn simulate(
    job: &mut EnsembleJob,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(LangevinSummary, Outcome)> {
    job.validate()?;
    let (_, pool) = crate::jobs::dem::thread_pool(Some(job.threads))?;
    let t0 = Instant::now();
    let out = match &job.interacting {
        Some(i) => {
            pool.install(|| run_soft(&i.config, job.scheme, i.pair_eps, i.pair_sigma, progress))?
        }
        None => pool.install(|| run_free(&job.cfg, job.scheme, progress))?,
    };
    let wall = t0.elapsed().as_secs_f64();
    Ok((summary_of(job, &out, wall), out))
}

/// The closed forms of the job's model, for free particles only.
fn stationary(job: &EnsembleJob) -> Option<Stationary> {
    let cfg = &job.cfg;
    Stationary::new(cfg.dim, cfg.gamma, cfg.noise)
        .ok()
        .filter(|_| job.interacting.is_none() && cfg.kicks.is_none())
}

/// The exact law of 1D Laplace kicks, where the kicks are those.
fn laplace_1d(cfg: &EnsembleConfig) -> Option<Laplace1d> {
    match &cfg.kicks {
        Some(Kicks {
            rate,
            size: KickSize::Exponential { mean },
        }) if cfg.dim == 1 && cfg.gamma > 0.0 && cfg.noise == 0.0 => {
            Some(Laplace1d::new(cfg.gamma, *rate, *mean))
        }
        _ => None,
    }
}

fn kicked_summary(cfg: &EnsembleConfig, out: &Outcome) -> Option<KickedSummary> {
    let k = cfg.kicks.as_ref()?;
    let u2 = out.speed_moment(2).value;
    Some(KickedSummary {
        rate: k.rate,
        size: match &k.size {
            KickSize::Exponential { mean } => format!("exp:{mean}"),
            KickSize::Fixed { size } => format!("fixed:{size}"),
            KickSize::Empirical(v) => format!("empirical:{}", v.len()),
        },
        mean_size: k.size.moment(1),
        noise_limit: k.noise_limit(cfg.dim),
        mean_speed_exact: k.mean_speed(cfg.gamma, cfg.dim, cfg.noise),
        speed_cubed_exact: k.speed_cubed(cfg.gamma, cfg.dim, cfg.noise, u2),
        zero_fraction_exact: laplace_1d(cfg).map(|l| l.p0),
    })
}

/// <|u|^n> for n = 1 to 4 with its error and, where known, the exact value (the stationary law
/// of free particles, or the kicked model's closed forms).
fn speed_moments(cfg: &EnsembleConfig, out: &Outcome, st: Option<&Stationary>) -> Vec<SpeedMoment> {
    let ex = |f: &dyn Fn(&Stationary) -> f64| st.map(f);
    (1..=4)
        .map(|n| {
            let e = out.speed_moment(n);
            let kicked = cfg.kicks.as_ref().and_then(|k| match n {
                1 => Some(k.mean_speed(cfg.gamma, cfg.dim, cfg.noise)),
                2 | 4 => laplace_1d(cfg).map(|l| l.moment(n as i32)),
                _ => None,
            });
            SpeedMoment {
                n,
                measured: e.value,
                err: e.se,
                exact: ex(&|s| s.speed_moment(n as u32)).or(kicked),
            }
        })
        .collect()
}

/// The step's report (its size in relaxation times and the scheme's expected bias, free
/// particles only) with the warnings of the run: error bars from time blocks that are not
/// independent (`tau` the integrated correlation time of u_x) and a law that sits at rest.
fn step_report(job: &EnsembleJob, out: &Outcome, tau: f64) -> granvdf_langevin::step::StepReport {
    let cfg = &job.cfg;
    let free_particles = job.interacting.is_none();
    let mut step = if free_particles && cfg.kicks.is_none() {
        granvdf_langevin::step::step_report(cfg.dim, job.scheme, cfg.gamma, cfg.noise, cfg.dt)
    } else {
        Default::default()
    };
    // errors from blocks in time are honest once the blocking analysis, merging neighbouring
    // blocks, finds them independent; the integrated correlation time of u_x (Green-Kubo D_x over
    // <u_x^2>) says by how much they fall short where it does not
    if let Some((what, b)) = out.unconverged_errors() {
        let block = cfg.steps as f64 * cfg.dt / cfg.time_blocks as f64;
        let coarsest = b.levels.last().map_or(cfg.time_blocks, |l| l.batches);
        // more blocks of the same run are only shorter: the blocking analysis already merges
        // them, so a longer run is what makes them independent (or, for free particles,
        // errors over independent sets of trajectories)
        let remedy = if free_particles {
            "lengthen the run (--steps; the blocks must be long against tau), or leave out --time-blocks to take the errors over independent sets of trajectories"
        } else {
            "lengthen the run (--steps): the blocks must be long against tau, and more --time-blocks of the same run only makes each block shorter"
        };
        // a run too short for the velocity autocorrelation has no Green-Kubo tau to size it by
        let factor = if tau.is_finite() {
            format!(
                "by a factor of order sqrt(1 + 2 tau / block) = {:.1} for <u_x> (tau = {tau:.3}, Green-Kubo D_x / <u_x^2>) and more for the higher moments",
                (1.0 + 2.0 * tau / block).sqrt()
            )
        } else {
            "by a factor of order sqrt(1 + 2 tau / block) that this run cannot size: it is too short to measure the correlation time tau (Green-Kubo D_x / <u_x^2>)".to_string()
        };
        step.warnings.push(format!(
            "the error bars come from {} time blocks of {block:.3} time units, and merging them into {coarsest} blocks did not make them independent (blocking analysis of {what}): they are too small, {factor}; {remedy}",
            cfg.time_blocks,
        ));
    }
    let zero = out.zero_fraction().value;
    if zero > 0.5 {
        step.warnings.push(format!(
            "{:.1} % of the samples are exactly at rest (u = 0): the moments measure the step, not the stationary law",
            100.0 * zero
        ));
    }
    step
}

/// The summary of a finished ensemble: its settings, moments with their errors and exact values,
/// diffusion, cost and warnings.
fn summary_of(job: &EnsembleJob, out: &Outcome, wall: f64) -> LangevinSummary {
    let cfg = &job.cfg;
    let free_particles = job.interacting.is_none();
    let st = stationary(job);
    let ex = |f: &dyn Fn(&Stationary) -> f64| st.as_ref().map(f);
    let var = out.var_component();
    let flat = out.flatness();
    let dx = out.diffusion_x();
    let gk = out.diffusion_x_green_kubo();
    let speed_moments = speed_moments(cfg, out, st.as_ref());
    let free = cfg.gamma > 0.0 && free_particles && cfg.kicks.is_none();
    let l1 = laplace_1d(cfg);
    let step = step_report(job, out, gk.value / var.value);
    LangevinSummary {
        dim: cfg.dim,
        gamma: cfg.gamma,
        noise: cfg.noise,
        dt: cfg.dt,
        scheme: job.scheme.name().to_string(),
        noise_law: if cfg.kicks.is_some() {
            if cfg.noise > 0.0 {
                "kicks+gaussian"
            } else {
                "kicks"
            }
            .to_string()
        } else {
            cfg.noise_law.name().to_string()
        },
        particles: cfg.particles,
        steps: cfg.steps,
        burn_in: cfg.burn_in,
        seed: cfg.seed,
        sample_every: cfg.observe.sample_every,
        hist_every: cfg.observe.hist_every,
        var_component: var.value,
        var_component_err: var.se,
        var_component_exact: ex(&|s| s.component_variance()).or(l1.map(|l| l.moment(2))),
        flatness: flat.value,
        flatness_err: flat.se,
        flatness_exact: ex(&|s| s.flatness()).or(l1.map(|l| l.flatness())),
        speed_moments,
        zero_fraction: out.zero_fraction().value,
        mean_component: out.mean_component().value,
        mean_component_err: out.mean_component().se,
        diffusion_x: dx.value,
        diffusion_x_err: dx.se,
        diffusion_x_exact: free.then(|| exact::diffusion_x(cfg.dim, cfg.gamma, cfg.noise)),
        diffusion_x_green_kubo: gk.value,
        diffusion_x_green_kubo_err: gk.se,
        temperature_over_mass_exact: free
            .then(|| exact::temperature(1.0, cfg.dim, cfg.noise, cfg.gamma)),
        particle_steps: cfg.particle_steps(),
        wall_seconds: wall,
        particle_steps_per_second: cfg.particle_steps() as f64 / wall,
        threads: job.threads,
        cores: crate::jobs::dem::cores(),
        steps_per_second: (cfg.steps + cfg.burn_in) as f64 / wall,
        errors: if cfg.time_blocks > 1 {
            format!("blocking analysis of {} blocks in time (jackknife at the level where merged blocks are independent)", cfg.time_blocks)
        } else {
            "jackknife over independent chunks of trajectories".to_string()
        },
        interacting: job.interacting.as_ref().map(|i| i.summary.clone()),
        kicks: kicked_summary(cfg, out),
        hist_component_outside: out.component_outside(),
        hist_speed_outside: out.speed_outside(),
        dt_relax: step.dt_relax,
        expected_var_bias: step.expected_bias,
        warnings: step.warnings,
    }
}

/// A histogram of an ensemble: bin centres, counts, the density (counts over all in-range
/// counts and the bin width) and the exact density at the centres where a closed form holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    pub x: Vec<f64>,
    pub count: Vec<u64>,
    pub density: Vec<f64>,
    pub exact: Option<Vec<f64>>,
}

/// The component (u_x) and speed histograms of an outcome of `job`.
pub fn histograms(job: &EnsembleJob, out: &Outcome) -> (Histogram, Histogram) {
    let cfg = &job.cfg;
    let st = stationary(job);
    let make =
        |bins: Vec<(f64, u64)>, total: u64, width: f64, pdf: &dyn Fn(&Stationary, f64) -> f64| {
            Histogram {
                x: bins.iter().map(|b| b.0).collect(),
                count: bins.iter().map(|b| b.1).collect(),
                density: bins
                    .iter()
                    .map(|b| b.1 as f64 / (total as f64 * width))
                    .collect(),
                exact: st
                    .as_ref()
                    .map(|s| bins.iter().map(|b| pdf(s, b.0)).collect()),
            }
        };
    let hist = out.component_histogram();
    let w = 2.0 * cfg.observe.hist_range / hist.len() as f64;
    let comp = make(hist, out.total.hist_component.iter().sum(), w, &|s, u| {
        s.component_pdf(u)
    });
    let sh = out.speed_histogram();
    let ws = cfg.observe.hist_range / sh.len() as f64;
    let speed = make(sh, out.total.hist_speed.iter().sum(), ws, &|s, r| {
        s.speed_pdf(r)
    });
    (comp, speed)
}

/// Writes the histograms, correlations, paths, the figure and summary.json (last) into `job.out`;
/// returns the component histogram.
fn write_outputs(job: &EnsembleJob, out: &Outcome, summary: &LangevinSummary) -> Result<Histogram> {
    let (comp, speed) = histograms(job, out);
    let mut s = crate::output::csv_head(
        "granvdf hist_component.csv: histogram of one velocity component u_x (all components pooled),\nD/gamma units as run; the density integrates to the share inside the range (the rest is\nhist_component_outside in summary.json).",
        &[
            ("u", "bin centre, [u]"),
            ("count", "samples in the bin"),
            ("density", "count / (all in-range samples x bin width), 1/[u]"),
            ("exact_density", "the exact marginal of P_st at the centre (empty: no closed form)"),
        ],
    );
    let mut comp_pts = Vec::new();
    let mut exact_pts = Vec::new();
    for k in 0..comp.x.len() {
        let (u, n, dens) = (comp.x[k], comp.count[k], comp.density[k]);
        let e = comp.exact.as_ref().map(|e| e[k]);
        writeln!(
            s,
            "{u},{n},{dens},{}",
            e.map_or(String::new(), |v| v.to_string())
        )?;
        comp_pts.push((u, dens));
        if let Some(e) = e {
            exact_pts.push((u, e));
        }
    }
    write_atomic(&job.out.join("hist_component.csv"), s.as_bytes())?;
    let mut s = crate::output::csv_head(
        "granvdf hist_speed.csv: histogram of the speed |u|; the rest is hist_speed_outside.",
        &[
            ("speed", "bin centre, [u]"),
            ("count", "samples in the bin"),
            (
                "density",
                "count / (all in-range samples x bin width), 1/[u]",
            ),
            (
                "exact_density",
                "the exact speed density at the centre (empty: no closed form)",
            ),
        ],
    );
    for k in 0..speed.x.len() {
        let e = speed.exact.as_ref().map(|e| e[k]);
        writeln!(
            s,
            "{},{},{},{}",
            speed.x[k],
            speed.count[k],
            speed.density[k],
            e.map_or(String::new(), |v| v.to_string())
        )?;
    }
    write_atomic(&job.out.join("hist_speed.csv"), s.as_bytes())?;
    write_correlations(job, out)?;
    figure(job, comp_pts, exact_pts)?;
    // last: the folder's marker of finished results
    crate::output::write_summary_json(
        &job.out.join("summary.json"),
        serde_json::to_value(summary)?,
        None,
    )?;
    Ok(comp)
}

/// correlations.csv (VACF and MSD against the lag) and, when paths were kept, paths.csv.
fn write_correlations(job: &EnsembleJob, out: &Outcome) -> Result {
    let mut s = crate::output::csv_head(
        "granvdf correlations.csv: velocity autocorrelation and mean squared displacement of one\ncomponent, averaged over trajectories and time origins.",
        &[
            ("lag", "lag, [t]"),
            ("vacf", "<u_x(t) u_x(t + lag)>, [u]^2"),
            ("msd", "<(x(t + lag) - x(t))^2>, [u]^2 [t]^2"),
        ],
    );
    for ((t, v), (_, x)) in out.vacf().iter().zip(out.msd()) {
        writeln!(s, "{t},{v},{x}")?;
    }
    write_atomic(&job.out.join("correlations.csv"), s.as_bytes())?;
    if !out.paths.is_empty() {
        let mut s = crate::output::csv_head(
            "granvdf paths.csv: stored trajectories (unused components 0).",
            &[
                ("index", "trajectory index"),
                ("t", "time, [t]"),
                ("ux", "velocity, [u]"),
                ("uy", "velocity, [u]"),
                ("uz", "velocity, [u]"),
                ("x", "position, [u][t]"),
                ("y", "position, [u][t]"),
                ("z", "position, [u][t]"),
            ],
        );
        for p in &out.paths {
            for ((t, u), x) in p.t.iter().zip(&p.u).zip(&p.x) {
                writeln!(
                    s,
                    "{},{t},{},{},{},{},{},{}",
                    p.index, u[0], u[1], u[2], x[0], x[1], x[2]
                )?;
            }
        }
        write_atomic(&job.out.join("paths.csv"), s.as_bytes())?;
    }
    Ok(())
}

/// hist_component.png: the measured x-marginal against the exact one where it is known.
fn figure(job: &EnsembleJob, comp_pts: Vec<(f64, f64)>, exact_pts: Vec<(f64, f64)>) -> Result {
    let cfg = &job.cfg;
    let title = format!(
        "u_x histogram, d = {}, {} scheme, dt = {}",
        cfg.dim,
        job.scheme.name(),
        cfg.dt
    );
    let exact_curves = if exact_pts.is_empty() {
        vec![]
    } else {
        vec![("exact marginal of P_st".to_string(), exact_pts)]
    };
    fig_density_vs_exact(
        &job.out.join("hist_component.png"),
        &title,
        "u_x",
        "density",
        &[("measured".to_string(), comp_pts)],
        &exact_curves,
        false,
        (800, 560),
    )?;
    Ok(())
}

/// What `granvdf bench langevin` prints: the cost of a free ensemble with histograms, one line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LangevinBench {
    pub bench: String,
    pub dim: usize,
    pub scheme: String,
    pub noise_law: String,
    pub particles: usize,
    pub steps: usize,
    pub sample_every: usize,
    pub hist_every: usize,
    pub threads: usize,
    pub cores: usize,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    pub particle_steps_per_second_per_thread: f64,
    pub steps_per_second: f64,
    /// <u_x^2> of the timed run (a check that the work was done).
    pub var_component: f64,
}

/// Times a free ensemble of these settings after a warm-up of 1 % of its trajectories; the
/// workload is the run's without correlations or paths, 64 histogram bins, no burn-in.
pub fn bench(settings: &EnsembleSettings) -> Result<LangevinBench> {
    let s = EnsembleSettings {
        burn_in: 0,
        corr_lags: 0,
        paths: 0,
        hist_bins: 64,
        ..settings.clone()
    };
    let cfg = s.config(false);
    cfg.validate()?;
    let (threads, pool) = crate::jobs::dem::thread_pool((s.threads > 0).then_some(s.threads))?;
    // warm-up (tables, pages, thread start), then the timed run
    let warm = EnsembleConfig {
        particles: (cfg.particles / 100).max(1),
        ..cfg.clone()
    };
    pool.install(|| run_free(&warm, s.scheme, &|_| {}))?;
    let t0 = Instant::now();
    let out = pool.install(|| run_free(&cfg, s.scheme, &|_| {}))?;
    let wall = t0.elapsed().as_secs_f64();
    let rate = cfg.particle_steps() as f64 / wall;
    Ok(LangevinBench {
        bench: "langevin".into(),
        dim: cfg.dim,
        scheme: s.scheme.name().into(),
        noise_law: cfg.noise_law.name().into(),
        particles: cfg.particles,
        steps: cfg.steps,
        sample_every: cfg.observe.sample_every,
        hist_every: cfg.observe.hist_every,
        threads,
        cores: crate::jobs::dem::cores(),
        wall_seconds: wall,
        particle_steps_per_second: rate,
        particle_steps_per_second_per_thread: rate / threads as f64,
        steps_per_second: (cfg.steps + cfg.burn_in) as f64 / wall,
        var_component: out.var_component().value,
    })
}
