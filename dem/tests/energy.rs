//! Without damping and slip the DEM conserves energy (kinetic + rotational + gravitational +
//! elastic), and the error shrinks with dt at the order of the scheme.

mod common;
use granvdf_dem::*;

/// 30 spheres in a closed 8 x 8 x 1.8 box with gravity, random velocities and spins.
fn gas(scheme: Scheme, dt: f64, p: ContactParams) -> System {
    let cfg = SystemConfig {
        dt,
        scheme,
        gravity: 1.0,
        container: Container {
            lx: 8.0,
            ly: 8.0,
            height: Some(1.8),
            drive: Drive::none(),
        },
        families: Families::uniform(p),
        skin: 0.1,
        spatial_sort: true,
    };
    let mut s = 7u64;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut spheres = Vec::new();
    for a in 0..6 {
        for b in 0..5 {
            let x = V3::new(0.8 + 1.3 * a as f64, 0.8 + 1.5 * b as f64, 0.9);
            spheres.push(Sphere {
                x,
                v: V3::new(rnd(), rnd(), 0.5 * rnd()),
                w: V3::new(rnd(), rnd(), rnd()),
                d: 1.0,
            });
        }
    }
    System::new(cfg, &spheres, &[]).unwrap()
}

/// Largest |E(t) - E(0)| over a run of duration `t_end`, relative to the initial kinetic energy.
fn drift(scheme: Scheme, dt: f64, law: TangentialLaw, t_end: f64) -> f64 {
    let p = ContactParams {
        eta_n: 0.0,
        eta_t: 0.0,
        slip: false,
        tangential: law,
        ..Default::default()
    };
    let mut sys = gas(scheme, dt, p);
    let e0 = sys.energies();
    let k0 = e0.translational + e0.rotational;
    let mut worst: f64 = 0.0;
    let n = (t_end / dt).round() as u64;
    for _ in 0..n {
        sys.step();
        worst = worst.max((sys.energies().total() - e0.total()).abs());
    }
    worst / k0
}

/// Normal springs alone (no tangential force) conserve energy; the error falls at second order.
/// (With the history spring and no slip the model itself is not conservative: a contact forgets its
/// stretched spring, and the energy k_t |xi|^2 / 2 in it, when it opens; see the next test.)
#[test]
fn undamped_gas_with_normal_springs_conserves_energy_and_the_error_falls_at_second_order() {
    for scheme in [Scheme::Ab2, Scheme::Verlet] {
        let law = TangentialLaw::None;
        let e1 = drift(scheme, 2e-4, law, 4.0);
        let e2 = drift(scheme, 1e-4, law, 4.0);
        let e3 = drift(scheme, 5e-5, law, 4.0);
        let order = (e1 / e3).ln() / 4f64.ln();
        eprintln!("{scheme:?}: relative energy drift {e1:.3e} {e2:.3e} {e3:.3e} at dt 2e-4 1e-4 5e-5, order {order:.2}");
        assert!(
            e2 < 1e-3,
            "{scheme:?}: relative energy error {e2:.3e} at dt = 1e-4"
        );
        assert!(
            e1 > e2 && e2 > e3,
            "{scheme:?}: error must fall with dt: {e1} {e2} {e3}"
        );
        assert!(
            order > 1.7,
            "{scheme:?}: observed order {order:.2}, expected 2"
        );
    }
}

/// With the history spring, Coulomb slip and no dashpots, slip is the only sink: the energy never
/// rises above its start by more than the integration error, and it does fall.
#[test]
fn frictional_undamped_gas_never_gains_energy() {
    for scheme in [Scheme::Ab2, Scheme::Verlet] {
        let p = ContactParams {
            eta_n: 0.0,
            eta_t: 0.0,
            ..Default::default()
        };
        let mut sys = gas(scheme, 1e-4, p);
        let e0 = sys.energies();
        let k0 = e0.translational + e0.rotational;
        let mut top: f64 = f64::NEG_INFINITY;
        for _ in 0..40_000 {
            sys.step();
            top = top.max(sys.energies().total() - e0.total());
        }
        let fell = e0.total() - sys.energies().total();
        eprintln!(
            "{scheme:?}: largest rise {:.3e} K0, dissipated {:.3e} K0",
            top / k0,
            fell / k0
        );
        assert!(
            top < 1e-3 * k0,
            "{scheme:?}: energy rose by {:.3e} K0",
            top / k0
        );
        assert!(fell > 1e-2 * k0, "{scheme:?}: slip must dissipate");
    }
}
