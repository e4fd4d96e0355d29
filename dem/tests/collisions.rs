//! Simulated collisions against contact mechanics: restitution and duration of head-on impacts,
//! oblique impacts against rigid-body Coulomb theory, and sliding into rolling at 5/7 v0.

mod common;
use common::*;
use granvdf_dem::*;

fn head_on(scheme: Scheme) -> (f64, f64) {
    let p = ContactParams::default();
    let cfg = config(0.0, p, scheme, 1e-4);
    let s = [
        sphere(V3::new(9.4, 10.0, 5.0), V3::new(0.5, 0.0, 0.0)),
        sphere(V3::new(10.6, 10.0, 5.0), V3::new(-0.5, 0.0, 0.0)),
    ];
    let mut sys = System::new(cfg, &s, &[]).unwrap();
    let (t, d) = record(&mut sys, 0.5, |s| 1.0 - (s.position(1).x - s.position(0).x));
    let (t0, k0) = crossing(&t, &d, 0, true).expect("contact starts");
    let (t1, _) = crossing(&t, &d, k0, false).expect("contact ends");
    let e = (sys.velocity(1).x - sys.velocity(0).x) / 1.0;
    (e, t1 - t0)
}

fn wall(scheme: Scheme) -> (f64, f64) {
    let p = ContactParams::default();
    let cfg = config(0.0, p, scheme, 1e-4);
    let mut sys = System::new(
        cfg,
        &[sphere(V3::new(10.0, 10.0, 0.6), V3::new(0.0, 0.0, -1.0))],
        &[],
    )
    .unwrap();
    let (t, d) = record(&mut sys, 0.5, |s| 0.5 - s.position(0).z);
    let (t0, k0) = crossing(&t, &d, 0, true).expect("contact starts");
    let (t1, _) = crossing(&t, &d, k0, false).expect("contact ends");
    (sys.velocity(0).z, t1 - t0)
}

#[test]
fn head_on_pair_collision_has_the_letters_restitution_and_duration() {
    for scheme in [Scheme::Ab2, Scheme::Verlet] {
        let p = ContactParams::default();
        let (e_th, tc_th) = (
            p.restitution(1.0, Some(1.0)),
            p.collision_time(1.0, Some(1.0)).unwrap(),
        );
        let (e, tc) = head_on(scheme);
        assert!(
            (e / e_th - 1.0).abs() < 5e-3,
            "{scheme:?}: e = {e}, theory {e_th}"
        );
        assert!(
            (tc / tc_th - 1.0).abs() < 5e-3,
            "{scheme:?}: t_c = {tc}, theory {tc_th}"
        );
        assert!((e - 0.638).abs() < 0.005 * 0.638 && (tc - 0.0100).abs() < 0.005 * 0.0100);
    }
}

#[test]
fn head_on_wall_collision_has_the_letters_restitution_and_duration() {
    for scheme in [Scheme::Ab2, Scheme::Verlet] {
        let (e, tc) = wall(scheme);
        assert!((e - 0.729).abs() < 0.005 * 0.729, "{scheme:?}: e = {e}");
        assert!(
            (tc - 0.0141).abs() < 0.005 * 0.0141,
            "{scheme:?}: t_c = {tc}"
        );
    }
}

/// Oblique impact on the plate at tangential/normal speed ratio `ratio`: returns
/// (change of v_x, change of w_y, contact-point slip speed before and after).
fn oblique(ratio: f64) -> (f64, f64, f64, f64) {
    let p = ContactParams::default();
    let cfg = config(0.0, p, Scheme::Ab2, 1e-4);
    let mut sys = System::new(
        cfg,
        &[sphere(V3::new(10.0, 10.0, 0.52), V3::new(ratio, 0.0, -1.0))],
        &[],
    )
    .unwrap();
    while sys.time() < 0.2 {
        sys.step();
    }
    let (v, w) = (sys.velocity(0), sys.spin(0));
    (v.x - ratio, w.y, ratio, v.x - 0.5 * w.y)
}

#[test]
fn oblique_impacts_follow_rigid_body_coulomb_theory_above_the_sticking_threshold() {
    let p = ContactParams::default();
    let j = wall_abs_impulse(&p, 1.0); // integral of |F_n| dt, m = 1, v_n = 1
                                       // Sliding throughout: contact-point slip falls by (1 + m r^2 / I) mu J = 3.5 mu J.
    let threshold = 3.5 * p.mu * j;
    for factor in [1.1, 1.5, 3.0] {
        let ratio = factor * threshold;
        let (dvx, wy, c0, c1) = oblique(ratio);
        assert!(
            (dvx + p.mu * j).abs() < 5e-3 * p.mu * j,
            "ratio {ratio}: dvx = {dvx}, theory {}",
            -p.mu * j
        );
        assert!(
            (wy - 0.5 * p.mu * j / 0.1).abs() < 5e-3 * wy.abs(),
            "spin {wy}"
        );
        let beta_t = -c1 / c0;
        let beta_th = -1.0 + threshold / ratio;
        assert!(
            (beta_t - beta_th).abs() < 5e-3,
            "tangential restitution {beta_t}, theory {beta_th}"
        );
    }
    // Below the threshold the contact point stops during the impact: the tangential impulse stays
    // under the Coulomb bound and the slip speed falls, with a tangential restitution between -1 and
    // the sliding line (the spring model's stick phase sets its value, rigid-body theory a constant).
    for factor in [0.1, 0.3, 0.6, 0.8] {
        let ratio = factor * threshold;
        let (dvx, _, c0, c1) = oblique(ratio);
        assert!(
            dvx.abs() < 0.995 * p.mu * j,
            "below threshold the contact sticks: |dvx| = {} vs mu J = {}",
            dvx.abs(),
            p.mu * j
        );
        let beta_t = -c1 / c0;
        assert!(
            beta_t > -1.0 && beta_t < 1.0 && beta_t < -1.0 + threshold / ratio - 5e-3,
            "factor {factor}: beta_t = {beta_t}"
        );
    }
}

#[test]
fn sliding_sphere_reaches_rolling_at_five_sevenths_and_keeps_rolling() {
    for law in [TangentialLaw::History, TangentialLaw::Literal] {
        let p = ContactParams {
            tangential: law,
            ..Default::default()
        };
        let cfg = config(1.0, p, Scheme::Ab2, 1e-4);
        let z0 = 0.5 - 1.0 / p.kn;
        let mut sys = System::new(
            cfg,
            &[sphere(V3::new(3.0, 10.0, z0), V3::new(1.0, 0.0, 0.0))],
            &[],
        )
        .unwrap();
        sys.run(10_000);
        let (v, w) = (sys.velocity(0), sys.spin(0));
        assert!(
            (v.x - 5.0 / 7.0).abs() < 5e-3 * 5.0 / 7.0,
            "{law:?}: v = {}",
            v.x
        );
        assert!(
            (0.5 * w.y - v.x).abs() < 5e-3 * v.x,
            "{law:?}: rolling r w = {}, v = {}",
            0.5 * w.y,
            v.x
        );
        sys.run(20_000);
        assert!(
            (sys.velocity(0).x - v.x).abs() < 1e-3 * v.x,
            "{law:?}: rolling decays: {} -> {}",
            v.x,
            sys.velocity(0).x
        );
    }
}

#[test]
fn at_the_largest_allowed_step_collisions_stay_stable_and_a_larger_one_is_refused() {
    let p = ContactParams::default();
    let limit = p.collision_time(1.0, Some(1.0)).unwrap() / 10.0;
    for scheme in [Scheme::Ab2, Scheme::Verlet] {
        let cfg = config(0.0, p, scheme, limit);
        let s = [
            sphere(V3::new(9.4, 10.0, 5.0), V3::new(0.5, 0.0, 0.0)),
            sphere(V3::new(10.6, 10.0, 5.0), V3::new(-0.5, 0.0, 0.0)),
        ];
        let mut sys = System::new(cfg, &s, &[]).unwrap();
        sys.run((0.5 / limit) as u64);
        let e = sys.velocity(1).x - sys.velocity(0).x;
        let e_th = p.restitution(1.0, Some(1.0));
        eprintln!("{scheme:?} at dt = {limit:.3e}: e = {e:.4} (theory {e_th:.4})");
        assert!(
            (e / e_th - 1.0).abs() < 0.1,
            "{scheme:?}: e = {e} at the stability limit"
        );
        let too_big = System::new(config(0.0, p, scheme, 1.01 * limit), &s, &[]);
        assert!(matches!(too_big, Err(DemError::TimeStepTooLarge { .. })));
    }
}
