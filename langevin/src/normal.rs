//! Standard normal variates: a 1024-layer ziggurat (Marsaglia and Tsang 2000, in the symmetric form
//! of Doornik 2005), and a bounded three-point alternative for weak-order schemes.

use crate::rng::{LaneRng, Xoshiro256pp};
use crate::state::{Lane, LANES};
use std::sync::OnceLock;

/// Number of layers of the ziggurat. 1024 rather than Marsaglia and Tsang's 256: a draw leaves
/// the fast path with probability 0.43 % instead of 1.49 %, which matters when 16 lanes draw
/// together (a group falls back to the lane-by-lane path 6.6 % of the time instead of 21 %); the
/// tables (16 KiB) still sit in L1.
const LAYERS: usize = 1024;
/// Low bits of a draw that pick the layer.
const LAYER_MASK: u64 = LAYERS as u64 - 1;
/// Right edge of the base layer for 1024 layers: the root R of the closing condition (the top
/// layer ends at f = 1), found by bisection in double precision.
const ZIG_R: f64 = 4.038_849_846_109_505;
/// Area of each layer, the base layer including its tail: R f(R) + sqrt(pi/2) erfc(R/sqrt 2).
const ZIG_V: f64 = 0.001_226_324_646_353_085_2;

/// Ziggurat tables: layer edges `x` (decreasing, `x[LAYERS] = 0`) and the density
/// `f = exp(-x^2/2)`.
pub(crate) struct Tables {
    pub(crate) x: [f64; LAYERS + 1],
    pub(crate) f: [f64; LAYERS + 1],
}

fn pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

fn build() -> Tables {
    let mut x = [0.0; LAYERS + 1];
    x[0] = ZIG_V / pdf(ZIG_R);
    x[1] = ZIG_R;
    for i in 1..LAYERS {
        let y = ZIG_V / x[i] + pdf(x[i]);
        x[i + 1] = if i + 1 == LAYERS || y >= 1.0 {
            0.0
        } else {
            (-2.0 * y.ln()).sqrt()
        };
    }
    let mut f = [0.0; LAYERS + 1];
    for i in 0..=LAYERS {
        f[i] = pdf(x[i]);
    }
    Tables { x, f }
}

/// The ziggurat tables, computed once.
pub(crate) fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(build)
}

/// One standard normal variate N(0, 1).
///
/// ```
/// use granvdf_langevin::{normal::standard_normal, rng::Xoshiro256pp};
/// let mut r = Xoshiro256pp::stream(42, 0);
/// let n = 100_000;
/// let m2: f64 = (0..n).map(|_| standard_normal(&mut r).powi(2)).sum::<f64>() / n as f64;
/// assert!((m2 - 1.0).abs() < 0.02);
/// ```
#[inline(always)]
pub fn standard_normal(rng: &mut Xoshiro256pp) -> f64 {
    standard_normal_with(tables(), rng)
}

/// `d` standard normals (the rest of the array 0), drawn again while all are 0, and their
/// length: g / |g| is a uniform direction in d dimensions.
pub(crate) fn gaussian_direction(d: usize, rng: &mut Xoshiro256pp) -> ([f64; 3], f64) {
    let mut g = [0.0f64; 3];
    let mut norm = 0.0;
    while norm == 0.0 {
        for x in g.iter_mut().take(d) {
            *x = standard_normal(rng);
        }
        norm = g[..d].iter().map(|x| x * x).sum::<f64>().sqrt();
    }
    (g, norm)
}

/// [`standard_normal`] with the tables passed in (hoists the `OnceLock` out of hot loops).
#[inline(always)]
pub(crate) fn standard_normal_with(t: &Tables, rng: &mut Xoshiro256pp) -> f64 {
    loop {
        let (i, u, x) = first_try(t, rng.next_u64());
        if x.abs() < t.x[i + 1] {
            return x;
        }
        if let Some(v) = slow_path(t, rng, i, u, x) {
            return v;
        }
    }
}

/// The ziggurat's first try from 64 random bits, shared by the scalar and the lane generators:
/// the layer i (low bits), the uniform u in [-1, 1) (the top 52 bits: a float in [2, 4), minus
/// 3), and the candidate x = u x_i, accepted when |x| < x_{i+1}.
#[inline(always)]
fn first_try(t: &Tables, bits: u64) -> (usize, f64, f64) {
    let i = (bits & LAYER_MASK) as usize;
    let u = f64::from_bits((bits >> 12) | 0x4000_0000_0000_0000) - 3.0;
    (i, u, u * t.x[i])
}

/// One standard normal per lane, each from its own stream: the same numbers as
/// [`standard_normal_with`] on each lane's generator, with the fast path of all lanes vectorised
/// and the rare rejections (0.43 % of draws) finished lane by lane.
#[inline(always)]
pub(crate) fn standard_normal_lanes(t: &Tables, rng: &mut LaneRng, out: &mut Lane) {
    let bits = rng.next_u64();
    let mut miss = 0u32;
    let mut uu = [0.0; LANES];
    for k in 0..LANES {
        let (i, u, x) = first_try(t, bits[k]);
        out[k] = x;
        uu[k] = u;
        miss |= ((x.abs() >= t.x[i + 1]) as u32) << k;
    }
    if miss != 0 {
        finish_lanes(t, rng, out, &bits, &uu, miss);
    }
}

/// The lanes of [`standard_normal_lanes`] (bits set in `miss`) whose first draw fell outside
/// the rectangles.
#[cold]
#[inline(never)]
fn finish_lanes(
    t: &Tables,
    rng: &mut LaneRng,
    out: &mut Lane,
    bits: &[u64; LANES],
    uu: &[f64; LANES],
    mut miss: u32,
) {
    while miss != 0 {
        let k = miss.trailing_zeros() as usize;
        miss &= miss - 1;
        let mut r = rng.lane(k);
        out[k] = match slow_path(t, &mut r, (bits[k] & LAYER_MASK) as usize, uu[k], out[k]) {
            Some(v) => v,
            None => standard_normal_with(t, &mut r),
        };
        rng.set_lane(k, &r);
    }
}

impl std::str::FromStr for NoiseLaw {
    type Err = String;
    /// The law from its name ([`NoiseLaw::name`]).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "gaussian" => Ok(NoiseLaw::Gaussian),
            "three-point" => Ok(NoiseLaw::ThreePoint),
            _ => Err(format!(
                "unknown noise law '{s}': use gaussian or three-point"
            )),
        }
    }
}

impl NoiseLaw {
    /// The law's name as the command line spells it.
    pub fn name(&self) -> &'static str {
        match self {
            NoiseLaw::Gaussian => "gaussian",
            NoiseLaw::ThreePoint => "three-point",
        }
    }
}

/// One three-point variate per lane (see [`three_point`]), each from its own stream.
#[inline(always)]
pub(crate) fn three_point_lanes(rng: &mut LaneRng, out: &mut Lane) {
    let bits = rng.next_u64();
    for k in 0..LANES {
        out[k] = three_point_of(bits[k]);
    }
}

#[cold]
#[inline(never)]
fn slow_path(t: &Tables, rng: &mut Xoshiro256pp, i: usize, u: f64, x: f64) -> Option<f64> {
    if i == 0 {
        // Tail beyond R (Marsaglia 1964).
        loop {
            let a = rng.uniform_open0().ln() / ZIG_R;
            let b = rng.uniform_open0().ln();
            if -2.0 * b >= a * a {
                return Some(if u < 0.0 { a - ZIG_R } else { ZIG_R - a });
            }
        }
    }
    if t.f[i + 1] + (t.f[i] - t.f[i + 1]) * rng.uniform() < pdf(x) {
        Some(x)
    } else {
        None
    }
}

/// The noise increment law used by an ensemble, per component and per step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NoiseLaw {
    /// Gaussian N(0, 1): the default, exact in law for the Wiener increment.
    #[default]
    Gaussian,
    /// Three-point law: +-sqrt(3) with probability 1/6 each, 0 with 2/3. Matches the Gaussian
    /// moments up to order five, so it keeps the weak order of the schemes (Kloeden and Platen
    /// 1992, section 14.2), but paths are not Brownian. An option for speed, never the default.
    ThreePoint,
}

/// One three-point variate (see [`NoiseLaw::ThreePoint`]): mean 0, variance 1, fourth moment 3.
///
/// ```
/// use granvdf_langevin::{normal::three_point, rng::Xoshiro256pp};
/// let mut r = Xoshiro256pp::stream(1, 1);
/// let v = three_point(&mut r);
/// assert!(v == 0.0 || (v.abs() - 3f64.sqrt()).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn three_point(rng: &mut Xoshiro256pp) -> f64 {
    three_point_of(rng.next_u64())
}

/// The three-point variate of 64 random bits: 6 U in [0, 6) from the top 32 bits, 0 -> -sqrt3,
/// 1 -> +sqrt3, else 0.
#[inline(always)]
fn three_point_of(bits: u64) -> f64 {
    THREE_POINT[(((bits >> 32) * 6) >> 32) as usize]
}

const S3: f64 = 1.732_050_807_568_877_2;
/// Values of the three-point law by 6 U: a table, not a match (the branch would be mispredicted
/// a third of the time).
const THREE_POINT: [f64; 6] = [-S3, S3, 0.0, 0.0, 0.0, 0.0];

#[cfg(test)]
mod tests {
    use super::*;

    /// The tables close: every layer has the area V, the base layer with its tail, and the top
    /// layer ends at the mode (f = 1) to rounding.
    #[test]
    fn the_ziggurat_layers_have_equal_areas_and_close_at_the_mode() {
        let t = tables();
        let tail =
            (std::f64::consts::PI / 2.0).sqrt() * statrs::function::erf::erfc(ZIG_R / 2f64.sqrt());
        let v = ZIG_R * pdf(ZIG_R) + tail;
        // (statrs erfc is good to about 1e-10 relative here; V came from libm erfc.)
        assert!((v / ZIG_V - 1.0).abs() < 1e-11, "V = {v} vs {ZIG_V}");
        assert!((t.x[0] * t.f[1] - ZIG_V).abs() < 1e-15);
        for i in 1..LAYERS - 1 {
            let area = t.x[i] * (t.f[i + 1] - t.f[i]);
            assert!(
                (area / ZIG_V - 1.0).abs() < 1e-9,
                "layer {i}: area {area} vs {ZIG_V}"
            );
        }
        let top = ZIG_V / t.x[LAYERS - 1] + t.f[LAYERS - 1];
        assert!((top - 1.0).abs() < 1e-12, "top layer ends at f = {top}");
        assert_eq!(t.x[LAYERS], 0.0);
    }

    /// The ziggurat draws a standard normal: chi-square over 80 bins of [-5, 5] plus the two
    /// tails, and the 2nd and 4th moments within 4 standard errors, from 4e6 draws.
    #[test]
    fn ziggurat_draws_follow_the_standard_normal_law() {
        let t = tables();
        let mut lanes = LaneRng::streams(2026, 0);
        let (bins, lo, w) = (80usize, -5.0, 0.125);
        let mut counts = vec![0u64; bins + 2];
        let (mut m2, mut m4) = (0.0, 0.0);
        let mut out = [0.0; LANES];
        let draws = 250_000;
        for _ in 0..draws {
            standard_normal_lanes(t, &mut lanes, &mut out);
            for &v in &out {
                m2 += v * v;
                m4 += v * v * v * v;
                let b = ((v - lo) / w).floor();
                counts[if b < 0.0 {
                    0
                } else if b >= bins as f64 {
                    bins + 1
                } else {
                    b as usize + 1
                }] += 1;
            }
        }
        let n = (draws * LANES) as f64;
        let (m2, m4) = (m2 / n, m4 / n);
        assert!((m2 - 1.0).abs() < 4.0 * (2.0 / n).sqrt(), "<z^2> = {m2}");
        assert!((m4 - 3.0).abs() < 4.0 * (96.0 / n).sqrt(), "<z^4> = {m4}");
        let cdf = |x: f64| 0.5 * statrs::function::erf::erfc(-x / 2f64.sqrt());
        let mut p = vec![cdf(lo)];
        p.extend((0..bins).map(|i| cdf(lo + (i + 1) as f64 * w) - cdf(lo + i as f64 * w)));
        p.push(1.0 - cdf(lo + bins as f64 * w));
        let (chi2, dof) = crate::stats::chi_square(&counts, &p, 5.0);
        let pv = crate::stats::chi_square_p_value(chi2, dof);
        assert!(pv > 1e-3, "chi2 = {chi2} for {dof} dof, p = {pv}");
    }

    /// The lane generator gives each lane exactly its scalar stream, through the rejections too
    /// (16 lanes x 20000 draws: about 1400 rejections, some in the tail).
    #[test]
    fn lane_normals_are_the_scalar_normals_of_each_lane() {
        let t = tables();
        let mut lanes = LaneRng::streams(11, 32);
        let mut scalar: Vec<Xoshiro256pp> = (0..LANES)
            .map(|k| Xoshiro256pp::stream(11, 32 + k as u64))
            .collect();
        let mut out = [0.0; LANES];
        let mut tail = 0;
        for _ in 0..20_000 {
            standard_normal_lanes(t, &mut lanes, &mut out);
            for (k, r) in scalar.iter_mut().enumerate() {
                let v = standard_normal_with(t, r);
                assert_eq!(out[k].to_bits(), v.to_bits());
                tail += (v.abs() > ZIG_R) as usize;
            }
        }
        assert!(tail > 0, "no draw reached the tail");
        let mut three = [0.0; LANES];
        three_point_lanes(&mut lanes, &mut three);
        for (k, r) in scalar.iter_mut().enumerate() {
            assert_eq!(three[k], three_point(r));
        }
    }
}
