//! The stationary velocity law of the free particle: variance, flatness, speed moments and the
//! spatial diffusion coefficient against the exact values, in d = 1, 2, 3.

mod common;
use common::{assert_within, config};
use granvdf_langevin::ensemble::run_free;
use granvdf_langevin::exact::{diffusion_x, Stationary};
use granvdf_langevin::scheme::SchemeKind;

/// Strang at dt = 0.01: its bias on <u_x^2> (about 2e-4 relative, see the convergence test) is
/// far below the statistical error (about 5e-3 relative).
fn check_dimension(dim: usize, seed: u64) {
    let mut cfg = config(dim, 0.01, 8192, 200.0, seed);
    cfg.observe.corr_lags = 80;
    cfg.observe.corr_every = 50; // lags up to 40 relaxation times
    let out = run_free(&cfg, SchemeKind::Strang, &|_| {}).unwrap();
    let st = Stationary::new(dim, 1.0, 1.0).unwrap();
    assert_within(
        &format!("d = {dim}: <u_x^2>"),
        out.var_component(),
        st.component_variance(),
        4.5,
    );
    assert_within(
        &format!("d = {dim}: flatness"),
        out.flatness(),
        st.flatness(),
        4.5,
    );
    for n in 1..=4 {
        assert_within(
            &format!("d = {dim}: <|u|^{n}>"),
            out.speed_moment(n),
            st.speed_moment(n as u32),
            4.5,
        );
    }
    assert_within(&format!("d = {dim}: <u_x>"), out.mean_component(), 0.0, 4.5);
    assert_within(
        &format!("d = {dim}: D_x from the MSD"),
        out.diffusion_x(),
        diffusion_x(dim, 1.0, 1.0),
        4.5,
    );
    assert_within(
        &format!("d = {dim}: D_x by Green-Kubo"),
        out.diffusion_x_green_kubo(),
        diffusion_x(dim, 1.0, 1.0),
        4.5,
    );
    // The flatness error bar is consistent with the delta-method variance from the exact moments:
    // SE^2 * samples / Var_1 is the integrated autocorrelation factor, between 1 and the number
    // of correlated samples per relaxation-time window.
    let samples = out.total.sums[0] * dim as f64;
    let inflation = out.flatness().se.powi(2) * samples / st.flatness_sample_variance();
    assert!(
        (1.0..2000.0).contains(&inflation),
        "d = {dim}: implausible flatness SE, inflation {inflation}"
    );
}

#[test]
fn one_dimensional_moments_flatness_and_diffusion_match_the_exact_values() {
    check_dimension(1, 11);
}

#[test]
fn two_dimensional_moments_flatness_and_diffusion_match_the_exact_values() {
    check_dimension(2, 12);
}

#[test]
fn three_dimensional_moments_flatness_and_diffusion_match_the_exact_values() {
    check_dimension(3, 13);
}
