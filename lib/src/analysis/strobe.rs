//! The stroboscopic reading of the flatness: K in each drive-phase bin of the window, with its
//! min, mean and max over the bins (always on for a moving box), and the phase-resolved
//! statistics of phase.csv (with `output.phase_bins`).

use super::moments::Sums;
use super::velocity_space::VelocitySpaceReport;
use super::{folded, phase_bin, restore_blocks_of, save_blocks, Frame, FrameObserver};
use crate::output::run_folder::{write_table, PhaseRow};
use granvdf_dem::checkpoint::{Reader, Writer};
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
        let nb = self.phase.len() as Real;
        let rows: Vec<PhaseRow> = self
            .phase
            .iter()
            .enumerate()
            .map(|(k, x)| {
                let r = by_phase.get(k).and_then(|v| v.as_ref());
                let g = |f: fn(&VelocitySpaceReport) -> Real| r.map_or(Real::NAN, f);
                PhaseRow {
                    phase_lo: k as Real / nb,
                    phase_hi: (k + 1) as Real / nb,
                    temperature: x.temperature(),
                    flatness: x.flatness(),
                    moving_fraction: x.moving_fraction(),
                    gamma_eff: g(|r| r.gamma_eff),
                    gamma_eff_err: g(|r| r.gamma_eff_err),
                    noise_v: g(|r| r.noise_v),
                    noise_v_err: g(|r| r.noise_v_err),
                }
            })
            .collect();
        write_table(dir, &rows)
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
