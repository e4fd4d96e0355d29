//! Streaming moments of pooled velocity components, in blocks (one block per drive cycle), with
//! jackknife errors over the blocks for ratios such as the flatness.

use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::DemError;
use granvdf_dem::Real;

/// Sums over samples of one block: count, m v^2 and v^2, v^4 of the pooled horizontal
/// components, |v_h|^2 and |v_h|^4 of the 2D speed, v_z^2 (m v_z^2), and moving spheres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sums {
    /// Pooled components counted (2 per sphere and sample).
    pub n: Real,
    pub mv2: Real,
    pub v2: Real,
    pub v4: Real,
    /// Spheres counted (1 per sphere and sample).
    pub ns: Real,
    pub s2: Real,
    pub s4: Real,
    pub mvz2: Real,
    pub moving: Real,
    /// Components of the moving spheres only (|v_h| above the threshold): count, v^2, v^4.
    pub nm: Real,
    pub v2m: Real,
    pub v4m: Real,
    /// The x component alone (one per sphere): v_x^2, v_x^4 (for boxes where y is confined).
    pub x2: Real,
    pub x4: Real,
    /// Samples (snapshots) counted, and the sum of their own component flatness
    /// <v_x^4>_s/<v_x^2>_s^2 (the snapshot-scaled reading of the letter's flatness).
    pub snaps: Real,
    pub snap_k: Real,
    /// The radial-profile reading at the bin widths [`RADIAL_BINS`] of c = |v_h|/sqrt(<v_x^2>_s):
    /// per width the count, and the sums of the bin centre c_k, c_k^3 and 1/c_k.
    pub rad: [[Real; 4]; 3],
}

/// Bin widths of the radial profile, in c = |v_h| / sqrt(<v_x^2>) of the snapshot: half, the
/// reported one, and twice it (to show how K_r depends on the width).
pub const RADIAL_BINS: [Real; 3] = [0.05, 0.1, 0.2];

impl Sums {
    pub fn add(&mut self, o: &Sums) {
        self.n += o.n;
        self.mv2 += o.mv2;
        self.v2 += o.v2;
        self.v4 += o.v4;
        self.ns += o.ns;
        self.s2 += o.s2;
        self.s4 += o.s4;
        self.mvz2 += o.mvz2;
        self.moving += o.moving;
        self.nm += o.nm;
        self.v2m += o.v2m;
        self.v4m += o.v4m;
        self.x2 += o.x2;
        self.x4 += o.x4;
        self.snaps += o.snaps;
        self.snap_k += o.snap_k;
        for (a, b) in self.rad.iter_mut().zip(&o.rad) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }
    pub fn sub(&self, o: &Sums) -> Sums {
        Sums {
            n: self.n - o.n,
            mv2: self.mv2 - o.mv2,
            v2: self.v2 - o.v2,
            v4: self.v4 - o.v4,
            ns: self.ns - o.ns,
            s2: self.s2 - o.s2,
            s4: self.s4 - o.s4,
            mvz2: self.mvz2 - o.mvz2,
            moving: self.moving - o.moving,
            nm: self.nm - o.nm,
            v2m: self.v2m - o.v2m,
            v4m: self.v4m - o.v4m,
            x2: self.x2 - o.x2,
            x4: self.x4 - o.x4,
            snaps: self.snaps - o.snaps,
            snap_k: self.snap_k - o.snap_k,
            rad: std::array::from_fn(|k| std::array::from_fn(|q| self.rad[k][q] - o.rad[k][q])),
        }
    }
    /// The snapshot-scaled component flatness: the mean over snapshots of their own K.
    pub fn flatness_scaled(&self) -> Real {
        self.snap_k / self.snaps
    }
    /// The radial-profile flatness K_r = `<c^3><c^-1>/<c>^2` from the bins of width
    /// [`RADIAL_BINS`]`[k]` (3 for a 2D Gaussian, 6 for the 2D exponential).
    pub fn flatness_radial(&self, k: usize) -> Real {
        let [n, c1, c3, cinv] = self.rad[k];
        (c3 / n) * (cinv / n) / ((c1 / n) * (c1 / n))
    }
    /// Adds one snapshot's snapshot-scaled and radial terms (horizontal velocities).
    pub fn add_snapshot(&mut self, v: &[granvdf_dem::V3]) {
        let (mut v2, mut v4) = (0.0, 0.0);
        for p in v {
            let (x2, y2) = (p.x * p.x, p.y * p.y);
            v2 += x2 + y2;
            v4 += x2 * x2 + y2 * y2;
        }
        let n = 2.0 * v.len() as Real;
        if !(v2 > 0.0) {
            return;
        }
        let m2 = v2 / n;
        self.snaps += 1.0;
        self.snap_k += (v4 / n) / (m2 * m2);
        let scale = m2.sqrt();
        for (k, w) in RADIAL_BINS.iter().enumerate() {
            let r = &mut self.rad[k];
            for p in v {
                let c = (p.x * p.x + p.y * p.y).sqrt() / scale;
                let ck = ((c / w).floor() + 0.5) * w;
                r[0] += 1.0;
                r[1] += ck;
                r[2] += ck * ck * ck;
                r[3] += 1.0 / ck;
            }
        }
    }
    /// Horizontal temperature T = <m v_x^2> (pooled over x and y).
    pub fn temperature(&self) -> Real {
        self.mv2 / self.n
    }
    /// Vertical temperature <m v_z^2>.
    pub fn temperature_z(&self) -> Real {
        self.mvz2 / self.ns
    }
    /// Per-component flatness <v_x^4> / <v_x^2>^2 (3 Gaussian, 6 Laplace).
    pub fn flatness(&self) -> Real {
        flatness_of(self.v2, self.v4, self.n)
    }
    /// 2D speed flatness <|v|^4> / <|v|^2>^2 (2 Gaussian).
    pub fn speed_flatness(&self) -> Real {
        flatness_of(self.s2, self.s4, self.ns)
    }
    /// Flatness of the components of the moving spheres only: separates the shape of the moving
    /// population from the weight of spheres at rest (a fraction phi at rest multiplies K by 1/(1-phi)).
    pub fn flatness_moving(&self) -> Real {
        flatness_of(self.v2m, self.v4m, self.nm)
    }
    /// Flatness of v_x alone (the wide direction of a thin box).
    pub fn flatness_x(&self) -> Real {
        flatness_of(self.x2, self.x4, self.ns)
    }
    /// Fraction of spheres moving horizontally.
    pub fn moving_fraction(&self) -> Real {
        self.moving / self.ns
    }
    /// The bytes [`Sums::save`] writes: sixteen sums and the 3 x 4 radial moments.
    pub const SAVED_BYTES: usize = 8 * (16 + 12);
    pub fn save(&self, w: &mut Writer) {
        for x in [
            self.n,
            self.mv2,
            self.v2,
            self.v4,
            self.ns,
            self.s2,
            self.s4,
            self.mvz2,
            self.moving,
            self.nm,
            self.v2m,
            self.v4m,
            self.x2,
            self.x4,
            self.snaps,
            self.snap_k,
        ] {
            w.f64(x);
        }
        self.rad.iter().flatten().for_each(|x| w.f64(*x));
    }
    pub fn restore(r: &mut Reader) -> Result<Sums, DemError> {
        Ok(Sums {
            n: r.f64()?,
            mv2: r.f64()?,
            v2: r.f64()?,
            v4: r.f64()?,
            ns: r.f64()?,
            s2: r.f64()?,
            s4: r.f64()?,
            mvz2: r.f64()?,
            moving: r.f64()?,
            nm: r.f64()?,
            v2m: r.f64()?,
            v4m: r.f64()?,
            x2: r.f64()?,
            x4: r.f64()?,
            snaps: r.f64()?,
            snap_k: r.f64()?,
            rad: {
                let mut a = [[0.0; 4]; 3];
                for row in a.iter_mut() {
                    for x in row.iter_mut() {
                        *x = r.f64()?;
                    }
                }
                a
            },
        })
    }
}

/// Estimate and jackknife standard error of a statistic of the pooled sums over blocks.
pub fn jackknife(blocks: &[Sums], f: impl Fn(&Sums) -> Real) -> (Real, Real) {
    let mut total = Sums::default();
    blocks.iter().for_each(|b| total.add(b));
    let est = f(&total);
    let nb = blocks.iter().filter(|b| b.n > 0.0).count();
    if nb < 2 {
        return (est, Real::NAN);
    }
    let loo: Vec<Real> = blocks
        .iter()
        .filter(|b| b.n > 0.0)
        .map(|b| f(&total.sub(b)))
        .collect();
    (est, granvdf_langevin::stats::jackknife_se(&loo))
}

/// <w^4> / <w^2>^2 from the sums of w^2 and w^4 over n samples.
fn flatness_of(sum2: Real, sum4: Real, n: Real) -> Real {
    let m2 = sum2 / n;
    (sum4 / n) / (m2 * m2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Exp, Normal};

    fn blocks_of(samples: &[Real], per_block: usize) -> Vec<Sums> {
        samples
            .chunks(per_block)
            .map(|c| {
                let mut s = Sums::default();
                for &v in c {
                    s.n += 1.0;
                    s.mv2 += v * v;
                    s.v2 += v * v;
                    s.v4 += v.powi(4);
                }
                s
            })
            .collect()
    }

    /// Flatness of a sample is within 4 standard errors of the exact value, and the jackknife
    /// error agrees with the asymptotic one, Var K = (m8 - 4 K m6 m2 ... ) estimated by the delta method.
    fn check(samples: &[Real], exact: Real) {
        let b = blocks_of(samples, samples.len() / 50);
        let (k, err) = jackknife(&b, |s| s.flatness());
        // delta-method standard error from the sample moments
        let n = samples.len() as Real;
        let m = |p: i32| samples.iter().map(|v| v.powi(p)).sum::<Real>() / n;
        let (m2, m4, m6, m8) = (m(2), m(4), m(6), m(8));
        let var = (m8 - m4 * m4 - 4.0 * (m4 / m2) * (m6 - m4 * m2)
            + 4.0 * (m4 / m2).powi(2) * (m4 - m2 * m2))
            / (m2.powi(4) * n);
        let se = var.sqrt();
        assert!((k - exact).abs() < 4.0 * se, "K = {k} vs {exact}, SE {se}");
        assert!(
            (err / se - 1.0).abs() < 0.35,
            "jackknife {err} vs delta method {se}"
        );
    }

    #[test]
    fn a_gaussian_sample_has_flatness_three_within_its_standard_error() {
        let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
        let g = Normal::new(0.0, 1.7).unwrap();
        let s: Vec<Real> = (0..400_000).map(|_| g.sample(&mut r)).collect();
        check(&s, 3.0);
    }

    #[test]
    fn a_laplace_sample_has_flatness_six_within_its_standard_error() {
        let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(12);
        let e = Exp::new(2.0).unwrap();
        let s: Vec<Real> = (0..400_000)
            .map(|_| if r.random::<bool>() { 1.0 } else { -1.0 } * e.sample(&mut r))
            .collect();
        check(&s, 6.0);
    }
}
