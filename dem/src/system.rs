//! The DEM system: configuration, construction with validation, and read access for observers.

use crate::contact::ContactParams;
use crate::container::Container;
use crate::error::DemError;
use crate::grid::{build_pairs, FixedEntry, PairBins, StaticGrid};
use crate::math::{Real, V3};
use crate::state::{Body, FixedList, PairList, PropTable, Props, Slab};
use crate::team::{map_sphere_chunks, map_sphere_chunks_of};
use serde::{Deserialize, Serialize};

/// Time-integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Second-order Adams-Bashforth for positions, velocities and spins, first step Euler (the letter's).
    Ab2,
    /// Velocity Verlet (forces evaluated with the half-step velocities).
    Verlet,
}

impl Scheme {
    /// The scheme's name as scene files spell it.
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::Ab2 => "ab2",
            Scheme::Verlet => "verlet",
        }
    }
}

/// Contact coefficients per family: mobile pairs, mobile-fixed sphere, and the three wall families.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Families {
    pub pair: ContactParams,
    pub fixed: ContactParams,
    pub bottom: ContactParams,
    pub top: ContactParams,
    pub side: ContactParams,
}

impl Families {
    /// The same coefficients for every family.
    pub fn uniform(p: ContactParams) -> Families {
        Families {
            pair: p,
            fixed: p,
            bottom: p,
            top: p,
            side: p,
        }
    }
    fn all(&self) -> [(&'static str, &ContactParams); 5] {
        [
            ("contact.pair", &self.pair),
            ("contact.fixed", &self.fixed),
            ("contact.bottom", &self.bottom),
            ("contact.top", &self.top),
            ("contact.side", &self.side),
        ]
    }
}

/// Everything but the spheres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SystemConfig {
    /// Time step (sqrt(d/g)).
    pub dt: Real,
    pub scheme: Scheme,
    /// Gravitational acceleration g along -z (g = 1 in the letter's units).
    pub gravity: Real,
    pub container: Container,
    pub families: Families,
    /// Neighbour-list skin (d): pairs within r_i + r_j + skin are listed; the list is rebuilt when a
    /// sphere has moved more than skin/2.
    pub skin: Real,
    /// Reorder the spheres in memory by their place at each list rebuild, so neighbours in space
    /// are neighbours in memory (fewer cache misses; results identical up to summation order).
    pub spatial_sort: bool,
}

/// A mobile sphere as the user gives it (lab frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    pub x: V3,
    pub v: V3,
    pub w: V3,
    /// Diameter (d); mass d^3.
    pub d: Real,
}

/// A sphere glued to the container, position in the box frame (bottom plate at z = 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FixedSphere {
    pub x: V3,
    pub d: Real,
}

/// Counters the engine keeps (diagnostics, and proofs in tests of what was integrated).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub neighbor_rebuilds: u64,
    /// Particle-steps in which the spin was integrated (0 when no family has tangential forces).
    pub rotation_updates: u64,
    /// Fixed-sphere contacts beyond the per-sphere history slots (their spring restarts at 0).
    pub fixed_slot_overflows: u64,
}

/// The DEM system and its solver state.
pub struct System {
    pub(crate) cfg: SystemConfig,
    pub(crate) bodies: Vec<Body>,
    pub(crate) props: PropTable,
    pub(crate) slabs: Vec<Slab>,
    /// Per sphere, the walls touched at the last evaluation ([`crate::state::WALL_BITS`]) and
    /// whether its fixed slots hold a spring ([`crate::state::FIXED_HELD`]), apart from the slabs
    /// so that a free sphere reads one byte, not a slab's cache lines.
    pub(crate) wall_touch: Vec<u8>,
    pub(crate) pairs: PairList,
    pub(crate) pair_out: Vec<[V3; 3]>,
    pub(crate) fixed: Vec<FixedSphere>,
    pub(crate) sgrid: Option<StaticGrid>,
    pub(crate) fixed_list: FixedList,
    pub(crate) rotation: bool,
    pub(crate) time: Real,
    pub(crate) steps: u64,
    pub(crate) started: bool,
    pub(crate) counters: Counters,
    /// Identity (input index) of the sphere in each storage slot, and its inverse.
    pub(crate) ids: Vec<u32>,
    pub(crate) slot_of: Vec<u32>,
    /// Largest squared box-frame displacement from the list positions, measured by the last pass
    /// for the next list check (None: compute it there).
    pub(crate) max_disp2: Option<Real>,
    /// Each team thread's share of the work weight in the next block, from the busy times it
    /// measured (equal at first): it moves only who computes what, never a result.
    pub(crate) team_share: Vec<f64>,
    /// One thread or the whole team for the next block, from the blocks' timings.
    pub(crate) team: crate::team::TeamChoice,
    /// The arrays the spatial sort gathers the bodies and slabs into, then swaps in: kept from
    /// one rebuild to the next, so that a sort neither allocates nor clears 464 bytes a sphere.
    pub(crate) spare: (Vec<Body>, Vec<Slab>),
}

/// The family with the shortest collision time for the smallest mass: its name, its parameters
/// and t_c.
fn shortest_collision(
    cfg: &SystemConfig,
    m_min: Real,
    has_pairs: bool,
    has_fixed: bool,
) -> Option<(&'static str, ContactParams, Real)> {
    let f = &cfg.families;
    let top = cfg.container.height.is_some();
    let mut cands: Vec<(&'static str, &ContactParams, Option<Real>)> = vec![
        ("contact.bottom", &f.bottom, None),
        ("contact.side", &f.side, None),
    ];
    if top {
        cands.push(("contact.top", &f.top, None));
    }
    if has_pairs {
        cands.push(("contact.pair", &f.pair, Some(m_min)));
    }
    if has_fixed {
        cands.push(("contact.fixed", &f.fixed, None));
    }
    // the most restrictive family sets the limit (and is the one the message names)
    let mut worst: Option<(&'static str, ContactParams, Real)> = None;
    for (name, p, mj) in cands {
        let mred = mj.map_or(m_min, |mj| m_min * mj / (m_min + mj));
        let tc = p
            .collision_time(m_min, mj)
            .unwrap_or(std::f64::consts::PI * (mred / p.kn).sqrt());
        if worst.is_none_or(|w| tc < w.2) {
            worst = Some((name, *p, tc));
        }
    }
    worst
}

/// Refuses a dt above a tenth of the shortest collision time.
fn check_time_step(
    cfg: &SystemConfig,
    m_min: Real,
    has_pairs: bool,
    has_fixed: bool,
) -> Result<(), DemError> {
    if let Some((name, p, tc)) = shortest_collision(cfg, m_min, has_pairs, has_fixed) {
        let limit = tc / 10.0;
        if cfg.dt > limit {
            return Err(DemError::TimeStepTooLarge {
                dt: cfg.dt,
                family: name.to_string(),
                kn: p.kn,
                eta_n: p.eta_n,
                mass: m_min,
                t_c: tc,
                limit,
            });
        }
    }
    Ok(())
}

/// Refuses a time step, gravity or neighbour skin that is not a positive (gravity: non-negative)
/// finite number, a bad container and bad contact coefficients of any family.
fn validate_config(cfg: &SystemConfig) -> Result<(), DemError> {
    if !(cfg.dt > 0.0 && cfg.dt.is_finite()) {
        return Err(DemError::range("dt", cfg.dt, "must be > 0 and finite"));
    }
    if !(cfg.gravity >= 0.0 && cfg.gravity.is_finite()) {
        return Err(DemError::range(
            "gravity",
            cfg.gravity,
            "must be >= 0 and finite",
        ));
    }
    if !(cfg.skin > 0.0 && cfg.skin.is_finite()) {
        return Err(DemError::range(
            "neighbor_skin",
            cfg.skin,
            "must be > 0 and finite",
        ));
    }
    cfg.container.validate()?;
    for (name, p) in cfg.families.all() {
        p.validate(name)?;
    }
    Ok(())
}

/// Refuses a mobile sphere with a diameter that is not positive and finite or a non-finite
/// position, velocity or spin, and a fixed sphere with a bad diameter (the first one found).
fn validate_spheres(spheres: &[Sphere], fixed: &[FixedSphere]) -> Result<(), DemError> {
    for (i, s) in spheres.iter().enumerate() {
        if !(s.d > 0.0 && s.d.is_finite()) {
            return Err(DemError::range(
                format!("sphere[{i}].d"),
                s.d,
                "must be > 0",
            ));
        }
        let fin = |v: V3| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
        if !(fin(s.x) && fin(s.v) && fin(s.w)) {
            return Err(DemError::Invalid(format!(
                "sphere {i} has a non-finite position, velocity or spin"
            )));
        }
    }
    for (i, s) in fixed.iter().enumerate() {
        if !(s.d > 0.0 && s.d.is_finite()) {
            return Err(DemError::range(format!("fixed[{i}].d"), s.d, "must be > 0"));
        }
    }
    Ok(())
}

/// The search grid of the fixed spheres (cells of 1 d, reach the largest mobile radius `rmax`
/// plus the skin, d); None without fixed spheres.
fn fixed_grid(cfg: &SystemConfig, fixed: &[FixedSphere], rmax: Real) -> Option<StaticGrid> {
    (!fixed.is_empty()).then(|| {
        let list: Vec<(V3, Real)> = fixed.iter().map(|f| (f.x, 0.5 * f.d)).collect();
        StaticGrid::new(
            &list,
            cfg.container.lx,
            cfg.container.ly,
            rmax + cfg.skin,
            1.0,
        )
    })
}

/// Whether spins must be integrated: some family that can touch a sphere (the top board only
/// with a board, pairs only with two mobile spheres, ...) has tangential forces.
fn needs_rotation(cfg: &SystemConfig, mobile: usize, fixed: usize) -> bool {
    let f = &cfg.families;
    let mut rotation = f.bottom.has_tangential() || f.side.has_tangential();
    rotation |= cfg.container.height.is_some() && f.top.has_tangential();
    rotation |= mobile > 1 && f.pair.has_tangential();
    rotation |= fixed != 0 && f.fixed.has_tangential();
    rotation
}

impl System {
    /// Builds a system, refusing bad parameters, a too large dt and overlapping initial spheres.
    pub fn new(
        cfg: SystemConfig,
        spheres: &[Sphere],
        fixed: &[FixedSphere],
    ) -> Result<System, DemError> {
        validate_config(&cfg)?;
        validate_spheres(spheres, fixed)?;
        let m_min = spheres
            .iter()
            .map(|s| s.d.powi(3))
            .fold(Real::INFINITY, Real::min);
        if spheres.is_empty() {
            return Err(DemError::Invalid(
                "a scene needs at least one mobile sphere".into(),
            ));
        }
        check_time_step(&cfg, m_min, spheres.len() > 1, !fixed.is_empty())?;
        let props = PropTable::new(spheres.iter().map(|s| Props::of_diameter(s.d)).collect());
        let bodies: Vec<Body> = spheres
            .iter()
            .map(|s| Body {
                x: s.x,
                v: s.v,
                w: s.w,
                ..Default::default()
            })
            .collect();
        let rmax = props.iter().map(|p| p.r).fold(0.0, Real::max);
        let sgrid = fixed_grid(&cfg, fixed, rmax);
        let rotation = needs_rotation(&cfg, spheres.len(), fixed.len());
        let mut sys = System {
            cfg,
            slabs: vec![Slab::default(); bodies.len()],
            wall_touch: vec![0; bodies.len()],
            bodies,
            props,
            pairs: PairList::default(),
            pair_out: Vec::new(),
            fixed: fixed.to_vec(),
            sgrid,
            fixed_list: FixedList::default(),
            rotation,
            time: 0.0,
            steps: 0,
            started: false,
            counters: Counters::default(),
            ids: (0..spheres.len() as u32).collect(),
            slot_of: (0..spheres.len() as u32).collect(),
            max_disp2: None,
            team_share: Vec::new(),
            team: Default::default(),
            spare: (Vec::new(), Vec::new()),
        };
        sys.check_overlaps()?;
        sys.rebuild_pairs();
        Ok(sys)
    }

    fn check_overlaps(&self) -> Result<(), DemError> {
        let x: Vec<V3> = self.bodies.iter().map(|b| b.x).collect();
        let r: Vec<Real> = self.props.iter().map(|p| p.r).collect();
        let (mut pi, mut pj) = (Vec::new(), Vec::new());
        build_pairs(&x, &r, 1e-12, &mut pi, &mut pj);
        for (&i, &j) in pi.iter().zip(&pj) {
            let (i, j) = (i as usize, j as usize);
            let dist = (x[i] - x[j]).norm();
            let rsum = r[i] + r[j];
            if dist < rsum {
                return Err(DemError::Overlap {
                    i,
                    j,
                    overlap: rsum - dist,
                    dist,
                    rsum,
                });
            }
        }
        let c = &self.cfg.container;
        let (zc, _) = c.drive.at(0.0);
        for (i, (p, rr)) in x.iter().zip(&r).enumerate() {
            let zb = p.z - zc;
            // a resting contact (overlap up to 1 % of the radius) is allowed
            let out = c
                .wall_overlaps(p.x, p.y, zb, *rr)
                .iter()
                .any(|&o| o > 0.01 * rr);
            if out {
                return Err(DemError::OutsideBox {
                    i,
                    x: p.x,
                    y: p.y,
                    z: p.z,
                    r: *rr,
                });
            }
            if let Some(g) = &self.sgrid {
                let pb = V3::new(p.x, p.y, zb);
                let mut hit = None;
                g.for_candidates(pb, *rr, |e| {
                    let dist = (pb - V3::new(e.x, e.y, e.z)).norm();
                    if dist < rr + e.r && hit.is_none() {
                        hit = Some((e.id, rr + e.r - dist));
                    }
                });
                if let Some((id, ov)) = hit {
                    return Err(DemError::Invalid(format!(
                        "initial sphere {i} overlaps fixed sphere {id} by {ov:.3e}; move it"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Rebuilds the mobile-pair list (keeping the springs of surviving pairs) and the fixed-sphere
    /// candidate lists.
    pub(crate) fn rebuild_pairs(&mut self) {
        self.rebuild_pairs_at(self.time);
    }

    /// [`System::rebuild_pairs`] with the box at its position of time `t`.
    pub(crate) fn rebuild_pairs_at(&mut self, t: Real) {
        if self.cfg.spatial_sort && self.bodies.len() >= 64 {
            self.spatial_sort();
        }
        let x: Vec<V3> = self.bodies.iter().map(|b| b.x).collect();
        let r: Vec<Real> = self.props.iter().map(|p| p.r).collect();
        let (zc, _) = self.cfg.container.drive.at(t);
        let x_ref: Vec<V3> = x.iter().map(|p| V3::new(p.x, p.y, p.z - zc)).collect();
        // the pair search and the fixed-sphere candidates, chunk by chunk, in one team job
        let bins = PairBins::new(&x, &r, self.cfg.skin);
        let grid = self.sgrid.as_ref();
        let passes = if grid.is_some() { 2 } else { 1 };
        let mut parts = map_sphere_chunks_of(x.len(), passes, |pass, spheres| match (pass, grid) {
            (0, _) => Part::Pairs(
                bins.as_ref()
                    .map_or_else(Default::default, |b| b.pairs_of(spheres)),
            ),
            (_, Some(g)) => Part::Fixed(self.fixed_candidates(g, &x_ref, spheres)),
            (_, None) => unreachable!("a second pass only with fixed spheres"),
        })
        .into_iter();
        let (mut ni, mut nj) = (Vec::new(), Vec::new());
        for p in parts.next().unwrap_or_default() {
            let Part::Pairs((ci, cj)) = p else {
                unreachable!("pass 0 is the pair search")
            };
            ni.extend_from_slice(&ci);
            nj.extend_from_slice(&cj);
        }
        let fixed: Vec<_> = (parts.next().unwrap_or_default().into_iter())
            .map(|p| {
                let Part::Fixed(f) = p else {
                    unreachable!("pass 1 is the fixed-sphere search")
                };
                f
            })
            .collect();
        self.pairs.replace(ni, nj, x.len());
        self.pairs.x_ref = x_ref;
        self.pair_out.resize(self.pairs.i.len(), [V3::ZERO; 3]);
        if grid.is_some() {
            self.fill_fixed_list(fixed);
        }
        self.counters.neighbor_rebuilds += 1;
    }

    /// Fixed spheres within reach + skin of each mobile sphere's box-frame reference position.
    pub(crate) fn rebuild_fixed_list(&mut self) {
        let Some(g) = &self.sgrid else { return };
        let x_ref = &self.pairs.x_ref;
        // by chunks of spheres (in parallel for many), joined in order
        let parts = map_sphere_chunks(x_ref.len(), |spheres| {
            self.fixed_candidates(g, x_ref, spheres)
        });
        self.fill_fixed_list(parts);
    }

    /// The fixed-sphere candidates in the grid `g` of the spheres in `spheres` (box-frame
    /// positions `x_ref`): the count of each sphere, and the entries of all in order.
    fn fixed_candidates(
        &self,
        g: &StaticGrid,
        x_ref: &[V3],
        spheres: std::ops::Range<usize>,
    ) -> (Vec<u32>, Vec<FixedEntry>) {
        let (mut counts, mut entries) = (Vec::with_capacity(spheres.len()), Vec::new());
        let (skin, props) = (self.cfg.skin, &self.props);
        for i in spheres {
            let (pb, r) = (x_ref[i], props[i].r);
            let before = entries.len();
            g.for_candidates(pb, r + skin, |e| {
                let reach = r + e.r + skin;
                if (pb - V3::new(e.x, e.y, e.z)).norm2() < reach * reach {
                    entries.push(*e);
                }
            });
            counts.push((entries.len() - before) as u32);
        }
        (counts, entries)
    }

    /// The fixed-sphere lists from the chunks' candidates, in sphere order.
    fn fill_fixed_list(&mut self, parts: Vec<(Vec<u32>, Vec<FixedEntry>)>) {
        let fl = &mut self.fixed_list;
        fl.start.clear();
        fl.entries.clear();
        fl.start.push(0);
        for (counts, entries) in parts {
            let mut at = fl.entries.len() as u32;
            for c in counts {
                at += c;
                fl.start.push(at);
            }
            fl.entries.extend_from_slice(&entries);
        }
    }

    /// The largest dt the system accepts: a tenth of its shortest collision time.
    pub fn time_step_limit(&self) -> Real {
        let m_min = self
            .props
            .iter()
            .map(|p| p.m)
            .fold(Real::INFINITY, Real::min);
        shortest_collision(
            &self.cfg,
            m_min,
            self.bodies.len() > 1,
            !self.fixed.is_empty(),
        )
        .map_or(Real::INFINITY, |w| w.2 / 10.0)
    }
    /// The configuration.
    pub fn config(&self) -> &SystemConfig {
        &self.cfg
    }
    /// Simulated time (sqrt(d/g)).
    pub fn time(&self) -> Real {
        self.time
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Number of mobile spheres.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }
    /// Whether there is no mobile sphere (never, for a built system).
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }
    /// Whether spins are integrated (false when no family has a tangential force).
    pub fn integrates_rotation(&self) -> bool {
        self.rotation
    }
    /// Whether a static grid of fixed spheres exists (false for scenes without fixed spheres).
    pub fn has_fixed_grid(&self) -> bool {
        self.sgrid.is_some()
    }
    pub fn counters(&self) -> Counters {
        self.counters
    }
    #[inline]
    fn slot(&self, id: usize) -> usize {
        self.slot_of[id] as usize
    }
    /// Position of sphere `id` (its index in the input; lab frame).
    pub fn position(&self, id: usize) -> V3 {
        self.bodies[self.slot(id)].x
    }
    pub fn velocity(&self, id: usize) -> V3 {
        self.bodies[self.slot(id)].v
    }
    pub fn spin(&self, id: usize) -> V3 {
        self.bodies[self.slot(id)].w
    }
    pub fn radius(&self, id: usize) -> Real {
        self.props[self.slot(id)].r
    }
    pub fn mass(&self, id: usize) -> Real {
        self.props[self.slot(id)].m
    }
    /// Moment of inertia of sphere `id`, m d^2 / 10.
    pub fn inertia(&self, id: usize) -> Real {
        1.0 / self.props[self.slot(id)].inv_i
    }
    /// Calls `f(id, position, velocity, spin, radius)` for every sphere in id order.
    pub fn for_each_sphere(&self, mut f: impl FnMut(usize, V3, V3, V3, Real)) {
        for id in 0..self.bodies.len() {
            let s = self.slot(id);
            f(
                id,
                self.bodies[s].x,
                self.bodies[s].v,
                self.bodies[s].w,
                self.props[s].r,
            );
        }
    }
    /// The fixed spheres (box frame).
    pub fn fixed(&self) -> &[FixedSphere] {
        &self.fixed
    }
    /// Container position and velocity now.
    pub fn container_at_now(&self) -> (Real, Real) {
        self.cfg.container.drive.at(self.time)
    }
    /// Sets the velocity of sphere i (for prepared collisions in tests and tools).
    pub fn set_velocity(&mut self, id: usize, v: V3) {
        let s = self.slot(id);
        self.bodies[s].v = v;
    }
}

impl System {
    /// Diagnostic (O(N^2 + N F)): the number of touching sphere pairs and sphere-fixed contacts
    /// that the neighbour lists do not hold. Always 0 unless the list invariant is broken.
    pub fn missing_contacts(&self) -> usize {
        let n = self.bodies.len();
        let mut listed = std::collections::HashSet::new();
        for (&i, &j) in self.pairs.i.iter().zip(&self.pairs.j) {
            listed.insert((i, j));
        }
        let mut missing = 0;
        for i in 0..n {
            for j in i + 1..n {
                let r = self.props[i].r + self.props[j].r;
                if (self.bodies[i].x - self.bodies[j].x).norm2() < r * r
                    && !listed.contains(&(i as u32, j as u32))
                {
                    missing += 1;
                }
            }
        }
        let (zc, _) = self.cfg.container.drive.at(self.time);
        for (i, b) in self.bodies.iter().enumerate() {
            let pb = V3::new(b.x.x, b.x.y, b.x.z - zc);
            let list = if self.sgrid.is_some() {
                &self.fixed_list.entries
                    [self.fixed_list.start[i] as usize..self.fixed_list.start[i + 1] as usize]
            } else {
                &[]
            };
            for (id, f) in self.fixed.iter().enumerate() {
                let r = self.props[i].r + 0.5 * f.d;
                if (pb - f.x).norm2() < r * r && !list.iter().any(|e| e.id == id as u32) {
                    missing += 1;
                }
            }
        }
        missing
    }
}

/// One chunk's share of a list rebuild (see [`System::rebuild_pairs_at`]).
enum Part {
    Pairs((Vec<u32>, Vec<u32>)),
    Fixed((Vec<u32>, Vec<FixedEntry>)),
}
