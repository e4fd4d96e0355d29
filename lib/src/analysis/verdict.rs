//! Whether the measurement window was a steady state: the drive ran throughout, the horizontal
//! motion did not die out (the absorbing pocket state), and T did not drift. A window too short
//! or too noisy to tell is `undetermined`, never `yes`.

use super::moments::Sums;
use super::MeasureConfig;
use granvdf_dem::Real;
use serde::{Deserialize, Serialize};

/// The steady-state verdict of a measurement window.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Driven throughout, moving, and T equal within 10 % in the window's two halves.
    Yes,
    /// Free cooling, motion dying out, or T drifting by more than 10 % and 3 sigma.
    No,
    /// Fewer than four cycles, T changing by more than 10 % but within 3 sigma, or a standard
    /// error of the halves' difference above 10 % of T: cannot tell (also the verdict of a
    /// summary written before verdicts had three values).
    #[default]
    Undetermined,
}

impl Verdict {
    /// "yes", "no" or "undetermined".
    pub fn name(&self) -> &'static str {
        match self {
            Verdict::Yes => "yes",
            Verdict::No => "no",
            Verdict::Undetermined => "undetermined",
        }
    }
}

/// Relative change of T between the window's halves below which the window is steady.
pub const DRIFT_TOLERANCE: Real = 0.1;
/// A change beyond the tolerance is a drift when it is more than this many standard errors.
pub const DRIFT_SIGMAS: Real = 3.0;

/// The verdict and its reason.
pub fn judge(cfg: &MeasureConfig, window: &[Sums]) -> (Verdict, String) {
    let (yes, no, undetermined) = (Verdict::Yes, Verdict::No, Verdict::Undetermined);
    // blocks with samples; a block at the window's end holding less than half of a typical one
    // (the frame at t_end opens a new block) is left out: it is not a cycle
    let mut blocks: Vec<&Sums> = window.iter().filter(|b| b.n > 0.0).collect();
    let mut sizes: Vec<Real> = blocks.iter().map(|b| b.ns).collect();
    sizes.sort_by(|a, b| a.total_cmp(b));
    if let Some(&typical) = sizes.get(sizes.len() / 2) {
        while blocks.len() > 1 && blocks[blocks.len() - 1].ns < 0.5 * typical {
            blocks.pop();
        }
    }
    if blocks.is_empty() {
        return (no, "no samples in the measurement window".into());
    }
    if cfg.stop_time < cfg.t_end {
        return (
            no,
            format!("free cooling: the drive stops at t = {:.2}", cfg.stop_time),
        );
    }
    let last = blocks[blocks.len() - 1];
    if last.moving_fraction() < 0.1 {
        return (
            no,
            format!(
                "horizontal motion dies out: {:.1} % of the spheres move horizontally (|v_h| > {}) in the last cycle (absorbing pocket state?)",
                100.0 * last.moving_fraction(),
                super::MOVING_SPEED
            ),
        );
    }
    if blocks.len() < 4 {
        return (
            undetermined,
            format!(
                "only {} cycles in the window: too few for a drift test",
                blocks.len()
            ),
        );
    }
    let half = blocks.len() / 2;
    let stats = |bs: &[&Sums]| {
        let t: Vec<Real> = bs.iter().map(|b| b.temperature()).collect();
        let m = t.iter().sum::<Real>() / t.len() as Real;
        let var =
            t.iter().map(|x| (x - m).powi(2)).sum::<Real>() / (t.len() as Real - 1.0).max(1.0);
        (m, (var / t.len() as Real).sqrt())
    };
    let (t1, e1) = stats(&blocks[..half]);
    let (t2, e2) = stats(&blocks[half..]);
    let sig = (e1 * e1 + e2 * e2).sqrt();
    let (rel, z) = ((t2 / t1 - 1.0).abs(), (t2 - t1).abs() / sig.max(1e-300));
    if sig > DRIFT_TOLERANCE * t1 {
        return (
            undetermined,
            format!("T = {t1:.4e} and {t2:.4e} in the two halves of the window, but their standard error is {:.0} % of T: too noisy to tell; lengthen the window", 100.0 * sig / t1),
        );
    }
    if rel <= DRIFT_TOLERANCE {
        return (
            yes,
            format!(
                "T = {t1:.4e} and {t2:.4e} in the two halves of the window (within {:.0} %)",
                100.0 * DRIFT_TOLERANCE
            ),
        );
    }
    if z > DRIFT_SIGMAS {
        return (no, format!("T drifts from {t1:.4e} to {t2:.4e} between the halves of the window ({:.0} %, {z:.1} sigma)", 100.0 * rel));
    }
    (
        undetermined,
        format!("T changes from {t1:.4e} to {t2:.4e} between the halves of the window ({:.0} %) but within {z:.1} sigma: too noisy to tell; lengthen the window", 100.0 * rel),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::frame_sums;
    use granvdf_dem::V3;

    fn cfg() -> MeasureConfig {
        MeasureConfig {
            t_measure: 0.0,
            t_end: 100.0,
            block: 2.0,
            frequency: 0.5,
            phase: 0.0,
            phase_bins: 0,
            stop_time: Real::INFINITY,
            vz_range: 10.0,
        }
    }

    /// Blocks whose temperature is `t[k]` (every sphere moving with |v_x| = |v_y| = sqrt(T)).
    fn blocks(t: &[Real]) -> Vec<Sums> {
        t.iter()
            .map(|&t| frame_sums(&[V3::new(t.sqrt(), -t.sqrt(), 0.0); 4], &[1.0; 4]))
            .collect()
    }

    #[test]
    fn a_flat_window_is_steady_and_a_clear_drift_is_not() {
        let flat = blocks(&[1.0, 1.02, 0.98, 1.01, 0.99, 1.0]);
        assert_eq!(judge(&cfg(), &flat).0, Verdict::Yes);
        // 40 % down with little scatter: a drift
        let drop = blocks(&[1.0, 1.01, 0.99, 0.6, 0.61, 0.59]);
        let (v, why) = judge(&cfg(), &drop);
        assert_eq!(v, Verdict::No, "{why}");
        assert!(why.contains("drifts"), "{why}");
    }

    #[test]
    fn a_large_change_within_the_noise_or_a_short_window_is_undetermined() {
        // the halves' means differ by 40 %, but the blocks scatter by a factor of two
        let noisy = blocks(&[0.5, 1.5, 1.0, 0.3, 0.9, 0.6]);
        let (v, why) = judge(&cfg(), &noisy);
        assert_eq!(v, Verdict::Undetermined, "{why}");
        assert!(why.contains("too noisy"), "{why}");
        let short = blocks(&[1.0, 1.0, 1.0]);
        assert_eq!(judge(&cfg(), &short).0, Verdict::Undetermined);
        // equal halves, but blocks scattering by a factor of three: not a yes
        let wild = blocks(&[0.5, 1.5, 1.0, 1.5, 0.5, 1.0]);
        assert_eq!(judge(&cfg(), &wild).0, Verdict::Undetermined);
    }

    #[test]
    fn a_one_frame_block_at_the_end_of_the_window_is_not_a_cycle() {
        let mut w = blocks(&[1.0, 1.0, 1.0]);
        // the frame at t_end: a block of one frame against four-frame blocks
        w.iter_mut().for_each(|b| {
            let c = *b;
            for _ in 0..3 {
                b.add(&c);
            }
        });
        w.push(blocks(&[1.0])[0]);
        let (v, why) = judge(&cfg(), &w);
        assert_eq!(v, Verdict::Undetermined, "{why}");
        assert!(why.contains("only 3 cycles"), "{why}");
    }
}
