//! The ensemble loop: independent trajectories in fixed chunks run by rayon, each trajectory with
//! its own random stream from `(seed, index)`, observables accumulated per chunk and merged in
//! chunk order, so results are bit-identical for any number of threads.

use crate::error::{check_dim, check_positive, check_range, LangevinError};
use crate::exact::Stationary;
use crate::normal::{self, NoiseLaw, Tables};
use crate::observe::{Accum, CorrRing, LaneMoments, ObserveConfig, Path};
use crate::potential::{Free, Potential};
use crate::rng::LaneRng;
use crate::scheme::{Carry, EulerMaruyama, ExactFriction, Scheme, SchemeKind, Strang};
use crate::state::{Lane, Lanes, StepConsts, LANES};
use rayon::prelude::*;

/// Initial velocities of the trajectories (positions start at the origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// Drawn from the exact stationary law P_st (so little burn-in is needed).
    Stationary,
    /// The same velocity for all (components beyond `dim` ignored), in \[u\].
    Fixed([f64; 3]),
}

/// Settings of an ensemble run of the Coulomb-friction Langevin equation.
#[derive(Clone, Debug, PartialEq)]
pub struct EnsembleConfig {
    /// Dimension d in 1..=3.
    pub dim: usize,
    /// Coulomb friction gamma >= 0, in \[u\]/\[t\].
    pub gamma: f64,
    /// Noise strength D >= 0 (`<eta eta> = 2 D delta`), in \[u\]^2/\[t\].
    pub noise: f64,
    /// Time step dt > 0, in \[t\].
    pub dt: f64,
    /// Number of independent trajectories, >= 1.
    pub particles: usize,
    /// Measured steps (after the burn-in).
    pub steps: usize,
    /// Steps run before measuring.
    pub burn_in: usize,
    /// Run seed; trajectory i uses stream (seed, i).
    pub seed: u64,
    /// Law of the noise increments.
    pub noise_law: NoiseLaw,
    /// Poisson kicks instead of Gaussian noise (with `noise` = 0; run by [`run_free`] with the
    /// exact kicked scheme of [`crate::kicks`], whatever the scheme asked).
    pub kicks: Option<crate::kicks::Kicks>,
    /// Initial velocities.
    pub init: Init,
    /// What to measure.
    pub observe: ObserveConfig,
    /// Error-bar batches: 1 (default) uses the chunks of trajectories; B > 1 uses B blocks in
    /// time over all trajectories (batch means), for ensembles with few trajectories. In
    /// 1..=steps; each block should span many relaxation times.
    pub time_blocks: usize,
}

impl Default for EnsembleConfig {
    fn default() -> Self {
        Self {
            dim: 2,
            gamma: 1.0,
            noise: 1.0,
            dt: 0.01,
            particles: 10_000,
            steps: 10_000,
            burn_in: 1_000,
            seed: 1,
            noise_law: NoiseLaw::Gaussian,
            kicks: None,
            init: Init::Stationary,
            observe: ObserveConfig::default(),
            time_blocks: 1,
        }
    }
}

impl EnsembleConfig {
    /// Checks every field; the error names the field and its allowed range.
    ///
    /// ```
    /// let mut c = granvdf_langevin::ensemble::EnsembleConfig::default();
    /// assert!(c.validate().is_ok());
    /// c.dt = 0.0;
    /// assert!(c.validate().unwrap_err().to_string().contains("dt"));
    /// ```
    pub fn validate(&self) -> Result<(), LangevinError> {
        check_dim(self.dim)?;
        check_range("gamma", self.gamma, 0.0, f64::MAX, "gamma >= 0 and finite")?;
        check_range("noise", self.noise, 0.0, f64::MAX, "noise >= 0 and finite")?;
        check_positive("dt", self.dt)?;
        check_range(
            "particles",
            self.particles as f64,
            1.0,
            f64::INFINITY,
            "particles >= 1",
        )?;
        let o = &self.observe;
        check_range(
            "sample_every",
            o.sample_every as f64,
            1.0,
            f64::INFINITY,
            "sample_every >= 1",
        )?;
        check_range(
            "hist_every",
            o.hist_every as f64,
            1.0,
            f64::INFINITY,
            "hist_every >= 1",
        )?;
        check_range(
            "corr_every",
            o.corr_every as f64,
            1.0,
            f64::INFINITY,
            "corr_every >= 1",
        )?;
        check_range(
            "path_every",
            o.path_every as f64,
            1.0,
            f64::INFINITY,
            "path_every >= 1",
        )?;
        check_range(
            "hist_bins",
            o.hist_bins as f64,
            1.0,
            1e8,
            "hist_bins in 1..=1e8",
        )?;
        check_positive("hist_range", o.hist_range)?;
        check_range(
            "time_blocks",
            self.time_blocks as f64,
            1.0,
            self.steps.max(1) as f64,
            "time_blocks in 1..=steps",
        )?;
        if self.init == Init::Stationary && !(self.gamma > 0.0 && self.noise > 0.0) {
            return Err(LangevinError::Incompatible(
                "init = stationary needs gamma > 0 and noise > 0; use Init::Fixed".into(),
            ));
        }
        Ok(())
    }

    /// Trajectories per chunk: a multiple of `LANES`, about particles/64, at most 4096. Depends
    /// only on the number of particles, never on the threads.
    pub fn chunk_size(&self) -> usize {
        let c = self.particles.div_ceil(64).clamp(1, 4096);
        c.div_ceil(LANES) * LANES
    }

    /// Total particle-steps of the run (burn-in included).
    pub fn particle_steps(&self) -> u64 {
        self.particles as u64 * (self.steps + self.burn_in) as u64
    }
}

/// The result of an ensemble run: per-batch sums (for error bars), their total, stored paths.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The settings of the run.
    pub config: EnsembleConfig,
    /// Sums of each error-bar batch: chunks of trajectories in index order, or blocks in time
    /// in time order (`time_blocks` > 1, or an interacting run).
    pub chunks: Vec<Accum>,
    /// Sums over all chunks.
    pub total: Accum,
    /// Stored paths, by trajectory index.
    pub paths: Vec<Path>,
    /// Final velocities, `dim` components per trajectory in index order (empty unless
    /// `observe.keep_final`).
    pub final_velocities: Vec<f64>,
}

/// What a chunk of trajectories returns: its accumulators (one per time block), its stored
/// paths and, when kept, its final velocities.
type Chunk = (Vec<Accum>, Vec<Path>, Vec<f64>);

/// Draws noise variates of one law, one per lane from the lane's stream; monomorphised into
/// the loop.
pub(crate) trait NoiseGen: Sync {
    fn draw(&self, t: &Tables, rng: &mut LaneRng, out: &mut Lane);

    /// One variate per component and lane, components in order (each lane's stream gives its
    /// components one after the other).
    #[inline(always)]
    fn draw_all<const D: usize>(&self, t: &Tables, rng: &mut LaneRng, xi: &mut [Lane; D]) {
        for comp in xi.iter_mut() {
            self.draw(t, rng, comp);
        }
    }
}

pub(crate) struct Gauss;
impl NoiseGen for Gauss {
    #[inline(always)]
    fn draw(&self, t: &Tables, rng: &mut LaneRng, out: &mut Lane) {
        normal::standard_normal_lanes(t, rng, out)
    }
}

pub(crate) struct ThreePt;
impl NoiseGen for ThreePt {
    #[inline(always)]
    fn draw(&self, _t: &Tables, rng: &mut LaneRng, out: &mut Lane) {
        normal::three_point_lanes(rng, out)
    }
}

/// Runs the free-particle ensemble with a built-in scheme (dimension and scheme matched once).
///
/// `progress` is called with the particle-steps of each finished chunk.
///
/// ```
/// use granvdf_langevin::{ensemble::{run_free, EnsembleConfig}, scheme::SchemeKind};
/// let cfg = EnsembleConfig { dim: 1, particles: 64, steps: 2000, burn_in: 0, dt: 0.05, ..Default::default() };
/// let out = run_free(&cfg, SchemeKind::Exact, &|_| {}).unwrap();
/// assert!((out.var_component().value - 2.0).abs() < 0.5);
/// ```
pub fn run_free(
    cfg: &EnsembleConfig,
    kind: SchemeKind,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Outcome, LangevinError> {
    fn with_dim<const D: usize>(
        cfg: &EnsembleConfig,
        kind: SchemeKind,
        p: &(dyn Fn(u64) + Sync),
    ) -> Result<Outcome, LangevinError> {
        if let Some(k) = &cfg.kicks {
            return crate::kicks::run_kicked::<D>(cfg, k, p);
        }
        match kind {
            SchemeKind::Em => run::<D, _, _>(cfg, &EulerMaruyama, &Free, p),
            SchemeKind::Exact => run::<D, _, _>(cfg, &ExactFriction, &Free, p),
            SchemeKind::Strang => run::<D, _, _>(cfg, &Strang, &Free, p),
        }
    }
    check_dim(cfg.dim)?;
    match cfg.dim {
        1 => with_dim::<1>(cfg, kind, progress),
        2 => with_dim::<2>(cfg, kind, progress),
        _ => with_dim::<3>(cfg, kind, progress),
    }
}

/// Runs an ensemble with any scheme and external potential in dimension `D` (= `cfg.dim`).
pub fn run<const D: usize, S: Scheme, P: Potential<D>>(
    cfg: &EnsembleConfig,
    scheme: &S,
    pot: &P,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Outcome, LangevinError> {
    cfg.validate()?;
    if cfg.kicks.is_some() {
        return Err(LangevinError::Incompatible(
            "kicks run with the free particle only: use run_free".into(),
        ));
    }
    if cfg.dim != D {
        return Err(LangevinError::Incompatible(format!(
            "cfg.dim = {} but the run is compiled for D = {D}",
            cfg.dim
        )));
    }
    match cfg.noise_law {
        NoiseLaw::Gaussian => run_with_noise::<D, _, _, _>(cfg, scheme, pot, &Gauss, progress),
        NoiseLaw::ThreePoint => run_with_noise::<D, _, _, _>(cfg, scheme, pot, &ThreePt, progress),
    }
}

fn run_with_noise<const D: usize, S: Scheme, P: Potential<D>, N: NoiseGen>(
    cfg: &EnsembleConfig,
    scheme: &S,
    pot: &P,
    noise: &N,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Outcome, LangevinError> {
    let chunk = cfg.chunk_size();
    let n_chunks = cfg.particles.div_ceil(chunk);
    let results: Vec<Chunk> = (0..n_chunks)
        .into_par_iter()
        .map(|i| {
            let first = i * chunk;
            let count = chunk.min(cfg.particles - first);
            let r = run_chunk_dispatch::<D, S, P, N>(cfg, scheme, pot, noise, first, count);
            progress(count as u64 * (cfg.steps + cfg.burn_in) as u64);
            r
        })
        .collect();
    let mut total = Accum::new(&cfg.observe);
    let mut chunks: Vec<Accum> = Vec::with_capacity(results.len().max(cfg.time_blocks));
    if cfg.time_blocks > 1 {
        chunks.resize(cfg.time_blocks, Accum::new(&cfg.observe));
    }
    let mut paths = Vec::new();
    let mut final_velocities = Vec::new();
    for (blocks, p, f) in results {
        final_velocities.extend(f);
        for (b, acc) in blocks.into_iter().enumerate() {
            total.merge(&acc);
            if cfg.time_blocks > 1 {
                chunks[b].merge(&acc);
            } else {
                chunks.push(acc);
            }
        }
        paths.extend(p);
    }
    Ok(Outcome {
        config: cfg.clone(),
        chunks,
        total,
        paths,
        final_velocities,
    })
}

/// True once every `period` calls (on calls period, 2 period, ...): `m % period == 0` for the
/// m-th call without a division.
struct Every {
    period: usize,
    left: usize,
}

impl Every {
    fn new(period: usize) -> Self {
        Self {
            period,
            left: period,
        }
    }

    #[inline(always)]
    fn tick(&mut self) -> bool {
        self.left -= 1;
        if self.left == 0 {
            self.left = self.period;
            true
        } else {
            false
        }
    }
}

/// Draws the initial velocities of a group from `init`.
pub(crate) fn initial<const D: usize>(
    cfg: &EnsembleConfig,
    t: &Tables,
    rngs: &mut LaneRng,
) -> Lanes<D> {
    let mut s = Lanes::<D>::zero();
    for k in 0..LANES {
        let mut r = rngs.lane(k);
        let rng = &mut r;
        match cfg.init {
            Init::Fixed(v) => (0..D).for_each(|c| s.u[c][k] = v[c]),
            Init::Stationary => {
                let a = Stationary::new(D, cfg.gamma, cfg.noise)
                    .map(|p| p.a())
                    .unwrap_or(1.0);
                let speed = -(0..D).map(|_| rng.uniform_open0().ln()).sum::<f64>() / a;
                let dir: [f64; D] = std::array::from_fn(|_| normal::standard_normal_with(t, rng));
                let norm = dir.iter().map(|v| v * v).sum::<f64>().sqrt();
                (0..D).for_each(|c| {
                    s.u[c][k] = if norm > 0.0 {
                        speed * dir[c] / norm
                    } else {
                        0.0
                    }
                });
            }
        }
        rngs.set_lane(k, &r);
    }
    s
}

/// Runs a chunk with AVX2 code when the CPU has it (same results: Rust never contracts a * b + c
/// into an FMA, and sqrt and division are correctly rounded in both paths). An AVX-512 path was
/// measured slower on this project's Xeon (1.3e8 against 1.5e8 particle-steps/s) and dropped.
fn run_chunk_dispatch<const D: usize, S: Scheme, P: Potential<D>, N: NoiseGen>(
    cfg: &EnsembleConfig,
    scheme: &S,
    pot: &P,
    noise: &N,
    first: usize,
    count: usize,
) -> Chunk {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2")
            && std::env::var_os("GRANVDF_NO_AVX2").is_none()
        {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { run_chunk_avx2::<D, S, P, N>(cfg, scheme, pot, noise, first, count) };
        }
    }
    run_chunk::<D, S, P, N>(cfg, scheme, pot, noise, first, count)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_chunk_avx2<const D: usize, S: Scheme, P: Potential<D>, N: NoiseGen>(
    cfg: &EnsembleConfig,
    scheme: &S,
    pot: &P,
    noise: &N,
    first: usize,
    count: usize,
) -> Chunk {
    run_chunk::<D, S, P, N>(cfg, scheme, pot, noise, first, count)
}

#[inline(always)]
fn run_chunk<const D: usize, S: Scheme, P: Potential<D>, N: NoiseGen>(
    cfg: &EnsembleConfig,
    scheme: &S,
    pot: &P,
    noise: &N,
    first: usize,
    count: usize,
) -> Chunk {
    let t = normal::tables();
    let o = &cfg.observe;
    let c = StepConsts::new(cfg.gamma, cfg.noise, cfg.dt);
    let mut accs: Vec<Accum> = (0..cfg.time_blocks).map(|_| Accum::new(o)).collect();
    // Measured step m (1-based) belongs to block (m - 1) B / steps.
    let block_of = |m: usize| (m - 1) * cfg.time_blocks / cfg.steps.max(1);
    let mut ring = CorrRing::<D>::new(o.corr_lags);
    let mut paths = Vec::new();
    let mut finals = Vec::new();
    let total_steps = cfg.burn_in + cfg.steps;
    let mut xi: [Lane; D] = [[0.0; LANES]; D];
    for g in (first..first + count).step_by(LANES) {
        let active = LANES.min(first + count - g);
        let mut rngs = LaneRng::streams(cfg.seed, g as u64);
        let mut s = initial::<D>(cfg, t, &mut rngs);
        let mut moments = LaneMoments::new(active);
        let mut carry = Carry::default();
        ring.reset();
        let mut group_paths = Path::for_group(g, active, o.paths);
        let record_path = |paths: &mut Vec<Path>, s: &Lanes<D>, step: usize| {
            for p in paths.iter_mut() {
                p.push_lane(s, p.index - g, step as f64 * cfg.dt);
            }
        };
        if !group_paths.is_empty() {
            record_path(&mut group_paths, &s, 0);
        }
        // Countdowns, not `m % every` (a 64-bit division per group-step, 5 % of the 2D bench).
        let (mut sample, mut hist, mut corr, mut path) = (
            Every::new(o.sample_every),
            Every::new(o.hist_every),
            Every::new(o.corr_every),
            Every::new(o.path_every),
        );
        for step in 1..=total_steps {
            noise.draw_all(t, &mut rngs, &mut xi);
            scheme.step_carry(&mut s, &xi, &c, pot, &mut carry);
            if step > cfg.burn_in {
                let m = step - cfg.burn_in;
                let b = if cfg.time_blocks > 1 { block_of(m) } else { 0 };
                let acc = &mut accs[b];
                if sample.tick() {
                    moments.record(&s, carry.speed());
                }
                if hist.tick() {
                    acc.record_histograms(&s, carry.speed(), active, o);
                }
                if corr.tick() && o.corr_lags > 0 {
                    ring.record(&s, active, acc);
                }
                if cfg.time_blocks > 1 && m < cfg.steps && block_of(m + 1) != b {
                    moments.flush(acc);
                    moments = LaneMoments::new(active);
                }
            }
            if path.tick() && !group_paths.is_empty() {
                record_path(&mut group_paths, &s, step);
            }
        }
        if cfg.steps > 0 {
            moments.flush(
                &mut accs[if cfg.time_blocks > 1 {
                    block_of(cfg.steps)
                } else {
                    0
                }],
            );
        }
        paths.extend(group_paths);
        if o.keep_final {
            for k in 0..active {
                finals.extend((0..D).map(|c| s.u[c][k]));
            }
        }
    }
    (accs, paths, finals)
}
