//! Interacting particles: du/dt = -gamma u/|u| - grad Phi/m + eta, dx/dt = u with Phi a pair
//! potential (soft spheres or a user force law, [`crate::pair`]) plus walls and an optional
//! external potential, in the box of [`crate::cells`].
//!
//! One step: every group of [`LANES`] particles is advanced by [`Scheme::advance`] with the
//! accelerations at the start of the step as a per-lane drift ([`LaneField`]), reflecting walls
//! fold the new positions back, the cell list is rebuilt and each particle gathers its pair (and
//! soft-wall and external) acceleration at the new positions, and [`Scheme::finish`] ends the
//! step with them (Strang's closing kick); those accelerations start the next step. The friction
//! is handled by the scheme exactly as for independent particles. Particle i draws its noise from stream
//! (seed, i), so with zero pair strength the velocities are those of the independent ensemble bit
//! for bit, and every result is the same on any number of threads.
//!
//! The particles of one system are correlated, so the error bars come from blocks in time
//! (`base.time_blocks`, 64 by default): [`Outcome::chunks`] holds one accumulator per block, and
//! the estimates merge them by a blocking analysis until they are independent.

use crate::cells::{Boundary, BoxGeom, CellList};
use crate::ensemble::{initial, EnsembleConfig, Gauss, NoiseGen, Outcome, ThreePt};
use crate::error::{check_positive, check_range, LangevinError};
use crate::normal::{self, NoiseLaw};
use crate::observe::{Accum, CorrRing, LaneMoments, Path};
use crate::pair::{pair_accelerations, PairLaw, SoftSphere};
use crate::potential::{Free, LaneField, Potential};
use crate::rng::{LaneRng, Xoshiro256pp};
use crate::scheme::{Carry, EulerMaruyama, ExactFriction, Scheme, SchemeKind, Strang};
use crate::state::{Lane, Lanes, StepConsts, LANES};
use rayon::prelude::*;

/// Initial positions of the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// A simple cubic lattice of ceil(N^(1/d)) sites per side, spacing L / sites, offset half a
    /// spacing from the faces.
    Lattice,
    /// Independent uniform positions in the box (stream (seed + 0x5EED, i) of particle i).
    Uniform,
}

/// Settings of an interacting run: the ensemble settings (`base.particles` particles in one box,
/// `base.init` for the velocities, `base.time_blocks` blocks in time for the error bars) and the
/// box.
#[derive(Clone, Debug, PartialEq)]
pub struct InteractConfig {
    /// Dimension, friction, noise, dt, particles, steps, seed, noise law, velocities, observables.
    pub base: EnsembleConfig,
    /// The box and its boundary.
    pub geom: BoxGeom,
    /// Particle mass m > 0 (the pair and wall forces are divided by it), in \[m\].
    pub mass: f64,
    /// Initial positions.
    pub placement: Placement,
}

impl Default for InteractConfig {
    fn default() -> Self {
        Self {
            base: EnsembleConfig {
                particles: 256,
                time_blocks: 64,
                ..Default::default()
            },
            geom: BoxGeom {
                length: 16.0,
                boundary: Boundary::Periodic,
            },
            mass: 1.0,
            placement: Placement::Lattice,
        }
    }
}

impl InteractConfig {
    /// Checks every field for a pair law of cutoff `cutoff`; the error names the field.
    ///
    /// ```
    /// let mut c = granvdf_langevin::interact::InteractConfig::default();
    /// assert!(c.validate(1.0).is_ok());
    /// c.mass = 0.0;
    /// assert!(c.validate(1.0).unwrap_err().to_string().contains("mass"));
    /// ```
    pub fn validate(&self, cutoff: f64) -> Result<(), LangevinError> {
        self.base.validate()?;
        check_positive("pair cutoff", cutoff)?;
        self.geom.validate(cutoff)?;
        check_positive("mass", self.mass)
    }
}

/// The state of one interacting system, advanced step by step (the run loop of
/// [`run_interacting`] owns one; tests drive it directly).
pub struct System<const D: usize> {
    cfg: InteractConfig,
    consts: StepConsts,
    groups: Vec<Lanes<D>>,
    /// What each group's last step left for the next (cleared when the velocities are set).
    carries: Vec<Carry>,
    rngs: Vec<LaneRng>,
    accel: Vec<[Lane; D]>,
    cells: CellList<D>,
    x: Vec<[f64; D]>,
    a: Vec<[f64; D]>,
    pair_energy: f64,
    wall_energy: f64,
    n: usize,
    /// Whether `accel` holds the accelerations at the current positions (from the end of the
    /// last step or a call of [`System::forces`]).
    fresh: bool,
}

impl<const D: usize> System<D> {
    /// A system at its initial state (positions from `cfg.placement`, velocities from
    /// `cfg.base.init`), for a pair law of cutoff `cutoff`.
    pub fn new(cfg: &InteractConfig, cutoff: f64) -> Result<Self, LangevinError> {
        cfg.validate(cutoff)?;
        if cfg.base.dim != D {
            return Err(LangevinError::Incompatible(format!(
                "base.dim = {} but the system is compiled for D = {D}",
                cfg.base.dim
            )));
        }
        let b = &cfg.base;
        let n = b.particles;
        let t = normal::tables();
        let ng = n.div_ceil(LANES);
        let mut rngs: Vec<LaneRng> = (0..ng)
            .map(|g| LaneRng::streams(b.seed, (g * LANES) as u64))
            .collect();
        let mut groups: Vec<Lanes<D>> = rngs.iter_mut().map(|r| initial::<D>(b, t, r)).collect();
        let l = cfg.geom.length;
        let sites = (1..).find(|s: &usize| s.pow(D as u32) >= n).unwrap_or(1);
        for i in 0..n {
            let (g, k) = (i / LANES, i % LANES);
            let mut r = Xoshiro256pp::stream(b.seed.wrapping_add(0x5EED), i as u64);
            let mut q = i;
            for c in 0..D {
                groups[g].x[c][k] = match cfg.placement {
                    Placement::Lattice => ((q % sites) as f64 + 0.5) * l / sites as f64,
                    Placement::Uniform => r.uniform() * l,
                };
                q /= sites;
            }
        }
        let mut s = Self {
            cfg: cfg.clone(),
            consts: StepConsts::new(b.gamma, b.noise, b.dt),
            carries: vec![Carry::default(); groups.len()],
            groups,
            rngs,
            accel: vec![[[0.0; LANES]; D]; ng],
            cells: CellList::new(&cfg.geom, cutoff, n),
            x: vec![[0.0; D]; n],
            a: vec![[0.0; D]; n],
            pair_energy: 0.0,
            wall_energy: 0.0,
            n,
            fresh: false,
        };
        s.gather_positions();
        Ok(s)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Never true (a system has at least one particle).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The groups of [`LANES`] particles (particle i is lane i % LANES of group i / LANES; the
    /// lanes past the last particle are padding).
    pub fn groups(&self) -> &[Lanes<D>] {
        &self.groups
    }

    /// Positions (unwrapped when periodic), in \[x\].
    pub fn positions(&self) -> Vec<[f64; D]> {
        (0..self.n)
            .map(|i| self.groups[i / LANES].position(i % LANES))
            .collect()
    }

    /// Velocities, in \[u\].
    pub fn velocities(&self) -> Vec<[f64; D]> {
        (0..self.n)
            .map(|i| self.groups[i / LANES].velocity(i % LANES))
            .collect()
    }

    /// Replaces the velocities (one per particle), in \[u\].
    pub fn set_velocities(&mut self, u: &[[f64; D]]) {
        for (i, v) in u.iter().enumerate().take(self.n) {
            (0..D).for_each(|c| self.groups[i / LANES].u[c][i % LANES] = v[c]);
        }
        self.carries.iter_mut().for_each(Carry::clear);
    }

    /// Replaces the positions (one per particle), in \[x\].
    pub fn set_positions(&mut self, x: &[[f64; D]]) {
        for (i, v) in x.iter().enumerate().take(self.n) {
            (0..D).for_each(|c| self.groups[i / LANES].x[c][i % LANES] = v[c]);
        }
        self.gather_positions();
        self.fresh = false;
    }

    fn gather_positions(&mut self) {
        self.x
            .par_chunks_mut(LANES)
            .zip(self.groups.par_iter())
            .with_min_len(256)
            .for_each(|(x, s)| {
                for (k, p) in x.iter_mut().enumerate() {
                    *p = s.position(k);
                }
            });
    }

    /// Total momentum per unit mass sum_i u_i, in \[u\].
    pub fn momentum(&self) -> [f64; D] {
        let mut p = [0.0; D];
        for i in 0..self.n {
            let u = self.groups[i / LANES].velocity(i % LANES);
            (0..D).for_each(|c| p[c] += u[c]);
        }
        p
    }

    /// Kinetic energy m/2 sum_i |u_i|^2, in \[m\]\[u\]^2.
    pub fn kinetic_energy(&self) -> f64 {
        let sum: f64 = (0..self.n)
            .map(|i| {
                self.groups[i / LANES]
                    .velocity(i % LANES)
                    .iter()
                    .map(|v| v * v)
                    .sum::<f64>()
            })
            .sum();
        0.5 * self.cfg.mass * sum
    }

    /// Pair plus soft-wall energy at the current positions, in \[m\]\[u\]^2 (a force-only pair law
    /// integrates its force, [`crate::pair::energy_from_force`]; the external potential is in
    /// [`System::total_energy`]).
    pub fn potential_energy<L: PairLaw>(&mut self, law: &L) -> f64 {
        self.evaluate(law, &Free, true);
        self.fresh = false;
        self.pair_energy + self.wall_energy
    }

    /// Kinetic, pair, soft-wall and external energy at the current state, in \[m\]\[u\]^2: what
    /// the noiseless, frictionless dynamics conserves (NaN for an external potential known by
    /// its force only).
    pub fn total_energy<L: PairLaw, P: Potential<D>>(&mut self, law: &L, pot: &P) -> f64 {
        let pair_and_walls = self.potential_energy(law);
        // potential_energy gathered the positions into `x`.
        let external: f64 = self.x.iter().map(|x| pot.potential(x)).sum();
        self.kinetic_energy() + pair_and_walls + self.cfg.mass * external
    }

    /// The accelerations of the last force evaluation, per particle, in \[u\]/\[t\].
    pub fn accelerations(&self) -> &[[f64; D]] {
        &self.a
    }

    /// Evaluates the pair, wall and external accelerations at the current positions; the next
    /// [`System::step`] starts from them. A caller that changes the law or the potential
    /// between steps calls this first (a step otherwise reuses the accelerations evaluated at
    /// the end of the previous one).
    pub fn forces<L: PairLaw, P: Potential<D>>(&mut self, law: &L, pot: &P) {
        self.evaluate(law, pot, false);
        self.fresh = true;
    }

    /// Accelerations at the current positions into `a` and `accel`; the pair energy too when
    /// `energy` (else `pair_energy` is 0).
    fn evaluate<L: PairLaw, P: Potential<D>>(&mut self, law: &L, pot: &P, energy: bool) {
        let g = self.cfg.geom;
        self.gather_positions();
        self.cells.build(&g, &self.x);
        self.pair_energy = pair_accelerations(
            &self.cells,
            &g,
            law,
            self.cfg.mass,
            &self.x,
            &mut self.a,
            energy,
        );
        // Walls, external field and the copy into lanes, group by group in parallel; the wall
        // energy summed over groups in index order (the same bits for any thread count).
        let mass = self.cfg.mass;
        let walls: Vec<f64> = self
            .a
            .par_chunks_mut(LANES)
            .zip(self.x.par_chunks(LANES))
            .zip(self.accel.par_iter_mut())
            .with_min_len(256)
            .map(|((a, x), lanes)| {
                let mut energy = 0.0;
                for (k, (ai, xi)) in a.iter_mut().zip(x).enumerate() {
                    let (w, e) = g.wall_force(xi, mass);
                    let ext = if P::FREE { [0.0; D] } else { pot.accel(xi) };
                    (0..D).for_each(|c| ai[c] += w[c] + ext[c]);
                    (0..D).for_each(|c| lanes[c][k] = ai[c]);
                    energy += e;
                }
                energy
            })
            .collect();
        self.wall_energy = walls.iter().sum();
    }

    /// Advances the system by one step of `scheme` with pair law `law` and external potential
    /// `pot`: [`Scheme::advance`] with the accelerations at the start of the step, one force
    /// evaluation at the new positions, [`Scheme::finish`] with it (so one evaluation per step,
    /// and a split scheme keeps its order).
    pub fn step<S: Scheme, L: PairLaw, P: Potential<D>>(&mut self, scheme: &S, law: &L, pot: &P) {
        match self.cfg.base.noise_law {
            NoiseLaw::Gaussian => self.step_with(scheme, law, pot, &Gauss),
            NoiseLaw::ThreePoint => self.step_with(scheme, law, pot, &ThreePt),
        }
    }

    fn step_with<S: Scheme, L: PairLaw, P: Potential<D>, N: NoiseGen>(
        &mut self,
        scheme: &S,
        law: &L,
        pot: &P,
        noise: &N,
    ) {
        if !self.fresh {
            self.forces(law, pot);
        }
        let (c, g) = (self.consts, self.cfg.geom);
        let t = normal::tables();
        self.groups
            .par_iter_mut()
            .zip(self.carries.par_iter_mut())
            .zip(self.rngs.par_iter_mut())
            .zip(self.accel.par_iter())
            .with_min_len(16)
            .for_each(|(((s, carry), rngs), a)| {
                let mut xi: [Lane; D] = [[0.0; LANES]; D];
                noise.draw_all(t, rngs, &mut xi);
                scheme.advance_carry(s, &xi, &c, &LaneField(a), carry);
                if g.boundary == Boundary::Reflecting {
                    for comp in 0..D {
                        for k in 0..LANES {
                            let (x, flip) = g.reflect(s.x[comp][k]);
                            s.x[comp][k] = x;
                            if flip {
                                s.u[comp][k] = -s.u[comp][k];
                            }
                        }
                    }
                }
            });
        self.forces(law, pot);
        self.groups
            .par_iter_mut()
            .zip(self.carries.par_iter_mut())
            .zip(self.accel.par_iter())
            .with_min_len(16)
            .for_each(|((s, carry), a)| scheme.finish_carry(s, &c, &LaneField(a), carry));
    }
}

/// Runs the soft-sphere system (pair strength `eps`, diameter `sigma`) with a built-in scheme
/// and no external potential; dimension and scheme matched once.
///
/// ```
/// use granvdf_langevin::{interact::{run_soft, InteractConfig}, scheme::SchemeKind};
/// let mut cfg = InteractConfig::default();
/// cfg.base.dim = 2;
/// cfg.base.particles = 64;
/// (cfg.base.steps, cfg.base.burn_in, cfg.base.dt) = (400, 0, 0.05);
/// let out = run_soft(&cfg, SchemeKind::Strang, 1.0, 0.5, &|_| {}).unwrap();
/// assert_eq!(out.chunks.len(), 64);
/// assert!((out.var_component().value - 3.0).abs() < 1.0);
/// ```
pub fn run_soft(
    cfg: &InteractConfig,
    kind: SchemeKind,
    eps: f64,
    sigma: f64,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Outcome, LangevinError> {
    fn with_dim<const D: usize>(
        cfg: &InteractConfig,
        kind: SchemeKind,
        law: &SoftSphere,
        p: &(dyn Fn(u64) + Sync),
    ) -> Result<Outcome, LangevinError> {
        match kind {
            SchemeKind::Em => run_interacting::<D, _, _, _>(cfg, &EulerMaruyama, law, &Free, p),
            SchemeKind::Exact => run_interacting::<D, _, _, _>(cfg, &ExactFriction, law, &Free, p),
            SchemeKind::Strang => run_interacting::<D, _, _, _>(cfg, &Strang, law, &Free, p),
        }
    }
    check_range("pair eps", eps, 0.0, f64::MAX, "eps >= 0 and finite")?;
    check_positive("pair sigma", sigma)?;
    let law = SoftSphere { eps, sigma };
    crate::error::check_dim(cfg.base.dim)?;
    match cfg.base.dim {
        1 => with_dim::<1>(cfg, kind, &law, progress),
        2 => with_dim::<2>(cfg, kind, &law, progress),
        _ => with_dim::<3>(cfg, kind, &law, progress),
    }
}

/// Runs an interacting system with any scheme, pair law and external potential in dimension
/// `D` (= `cfg.base.dim`): burn-in, then `steps` measured steps, the
/// observables of the independent ensemble ([`crate::observe`]) over all particles, one
/// accumulator per block of `base.time_blocks`.
/// `progress` is called with the particle-steps of each finished step.
pub fn run_interacting<const D: usize, S: Scheme, L: PairLaw, P: Potential<D>>(
    cfg: &InteractConfig,
    scheme: &S,
    law: &L,
    pot: &P,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Outcome, LangevinError> {
    let mut sys = System::<D>::new(cfg, law.cutoff())?;
    let b = &cfg.base;
    let o = &b.observe;
    let n = sys.n;
    let ng = sys.groups.len();
    let active = |g: usize| LANES.min(n - g * LANES);
    let mut moments: Vec<LaneMoments> = (0..ng).map(|g| LaneMoments::new(active(g))).collect();
    let mut rings: Vec<CorrRing<D>> = (0..ng).map(|_| CorrRing::new(o.corr_lags)).collect();
    let mut paths = Path::for_group(0, n, o.paths);
    let record_path = |paths: &mut Vec<Path>, sys: &System<D>, step: usize| {
        for p in paths.iter_mut() {
            p.push_lane(
                &sys.groups[p.index / LANES],
                p.index % LANES,
                step as f64 * b.dt,
            );
        }
    };
    record_path(&mut paths, &sys, 0);
    let blocks = b.time_blocks;
    let mut chunks = Vec::with_capacity(blocks);
    let mut acc = Accum::new(o);
    let block_of = |m: usize| (m - 1) * blocks / b.steps.max(1);
    for step in 1..=b.burn_in + b.steps {
        sys.step(scheme, law, pot);
        if step > b.burn_in {
            let m = step - b.burn_in;
            for (g, s) in sys.groups.iter().enumerate() {
                if m.is_multiple_of(o.sample_every) {
                    moments[g].record(s, sys.carries[g].speed());
                }
                if m.is_multiple_of(o.hist_every) {
                    acc.record_histograms(s, sys.carries[g].speed(), active(g), o);
                }
                if o.corr_lags > 0 && m.is_multiple_of(o.corr_every) {
                    rings[g].record(s, active(g), &mut acc);
                }
            }
            if m == b.steps || block_of(m + 1) != block_of(m) {
                for (g, mom) in moments.iter_mut().enumerate() {
                    mom.flush(&mut acc);
                    *mom = LaneMoments::new(active(g));
                }
                chunks.push(std::mem::replace(&mut acc, Accum::new(o)));
            }
        }
        if !paths.is_empty() && step % o.path_every == 0 {
            record_path(&mut paths, &sys, step);
        }
        progress(n as u64);
    }
    let mut total = Accum::new(o);
    chunks.iter().for_each(|c| total.merge(c));
    let mut final_velocities = Vec::new();
    if o.keep_final {
        for i in 0..sys.n {
            let (g, k) = (i / LANES, i % LANES);
            final_velocities.extend((0..D).map(|c| sys.groups[g].u[c][k]));
        }
    }
    Ok(Outcome {
        config: b.clone(),
        chunks,
        total,
        paths,
        final_velocities,
    })
}
