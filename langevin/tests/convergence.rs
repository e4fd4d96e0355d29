//! Weak convergence of the stationary <u_x^2> in dt, in d = 2, at each scheme's observed order.
//!
//! Measured (gamma = D = 1, see the report of `granvdf langevin study`): Euler-Maruyama biases
//! <u_x^2> up, order 1 (+0.32, +0.15, +0.072, +0.036 relative at dt = 0.8, 0.4, 0.2, 0.1); the
//! exact-friction step biases it down, order 1 (-0.22, -0.12, -0.062, -0.030); Strang is about
//! ten times smaller with observed order about 1.5 (+0.024, +0.009, +0.003 at dt = 0.8, 0.4, 0.2).

mod common;
use common::config;
use granvdf_langevin::ensemble::run_free;
use granvdf_langevin::exact::Stationary;
use granvdf_langevin::scheme::SchemeKind;
use granvdf_langevin::stats::slope;

/// Relative errors of <u_x^2> with their standard errors, one per dt.
fn errors(kind: SchemeKind, dts: &[f64], particles: usize, duration: f64) -> Vec<(f64, f64)> {
    let exact = Stationary::new(2, 1.0, 1.0).unwrap().component_variance();
    dts.iter()
        .map(|&dt| {
            let cfg = config(2, dt, particles, duration, 31);
            let v = run_free(&cfg, kind, &|_| {}).unwrap().var_component();
            (v.value / exact - 1.0, v.se / exact)
        })
        .collect()
}

/// Least-squares order of |error| against dt on log-log axes, with its standard error from the
/// statistical errors of the points (propagated as SE/|error| in log).
fn order(dts: &[f64], errs: &[(f64, f64)]) -> (f64, f64) {
    let x: Vec<f64> = dts.iter().map(|d| d.ln()).collect();
    let y: Vec<f64> = errs.iter().map(|e| e.0.abs().ln()).collect();
    let (p, _) = slope(&x, &y);
    let mx = x.iter().sum::<f64>() / x.len() as f64;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let var: f64 = x
        .iter()
        .zip(errs)
        .map(|(xi, e)| ((xi - mx) / sxx).powi(2) * (e.1 / e.0).powi(2))
        .sum();
    (p, var.sqrt())
}

#[test]
fn euler_maruyama_and_exact_friction_converge_at_first_order_with_opposite_biases() {
    let dts = [0.8, 0.4, 0.2, 0.1];
    let em = errors(SchemeKind::Em, &dts, 8192, 1000.0);
    let ex = errors(SchemeKind::Exact, &dts, 8192, 1000.0);
    for (e, x) in em.iter().zip(&ex) {
        // Every bias is resolved: more than 10 SE from zero.
        assert!(
            e.0 > 10.0 * e.1,
            "EM bias {e:?} should be positive and resolved"
        );
        assert!(
            -x.0 > 10.0 * x.1,
            "exact-friction bias {x:?} should be negative and resolved"
        );
    }
    let (p_em, se_em) = order(&dts, &em);
    let (p_ex, se_ex) = order(&dts, &ex);
    assert!(
        (p_em - 1.0).abs() < 0.15 + 4.0 * se_em,
        "EM order {p_em} +- {se_em}"
    );
    assert!(
        (p_ex - 1.0).abs() < 0.15 + 4.0 * se_ex,
        "exact-friction order {p_ex} +- {se_ex}"
    );
}

#[test]
fn strang_bias_is_an_order_of_magnitude_smaller_and_converges_faster_than_first_order() {
    let dts = [1.6, 0.8, 0.4, 0.2];
    // The bias at dt = 0.2 (about +0.003) is under 3 SE with 16384 trajectories: four times as
    // many there put it near 5.5 SE, so "resolved at 2 SE" holds with high probability for any seed.
    let st: Vec<(f64, f64)> = dts
        .iter()
        .zip([16384, 16384, 16384, 65536])
        .map(|(&dt, n)| errors(SchemeKind::Strang, &[dt], n, 1000.0)[0])
        .collect();
    let ex = errors(SchemeKind::Exact, &dts[1..2], 8192, 1000.0);
    eprintln!("Strang relative bias of <u_x^2> (value, SE) at dt {dts:?}: {st:?}");
    assert!(
        st[1].0.abs() * 5.0 < ex[0].0.abs(),
        "Strang {:?} vs exact-friction {:?} at dt = 0.8",
        st[1],
        ex[0]
    );
    for e in &st {
        assert!(
            e.0 > 2.0 * e.1,
            "Strang bias {e:?} should be positive and resolved"
        );
    }
    let (p, se) = order(&dts, &st);
    assert!(
        p > 1.25 && p < 2.2,
        "Strang observed order {p} +- {se} (expected about 1.5)"
    );
}
