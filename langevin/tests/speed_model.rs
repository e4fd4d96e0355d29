//! The speed-dependent model against its exact zero-flux law: the Fokker-Planck steady state on
//! the 1D and radial grids meets p(s) ~ s^(d-1) exp(integral a/D) / D(s) to round-off, its
//! generator (Thomas) agrees with the recursion, and the Euler-Maruyama ensemble meets the law
//! within its errors once its first-order step bias is extrapolated away.

use granvdf_langevin::fp::{steady_state, FpModel, Grid, LineMethod, SteadyOptions};
use granvdf_langevin::speed_model::{SpeedModel, SpeedRun};
use std::sync::Arc;

const GAMMA: f64 = 0.7;
const K: f64 = 0.9;
const D0: f64 = 0.6;
const C: f64 = 0.8;

/// a(u) = -(gamma + k |u|) u/|u| (Coulomb plus linear), D(s) = D0 (1 + c s): an exponential
/// tail exp(-k s / (D0 c)).
fn model() -> FpModel {
    let mut m = FpModel::coulomb(GAMMA, D0).unwrap();
    m.field = Some(Arc::new(|u: [f64; 2]| [-K * u[0], -K * u[1]]));
    m.speed_noise = Some(Arc::new(|s: f64| D0 * (1.0 + C * s)));
    m
}

/// ln(P(s) / P(0)) of the zero-flux law: Phi(s) - ln(D(s)/D(0)), Phi = integral_0^s a/D.
fn log_exact(s: f64) -> f64 {
    let w = 1.0 + C * s;
    -(GAMMA - K / C) * w.ln() / (D0 * C) - K * s / (D0 * C) - w.ln()
}

#[test]
fn the_steady_state_with_speed_dependent_noise_meets_the_zero_flux_law_to_round_off() {
    for grid in [
        Grid::Line {
            cells: 400,
            extent: 12.0,
        },
        Grid::Radial {
            dim: 2,
            cells: 300,
            extent: 12.0,
        },
        Grid::Radial {
            dim: 3,
            cells: 300,
            extent: 12.0,
        },
    ] {
        let m = model();
        let axis = grid.axis();
        let origin = axis.iter().position(|&u| u == 0.0).unwrap();
        for method in [LineMethod::Recursion, LineMethod::Thomas] {
            let opts = SteadyOptions {
                line_method: method,
                ..Default::default()
            };
            let st = steady_state(grid, &m, &opts).unwrap();
            let p = &st.density.values;
            let worst = axis
                .iter()
                .zip(p)
                .map(|(&u, &v)| ((v / p[origin]).ln() - log_exact(u.abs())).abs())
                .fold(0.0f64, f64::max);
            // measured: 1e-14 by the recursion, 5e-13 by the Thomas solve of the generator
            assert!(
                worst < 1e-10,
                "{grid:?} {method:?}: worst log error {worst}"
            );
        }
    }
}

#[test]
fn a_speed_dependent_noise_is_refused_on_the_square() {
    let e = steady_state(
        Grid::Cartesian {
            cells: 16,
            extent: 4.0,
        },
        &model(),
        &SteadyOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("speed_noise"), "{e}");
}

/// The table of the same model at 61 speeds (piecewise linear between them).
fn table(dim: usize) -> SpeedModel {
    let s: Vec<f64> = (0..=60).map(|i| i as f64 * 0.2).collect();
    SpeedModel::new(
        dim,
        s.clone(),
        s.iter().map(|&x| -GAMMA - K * x).collect(),
        s.iter().map(|&x| D0 * (1.0 + C * x)).collect(),
    )
    .unwrap()
}

#[test]
fn the_tabulated_model_gives_the_same_law_by_quadrature_and_by_the_solver() {
    for dim in [1, 2, 3] {
        let m = table(dim);
        let law = m.stationary(12.0, 24_000);
        let grid = if dim == 1 {
            Grid::Line {
                cells: 1200,
                extent: 12.0,
            }
        } else {
            Grid::Radial {
                dim,
                cells: 600,
                extent: 12.0,
            }
        };
        let st = steady_state(grid, &m.fp_model(), &SteadyOptions::default()).unwrap();
        let mo = st.density.moments();
        // the solver's <s^2> against the quadrature's (both second order in their cells)
        assert!(
            (mo.speed2 / law.mean_s2 - 1.0).abs() < 1e-4,
            "d = {dim}: {} against {}",
            mo.speed2,
            law.mean_s2
        );
    }
}

#[test]
fn euler_maruyama_meets_the_stationary_law_once_its_first_order_bias_is_removed() {
    let m = table(2);
    let law = m.stationary(12.0, 24_000);
    let run = |dt: f64| {
        m.simulate(&SpeedRun {
            dt,
            particles: 32_768,
            burn_in: (2.0 / dt) as usize,
            steps: (20.0 / dt) as usize,
            sample_every: (0.5 / dt) as usize,
            bins: 12,
            s_max: 3.0,
            seed: 11,
        })
        .unwrap()
    };
    let (a, b) = (run(0.02), run(0.01));
    let (ma, mb) = (a.mean_s2, b.mean_s2);
    // the step's bias is there and first order (measured +2.7 % at dt = 0.02, +1.3 % at 0.01)
    assert!(
        ma.0 - law.mean_s2 > 4.0 * ma.1,
        "no bias seen at dt = 0.02: {ma:?}"
    );
    // weak order 1: m(dt) = m + c dt, so 2 m(dt/2) - m(dt) = m + O(dt^2)
    let rich = 2.0 * mb.0 - ma.0;
    let err = (4.0 * mb.1 * mb.1 + ma.1 * ma.1).sqrt();
    assert!(
        (rich - law.mean_s2).abs() < 4.0 * err,
        "extrapolated <s^2> {rich} ± {err}, exact {}; dt = 0.02: {:?}, 0.01: {:?}",
        law.mean_s2,
        ma,
        mb
    );
    for bin in 0..12 {
        let lo = bin as f64 * 0.25;
        let p = law.probability(lo, lo + 0.25);
        let r = 2.0 * b.hist[bin] - a.hist[bin];
        let e = (4.0 * b.hist_err[bin].powi(2) + a.hist_err[bin].powi(2)).sqrt();
        assert!((r - p).abs() < 4.0 * e, "bin {bin}: {r} ± {e}, exact {p}");
    }
}

#[test]
fn the_ensemble_does_not_depend_on_the_thread_count() {
    let m = table(2);
    let r = SpeedRun {
        dt: 0.05,
        particles: 1024,
        burn_in: 10,
        steps: 100,
        sample_every: 10,
        bins: 8,
        s_max: 3.0,
        seed: 5,
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| m.simulate(&r).unwrap());
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| m.simulate(&r).unwrap());
    assert_eq!(one, two);
}

/// The Ornstein-Uhlenbeck drift a = -k s tabulated only to its 99th percentile speed, as a bed's
/// coefficients are: the drift continued along its slope beyond the table keeps the Gaussian
/// law's <s^4>/<s^2>^2 (2 in 2D, 3 in 1D); held constant there it gave 1D K = 3.22.
#[test]
fn a_linear_drift_tabulated_to_its_99th_percentile_keeps_its_gaussian_tail() {
    let (k, d): (f64, f64) = (1.0, 0.5);
    for (dim, ratio, s99) in [
        (1, 3.0, 2.576 * (d / k).sqrt()),
        (2, 2.0, (2.0 * 0.5 * 9.21f64).sqrt()),
    ] {
        let speeds: Vec<f64> = (0..16).map(|i| (i as f64 + 0.5) * s99 / 16.0).collect();
        let drift = speeds.iter().map(|s| -k * s).collect();
        let m = SpeedModel::new(dim, speeds, drift, vec![d; 16]).unwrap();
        let law = m.stationary(12.0, 24_000);
        let got = law.mean_s4 / (law.mean_s2 * law.mean_s2);
        // the exact law's moments: <s^2> = dim D / k
        assert!(
            (law.mean_s2 - dim as f64 * d / k).abs() < 1e-3,
            "{dim}D: <s^2> {}",
            law.mean_s2
        );
        assert!(
            (got - ratio).abs() < 1e-3,
            "{dim}D: <s^4>/<s^2>^2 = {got} against {ratio}"
        );
    }
    // a drift that weakens beyond the table is held at its last value, not continued upwards
    let m = SpeedModel::new(2, vec![0.5, 1.0, 1.5], vec![-1.0, -0.9, -0.8], vec![1.0; 3]).unwrap();
    assert_eq!(m.drift_at(5.0), -0.8);
}
