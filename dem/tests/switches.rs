//! The letter's switches: `no-tangential` integrates no rotation and leaves every spin at zero;
//! `no-slip` never caps the tangential force (so a sliding sphere is not slowed by mu).

mod common;
use common::*;
use granvdf_dem::*;

fn gas(p: ContactParams) -> System {
    let cfg = SystemConfig {
        container: Container {
            lx: 10.0,
            ly: 10.0,
            height: Some(1.8),
            drive: Drive {
                amplitude: 0.3,
                frequency: 2.0,
                ..Drive::none()
            },
        },
        ..config(1.0, p, Scheme::Ab2, 1e-4)
    };
    let spheres: Vec<Sphere> = (0..40)
        .map(|k| {
            let (a, b) = ((k % 8) as f64, (k / 8) as f64);
            sphere(
                V3::new(0.7 + 1.2 * a, 0.7 + 1.6 * b, 0.6),
                V3::new((k as f64 * 0.7).sin(), (k as f64 * 1.3).cos(), 0.0),
            )
        })
        .collect();
    System::new(cfg, &spheres, &[]).unwrap()
}

#[test]
fn no_tangential_integrates_no_rotation_and_leaves_every_spin_at_zero() {
    let mut sys = gas(ContactParams {
        tangential: TangentialLaw::None,
        ..Default::default()
    });
    assert!(!sys.integrates_rotation());
    sys.run(20_000);
    assert_eq!(sys.counters().rotation_updates, 0);
    assert!(sys.counters().neighbor_rebuilds > 1);
    for i in 0..sys.len() {
        assert_eq!(sys.spin(i), V3::ZERO);
    }
    let mut with = gas(ContactParams::default());
    assert!(with.integrates_rotation());
    with.run(2000);
    assert_eq!(with.counters().rotation_updates, 2000 * 40);
    assert!((0..with.len()).any(|i| with.spin(i) != V3::ZERO));
}

#[test]
fn no_slip_never_caps_the_tangential_force() {
    // A sphere thrown along a plate: with slip it decelerates at mu g while sliding; without the
    // cap the tangential spring grips at once and the sphere rolls after a fast elastic transient
    // (it never loses speed at the Coulomb rate).
    let run = |slip: bool| {
        let p = ContactParams {
            slip,
            ..Default::default()
        };
        let z0 = 0.5 - 1.0 / p.kn;
        let mut sys = System::new(
            config(1.0, p, Scheme::Ab2, 1e-4),
            &[sphere(V3::new(3.0, 10.0, z0), V3::new(1.0, 0.0, 0.0))],
            &[],
        )
        .unwrap();
        sys.run(500); // t = 0.05, a seventh of the sliding time at mu = 0.8
        sys.velocity(0).x
    };
    let v_slip = run(true);
    assert!(
        (v_slip - (1.0 - 0.8 * 0.05)).abs() < 2e-3,
        "Coulomb sliding: {v_slip}"
    );
    let v_stick = run(false);
    assert!(
        (v_stick - 5.0 / 7.0).abs() < 0.05,
        "without the cap the sphere grips at once: {v_stick}"
    );
}
