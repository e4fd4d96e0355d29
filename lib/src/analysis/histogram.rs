//! Streaming velocity histograms: signed logarithmic bins for the horizontal components (any
//! temperature, tails to many thermal speeds, rescaled to c = v / sqrt(T/m) at the end) and
//! linear bins for the vertical component.

use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::DemError;
use granvdf_dem::Real;

/// Bins of |v| per decade, and the decade range of the horizontal histogram.
pub const PER_DECADE: usize = 40;
pub const LOG_MIN: i32 = -6;
pub const LOG_MAX: i32 = 3;

/// Counts in log-spaced bins of |v| from 10^LOG_MIN to 10^LOG_MAX, separately for each sign,
/// plus the count below the first edge (|v| < 10^LOG_MIN).
#[derive(Clone, Debug, PartialEq)]
pub struct SignedLogHist {
    pub neg: Vec<u64>,
    pub pos: Vec<u64>,
    pub tiny: u64,
    pub total: u64,
}

impl Default for SignedLogHist {
    fn default() -> Self {
        let nb = PER_DECADE * (LOG_MAX - LOG_MIN) as usize;
        SignedLogHist {
            neg: vec![0; nb],
            pos: vec![0; nb],
            tiny: 0,
            total: 0,
        }
    }
}

impl SignedLogHist {
    /// Edge k of the |v| bins.
    pub fn edge(k: usize) -> Real {
        10f64.powf(LOG_MIN as Real + k as Real / PER_DECADE as Real)
    }
    #[inline]
    pub fn add(&mut self, v: Real) {
        self.total += 1;
        let a = v.abs();
        let l = (a.log10() - LOG_MIN as Real) * PER_DECADE as Real;
        if !(l >= 0.0) {
            self.tiny += 1;
            return;
        }
        let k = (l as usize).min(self.pos.len() - 1);
        if v < 0.0 {
            self.neg[k] += 1;
        } else {
            self.pos[k] += 1;
        }
    }
    /// Rows (c_lo, c_hi, c_mid, density, count) of the density of c = v / scale, normalised to the
    /// total count, from the most negative to the most positive non-empty bin.
    pub fn scaled_rows(&self, scale: Real) -> Vec<[Real; 5]> {
        let n = self.total.max(1) as Real;
        let mut rows = Vec::new();
        let row = |lo: Real, hi: Real, c: u64| {
            [
                lo,
                hi,
                0.5 * (lo + hi),
                c as Real / (n * (hi - lo)),
                c as Real,
            ]
        };
        for k in (0..self.neg.len()).rev() {
            if self.neg[k] > 0 {
                rows.push(row(
                    -Self::edge(k + 1) / scale,
                    -Self::edge(k) / scale,
                    self.neg[k],
                ));
            }
        }
        for k in 0..self.pos.len() {
            if self.pos[k] > 0 {
                rows.push(row(
                    Self::edge(k) / scale,
                    Self::edge(k + 1) / scale,
                    self.pos[k],
                ));
            }
        }
        rows
    }
    pub fn merge(&mut self, o: &SignedLogHist) {
        self.neg.iter_mut().zip(&o.neg).for_each(|(a, b)| *a += b);
        self.pos.iter_mut().zip(&o.pos).for_each(|(a, b)| *a += b);
        self.tiny += o.tiny;
        self.total += o.total;
    }
    pub fn save(&self, w: &mut Writer) {
        w.u64(self.tiny);
        w.u64(self.total);
        self.neg.iter().chain(&self.pos).for_each(|&c| w.u64(c));
    }
    pub fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.tiny = r.u64()?;
        self.total = r.u64()?;
        for c in self.neg.iter_mut().chain(self.pos.iter_mut()) {
            *c = r.u64()?;
        }
        Ok(())
    }
}

/// Counts in equal bins over [lo, hi], with under- and overflow.
#[derive(Clone, Debug, PartialEq)]
pub struct LinHist {
    pub lo: Real,
    pub hi: Real,
    pub counts: Vec<u64>,
    pub under: u64,
    pub over: u64,
}

impl LinHist {
    pub fn new(lo: Real, hi: Real, bins: usize) -> Self {
        LinHist {
            lo,
            hi,
            counts: vec![0; bins],
            under: 0,
            over: 0,
        }
    }
    #[inline]
    pub fn add(&mut self, v: Real) {
        let f = (v - self.lo) / (self.hi - self.lo);
        if !(f >= 0.0) {
            self.under += 1;
        } else if f >= 1.0 {
            self.over += 1;
        } else {
            let k = (f * self.counts.len() as Real) as usize;
            self.counts[k] += 1;
        }
    }
    /// Rows (lo, hi, density, count) normalised to every count, overflow included.
    pub fn rows(&self) -> Vec<[Real; 4]> {
        let n = (self.counts.iter().sum::<u64>() + self.under + self.over).max(1) as Real;
        let w = (self.hi - self.lo) / self.counts.len() as Real;
        self.counts
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                [
                    self.lo + k as Real * w,
                    self.lo + (k + 1) as Real * w,
                    c as Real / (n * w),
                    c as Real,
                ]
            })
            .collect()
    }
    pub fn save(&self, w: &mut Writer) {
        w.u64(self.under);
        w.u64(self.over);
        self.counts.iter().for_each(|&c| w.u64(c));
    }
    pub fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.under = r.u64()?;
        self.over = r.u64()?;
        for c in self.counts.iter_mut() {
            *c = r.u64()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaled_log_histogram_integrates_to_one_and_keeps_the_sign() {
        let mut h = SignedLogHist::default();
        for k in 0..10_000 {
            h.add(((k as Real) * 0.37).sin() * 3.0);
        }
        let rows = h.scaled_rows(2.0);
        let mass: Real = rows.iter().map(|r| r[3] * (r[1] - r[0])).sum();
        assert!((mass - (1.0 - h.tiny as Real / 1e4)).abs() < 1e-12);
        assert!(rows.first().unwrap()[2] < 0.0 && rows.last().unwrap()[2] > 0.0);
        assert!(rows.last().unwrap()[1] <= 3.0 / 2.0 * 1.06);
    }
}
