//! Every fit of one D(T) table in one serialisable report: the sqrt fit (all points and per
//! group), the power law, gamma from the letter's reading, and the Langevin comparison.

use super::{
    fit_power, fit_sqrt, gamma_from_sqrt_coefficient, langevin_comparison, ComparisonRow, FitError,
    FitOptions, FitResult, GammaReading, Point,
};
use serde::Serialize;

pub use crate::study::letter::{LetterValues, LETTER};

/// A sqrt fit of the points of one group.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupFit {
    pub group: String,
    pub fit: FitResult,
}

/// The summary of the Langevin comparison over all points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ComparisonSummary {
    /// Smallest and largest D_measured / D_langevin.
    pub ratio_min: f64,
    pub ratio_max: f64,
    /// Geometric mean of the per-point matching gamma (points with D > 0), g.
    pub gamma_matching_geomean: Option<f64>,
}

/// All fits of one table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// Units of the numbers (d = m = g = 1).
    pub units: &'static str,
    /// Number of points.
    pub points: usize,
    /// Mass m used in gamma = a sqrt(3m) and in the Langevin relation.
    pub mass: f64,
    /// The options of the fits.
    pub options: FitOptions,
    /// D = a sqrt(T) + b over all points.
    pub sqrt_fit: FitResult,
    /// The same per group (groups with at least 2 points; empty if there is only one group).
    pub sqrt_fit_by_group: Vec<GroupFit>,
    /// D = a T^b + c, if it could be fitted.
    pub power_fit: Option<FitResult>,
    /// Why the power law could not be fitted.
    pub power_fit_error: Option<String>,
    /// gamma = a sqrt(3m) from the sqrt fit (the letter's reading).
    pub gamma: GammaReading,
    /// Per point: measured D against the Langevin model's spatial D_x at that gamma.
    pub langevin: Vec<ComparisonRow>,
    /// Their summary.
    pub langevin_summary: ComparisonSummary,
    /// The letter's numbers.
    pub letter: LetterValues,
    /// Why the sqrt(T) fit is no result, if it is not: fewer than [`MIN_FIT_POINTS`] points,
    /// or a coefficient a whose error is as large as itself.
    pub undetermined: Option<String>,
}

/// A fit of D(T) from fewer points than this is reported as undetermined: two or three points
/// over a narrow range of T fix a line through them and nothing about the law.
pub const MIN_FIT_POINTS: usize = 8;

fn groups(pts: &[Point]) -> Vec<String> {
    let mut g: Vec<String> = Vec::new();
    for p in pts {
        if !g.contains(&p.group) {
            g.push(p.group.clone());
        }
    }
    g
}

fn summary(rows: &[ComparisonRow]) -> ComparisonSummary {
    let ratios = rows.iter().map(|r| r.ratio);
    let gm: Vec<f64> = rows.iter().filter_map(|r| r.gamma_matching).collect();
    ComparisonSummary {
        ratio_min: ratios.clone().fold(f64::INFINITY, f64::min),
        ratio_max: ratios.fold(f64::NEG_INFINITY, f64::max),
        gamma_matching_geomean: (!gm.is_empty())
            .then(|| (gm.iter().map(|g| g.ln()).sum::<f64>() / gm.len() as f64).exp()),
    }
}

/// Runs every fit on `pts` (mass `mass`, in m): fails only if the sqrt fit fails; a failed power
/// law is reported in `power_fit_error`.
pub fn fit_all(pts: &[Point], opts: &FitOptions, mass: f64) -> Result<FitReport, FitError> {
    let sqrt_fit = fit_sqrt(pts, opts)?;
    let names = groups(pts);
    let sqrt_fit_by_group = if names.len() > 1 {
        names
            .iter()
            .filter_map(|g| {
                let sub: Vec<Point> = pts.iter().filter(|p| &p.group == g).cloned().collect();
                fit_sqrt(&sub, opts).ok().map(|fit| GroupFit {
                    group: g.clone(),
                    fit,
                })
            })
            .collect()
    } else {
        Vec::new()
    };
    let (power_fit, power_fit_error) = match fit_power(pts, opts, None) {
        Ok(f) => (Some(f), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let (a, sa) = (sqrt_fit.params[0], sqrt_fit.stderr[0]);
    let gamma = gamma_from_sqrt_coefficient(a, sa, mass);
    let langevin = langevin_comparison(pts, &gamma, mass);
    let undetermined = if pts.len() < MIN_FIT_POINTS {
        Some(format!(
            "{} points; a fit of D(T) needs at least {MIN_FIT_POINTS}",
            pts.len()
        ))
    } else if !(sa < a.abs()) {
        Some(format!(
            "a = {a:.4} ± {sa:.4}: its error is as large as its value"
        ))
    } else {
        None
    };
    Ok(FitReport {
        undetermined,
        units: "d = m = g = 1: T in m g d, D in d^(3/2) g^(1/2), gamma in g",
        points: pts.len(),
        mass,
        options: *opts,
        sqrt_fit,
        sqrt_fit_by_group,
        power_fit,
        power_fit_error,
        langevin_summary: summary(&langevin),
        gamma,
        langevin,
        letter: LETTER,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::testdata::{letter_sqrt, synthetic};

    #[test]
    fn a_table_drawn_from_the_letters_sqrt_law_gives_the_letters_gamma() {
        let pts = synthetic(21, 30, 0.002, 0.01, letter_sqrt);
        let r = fit_all(&pts, &FitOptions::default(), 1.0).unwrap();
        assert!(
            (r.gamma.gamma - 0.129).abs() < 3.0 * r.gamma.gamma_err,
            "{:?}",
            r.gamma
        );
        assert_eq!(r.sqrt_fit_by_group.len(), 2);
        assert!(r.power_fit.is_some() && r.power_fit_error.is_none());
        assert!(r.langevin_summary.ratio_max < 0.05);
        let v = serde_json::to_value(&r).unwrap();
        assert!(v["sqrt_fit"]["p_value"].is_number() && v["langevin"][0]["d_langevin"].is_number());
        assert_eq!(r.undetermined, None);
    }

    /// Seven points of the letter's law fit a line, but the report calls it undetermined; eight
    /// well-measured ones are a result; eight points that zigzag about D = 0.1 are not.
    #[test]
    fn fewer_than_eight_points_or_a_coefficient_lost_in_its_error_are_undetermined() {
        let seven = synthetic(3, 7, 0.002, 0.01, letter_sqrt);
        let r = fit_all(&seven, &FitOptions::default(), 1.0).unwrap();
        assert!(
            r.undetermined.as_deref().unwrap().contains("7 points"),
            "{:?}",
            r.undetermined
        );
        let eight = synthetic(3, 8, 0.002, 0.01, letter_sqrt);
        assert_eq!(
            fit_all(&eight, &FitOptions::default(), 1.0)
                .unwrap()
                .undetermined,
            None
        );
        // D alternating by 0.05 about 0.1 over T in [0.2, 3]: no trend in sqrt(T) to speak of
        let flat: Vec<Point> = (0..8)
            .map(|i| Point {
                t: 0.2 + 0.4 * i as f64,
                t_err: 0.002,
                d: 0.1 + if i % 2 == 0 { 0.05 } else { -0.05 },
                d_err: 0.05,
                group: String::new(),
            })
            .collect();
        let r = fit_all(&flat, &FitOptions::default(), 1.0).unwrap();
        assert!(
            r.undetermined.as_deref().unwrap().contains("as large as"),
            "{:?}",
            r
        );
    }
}
