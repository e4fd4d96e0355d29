//! The survival of beds over seeds: the Kaplan-Meier estimate of the probability that a bed is
//! still alive (not yet absorbed) after t cycles, from lifetimes some of which are censored (the
//! run ended with the bed alive), with Greenwood's standard error.

use serde::{Deserialize, Serialize};

/// One step of a survival curve: at time `t` (cycles), `events` beds died among the `at_risk`
/// still alive and observed; `survival` is the estimate just after t and `err` its Greenwood
/// standard error (0 once the estimate is 0 or 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurvivalStep {
    pub t: f64,
    pub at_risk: usize,
    pub events: usize,
    pub survival: f64,
    pub err: f64,
}

/// The Kaplan-Meier curve of lifetimes `(t, died)`: `died` false for a bed still alive when its
/// run ended at t (censored). A bed censored at t counts as at risk at t (ties: deaths first).
pub fn kaplan_meier(obs: &[(f64, bool)]) -> Vec<SurvivalStep> {
    let mut times: Vec<f64> = obs.iter().filter(|o| o.1).map(|o| o.0).collect();
    times.sort_by(|a, b| a.total_cmp(b));
    times.dedup();
    let (mut s, mut greenwood) = (1.0, 0.0);
    let mut out = Vec::with_capacity(times.len());
    for t in times {
        let at_risk = obs.iter().filter(|o| o.0 >= t).count();
        let events = obs.iter().filter(|o| o.1 && o.0 == t).count();
        s *= 1.0 - events as f64 / at_risk as f64;
        let err = if at_risk > events {
            greenwood += events as f64 / (at_risk as f64 * (at_risk - events) as f64);
            s * greenwood.sqrt()
        } else {
            0.0
        };
        out.push(SurvivalStep {
            t,
            at_risk,
            events,
            survival: s,
            err,
        });
    }
    out
}

/// The estimate and its error at time t: the last step at or before t (1 and 0 before the first).
pub fn survival_at(curve: &[SurvivalStep], t: f64) -> (f64, f64) {
    curve
        .iter()
        .rev()
        .find(|s| s.t <= t)
        .map_or((1.0, 0.0), |s| (s.survival, s.err))
}

/// The median lifetime: the first time the estimate falls to 1/2 or below (None: it never does
/// within the observations).
pub fn median_lifetime(curve: &[SurvivalStep]) -> Option<f64> {
    curve.iter().find(|s| s.survival <= 0.5).map(|s| s.t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_censoring_the_estimate_is_the_share_still_alive() {
        // five beds dying at 2, 4, 4, 7 and 9 cycles
        let obs = [
            (2.0, true),
            (4.0, true),
            (4.0, true),
            (7.0, true),
            (9.0, true),
        ];
        let c = kaplan_meier(&obs);
        assert_eq!(c.len(), 4);
        for (t, share) in [(1.0, 1.0), (2.0, 0.8), (5.0, 0.4), (8.0, 0.2), (9.0, 0.0)] {
            assert!((survival_at(&c, t).0 - share).abs() < 1e-12, "t = {t}");
        }
        // Greenwood without censoring is the binomial error sqrt(S (1 - S) / n)
        let (s, e) = survival_at(&c, 5.0);
        assert!((e - (s * (1.0 - s) / 5.0).sqrt()).abs() < 1e-12, "{e}");
        assert_eq!(median_lifetime(&c), Some(4.0));
    }

    #[test]
    fn censored_beds_leave_the_risk_set_without_dying() {
        // the textbook case: deaths at 3 and 6; censored at 4 and 8, plus one alive at 10
        let obs = [
            (3.0, true),
            (4.0, false),
            (6.0, true),
            (8.0, false),
            (10.0, false),
        ];
        let c = kaplan_meier(&obs);
        // S(3) = 4/5; at 6 three are at risk, one dies: S = 4/5 * 2/3
        assert!((survival_at(&c, 3.5).0 - 0.8).abs() < 1e-12);
        let s6 = 0.8 * 2.0 / 3.0;
        assert!((survival_at(&c, 10.0).0 - s6).abs() < 1e-12);
        let g: f64 = 1.0 / (5.0 * 4.0) + 1.0 / (3.0 * 2.0);
        assert!((survival_at(&c, 10.0).1 - s6 * g.sqrt()).abs() < 1e-12);
        assert_eq!(median_lifetime(&c), None);
        // all censored: survival 1 throughout
        assert!(kaplan_meier(&[(5.0, false), (7.0, false)]).is_empty());
    }
}
