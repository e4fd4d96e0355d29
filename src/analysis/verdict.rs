//! Whether the measurement window was a steady state: the drive ran throughout, the horizontal
//! motion did not die out (SPEC's absorbing pocket state), and T did not drift.

use super::moments::Sums;
use super::MeasureConfig;
use granvdf_dem::Real;

/// (steady, reason).
pub fn judge(cfg: &MeasureConfig, window: &[Sums]) -> (bool, String) {
    let blocks: Vec<&Sums> = window.iter().filter(|b| b.n > 0.0).collect();
    if blocks.is_empty() {
        return (false, "no samples in the measurement window".into());
    }
    if cfg.stop_time < cfg.t_end {
        return (
            false,
            format!("free cooling: the drive stops at t = {:.2}", cfg.stop_time),
        );
    }
    let last = blocks[blocks.len() - 1];
    if last.moving_fraction() < 0.1 {
        return (
            false,
            format!(
                "horizontal motion dies out: {:.1} % of the spheres move horizontally (|v_h| > {}) in the last cycle (absorbing pocket state?)",
                100.0 * last.moving_fraction(),
                super::MOVING_SPEED
            ),
        );
    }
    if blocks.len() < 4 {
        return (
            true,
            format!("only {} cycles in the window: no drift test", blocks.len()),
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
    if (t2 - t1).abs() > 3.0 * sig && (t2 / t1 - 1.0).abs() > 0.1 {
        return (
            false,
            format!(
                "T drifts from {t1:.4e} to {t2:.4e} between the halves of the window ({:.1} sigma)",
                (t2 - t1).abs() / sig
            ),
        );
    }
    (true, format!("T = {t1:.4e} and {t2:.4e} in the two halves of the window (within {:.1} sigma or 10 %)", (t2 - t1).abs() / sig.max(1e-300)))
}
