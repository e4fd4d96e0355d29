//! Where a run's time step stands: dt in relaxation times D/gamma^2, the scheme's expected
//! relative bias of <u_x^2> there (from the bias table measured in d = 2, see the crate docs and
//! `granvdf langevin study`), and what the step cannot do: go beyond the table, resolve a
//! stationary law narrower than one step's friction, or reach a stationary state that does not
//! exist (gamma = 0).

use crate::scheme::SchemeKind;

/// The steps of the measured bias table, in D/gamma^2.
pub const TABLE_DT: [f64; 4] = [0.1, 0.2, 0.4, 0.8];

/// The relative bias of <u_x^2> measured in d = 2 at [`TABLE_DT`] (gamma = D = 1, 2^20
/// trajectory-steps per point and more; `tests/convergence.rs` checks its order). Strang's
/// value at 0.1 is below the table's resolution and is carried from 0.2 by its order 1.5.
pub fn bias_table(kind: SchemeKind) -> [f64; 4] {
    match kind {
        SchemeKind::Em => [0.036, 0.072, 0.15, 0.32],
        SchemeKind::Exact => [-0.030, -0.062, -0.12, -0.22],
        SchemeKind::Strang => [0.003 * 0.353_553_390_593_273_8, 0.003, 0.009, 0.024],
    }
}

/// The observed weak order of each scheme below the table (1, 1 and about 1.5).
fn order(kind: SchemeKind) -> f64 {
    match kind {
        SchemeKind::Em | SchemeKind::Exact => 1.0,
        SchemeKind::Strang => 1.5,
    }
}

/// What a run is told about its step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepReport {
    /// dt gamma^2 / D (None without friction or noise).
    pub dt_relax: Option<f64>,
    /// The expected relative bias of <u_x^2> at this step (None beyond the table, outside
    /// d = 2, or without a relaxation time).
    pub expected_bias: Option<f64>,
    /// Why the results may not be what the user expects, one sentence each.
    pub warnings: Vec<String>,
}

/// The step report of a free-particle run of dimension `dim` with Gaussian noise.
///
/// ```
/// use granvdf_langevin::{scheme::SchemeKind, step::step_report};
/// let r = step_report(2, SchemeKind::Strang, 1.0, 1.0, 0.4);
/// assert_eq!((r.dt_relax, r.expected_bias), (Some(0.4), Some(0.009)));
/// assert!(r.warnings.is_empty());
/// assert!(!step_report(2, SchemeKind::Strang, 0.0, 1.0, 0.01).warnings.is_empty());
/// ```
pub fn step_report(dim: usize, kind: SchemeKind, gamma: f64, noise: f64, dt: f64) -> StepReport {
    let mut r = StepReport::default();
    if gamma == 0.0 {
        r.warnings.push(
            "gamma = 0: no friction, so no stationary state: the velocity diffuses without bound (<u_x^2> grows as 2 D t), the moments depend on the run's length and have no exact value".into(),
        );
        return r;
    }
    if noise == 0.0 {
        r.warnings.push(format!(
            "D = 0: no noise, so every trajectory stops within |u_0| / gamma and the stationary law is the point u = 0 (the friction stops a sphere in {:.3e} steps per unit speed)",
            1.0 / (gamma * dt)
        ));
        return r;
    }
    let x = dt * gamma * gamma / noise;
    r.dt_relax = Some(x);
    let table = bias_table(kind);
    let (lo, hi) = (TABLE_DT[0], TABLE_DT[TABLE_DT.len() - 1]);
    if dim == 2 && x <= hi {
        r.expected_bias = Some(if x <= lo {
            table[0] * (x / lo).powf(order(kind))
        } else {
            // log-linear in dt between the table's points (the bias keeps its sign)
            let k = TABLE_DT.iter().rposition(|&t| t <= x).unwrap_or(0).min(2);
            let w = (x / TABLE_DT[k]).ln() / (TABLE_DT[k + 1] / TABLE_DT[k]).ln();
            table[k] * (table[k + 1] / table[k]).powf(w)
        });
    }
    if x > hi {
        r.warnings.push(format!(
            "dt = {x:.3e} D/gamma^2 is beyond the measured bias table (to {hi}), where {} already biases <u_x^2> by {:+.1} %: expect a larger bias",
            kind.name(),
            100.0 * table[3]
        ));
    }
    if x > 1.0 {
        r.warnings.push(format!(
            "the step cannot resolve the stationary law: one step's friction gamma dt = {:.3e} exceeds the law's width D/gamma = {:.3e} ({x:.3e} relaxation times per step); shorten dt below D/gamma^2 = {:.3e}",
            gamma * dt,
            noise / gamma,
            noise / (gamma * gamma)
        ));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_met_at_its_points_and_followed_between_and_below() {
        for kind in SchemeKind::ALL {
            for (t, b) in TABLE_DT.iter().zip(bias_table(kind)) {
                let r = step_report(2, kind, 2.0, 4.0, *t); // gamma^2 / D = 1
                assert!((r.expected_bias.unwrap() - b).abs() < 1e-12, "{kind:?} {t}");
            }
            // between two points, between their values; below, by the scheme's order
            let mid = step_report(2, kind, 1.0, 1.0, 0.3).expected_bias.unwrap();
            let t = bias_table(kind);
            assert!(
                mid.abs() > t[1].abs() && mid.abs() < t[2].abs(),
                "{kind:?} {mid}"
            );
            let small = step_report(2, kind, 1.0, 1.0, 0.01).expected_bias.unwrap();
            let want = t[0] * 0.1f64.powf(order(kind));
            assert!((small - want).abs() < 1e-12 * want.abs(), "{kind:?}");
        }
        // d = 1 and 3 have no measured table
        assert_eq!(
            step_report(3, SchemeKind::Strang, 1.0, 1.0, 0.1).expected_bias,
            None
        );
    }

    #[test]
    fn each_extreme_is_named() {
        let w = |g: f64, d: f64, dt: f64| step_report(2, SchemeKind::Strang, g, d, dt).warnings;
        assert!(w(1.0, 1.0, 0.01).is_empty());
        let huge = w(1.0, 1.0, 10.0);
        assert!(
            huge.len() == 2 && huge[0].contains("beyond") && huge[1].contains("cannot resolve")
        );
        let faint = w(1.0, 1e-12, 0.01); // vanishing noise: 1e10 relaxation times per step
        assert!(
            faint.iter().any(|s| s.contains("cannot resolve")),
            "{faint:?}"
        );
        assert!(w(0.0, 1.0, 0.01)[0].contains("no stationary state"));
        assert!(w(1.0, 0.0, 0.01)[0].contains("no noise"));
        assert_eq!(
            step_report(2, SchemeKind::Em, 1.0, 1.0, 0.9).expected_bias,
            None
        );
    }
}
