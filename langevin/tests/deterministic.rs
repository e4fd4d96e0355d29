//! The deterministic limit (noise 0): with the exact-friction step u reaches 0 exactly at
//! t = |u0|/gamma and stays there; Euler-Maruyama chatters around 0 within gamma dt.

use granvdf_langevin::potential::Free;
use granvdf_langevin::scheme::{EulerMaruyama, ExactFriction, Scheme, Strang};
use granvdf_langevin::state::{Lanes, StepConsts, LANES};

/// Velocity modulus of lane 0 after each step, from u0 = (0.6, 0.8, 0) |u0| = 1 (or the first
/// `D` components).
fn speeds<const D: usize, S: Scheme>(s: &S, dt: f64, steps: usize) -> Vec<f64> {
    let c = StepConsts::new(1.0, 0.0, dt);
    let mut l = Lanes::<D>::zero();
    let u0 = [0.6, 0.8, 0.0];
    let norm = u0[..D].iter().map(|v| v * v).sum::<f64>().sqrt();
    for k in 0..LANES {
        for c in 0..D {
            l.u[c][k] = u0[c] / norm;
        }
    }
    let xi = [[0.0; LANES]; D];
    (0..steps)
        .map(|_| {
            s.step(&mut l, &xi, &c, &Free);
            l.velocity(0).iter().map(|v| v * v).sum::<f64>().sqrt()
        })
        .collect()
}

#[test]
fn exact_friction_step_stops_exactly_at_the_deterministic_stopping_time_and_stays_at_rest() {
    // |u0| = 1, gamma = 1, dt = 1/8: stop at t = 1, i.e. after step 8, in every dimension.
    for (d, v) in [
        (1, speeds::<1, _>(&ExactFriction, 0.125, 40)),
        (2, speeds::<2, _>(&ExactFriction, 0.125, 40)),
        (3, speeds::<3, _>(&ExactFriction, 0.125, 40)),
    ] {
        for (n, s) in v.iter().enumerate() {
            let t = (n + 1) as f64 * 0.125;
            let expect = (1.0 - t).max(0.0);
            assert!(
                (s - expect).abs() < 1e-12,
                "d = {d}, t = {t}: |u| = {s}, expected {expect}"
            );
            // At t = 1 exactly (step 8) |u| is zero up to rounding of the shrink factors (exactly 0
            // in d = 1, where u0 - n gamma dt is exact in binary); from the next step on it is 0.
            if n == 7 && d == 1 {
                assert_eq!(*s, 0.0, "d = 1: not exactly at rest at t = {t}");
            }
            if n >= 8 {
                assert_eq!(*s, 0.0, "d = {d}: not exactly at rest at t = {t}");
            }
        }
    }
}

#[test]
fn strang_step_also_stops_and_stays_at_rest() {
    let v = speeds::<2, _>(&Strang, 0.125, 40);
    assert!(v[7] < 1e-14 && v[8..].iter().all(|&s| s == 0.0), "{v:?}");
}

#[test]
fn euler_maruyama_chatters_around_zero_within_gamma_dt() {
    let dt = 0.3; // not a divisor of the stopping time: EM overshoots
    let v = speeds::<1, _>(&EulerMaruyama, dt, 200);
    let stop = (1.0f64 / dt).ceil() as usize;
    assert!(
        v[stop..].iter().all(|&s| s <= dt + 1e-12),
        "chatter beyond gamma dt: {:?}",
        &v[stop..stop + 6]
    );
    assert!(
        v[stop..].iter().any(|&s| s > 0.0),
        "EM is expected to chatter, not to stop"
    );
    let v2 = speeds::<2, _>(&EulerMaruyama, dt, 200);
    assert!(v2[stop..].iter().all(|&s| s <= dt + 1e-12));
}
