//! The stroboscopic reading of the flatness: K in each drive-phase bin of the window, with its
//! min, mean and max over the bins (always on for a moving box), and the phase-resolved
//! statistics of phase.csv (with `output.phase_bins`).

use super::moments::Sums;
use super::velocity_space::VelocitySpaceReport;
use super::{folded, phase_bin, restore_blocks_of, save_blocks, Frame, FrameObserver};
use granvdf_dem::checkpoint::{write_atomic, Reader, Writer};
use granvdf_dem::{DemError, Real};
use std::path::Path;

/// Drive-phase bins of the stroboscopic flatness, always on for a moving box.
pub const STROBE_BINS: usize = 20;

/// The window's sums by drive phase: per window block in [`STROBE_BINS`] bins, and over the
/// whole window in the scene's `output.phase_bins`.
pub struct Stroboscope {
    phase: Vec<Sums>,
    strobe: Vec<Vec<Sums>>,
}

/// The min, mean and max over the phase bins of each bin's pooled K, with jackknife errors over
/// the window's blocks (NaN without a moving box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrobeReport {
    pub min: (Real, Real),
    pub mean: (Real, Real),
    pub max: (Real, Real),
}

/// Min, mean and max over the phase bins of the pooled K of each bin's sums.
fn strobe_stats(bins: &[Sums]) -> [Real; 3] {
    let ks: Vec<Real> = bins
        .iter()
        .filter(|s| s.n > 0.0)
        .map(|s| s.flatness())
        .collect();
    if ks.is_empty() {
        return [Real::NAN; 3];
    }
    let min = ks.iter().copied().fold(Real::INFINITY, Real::min);
    let max = ks.iter().copied().fold(Real::NEG_INFINITY, Real::max);
    [min, ks.iter().sum::<Real>() / ks.len() as Real, max]
}

/// The stroboscopic min, mean and max with jackknife errors over the blocks (each left out by
/// subtracting its sums from the totals, as [`super::moments::jackknife`] does).
fn strobe_jackknife(blocks: &[Vec<Sums>]) -> [(Real, Real); 3] {
    let mut tot = vec![Sums::default(); STROBE_BINS];
    for b in blocks {
        for (t, s) in tot.iter_mut().zip(b) {
            t.add(s);
        }
    }
    let est = strobe_stats(&tot);
    let used: Vec<&Vec<Sums>> = blocks
        .iter()
        .filter(|b| b.iter().any(|s| s.n > 0.0))
        .collect();
    if used.len() < 2 {
        return est.map(|e| (e, Real::NAN));
    }
    let loo: Vec<[Real; 3]> = used
        .iter()
        .map(|b| {
            let rest: Vec<Sums> = tot.iter().zip(b.iter()).map(|(t, s)| t.sub(s)).collect();
            strobe_stats(&rest)
        })
        .collect();
    std::array::from_fn(|q| {
        let v: Vec<Real> = loo.iter().map(|l| l[q]).collect();
        (est[q], granvdf_langevin::stats::jackknife_se(&v))
    })
}

impl Stroboscope {
    /// `phase_bins` bins for phase.csv (0: none).
    pub fn new(phase_bins: usize) -> Stroboscope {
        Stroboscope {
            phase: vec![Sums::default(); phase_bins],
            strobe: Vec::new(),
        }
    }

    /// The report, the window's blocks folded by `fold` ([`super::Measure`]'s rule).
    pub fn report(&self, fold: bool) -> StrobeReport {
        let strobe = folded(&self.strobe, fold, |a, b| {
            a.iter_mut().zip(b).for_each(|(x, y)| x.add(y))
        });
        let [min, mean, max] = strobe_jackknife(&strobe);
        StrobeReport { min, mean, max }
    }

    /// Writes phase.csv into `dir` (with phase bins), beside the velocity-space estimators of
    /// the increments that start in each bin (`by_phase`, one per bin or none).
    pub fn write_csv(
        &self,
        dir: &Path,
        by_phase: &[Option<VelocitySpaceReport>],
    ) -> Result<(), DemError> {
        if self.phase.is_empty() {
            return Ok(());
        }
        let mut s = crate::output::csv_head(
            "granvdf phase.csv: stroboscopic statistics in the window, by phase of the drive (0..1).",
            &[
                ("phase_lo", "lower edge of the phase bin (cycles)"),
                ("phase_hi", "upper edge of the phase bin (cycles)"),
                ("temperature", "T = m <v_x^2> at that phase, m g d"),
                ("flatness", "K = <v_x^4>/<v_x^2>^2 at that phase"),
                ("moving_fraction", "share of spheres moving at that phase"),
                ("gamma_eff", "-<dv . v/|v|>/tau of the moving spheres, increments starting at that phase, g"),
                ("gamma_eff_err", "its jackknife error over cycles"),
                ("noise_v", "<dv_perp^2>/(2 tau), the same increments, g^2 d / sqrt(d/g)"),
                ("noise_v_err", "its jackknife error over cycles"),
            ],
        );
        let nb = self.phase.len() as Real;
        for (k, x) in self.phase.iter().enumerate() {
            let r = by_phase.get(k).and_then(|v| v.as_ref());
            let g = |f: fn(&VelocitySpaceReport) -> Real| r.map_or(Real::NAN, f);
            s.push_str(&format!(
                "{:.4},{:.4},{:.6e},{:.5},{:.4},{:.5},{:.5},{:.5},{:.5}\n",
                k as Real / nb,
                (k + 1) as Real / nb,
                x.temperature(),
                x.flatness(),
                x.moving_fraction(),
                g(|r| r.gamma_eff),
                g(|r| r.gamma_eff_err),
                g(|r| r.noise_v),
                g(|r| r.noise_v_err)
            ));
        }
        write_atomic(&dir.join("phase.csv"), s.as_bytes())
    }
}

impl FrameObserver for Stroboscope {
    fn frame(&mut self, f: &Frame) -> Result<(), DemError> {
        let (Some(wb), Some(ph)) = (f.window_block, f.phase) else {
            return Ok(());
        };
        if self.strobe.len() <= wb {
            self.strobe
                .resize(wb + 1, vec![Sums::default(); STROBE_BINS]);
        }
        self.strobe[wb][phase_bin(ph, STROBE_BINS)].add(f.sums);
        if !self.phase.is_empty() {
            let k = phase_bin(ph, self.phase.len());
            self.phase[k].add(f.sums);
        }
        Ok(())
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        save_blocks(w, &self.phase);
        w.u64(self.strobe.len() as u64);
        self.strobe.iter().for_each(|b| save_blocks(w, b));
        Ok(())
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.phase = restore_blocks_of(r, self.phase.len(), "phase bins")?;
        let ns = r.count(8)?;
        self.strobe = (0..ns)
            .map(|_| restore_blocks_of(r, STROBE_BINS, "stroboscope bins"))
            .collect::<Result<_, _>>()?;
        Ok(())
    }
}
