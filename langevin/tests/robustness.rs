//! Extreme parameters: huge gamma dt, tiny and huge noise, dt near and beyond the relaxation time.
//! Documented behaviour: no NaN, no blow-up; the exact-friction step keeps |u| bounded by the
//! noise increments (it only ever shrinks them), Euler-Maruyama by gamma dt plus the noise.

mod common;
use common::config;
use granvdf_langevin::ensemble::{run_free, EnsembleConfig, Init};
use granvdf_langevin::scheme::SchemeKind;

fn all_finite(cfg: &EnsembleConfig, kind: SchemeKind) -> granvdf_langevin::ensemble::Outcome {
    let out = run_free(cfg, kind, &|_| {}).unwrap();
    assert!(
        out.total.sums.iter().all(|v| v.is_finite()),
        "{kind:?}: non-finite sums for {cfg:?}"
    );
    out
}

#[test]
fn huge_gamma_dt_keeps_every_scheme_finite_and_the_exact_step_mostly_at_rest() {
    // gamma dt = 100 with sigma = sqrt(2 dt) = 1.4: the exact step is at rest almost always.
    let mut cfg = config(2, 1.0, 256, 200.0, 41);
    cfg.gamma = 100.0;
    for kind in SchemeKind::ALL {
        let out = all_finite(&cfg, kind);
        let v = out.var_component().value;
        match kind {
            SchemeKind::Em => assert!(v < 2.0 * 100.0f64.powi(2), "EM var {v}"),
            _ => {
                assert!(out.zero_fraction().value > 0.99, "{kind:?}");
                assert!(v < 1e-6, "{kind:?}: var {v}");
            }
        }
    }
}

#[test]
fn tiny_and_huge_noise_give_the_exact_variance_scaling() {
    // <u_x^2> = (d+1) (D/gamma)^2 over 24 orders of magnitude, with dt scaled to D/gamma^2.
    for noise in [1e-12, 1e12] {
        let mut cfg = config(1, 0.01, 512, 100.0, 42);
        cfg.noise = noise;
        cfg.gamma = 1.0;
        cfg.dt = 0.01 * noise; // dt / relaxation time = 0.01
        cfg.observe.hist_range = 10.0 * noise;
        let out = all_finite(&cfg, SchemeKind::Strang);
        let rel = out.var_component().value / (2.0 * noise * noise) - 1.0;
        assert!(rel.abs() < 0.05, "noise {noise}: relative error {rel}");
    }
}

#[test]
fn dt_near_and_beyond_the_relaxation_time_is_stable() {
    for dt in [1.0, 10.0, 1000.0] {
        for kind in SchemeKind::ALL {
            let cfg = config(3, dt, 64, 200.0 * dt, 43);
            let out = all_finite(&cfg, kind);
            // Biased (see the convergence test) but bounded. Once gamma dt >> sqrt(2 D dt), i.e.
            // dt >> D/gamma^2, the exact-friction steps end nearly every step at rest (variance
            // -> 0), while EM chatters with amplitude gamma dt.
            let v = out.var_component().value;
            assert!(v >= 0.0 && v < 400.0 * dt, "{kind:?} dt = {dt}: var {v}");
            if dt >= 1000.0 && kind != SchemeKind::Em {
                assert!(out.zero_fraction().value > 0.99, "{kind:?} dt = {dt}");
            }
            if dt <= 10.0 {
                assert!(v > 0.0, "{kind:?} dt = {dt}");
            }
        }
    }
}

#[test]
fn zero_friction_is_free_brownian_motion_in_velocity() {
    // gamma = 0: <u_x^2>(t) = u0^2 + 2 D t; no stationary law, start at rest.
    let mut cfg = config(1, 0.01, 4096, 1.0, 44);
    cfg.gamma = 0.0;
    cfg.burn_in = 0;
    cfg.steps = 100;
    cfg.init = Init::Fixed([0.0; 3]);
    cfg.observe.sample_every = 100;
    cfg.observe.hist_range = 20.0;
    let out = all_finite(&cfg, SchemeKind::Exact);
    let v = out.var_component();
    assert!(
        (v.value - 2.0).abs() < 5.0 * v.se.max(2.0 * (2.0f64 / 4096.0).sqrt()),
        "{v:?}"
    );
}

#[test]
fn invalid_parameters_are_refused_with_the_field_named() {
    let mut cfg = config(2, 0.01, 8, 1.0, 1);
    cfg.dt = -1.0;
    assert!(run_free(&cfg, SchemeKind::Exact, &|_| {})
        .unwrap_err()
        .to_string()
        .contains("dt"));
    cfg.dt = 0.01;
    cfg.gamma = -1.0;
    assert!(run_free(&cfg, SchemeKind::Exact, &|_| {})
        .unwrap_err()
        .to_string()
        .contains("gamma"));
    cfg.gamma = 1.0;
    cfg.dim = 4;
    assert!(run_free(&cfg, SchemeKind::Exact, &|_| {})
        .unwrap_err()
        .to_string()
        .contains("dim"));
}
