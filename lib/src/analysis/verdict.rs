//! Whether the measurement window was a steady state (the drive ran throughout, the horizontal
//! motion did not die out, T did not drift), and whether the bed lives: its moving fraction
//! holds (alive), falls (dying, with the trend) or has fallen into the absorbing pocket state
//! (absorbed). A window too short or too noisy to tell is `undetermined`, never `yes` or `alive`.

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

/// Whether the bed's horizontal motion lives through the window, from its moving fraction
/// (|v_h| > [`super::MOVING_SPEED`]) per cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Life {
    /// The moving fraction holds: the halves of the window within 10 % (or rising).
    Alive,
    /// The moving fraction falls by more than 10 % and 3 sigma between the window's halves.
    Dying,
    /// Fewer than [`ABSORBED_FRACTION`] of the spheres move in the last cycle.
    Absorbed,
    /// Fewer than four cycles, or a change within the noise: cannot tell (also the verdict of a
    /// summary written before this one existed).
    #[default]
    Undetermined,
}

impl Life {
    /// "alive", "dying", "absorbed" or "undetermined".
    pub fn name(&self) -> &'static str {
        match self {
            Life::Alive => "alive",
            Life::Dying => "dying",
            Life::Absorbed => "absorbed",
            Life::Undetermined => "undetermined",
        }
    }
}

/// Moving fraction of the last cycle below which the bed is absorbed.
pub const ABSORBED_FRACTION: Real = 0.1;

/// Whole cycles in a row under [`ABSORBED_FRACTION`] that make a bed's death: its lifetime is the
/// first of them, and `run.stop_when_absorbed` ends a run after them.
pub const ABSORBED_CYCLES: usize = 3;

/// The bed's lifetime from its moving fraction per cycle (every cycle of the run, from t = 0):
/// the first cycle of the last run of cycles under [`ABSORBED_FRACTION`] that reaches the run's
/// end, when that run is at least [`ABSORBED_CYCLES`] long; None when the bed is still moving at
/// the end (the lifetime is then censored at the cycles observed).
pub fn lifetime(moving: &[Real]) -> Option<usize> {
    let trailing = moving
        .iter()
        .rev()
        .take_while(|&&f| f < ABSORBED_FRACTION)
        .count();
    (trailing >= ABSORBED_CYCLES).then(|| moving.len() - trailing)
}

/// Relative change of T between the window's halves below which the window is steady.
pub const DRIFT_TOLERANCE: Real = 0.1;
/// A change beyond the tolerance is a drift when it is more than this many standard errors.
pub const DRIFT_SIGMAS: Real = 3.0;

/// The window's cycles: blocks with samples, less a block at the window's end holding less than
/// half of a typical one (the frame at t_end opens a new block): it is not a cycle.
fn cycles(window: &[Sums]) -> Vec<&Sums> {
    let mut blocks: Vec<&Sums> = window.iter().filter(|b| b.n > 0.0).collect();
    let mut sizes: Vec<Real> = blocks.iter().map(|b| b.ns).collect();
    sizes.sort_by(|a, b| a.total_cmp(b));
    if let Some(&typical) = sizes.get(sizes.len() / 2) {
        while blocks.len() > 1 && blocks[blocks.len() - 1].ns < 0.5 * typical {
            blocks.pop();
        }
    }
    blocks
}

/// Mean of `f` over blocks and its standard error from their scatter.
fn mean_se(bs: &[&Sums], f: impl Fn(&Sums) -> Real) -> (Real, Real) {
    let t: Vec<Real> = bs.iter().map(|b| f(b)).collect();
    let m = t.iter().sum::<Real>() / t.len() as Real;
    let var = t.iter().map(|x| (x - m).powi(2)).sum::<Real>() / (t.len() as Real - 1.0).max(1.0);
    (m, (var / t.len() as Real).sqrt())
}

/// The life verdict and its reason: absorbed when under [`ABSORBED_FRACTION`] move in the last
/// cycle, dying when the moving fraction falls between the window's halves by more than 10 %
/// and 3 sigma (with its least-squares trend per cycle and when, at that rate, it would cross
/// [`ABSORBED_FRACTION`]), alive when the halves agree within 10 % or it rises.
pub fn judge_life(window: &[Sums]) -> (Life, String) {
    let blocks = cycles(window);
    let Some(last) = blocks.last() else {
        return (
            Life::Undetermined,
            "no samples in the measurement window".into(),
        );
    };
    let f_last = last.moving_fraction();
    if f_last < ABSORBED_FRACTION {
        return (
            Life::Absorbed,
            format!(
                "{:.1} % of the spheres move horizontally (|v_h| > {}) in the last cycle, under {:.0} %: the absorbing pocket state",
                100.0 * f_last,
                super::MOVING_SPEED,
                100.0 * ABSORBED_FRACTION
            ),
        );
    }
    if blocks.len() < 4 {
        return (
            Life::Undetermined,
            format!(
                "only {} cycles in the window: too few for a trend",
                blocks.len()
            ),
        );
    }
    let half = blocks.len() / 2;
    let frac = |b: &Sums| b.moving_fraction();
    let (f1, e1) = mean_se(&blocks[..half], frac);
    let (f2, e2) = mean_se(&blocks[half..], frac);
    let sig = (e1 * e1 + e2 * e2).sqrt();
    let rel = f2 / f1 - 1.0;
    let z = (f2 - f1) / sig.max(1e-300);
    // least-squares slope of the moving fraction per cycle
    let n = blocks.len() as Real;
    let xm = (n - 1.0) / 2.0;
    let ym = blocks.iter().map(|b| frac(b)).sum::<Real>() / n;
    let (sxy, sxx) = blocks
        .iter()
        .enumerate()
        .fold((0.0, 0.0), |(a, b), (k, s)| {
            let x = k as Real - xm;
            (a + x * (frac(s) - ym), b + x * x)
        });
    let slope = sxy / sxx;
    let halves = format!(
        "moving fraction {f1:.3} and {f2:.3} in the window's halves ({:+.0} %, {z:+.1} sigma), {slope:+.4} per cycle",
        100.0 * rel
    );
    if rel >= -DRIFT_TOLERANCE {
        return (Life::Alive, halves);
    }
    if z < -DRIFT_SIGMAS {
        let left = (f_last - ABSORBED_FRACTION) / -slope;
        let when = if slope < 0.0 {
            format!(
                "; at this rate under {:.0} % in about {left:.1} cycles",
                100.0 * ABSORBED_FRACTION
            )
        } else {
            String::new()
        };
        return (Life::Dying, format!("{halves}{when}"));
    }
    (
        Life::Undetermined,
        format!("{halves}: a fall within the noise; lengthen the window"),
    )
}

/// The verdict and its reason.
pub fn judge(cfg: &MeasureConfig, window: &[Sums]) -> (Verdict, String) {
    let (yes, no, undetermined) = (Verdict::Yes, Verdict::No, Verdict::Undetermined);
    let blocks = cycles(window);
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
    if last.moving_fraction() < ABSORBED_FRACTION {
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
    let (t1, e1) = mean_se(&blocks[..half], |b| b.temperature());
    let (t2, e2) = mean_se(&blocks[half..], |b| b.temperature());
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

    #[test]
    fn the_lifetime_is_the_start_of_the_last_absorbed_run_of_three_cycles() {
        let a = ABSORBED_FRACTION;
        // alive at the end: censored
        assert_eq!(lifetime(&[0.5, 0.4, 0.5]), None);
        // two cycles under the threshold at the end are not yet a death
        assert_eq!(lifetime(&[0.5, 0.5, 0.5 * a, 0.5 * a]), None);
        // a dip that recovers does not count; the last run of three does, from its first cycle
        assert_eq!(
            lifetime(&[0.5, 0.5 * a, 0.5 * a, 0.5 * a, 0.5, 0.4, 0.0, 0.0, 0.0, 0.0]),
            Some(6)
        );
        assert_eq!(lifetime(&[0.0; 3]), Some(0));
        assert_eq!(lifetime(&[]), None);
    }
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

    /// Blocks of 100 spheres of which a share `f[k]` move (|v_x| = 1), the rest at rest.
    fn moving(f: &[Real]) -> Vec<Sums> {
        f.iter()
            .map(|&f| {
                let k = (100.0 * f).round() as usize;
                let v: Vec<V3> = (0..100)
                    .map(|i| V3::new(if i < k { 1.0 } else { 0.0 }, 0.0, 0.0))
                    .collect();
                frame_sums(&v, &[1.0; 100])
            })
            .collect()
    }

    #[test]
    fn the_life_verdict_tells_alive_dying_and_absorbed_beds_apart() {
        let (v, why) = judge_life(&moving(&[0.70, 0.72, 0.69, 0.71, 0.70, 0.72, 0.70, 0.71]));
        assert_eq!(v, Life::Alive, "{why}");
        // the bed of the issue: 0.71 down to 0.19 over eight cycles
        let fall: Vec<Real> = (0..8).map(|k| 0.71 - 0.52 * k as Real / 7.0).collect();
        let (v, why) = judge_life(&moving(&fall));
        assert_eq!(v, Life::Dying, "{why}");
        assert!(why.contains("-0.07") && why.contains("per cycle"), "{why}");
        assert!(why.contains("in about 1.2 cycles"), "{why}");
        // the steady verdict of that bed only says T drifts or not; the life verdict says why
        let (v, why) = judge_life(&moving(&[0.5, 0.4, 0.3, 0.2, 0.08]));
        assert_eq!(v, Life::Absorbed, "{why}");
        assert_eq!(judge_life(&moving(&[0.7, 0.7, 0.7])).0, Life::Undetermined);
        // a fall of 40 % between halves that scatter by a factor of three: cannot tell
        let (v, why) = judge_life(&moving(&[0.9, 0.3, 0.6, 0.2, 0.6, 0.3]));
        assert_eq!(v, Life::Undetermined, "{why}");
        // a bed that wakes up is alive
        assert_eq!(
            judge_life(&moving(&[0.2, 0.3, 0.4, 0.5, 0.6, 0.7])).0,
            Life::Alive
        );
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
