//! The lid: how the scatterers under the top board are placed (arrangement, diameter law, jitter,
//! the plane of their centres), and what a lid leaves free: the board area where a mobile sphere's
//! top can touch the flat board without touching a fixed sphere, the size of the empty pocket
//! around each free point, and the connected free regions. A sphere that rises into such a pocket
//! meets only the flat board, which gives it no horizontal kick: the pockets are where a dilute
//! bed can fall into its absorbing state.

use crate::bed::rng;
use crate::error::DemError;
use crate::math::{Real, V3};
use crate::system::FixedSphere;
use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the scatterers are placed on the board.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Arrangement {
    /// Random sequential addition without overlap of the projections (default; jams near 0.547).
    #[default]
    Sequential,
    /// Independent uniform centres that may overlap (a Boolean model): `fraction` is the covered
    /// share 1 - exp(-n `<a>` / A) the count gives.
    Poisson,
    /// A square lattice filling the board, each site moved by up to `jitter` in a random direction.
    Square,
    /// A hexagonal (triangular) lattice filling the board, with the same jitter.
    Hexagonal,
    /// The positions given in `scatterers.positions` (or read from `scatterers.file`).
    Given,
}

impl Arrangement {
    /// The scene-file name.
    pub fn name(&self) -> &'static str {
        match self {
            Arrangement::Sequential => "sequential",
            Arrangement::Poisson => "poisson",
            Arrangement::Square => "square",
            Arrangement::Hexagonal => "hexagonal",
            Arrangement::Given => "given",
        }
    }
}

/// How the scatterer diameters are drawn from [min, max].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DiameterLaw {
    /// d uniform in [min, max] (default).
    #[default]
    Uniform,
    /// d^2 uniform in [min^2, max^2]: the projected area uniform.
    UniformArea,
    /// min or max, each with probability 1/2.
    Bidisperse,
}

impl DiameterLaw {
    /// One diameter from [lo, hi].
    fn draw(&self, r: &mut impl RngExt, lo: Real, hi: Real) -> Real {
        if hi <= lo {
            return lo;
        }
        match self {
            DiameterLaw::Uniform => r.random_range(lo..hi),
            DiameterLaw::UniformArea => r.random_range(lo * lo..hi * hi).sqrt(),
            DiameterLaw::Bidisperse => {
                if r.random_bool(0.5) {
                    hi
                } else {
                    lo
                }
            }
        }
    }

    /// The mean projected area pi `<d^2>` / 4 of one scatterer (d^2).
    pub fn mean_area(&self, lo: Real, hi: Real) -> Real {
        let d2 = match self {
            DiameterLaw::Uniform => (lo * lo + lo * hi + hi * hi) / 3.0,
            DiameterLaw::UniformArea | DiameterLaw::Bidisperse => 0.5 * (lo * lo + hi * hi),
        };
        0.25 * PI * d2
    }
}

/// A resolved lid: what [`place`] needs.
#[derive(Clone, Debug, PartialEq)]
pub struct LidPlan {
    pub arrangement: Arrangement,
    /// Target fraction of the board (meaning per arrangement; unused for `Given`).
    pub fraction: Real,
    /// Diameter range [min, max] (d) and law.
    pub diameter: (Real, Real),
    pub law: DiameterLaw,
    /// Largest displacement of a lattice site (d), uniform in a disc.
    pub jitter: Real,
    /// Height of the scatterer centres above the plate (d).
    pub z: Real,
    /// Given positions (x, y, d), box frame.
    pub positions: Vec<[Real; 3]>,
}

/// Most fixed spheres a generated bed may have (memory bound; the letter's largest bed has 25,000).
pub const MAX_FIXED: usize = 10_000_000;

/// Largest fraction random sequential addition is asked to reach (it jams near 0.547).
pub const SEQUENTIAL_MAX: Real = 0.5;
/// Largest covered fraction of the Poisson arrangement.
pub const POISSON_MAX: Real = 0.99;

/// The allowed fraction of each arrangement, as the error messages and `granvdf scene keys` say it.
pub fn fraction_range(a: Arrangement) -> &'static str {
    match a {
        Arrangement::Sequential => "[0, 0.5) (random sequential addition jams near 0.547)",
        Arrangement::Poisson => "[0, 0.99] (the covered share; overlaps allowed)",
        Arrangement::Square => "[0, pi/4 <d^2>/(max + 2 jitter)^2] (neighbours may not overlap)",
        Arrangement::Hexagonal => {
            "[0, pi/(2 sqrt 3) <d^2>/(max + 2 jitter)^2] (neighbours may not overlap)"
        }
        Arrangement::Given => "(set by the positions)",
    }
}

/// Places the scatterers of `plan` on a board `lx` x `ly`; returns them (box frame) and the
/// fraction of the board they cover: the projected area over the board's for the arrangements
/// without overlap (`Given`: overlaps counted twice), 1 - exp(-sum(a) / A) for `Poisson`.
pub fn place(
    lx: Real,
    ly: Real,
    plan: &LidPlan,
    seed: u64,
) -> Result<(Vec<FixedSphere>, Real), DemError> {
    check_shape(lx, ly, plan)?;
    check_fraction(plan)?;
    let area = lx * ly;
    let mean_a = plan.law.mean_area(plan.diameter.0, plan.diameter.1);
    check_count(lx, ly, plan, area, mean_a)?;
    let mut r = rng(seed, 2);
    let out: Vec<FixedSphere> = match plan.arrangement {
        Arrangement::Sequential => sequential(lx, ly, plan, &mut r)?,
        Arrangement::Poisson => poisson(lx, ly, plan, area, mean_a, &mut r),
        Arrangement::Square | Arrangement::Hexagonal => lattice(lx, ly, plan, &mut r)?,
        Arrangement::Given => given(lx, ly, plan)?,
    };
    let reached = covered_fraction(&out, plan.arrangement, area);
    Ok((out, reached))
}

/// Refuses a diameter range that does not fit the board (d), or a jitter that is negative or
/// given to an arrangement without lattice sites to move.
fn check_shape(lx: Real, ly: Real, plan: &LidPlan) -> Result<(), DemError> {
    let (lo, hi) = plan.diameter;
    if plan.arrangement != Arrangement::Given && !(lo > 0.0 && hi >= lo && hi < lx.min(ly)) {
        return Err(DemError::Invalid(format!(
            "scatterers.diameter = [{lo}, {hi}] must satisfy 0 < min <= max < box side"
        )));
    }
    if !(plan.jitter >= 0.0 && plan.jitter.is_finite()) {
        return Err(DemError::range(
            "scatterers.jitter",
            plan.jitter,
            "must be >= 0 and finite",
        ));
    }
    if plan.jitter > 0.0
        && !matches!(
            plan.arrangement,
            Arrangement::Square | Arrangement::Hexagonal
        )
    {
        return Err(DemError::Invalid(format!(
            "scatterers.jitter = {} moves lattice sites: it needs arrangement = \"square\" or \"hexagonal\" (not \"{}\")",
            plan.jitter,
            plan.arrangement.name()
        )));
    }
    Ok(())
}

/// Refuses a fraction outside what random sequential addition or the Poisson arrangement can
/// reach (the lattices check theirs where their spacing is known).
fn check_fraction(plan: &LidPlan) -> Result<(), DemError> {
    let f = plan.fraction;
    let max = match plan.arrangement {
        Arrangement::Sequential => Some((SEQUENTIAL_MAX, false)),
        Arrangement::Poisson => Some((POISSON_MAX, true)),
        _ => None,
    };
    if let Some((m, inclusive)) = max {
        if !(f >= 0.0 && (f < m || (inclusive && f <= m))) {
            return Err(DemError::range(
                "scatterers.fraction",
                f,
                format!(
                    "must be in {} for arrangement = \"{}\"",
                    fraction_range(plan.arrangement),
                    plan.arrangement.name()
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a generated lid that would take more than [`MAX_FIXED`] scatterers on the board of
/// `area` (d^2) at a mean projected area `mean_a` (d^2) each.
fn check_count(
    lx: Real,
    ly: Real,
    plan: &LidPlan,
    area: Real,
    mean_a: Real,
) -> Result<(), DemError> {
    let f = plan.fraction;
    if plan.arrangement != Arrangement::Given {
        let expected = match plan.arrangement {
            Arrangement::Poisson => -(1.0 - f).ln() * area / mean_a,
            _ => f * area / mean_a,
        };
        if expected > MAX_FIXED as Real {
            return Err(DemError::Invalid(format!(
                "scatterers: covering {f} of a {lx} x {ly} board takes about {expected:.3e} scatterers, more than the {MAX_FIXED} allowed; lower scatterers.fraction or the box"
            )));
        }
    }
    Ok(())
}

/// The Boolean model: as many independent uniform centres as cover the fraction on average
/// (overlaps allowed), each drawing its diameter, then x, then y.
fn poisson(
    lx: Real,
    ly: Real,
    plan: &LidPlan,
    area: Real,
    mean_a: Real,
    r: &mut impl RngExt,
) -> Vec<FixedSphere> {
    let (lo, hi) = plan.diameter;
    let n = (-(1.0 - plan.fraction).ln() * area / mean_a).round() as usize;
    (0..n)
        .map(|_| {
            let d = plan.law.draw(r, lo, hi);
            let rad = 0.5 * d;
            let x = r.random_range(rad..lx - rad);
            let y = r.random_range(rad..ly - rad);
            FixedSphere {
                x: V3::new(x, y, plan.z),
                d,
            }
        })
        .collect()
}

/// The given positions (x, y, d), each checked: a finite diameter > 0 and a centre on the board.
fn given(lx: Real, ly: Real, plan: &LidPlan) -> Result<Vec<FixedSphere>, DemError> {
    let mut v = Vec::with_capacity(plan.positions.len());
    for (k, p) in plan.positions.iter().enumerate() {
        let [x, y, d] = *p;
        if !(d > 0.0 && d.is_finite()) {
            return Err(DemError::range(
                format!("scatterers.positions[{k}] diameter"),
                d,
                "must be > 0 and finite",
            ));
        }
        for (name, v, side) in [("x", x, lx), ("y", y, ly)] {
            if !(0.0..=side).contains(&v) {
                return Err(DemError::range(
                    format!("scatterers.positions[{k}] {name}"),
                    v,
                    format!("must be on the board, in [0, {side}]"),
                ));
            }
        }
        v.push(FixedSphere {
            x: V3::new(x, y, plan.z),
            d,
        });
    }
    Ok(v)
}

/// The fraction of a board of `area` (d^2) the scatterers cover: their projected area over the
/// board's, or 1 - exp(-sum(a) / A) for the overlapping Poisson arrangement.
fn covered_fraction(out: &[FixedSphere], arrangement: Arrangement, area: Real) -> Real {
    let sum_a: Real = out.iter().map(|s| 0.25 * PI * s.d * s.d).sum();
    match arrangement {
        Arrangement::Poisson => 1.0 - (-sum_a / area).exp(),
        _ => sum_a / area,
    }
}

/// Random sequential addition: draws (d, x, y) until the projected area reaches the fraction.
fn sequential(
    lx: Real,
    ly: Real,
    plan: &LidPlan,
    r: &mut impl RngExt,
) -> Result<Vec<FixedSphere>, DemError> {
    let (lo, hi) = plan.diameter;
    let target = plan.fraction * lx * ly;
    let mut grid = crate::bed::DiscGrid::new(lx, ly, hi);
    let (mut out, mut area, mut fails) = (Vec::new(), 0.0, 0u64);
    while area < target {
        let d = plan.law.draw(r, lo, hi);
        let rad = 0.5 * d;
        let x = r.random_range(rad..lx - rad);
        let y = r.random_range(rad..ly - rad);
        if grid.free(x, y, rad, 0.0) {
            grid.insert(x, y, rad);
            out.push(FixedSphere {
                x: V3::new(x, y, plan.z),
                d,
            });
            area += PI * rad * rad;
            fails = 0;
        } else {
            fails += 1;
            if fails > 1_000_000 {
                return Err(DemError::Invalid(format!("scatterers: could not reach the fraction {} (stuck at {:.4}); lower scatterers.fraction", plan.fraction, area / (lx * ly))));
            }
        }
    }
    Ok(out)
}

/// The sites of a square or hexagonal lattice whose spacing gives the fraction, rounded to fill
/// the board evenly (nx columns of spacing lx / nx, ny rows of ly / ny; the hexagonal lattice's
/// odd rows shifted by half a spacing, one site shorter); then the diameters and the jitter.
fn lattice(
    lx: Real,
    ly: Real,
    plan: &LidPlan,
    r: &mut impl RngExt,
) -> Result<Vec<FixedSphere>, DemError> {
    let (lo, hi) = plan.diameter;
    let (f, j) = (plan.fraction, plan.jitter);
    let name = plan.arrangement.name();
    if !(f > 0.0 && f.is_finite()) {
        return Err(DemError::range(
            "scatterers.fraction",
            f,
            format!("must be > 0 for arrangement = \"{name}\" (remove [scatterers] for none)"),
        ));
    }
    let hex = plan.arrangement == Arrangement::Hexagonal;
    let mean_a = plan.law.mean_area(lo, hi);
    let row_ratio = if hex { 0.75f64.sqrt() } else { 1.0 };
    let a0 = (mean_a / (f * row_ratio)).sqrt();
    let nx = ((lx / a0).round() as usize).max(1);
    let ny = ((ly / (a0 * row_ratio)).round() as usize).max(1);
    let (ax, ay) = (lx / nx as Real, ly / ny as Real);
    let nearest = if hex {
        ax.min((0.25 * ax * ax + ay * ay).sqrt())
    } else {
        ax.min(ay)
    };
    let need = hi + 2.0 * j;
    if nearest < need {
        let cell = if hex { 0.75f64.sqrt() } else { 1.0 };
        let f_max = mean_a / (cell * need * need);
        return Err(DemError::range(
            "scatterers.fraction",
            f,
            format!(
                "puts the neighbours of a {name} lattice {nearest:.4} d apart, closer than the largest diameter {hi} plus twice the jitter {j} ({need:.4}): it must be at most about {f_max:.4} for this lattice (lower the fraction, the jitter or scatterers.diameter)"
            ),
        ));
    }
    let mut out = Vec::with_capacity(nx * ny);
    for row in 0..ny {
        let shifted = hex && row % 2 == 1;
        let y0 = (row as Real + 0.5) * ay;
        let (cols, x_first) = if shifted {
            (nx.saturating_sub(1).max(1), ax)
        } else {
            (nx, 0.5 * ax)
        };
        for col in 0..cols {
            let d = plan.law.draw(r, lo, hi);
            let (mut x, mut y) = (x_first + col as Real * ax, y0);
            if j > 0.0 {
                loop {
                    let (dx, dy) = (r.random_range(-j..j), r.random_range(-j..j));
                    if dx * dx + dy * dy <= j * j {
                        x += dx;
                        y += dy;
                        break;
                    }
                }
            }
            out.push(FixedSphere {
                x: V3::new(x.clamp(0.0, lx), y.clamp(0.0, ly), plan.z),
                d,
            });
        }
    }
    Ok(out)
}

/// What a lid leaves free for a mobile sphere of radius `r` pressed against the board: measured on
/// a square grid of points (the sphere's centre positions, from r to the side minus r).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LidReport {
    /// Spacing of the grid points (d) and their count along x and y.
    pub resolution: Real,
    pub nx: usize,
    pub ny: usize,
    /// Radius of the mobile sphere the lid is measured for (d).
    pub sphere_radius: Real,
    /// Share of the points where the sphere's top touches the flat board without touching a fixed
    /// sphere, and the free area (d^2) they stand for.
    #[serde(with = "crate::math::nan_null")]
    pub free_fraction: Real,
    pub free_area: Real,
    /// Pocket radius (d) of the free points (the largest disc around a point that stays free, the
    /// side walls included): 10, 50 and 90 % quantiles, mean and maximum (NaN: no free point).
    #[serde(with = "nan_null_3")]
    pub pocket_quantiles: [Real; 3],
    #[serde(with = "crate::math::nan_null")]
    pub pocket_mean: Real,
    #[serde(with = "crate::math::nan_null")]
    pub pocket_max: Real,
    /// Connected free regions (points joined to their four neighbours): count, largest area
    /// (d^2), and the largest region's share of the free area.
    pub regions: usize,
    pub largest_region_area: Real,
    #[serde(with = "crate::math::nan_null")]
    pub largest_region_share: Real,
}

/// Serde for three floats, each null in JSON when not finite.
mod nan_null_3 {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(x: &[f64; 3], s: S) -> Result<S::Ok, S::Error> {
        x.map(|v| v.is_finite().then_some(v)).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        Ok(<[Option<f64>; 3]>::deserialize(d)?.map(|v| v.unwrap_or(f64::NAN)))
    }
}

/// The measured lid and its grid: per point the pocket radius, NaN where a fixed sphere is touched
/// (row-major, y outer), for the map.
#[derive(Clone, Debug)]
pub struct LidMap {
    pub report: LidReport,
    /// Points x = r + i h, y = r + k h (h = `report.resolution`).
    pub pocket: Vec<f32>,
    /// The lid's excluded discs (x, y, radius) on the centre plane.
    pub discs: Vec<[Real; 3]>,
    /// The areas of the connected free regions (d^2), largest first.
    pub region_areas: Vec<Real>,
}

/// Grid spacing used when none is given: 0.05 d, coarser for boards wider than 100 d (at most
/// 2000 points a side).
pub fn default_resolution(lx: Real, ly: Real) -> Real {
    (lx.max(ly) / 2000.0).max(0.05)
}

/// Measures the lid for a mobile sphere of radius `r` under a board `h` above the plate: a fixed
/// sphere at (x_j, z_j) of radius r_j excludes the disc of radius
/// sqrt((r + r_j)^2 - (h - r - z_j)^2) around x_j from the centre plane z = h - r.
pub fn measure(
    lx: Real,
    ly: Real,
    h: Real,
    r: Real,
    fixed: &[FixedSphere],
    resolution: Real,
) -> Result<LidMap, DemError> {
    let g = PointGrid::new(lx, ly, r, resolution)?;
    let discs = exclusion_discs(fixed, r, h - r);
    let bins = DiscBins::new(&discs, lx, ly);
    let pocket = g.pockets(&bins);
    let (report, region_areas) = summarise(&pocket, g.nx, g.ny, g.hx * g.hy, g.hx.max(g.hy), r);
    Ok(LidMap {
        report,
        pocket,
        discs,
        region_areas,
    })
}

/// The points a lid is measured on: the centre positions of a sphere of radius `r` on a board
/// `lx` x `ly` (d), spanning [r, side - r] exactly in gx x gy spacings hx, hy (d).
struct PointGrid {
    lx: Real,
    ly: Real,
    r: Real,
    gx: usize,
    gy: usize,
    hx: Real,
    hy: Real,
    nx: usize,
    ny: usize,
}

impl PointGrid {
    /// The grid for spacings of at most `resolution` (d); refuses a bad resolution, a sphere that
    /// does not fit the board and more than 10^8 points.
    fn new(lx: Real, ly: Real, r: Real, resolution: Real) -> Result<PointGrid, DemError> {
        if !(resolution > 0.0 && resolution.is_finite()) {
            return Err(DemError::range(
                "resolution",
                resolution,
                "must be > 0 and finite",
            ));
        }
        let (wx, wy) = (lx - 2.0 * r, ly - 2.0 * r);
        if !(wx > 0.0 && wy > 0.0) {
            return Err(DemError::Invalid(format!(
                "a sphere of radius {r} does not fit a {lx} x {ly} board"
            )));
        }
        // the grid spans [r, side - r] exactly: spacings side / n, never above the one asked for
        let gx = (wx / resolution).ceil().max(1.0) as usize;
        let gy = (wy / resolution).ceil().max(1.0) as usize;
        let (hx, hy) = (wx / gx as Real, wy / gy as Real);
        let (nx, ny) = (gx + 1, gy + 1);
        if nx.saturating_mul(ny) > 100_000_000 {
            return Err(DemError::range(
                "resolution",
                resolution,
                format!("gives {nx} x {ny} points, more than 10^8: coarsen it"),
            ));
        }
        Ok(PointGrid {
            lx,
            ly,
            r,
            gx,
            gy,
            hx,
            hy,
            nx,
            ny,
        })
    }

    /// The pocket radius (d) at every point, row-major with y outer, NaN where the sphere
    /// touches a fixed sphere; the rows in parallel, each point on its own.
    fn pockets(&self, bins: &DiscBins) -> Vec<f32> {
        let PointGrid {
            lx,
            ly,
            r,
            gx,
            gy,
            hx,
            hy,
            nx,
            ny,
        } = *self;
        (0..ny)
            .into_par_iter()
            .flat_map_iter(|k| {
                let y = if k == gy { ly - r } else { r + k as Real * hy };
                (0..nx).map(move |i| {
                    let x = if i == gx { lx - r } else { r + i as Real * hx };
                    let p = bins.pocket_at(x, y, r, lx, ly);
                    if p < 0.0 {
                        f32::NAN
                    } else {
                        p as f32
                    }
                })
            })
            .collect()
    }
}

/// The discs (x, y, radius; d) the fixed spheres exclude from the centre plane `zc` of a sphere
/// of radius `r`, in the order of `fixed`; a fixed sphere out of its reach excludes none.
fn exclusion_discs(fixed: &[FixedSphere], r: Real, zc: Real) -> Vec<[Real; 3]> {
    fixed
        .iter()
        .filter_map(|f| {
            let s = r + 0.5 * f.d;
            let dz = zc - f.x.z;
            let rho2 = s * s - dz * dz;
            (rho2 > 0.0).then(|| [f.x.x, f.x.y, rho2.sqrt()])
        })
        .collect()
}

/// The exclusion discs binned by their centres into square cells at least one disc diameter
/// wide (at least 1 d), so a point's nearest disc boundary is found by a walk out in rings.
struct DiscBins<'a> {
    discs: &'a [[Real; 3]],
    rho_max: Real,
    cell: Real,
    cx: usize,
    cy: usize,
    bins: Vec<Vec<u32>>,
}

impl<'a> DiscBins<'a> {
    /// Bins `discs` over a board `lx` x `ly` (d), each cell's list in the order of `discs`.
    fn new(discs: &'a [[Real; 3]], lx: Real, ly: Real) -> DiscBins<'a> {
        let rho_max = discs.iter().map(|d| d[2]).fold(0.0, Real::max);
        let cell = (2.0 * rho_max).max(1.0);
        let (cx, cy) = (
            ((lx / cell).ceil() as usize).max(1),
            ((ly / cell).ceil() as usize).max(1),
        );
        let mut b = DiscBins {
            discs,
            rho_max,
            cell,
            cx,
            cy,
            bins: vec![Vec::new(); cx * cy],
        };
        for (k, d) in discs.iter().enumerate() {
            let at = b.cell_of(d[1], cy) * cx + b.cell_of(d[0], cx);
            b.bins[at].push(k as u32);
        }
        b
    }

    /// The cell index of coordinate `v` (d) along an axis of `n` cells, clamped to the board.
    fn cell_of(&self, v: Real, n: usize) -> usize {
        ((v / self.cell).floor().max(0.0) as usize).min(n - 1)
    }

    /// Pocket of point (x, y) for a sphere of radius `r` on a board `lx` x `ly` (d): the
    /// distance to the nearest disc boundary or side wall; negative inside a disc.
    fn pocket_at(&self, x: Real, y: Real, r: Real, lx: Real, ly: Real) -> Real {
        let (cell, cx, cy) = (self.cell, self.cx, self.cy);
        let mut best = (x - r).min(lx - r - x).min(y - r).min(ly - r - y);
        if self.discs.is_empty() {
            return best;
        }
        let (ix, iy) = (self.cell_of(x, cx) as isize, self.cell_of(y, cy) as isize);
        let mut ring = 0isize;
        loop {
            // a disc centre in this ring or beyond is at least (ring - 1) cells away
            if ring > 0 && (ring - 1) as Real * cell - self.rho_max >= best {
                return best;
            }
            if self.ring_nearest(x, y, (ix, iy), ring, &mut best) {
                return best;
            }
            let beyond = ix - ring <= 0
                && iy - ring <= 0
                && ix + ring >= cx as isize - 1
                && iy + ring >= cy as isize - 1;
            if beyond {
                return best;
            }
            ring += 1;
        }
    }

    /// Lowers `best` to the distance from (x, y) to the boundary of any disc binned in the ring
    /// of cells `ring` away from cell `(ix, iy)` that is nearer; true if (x, y) is inside one.
    fn ring_nearest(
        &self,
        x: Real,
        y: Real,
        (ix, iy): (isize, isize),
        ring: isize,
        best: &mut Real,
    ) -> bool {
        let (cx, cy) = (self.cx, self.cy);
        let mut inside = false;
        for jy in (iy - ring)..=(iy + ring) {
            if jy < 0 || jy >= cy as isize {
                continue;
            }
            let edge_row = jy == iy - ring || jy == iy + ring;
            let step = if edge_row { 1 } else { (2 * ring).max(1) };
            let mut jx = ix - ring;
            while jx <= ix + ring {
                if jx >= 0 && jx < cx as isize {
                    for &k in &self.bins[jy as usize * cx + jx as usize] {
                        let d = &self.discs[k as usize];
                        let g = ((x - d[0]).powi(2) + (y - d[1]).powi(2)).sqrt() - d[2];
                        if g < *best {
                            *best = g;
                            inside |= g < 0.0;
                        }
                    }
                }
                jx += step;
            }
        }
        inside
    }
}

/// The report of a pocket grid (free share, pocket quantiles, 4-connected free regions) and the
/// regions' areas, largest first.
fn summarise(
    pocket: &[f32],
    nx: usize,
    ny: usize,
    cell_area: Real,
    h: Real,
    r: Real,
) -> (LidReport, Vec<Real>) {
    let mut free: Vec<Real> = pocket
        .iter()
        .filter(|p| !p.is_nan())
        .map(|&p| p as Real)
        .collect();
    let n_free = free.len();
    let free_fraction = n_free as Real / pocket.len() as Real;
    let free_area = free_fraction * (nx - 1) as Real * (ny - 1) as Real * cell_area;
    free.sort_by(|a, b| a.total_cmp(b));
    let q = |p: Real| {
        if free.is_empty() {
            Real::NAN
        } else {
            free[((p * (free.len() - 1) as Real).round() as usize).min(free.len() - 1)]
        }
    };
    let pocket_mean = if free.is_empty() {
        Real::NAN
    } else {
        free.iter().sum::<Real>() / free.len() as Real
    };
    let pocket_max = free.last().copied().unwrap_or(Real::NAN);
    let sizes = region_sizes(pocket, nx, ny);
    // a region's area: its share of the points times the area they span
    let total_area = (nx - 1) as Real * (ny - 1) as Real * cell_area;
    let mut region_areas: Vec<Real> = sizes
        .iter()
        .map(|&s| s as Real / pocket.len() as Real * total_area)
        .collect();
    region_areas.sort_by(|a, b| b.total_cmp(a));
    let largest = region_areas.first().copied().unwrap_or(0.0);
    let report = LidReport {
        resolution: h,
        nx,
        ny,
        sphere_radius: r,
        free_fraction,
        free_area,
        pocket_quantiles: [q(0.1), q(0.5), q(0.9)],
        pocket_mean,
        pocket_max,
        regions: region_areas.len(),
        largest_region_area: largest,
        largest_region_share: if free_area > 0.0 {
            largest / free_area
        } else {
            Real::NAN
        },
    };
    (report, region_areas)
}

/// The point counts of the connected free regions of an `nx` x `ny` pocket grid (free: not NaN;
/// points joined to their four neighbours), by a flood fill, in the order of their first point.
fn region_sizes(pocket: &[f32], nx: usize, ny: usize) -> Vec<usize> {
    let mut label = vec![u32::MAX; pocket.len()];
    let mut sizes: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..pocket.len() {
        if pocket[start].is_nan() || label[start] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut size = 0;
        label[start] = id;
        stack.push(start);
        while let Some(p) = stack.pop() {
            size += 1;
            let (i, k) = (p % nx, p / nx);
            let mut visit = |q: usize| {
                if !pocket[q].is_nan() && label[q] == u32::MAX {
                    label[q] = id;
                    stack.push(q);
                }
            };
            if i > 0 {
                visit(p - 1);
            }
            if i + 1 < nx {
                visit(p + 1);
            }
            if k > 0 {
                visit(p - nx);
            }
            if k + 1 < ny {
                visit(p + nx);
            }
        }
        sizes.push(size);
    }
    sizes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(a: Arrangement, f: Real) -> LidPlan {
        LidPlan {
            arrangement: a,
            fraction: f,
            diameter: (0.6, 0.8),
            law: DiameterLaw::Uniform,
            jitter: 0.0,
            z: 1.95,
            positions: Vec::new(),
        }
    }

    #[test]
    fn scatterers_reach_their_target_fraction_without_overlap() {
        let l = crate::bed::box_side(&vec![1.0; 1000], 0.065);
        let (s, phi) = place(l, l, &plan(Arrangement::Sequential, 0.21), 1).unwrap();
        assert!(
            phi >= 0.21 && phi < 0.21 + 0.8 * 0.8 / (l * l),
            "fraction {phi}"
        );
        assert!(
            (6300..6900).contains(&s.len()),
            "about 6600 scatterers for N = 1000: {}",
            s.len()
        );
        for (a, p) in s.iter().enumerate() {
            assert!(p.d >= 0.6 && p.d <= 0.8 && (p.x.z - 1.95).abs() < 1e-12);
            for q in &s[a + 1..] {
                let dist = (p.x.x - q.x.x).hypot(p.x.y - q.x.y);
                assert!(dist >= 0.5 * (p.d + q.d) - 1e-12);
            }
        }
    }

    #[test]
    fn a_lid_without_fixed_spheres_is_all_free_and_one_region() {
        let m = measure(20.0, 12.0, 1.8, 0.5, &[], 0.1).unwrap();
        let rep = &m.report;
        assert_eq!(rep.free_fraction, 1.0);
        assert_eq!(rep.regions, 1);
        assert!(
            (rep.free_area - 19.0 * 11.0).abs() < 1e-9,
            "{}",
            rep.free_area
        );
        // the largest pocket is the distance from the centre to the nearer side wall's reach
        assert!((rep.pocket_max - 5.5).abs() < 1e-9, "{}", rep.pocket_max);
    }

    #[test]
    fn a_square_lattice_gives_the_pocket_radius_of_its_geometry() {
        // sites at (1, 1) + 2 (i, j), spheres of diameter 0.8 at 0.15 above a board at 1.8: each
        // excludes rho = sqrt(0.9^2 - 0.65^2) around its site on the plane of a unit sphere's
        // centre; the cell centres (2 i, 2 j) are grid points, the farthest from every site
        let fixed: Vec<FixedSphere> = (0..10)
            .flat_map(|i| {
                (0..10).map(move |j| FixedSphere {
                    x: V3::new(1.0 + 2.0 * i as Real, 1.0 + 2.0 * j as Real, 1.95),
                    d: 0.8,
                })
            })
            .collect();
        let m = measure(20.0, 20.0, 1.8, 0.5, &fixed, 1.0 / 16.0).unwrap();
        let rho = (0.9f64 * 0.9 - 0.65 * 0.65).sqrt();
        let expected = 2f64.sqrt() - rho;
        assert!(
            (m.report.pocket_max - expected).abs() < 1e-6,
            "{} against {expected}",
            m.report.pocket_max
        );
        // the free share is 1 - pi rho^2 / 4 up to the grid and the walls' half cells
        let ideal = 1.0 - PI * rho * rho / 4.0;
        assert!(
            (m.report.free_fraction - ideal).abs() < 0.03,
            "{} against {ideal}",
            m.report.free_fraction
        );
        // the exclusion discs do not touch (rho < 1): the free points form one region, less the
        // four corners, each a pocket the corner site cuts off (the corner point is sqrt(1/2)
        // from the site, more than rho, its neighbours along the walls less)
        assert_eq!(m.report.regions, 5);
        assert!(m.report.largest_region_share > 0.999);
    }

    #[test]
    fn a_lattice_dense_enough_to_leave_no_pocket_gives_zero_free_area() {
        // rho >= spacing / sqrt 2 covers every point of the plane
        let fixed: Vec<FixedSphere> = (0..21)
            .flat_map(|i| {
                (0..21).map(move |j| FixedSphere {
                    x: V3::new(0.5 * i as Real, 0.5 * j as Real, 1.3),
                    d: 0.8,
                })
            })
            .collect();
        // a sphere centre at 1.3 meets each scatterer head on: rho = 0.9 > 0.5 / sqrt 2
        let m = measure(10.0, 10.0, 1.8, 0.5, &fixed, 0.05).unwrap();
        assert_eq!(m.report.free_fraction, 0.0);
        assert_eq!(m.report.regions, 0);
        assert!(m.report.pocket_max.is_nan());
    }

    #[test]
    fn lattices_hold_their_fraction_and_refuse_overlapping_neighbours() {
        for a in [Arrangement::Square, Arrangement::Hexagonal] {
            let (s, phi) = place(60.0, 60.0, &plan(a, 0.3), 1).unwrap();
            // the rounding of the site count moves the fraction by a few per cent at most
            assert!((phi - 0.3).abs() < 0.02, "{a:?}: {phi}");
            let gap = min_gap(&s);
            assert!(gap >= -1e-12, "{a:?}: {gap}");
            let e = place(60.0, 60.0, &plan(a, 0.8), 1).unwrap_err().to_string();
            assert!(
                e.contains("scatterers.fraction") && e.contains("at most"),
                "{e}"
            );
        }
        // jitter keeps the neighbours apart as the refusal promises
        let mut p = plan(Arrangement::Hexagonal, 0.25);
        p.jitter = 0.1;
        let (s, _) = place(40.0, 40.0, &p, 3).unwrap();
        assert!(min_gap(&s) >= -1e-12);
        p.jitter = 0.5;
        assert!(place(40.0, 40.0, &p, 3).is_err());
    }

    #[test]
    fn poisson_covers_its_fraction_and_jitter_needs_a_lattice() {
        // the expected covered share 1 - exp(-n <a> / A) within the count's Poisson error
        let (s, phi) = place(100.0, 100.0, &plan(Arrangement::Poisson, 0.4), 5).unwrap();
        assert!((phi - 0.4).abs() < 0.01, "{phi}");
        assert!(min_gap(&s) < -0.1, "overlaps are allowed");
        let mut p = plan(Arrangement::Sequential, 0.2);
        p.jitter = 0.1;
        let e = place(50.0, 50.0, &p, 1).unwrap_err().to_string();
        assert!(e.contains("jitter") && e.contains("square"), "{e}");
        let e = place(50.0, 50.0, &plan(Arrangement::Sequential, 0.6), 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("scatterers.fraction") && e.contains("0.5"),
            "{e}"
        );
    }

    #[test]
    fn diameter_laws_draw_in_range_with_their_mean_area() {
        let mut r = rng(9, 7);
        for law in [
            DiameterLaw::Uniform,
            DiameterLaw::UniformArea,
            DiameterLaw::Bidisperse,
        ] {
            let n = 200_000;
            let ds: Vec<Real> = (0..n).map(|_| law.draw(&mut r, 0.6, 0.8)).collect();
            assert!(ds.iter().all(|d| (0.6..=0.8).contains(d)));
            let a: Real = ds.iter().map(|d| 0.25 * PI * d * d).sum::<Real>() / n as Real;
            // standard error of the mean area below 2.5e-4 for these ranges: 5 sigma
            assert!(
                (a - law.mean_area(0.6, 0.8)).abs() < 1.2e-3,
                "{law:?}: {a} against {}",
                law.mean_area(0.6, 0.8)
            );
        }
    }

    /// The smallest gap between two projections (negative: they overlap).
    fn min_gap(s: &[FixedSphere]) -> Real {
        let mut m = Real::INFINITY;
        for (k, a) in s.iter().enumerate() {
            for b in &s[k + 1..] {
                let d = ((a.x.x - b.x.x).powi(2) + (a.x.y - b.x.y).powi(2)).sqrt();
                m = m.min(d - 0.5 * (a.d + b.d));
            }
        }
        m
    }
}
