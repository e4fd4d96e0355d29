//! The Fokker-Planck steady state against Langevin ensembles: bin probabilities integrated from
//! the numerical steady density, compared with the ensemble's histograms by Pearson's chi-square,
//! and moments compared within the ensemble's jackknife standard errors. Three cases: the 1D line
//! with a constant external acceleration g = 0.4 gamma (asymmetric), the 2D speed |u| on the
//! radial line, and the 2D x-marginal with g = 0.4 gamma along x (no closed form: the FP density
//! on the square, summed over u_y).
//!
//! Histogram samples are 20 relaxation times apart (correlations below 1 %), so the counts are
//! close to multinomial. The exact-friction step's O(dt) atom at u = 0 sits in the bins touching
//! 0, which are left out (expected counts renormalised to the rest).

mod common;
use common::{assert_within, config};
use granvdf_langevin::ensemble::{run, EnsembleConfig, Outcome};
use granvdf_langevin::fp::{edge_integral, steady_state, Density, FpModel, Grid, SteadyOptions};
use granvdf_langevin::potential::Closure;
use granvdf_langevin::scheme::Strang;
use granvdf_langevin::stats::{chi_square, chi_square_p_value, Estimate};

const G: f64 = 0.4;
const BINS: usize = 80;
const RANGE: f64 = 8.0;

fn ensemble_config(dim: usize, seed: u64) -> EnsembleConfig {
    let dt = 0.02; // Strang: its bias at this dt is below 0.1 % (checked against dt = 0.005)
    let mut cfg = config(dim, dt, 20_000, 200.0, seed);
    cfg.observe.hist_every = (20.0 / dt) as usize;
    // The stationary start is that of g = 0: the tail at rate gamma - g relaxes over tens of
    // relaxation times.
    cfg.burn_in = (60.0 / dt) as usize;
    cfg.observe.hist_bins = BINS;
    cfg.observe.hist_range = RANGE;
    cfg
}

/// Chi-square p-value of `observed` against `prob` (all bins), leaving out the bins in `skip`.
fn p_value(observed: &[u64], prob: &[f64], skip: &[usize]) -> (f64, usize, f64) {
    let (mut o, mut p) = (Vec::new(), Vec::new());
    for i in (0..observed.len()).filter(|i| !skip.contains(i)) {
        o.push(observed[i]);
        p.push(prob[i]);
    }
    let tot: f64 = p.iter().sum();
    p.iter_mut().for_each(|v| *v /= tot);
    let (chi2, dof) = chi_square(&o, &p, 5.0);
    (chi2, dof, chi_square_p_value(chi2, dof))
}

/// Bin probabilities of the component histogram from a density on a line of nodes `u` with
/// values `p` (interpolated geometrically between nodes, exact for SG), the histogram edges
/// being nodes; the first and last bins take the tails.
fn component_bins(u: &[f64], p: &[f64]) -> Vec<f64> {
    let w = 2.0 * RANGE / BINS as f64;
    let mut prob = vec![0.0; BINS];
    for i in 0..u.len() - 1 {
        let mid = 0.5 * (u[i] + u[i + 1]);
        let b = (((mid + RANGE) / w).floor().max(0.0) as usize).min(BINS - 1);
        prob[b] += edge_integral(u[i], u[i + 1], p[i], p[i + 1], 0);
    }
    let tot: f64 = prob.iter().sum();
    prob.iter().map(|v| v / tot).collect()
}

fn check_moments(what: &str, out: &Outcome, fp_mean: f64, fp_m2: f64) {
    // The pooled mean is (sum over components)/d, and only u_x has a mean here.
    let d = out.config.dim as f64;
    let pooled = out.mean_component();
    let mean_x = Estimate {
        value: d * pooled.value,
        se: d * pooled.se,
    };
    eprintln!(
        "{what}: <u_x> {:.4} +- {:.4} (FP {fp_mean:.4}), <u_x^2> {:.4} +- {:.4} (FP {fp_m2:.4})",
        mean_x.value,
        mean_x.se,
        out.var_of_component(0).value,
        out.var_of_component(0).se
    );
    assert_within(&format!("{what}: <u_x>"), mean_x, fp_mean, 4.0);
    assert_within(
        &format!("{what}: <u_x^2>"),
        out.var_of_component(0),
        fp_m2,
        4.0,
    );
}

#[test]
fn one_dimensional_line_with_a_constant_force_matches_the_ensemble_histogram() {
    let grid = Grid::Line {
        cells: 1920,
        extent: 48.0,
    }; // h = 0.05: every 4th node is a bin edge
    let mut model = FpModel::coulomb(1.0, 1.0).unwrap();
    model.external = [G, 0.0];
    let st = steady_state(grid, &model, &SteadyOptions::default()).unwrap();
    let (u, p) = (grid.axis(), &st.density.values);
    let prob = component_bins(&u, p);
    let out = run::<1, _, _>(
        &ensemble_config(1, 81),
        &Strang,
        &Closure(|_: &[f64; 1]| [G]),
        &|_| {},
    )
    .unwrap();
    let (chi2, dof, pv) = p_value(
        &out.component_histogram_clamped(),
        &prob,
        &[BINS / 2 - 1, BINS / 2],
    );
    eprintln!("1D, g = {G}: chi2 = {chi2:.1} for {dof} dof, p = {pv:.3}");
    assert!(pv > 1e-3, "chi2 = {chi2} for {dof} dof, p = {pv}");
    let m = |n| {
        (0..u.len() - 1)
            .map(|i| edge_integral(u[i], u[i + 1], p[i], p[i + 1], n))
            .sum::<f64>()
    };
    let (mean, m2) = (m(1) / m(0), m(2) / m(0));
    // Closed form for the check of the FP side: p ~ e^{-(1-g)u} (u > 0), e^{(1+g)u} (u < 0).
    let (a, b) = (1.0 - G, 1.0 + G);
    let exact_mean = (1.0 / (a * a) - 1.0 / (b * b)) / (1.0 / a + 1.0 / b);
    assert!(
        (mean - exact_mean).abs() < 1e-10,
        "FP mean {mean} vs {exact_mean}"
    );
    check_moments("1D", &out, mean, m2);
}

#[test]
fn two_dimensional_radial_density_matches_the_ensemble_speed_histogram() {
    let grid = Grid::Radial {
        dim: 2,
        cells: 480,
        extent: 24.0,
    }; // h = 0.05: bin edges every 2
    let st = steady_state(
        grid,
        &FpModel::coulomb(1.0, 1.0).unwrap(),
        &SteadyOptions::default(),
    )
    .unwrap();
    let (r, p) = (grid.axis(), &st.density.values);
    let w = RANGE / BINS as f64;
    let mut prob = vec![0.0; BINS];
    for i in 0..r.len() - 1 {
        let b = ((0.5 * (r[i] + r[i + 1]) / w) as usize).min(BINS - 1);
        prob[b] += 2.0 * std::f64::consts::PI * edge_integral(r[i], r[i + 1], p[i], p[i + 1], 1);
    }
    let out = run::<2, _, _>(
        &ensemble_config(2, 82),
        &Strang,
        &Closure(|_: &[f64; 2]| [0.0, 0.0]),
        &|_| {},
    )
    .unwrap();
    let (chi2, dof, pv) = p_value(&out.speed_histogram_clamped(), &prob, &[0]);
    eprintln!("2D speed: chi2 = {chi2:.1} for {dof} dof, p = {pv:.3}");
    assert!(pv > 1e-3, "chi2 = {chi2} for {dof} dof, p = {pv}");
    let fp = st.density.moments();
    assert_within("2D: <|u|^2>", out.speed_moment(2), fp.speed2, 4.0);
}

#[test]
fn two_dimensional_square_with_a_constant_force_matches_the_ensemble_x_marginal() {
    let grid = Grid::Cartesian {
        cells: 480,
        extent: 24.0,
    }; // h = 0.1: bin edges every 2 nodes
    let mut model = FpModel::coulomb(1.0, 1.0).unwrap();
    model.external = [G, 0.0];
    let st = steady_state(grid, &model, &SteadyOptions::default()).unwrap();
    let out = run::<2, _, _>(
        &ensemble_config(2, 83),
        &Strang,
        &Closure(|_: &[f64; 2]| [G, 0.0]),
        &|_| {},
    )
    .unwrap();
    // The component histogram pools u_x and u_y: its law is the mean of the two marginals.
    let (px, py) = (marginal_bins(&st.density, 0), marginal_bins(&st.density, 1));
    let pooled: Vec<f64> = px.iter().zip(&py).map(|(a, b)| 0.5 * (a + b)).collect();
    let (chi2, dof, pv) = p_value(
        &out.component_histogram_clamped(),
        &pooled,
        &[BINS / 2 - 1, BINS / 2],
    );
    eprintln!("2D x/y marginals, g = {G}: chi2 = {chi2:.1} for {dof} dof, p = {pv:.3}");
    assert!(pv > 1e-3, "chi2 = {chi2} for {dof} dof, p = {pv}");
    let fp = st.density.moments();
    let m2 = fp.var_component[0] + fp.mean_component[0].powi(2);
    // The FP side against the closed form: Z(g) = int e^{-|u| + g u_x} d^2u = 2 pi (1 - g^2)^{-3/2},
    // so <u_x> = d ln Z / dg = 3 g / (1 - g^2) and <u_x^2> = Z''/Z = <u_x>^2 + 3 (1 + g^2) / (1 - g^2)^2.
    let exact_mean = 3.0 * G / (1.0 - G * G);
    let exact_m2 = exact_mean.powi(2) + 3.0 * (1.0 + G * G) / (1.0 - G * G).powi(2);
    assert!(
        (fp.mean_component[0] / exact_mean - 1.0).abs() < 1e-3,
        "FP <u_x> {} vs {exact_mean}",
        fp.mean_component[0]
    );
    assert!(
        (m2 / exact_m2 - 1.0).abs() < 1e-3,
        "FP <u_x^2> {m2} vs {exact_m2}"
    );
    check_moments("2D", &out, fp.mean_component[0], m2);
}

/// Bin probabilities of the marginal of component `axis` on the square: P summed over the other
/// axis with the control volumes (trapezoid), then the trapezoid along `axis` between nodes (the
/// marginal is smooth away from 0, which is a node and a bin edge); the bin edges are nodes.
fn marginal_bins(d: &Density, axis: usize) -> Vec<f64> {
    let (m, h) = (d.grid.axis_nodes(), d.grid.spacing());
    let v = d.grid.control_volumes();
    let mut marg = vec![0.0; m];
    for (k, p) in d.values.iter().enumerate() {
        let keep = if axis == 0 { k % m } else { k / m };
        let width = if keep == 0 || keep == m - 1 {
            0.5 * h
        } else {
            h
        };
        marg[keep] += v[k] * p / width;
    }
    let u = d.grid.axis();
    let w = 2.0 * RANGE / BINS as f64;
    let mut prob = vec![0.0; BINS];
    for i in 0..m - 1 {
        let b = (((0.5 * (u[i] + u[i + 1]) + RANGE) / w).floor().max(0.0) as usize).min(BINS - 1);
        prob[b] += 0.5 * (u[i + 1] - u[i]) * (marg[i] + marg[i + 1]);
    }
    prob
}
