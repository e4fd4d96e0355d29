//! Chi-square goodness of fit of the measured component histograms: the 1D Laplace law P_st and
//! the 2D x-marginal (a^2/pi)|u_x| K_1(a|u_x|).
//!
//! Samples are taken every 20 relaxation times (correlations below 1%), so the counts are close
//! to multinomial. The exact-friction steps leave an O(dt) atom at u = 0: the two bins touching
//! 0 are left out, and the expected counts renormalised to the rest.

mod common;
use common::config;
use granvdf_langevin::ensemble::run_free;
use granvdf_langevin::exact::Stationary;
use granvdf_langevin::scheme::SchemeKind;
use granvdf_langevin::stats::{chi_square, chi_square_p_value};

fn fit(dim: usize, seed: u64) -> (f64, usize, f64) {
    let dt = 0.01;
    let mut cfg = config(dim, dt, 20_000, 200.0, seed);
    cfg.observe.hist_every = 2000;
    cfg.observe.hist_bins = 80;
    cfg.observe.hist_range = 8.0;
    let out = run_free(&cfg, SchemeKind::Strang, &|_| {}).unwrap();
    let st = Stationary::new(dim, 1.0, 1.0).unwrap();
    let nb = cfg.observe.hist_bins;
    let w = 2.0 * cfg.observe.hist_range / nb as f64;
    let edge = |i: usize| -cfg.observe.hist_range + i as f64 * w;
    // Edge bins hold the overflows: their probabilities run to -inf and +inf.
    let cdf = |i: usize| {
        if i == 0 {
            0.0
        } else if i == nb {
            1.0
        } else {
            st.component_cdf(edge(i))
        }
    };
    let centre = [nb / 2 - 1, nb / 2];
    let (mut obs, mut prob) = (Vec::new(), Vec::new());
    for i in 0..nb {
        if !centre.contains(&i) {
            obs.push(out.component_histogram_clamped()[i]);
            prob.push(cdf(i + 1) - cdf(i));
        }
    }
    let ptot: f64 = prob.iter().sum();
    prob.iter_mut().for_each(|p| *p /= ptot);
    let (chi2, dof) = chi_square(&obs, &prob, 5.0);
    (chi2, dof, chi_square_p_value(chi2, dof))
}

#[test]
fn one_dimensional_histogram_fits_the_laplace_stationary_density() {
    let (chi2, dof, p) = fit(1, 21);
    assert!(p > 1e-3, "chi2 = {chi2} for {dof} dof, p = {p}");
}

#[test]
fn two_dimensional_x_marginal_fits_the_bessel_k1_form() {
    let (chi2, dof, p) = fit(2, 22);
    assert!(p > 1e-3, "chi2 = {chi2} for {dof} dof, p = {p}");
}

#[test]
fn two_dimensional_x_marginal_rejects_a_laplace_density_of_the_same_variance() {
    // The test has power: the same data against a Laplace law with <u_x^2> = 3 fails.
    let dt = 0.01;
    let mut cfg = config(2, dt, 20_000, 200.0, 22);
    cfg.observe.hist_every = 2000;
    cfg.observe.hist_bins = 80;
    cfg.observe.hist_range = 8.0;
    let out = run_free(&cfg, SchemeKind::Strang, &|_| {}).unwrap();
    let b = (3.0f64 / 2.0).sqrt(); // Laplace scale with variance 2 b^2 = 3
    let lap_cdf = |u: f64| {
        if u < 0.0 {
            0.5 * (u / b).exp()
        } else {
            1.0 - 0.5 * (-u / b).exp()
        }
    };
    let nb = 80;
    let w = 16.0 / nb as f64;
    let cdf = |i: usize| {
        if i == 0 {
            0.0
        } else if i == nb {
            1.0
        } else {
            lap_cdf(-8.0 + i as f64 * w)
        }
    };
    let prob: Vec<f64> = (0..nb).map(|i| cdf(i + 1) - cdf(i)).collect();
    let (chi2, dof) = chi_square(&out.component_histogram_clamped(), &prob, 5.0);
    assert!(
        chi_square_p_value(chi2, dof) < 1e-10,
        "chi2 = {chi2} for {dof} dof"
    );
}
