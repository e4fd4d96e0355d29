//! Interacting soft spheres: the cell list against the O(N^2) forces, the independent limit bit
//! for bit, conservation laws of the noiseless frictionless dynamics and their order in dt,
//! thread-count independence, uniform positions between reflecting walls, and the dilute limit
//! of the velocity moments and the diffusion coefficient (error bars from time blocks).

mod common;
use common::{assert_within, config};
use granvdf_langevin::cells::{Boundary, BoxGeom, CellList};
use granvdf_langevin::ensemble::{run, run_free, Init, Outcome};
use granvdf_langevin::exact;
use granvdf_langevin::interact::{run_soft, InteractConfig, Placement, System};
use granvdf_langevin::pair::{
    brute_force_accelerations, pair_accelerations, PairFn, PairLaw, SoftSphere,
};
use granvdf_langevin::potential::{Free, Harmonic};
use granvdf_langevin::rng::Xoshiro256pp;
use granvdf_langevin::scheme::{EulerMaruyama, ExactFriction, Scheme, SchemeKind, Strang};
use granvdf_langevin::stats::{chi_square, chi_square_p_value};

fn random_positions<const D: usize>(n: usize, lo: f64, hi: f64, seed: u64) -> Vec<[f64; D]> {
    let mut r = Xoshiro256pp::stream(seed, 0);
    (0..n)
        .map(|_| std::array::from_fn(|_| lo + (hi - lo) * r.uniform()))
        .collect()
}

fn compare_with_brute_force<const D: usize>(
    b: BoxGeom,
    n: usize,
    lo: f64,
    hi: f64,
    law: &impl PairLaw,
) {
    let x = random_positions::<D>(n, lo, hi, 7 + D as u64);
    let mut cl = CellList::<D>::new(&b, law.cutoff(), n);
    cl.build(&b, &x);
    let (mut a, mut r) = (vec![[0.0; D]; n], vec![[0.0; D]; n]);
    let e = pair_accelerations(&cl, &b, law, 2.0, &x, &mut a, true);
    let e_ref = brute_force_accelerations(&b, law, 2.0, &x, &mut r);
    let scale = r.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(scale > 0.0, "no overlaps: the test would be empty");
    let err = a
        .iter()
        .flatten()
        .zip(r.iter().flatten())
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    assert!(
        err <= 1e-12 * scale,
        "{b:?} D = {D}: max |a - a_ref| = {err} (scale {scale})"
    );
    assert!(e_ref > 0.0, "no pair energy: the test would be empty");
    assert!((e - e_ref).abs() <= 1e-12 * e_ref, "energy {e} vs {e_ref}");
}

#[test]
fn cell_list_forces_equal_the_brute_force_double_loop_in_every_box_and_dimension() {
    let law = SoftSphere {
        eps: 1.5,
        sigma: 1.0,
    };
    for boundary in [
        Boundary::Periodic,
        Boundary::Reflecting,
        Boundary::Soft {
            eps: 1.0,
            range: 0.5,
        },
    ] {
        // Wide boxes (many cells) and narrow ones (2 or 3 cells per axis, images met twice).
        for length in [2.0, 2.5, 3.2, 7.3] {
            let b = BoxGeom { length, boundary };
            // Soft walls let particles sit past the faces: positions from -0.3 to L + 0.3.
            let (lo, hi) = if let Boundary::Soft { .. } = boundary {
                (-0.3, length + 0.3)
            } else {
                (0.0, length)
            };
            compare_with_brute_force::<1>(b, 40, lo, hi, &law);
            compare_with_brute_force::<2>(b, 150, lo, hi, &law);
            compare_with_brute_force::<3>(b, 300, lo, hi, &law);
        }
    }
    // A user force law (force only: its energy integrated) and unwrapped periodic positions
    // several boxes away.
    let user = PairFn {
        cutoff: 0.8,
        force: |r: f64| (0.8 - r).powi(2) / r,
    };
    compare_with_brute_force::<2>(
        BoxGeom {
            length: 5.0,
            boundary: Boundary::Periodic,
        },
        200,
        -12.0,
        17.0,
        &user,
    );
}

#[test]
fn zero_pair_strength_reproduces_the_independent_ensemble_bit_for_bit() {
    let mut base = config(2, 0.05, 203, 20.0, 31);
    base.observe.paths = 11;
    base.observe.path_every = 3;
    base.observe.corr_lags = 8;
    base.observe.corr_every = 4;
    base.time_blocks = 20;
    let free = run_free(&base, SchemeKind::Strang, &|_| {}).unwrap();
    let cfg = InteractConfig {
        base: base.clone(),
        geom: BoxGeom {
            length: 6.0,
            boundary: Boundary::Periodic,
        },
        ..Default::default()
    };
    let int = run_soft(&cfg, SchemeKind::Strang, 0.0, 1.0, &|_| {}).unwrap();
    // Same velocities; positions the same up to the start (origin versus lattice site).
    assert_eq!(free.paths.len(), int.paths.len());
    for (a, b) in free.paths.iter().zip(&int.paths) {
        assert_eq!(a.u, b.u, "velocities of particle {}", a.index);
        for (xa, xb) in a.x.iter().zip(&b.x) {
            for c in 0..2 {
                assert!(
                    ((xb[c] - b.x[0][c]) - xa[c]).abs() < 1e-12,
                    "positions of particle {}",
                    a.index
                );
            }
        }
    }
    assert_eq!(free.total.hist_component, int.total.hist_component);
    assert_eq!(free.total.hist_speed, int.total.hist_speed);
    // The sums are the same numbers added in another order (chunks of particles, blocks in time).
    for (a, b) in free.total.sums.iter().zip(&int.total.sums) {
        assert!((a - b).abs() <= 1e-11 * a.abs().max(1.0), "{a} vs {b}");
    }
}

/// Forces handed to the schemes as arrays (the interacting route: advance, one evaluation at the
/// new positions, finish) give the same trajectories as the closed-form potential of the
/// independent route, for each scheme: Strang's closing kick sees the new positions in both.
#[test]
fn an_external_potential_through_the_force_arrays_matches_the_closed_form_route() {
    fn check<S: Scheme>(scheme: &S) {
        let mut base = config(2, 0.05, 21, 6.0, 17);
        base.burn_in = 0;
        base.observe.paths = 21;
        base.observe.path_every = 1;
        let pot = Harmonic { omega2: 2.0 };
        let ens = run::<2, _, _>(&base, scheme, &pot, &|_| {}).unwrap();
        let cfg = InteractConfig {
            base: base.clone(),
            geom: BoxGeom {
                length: 40.0,
                boundary: Boundary::Periodic,
            },
            ..Default::default()
        };
        let law = SoftSphere {
            eps: 0.0,
            sigma: 1.0,
        };
        let mut sys = System::<2>::new(&cfg, law.sigma).unwrap();
        sys.set_positions(&[[0.0; 2]; 21]);
        for step in 1..=base.steps {
            sys.step(scheme, &law, &pot);
            for (i, (u, x)) in sys.velocities().iter().zip(sys.positions()).enumerate() {
                let p = &ens.paths[i];
                assert_eq!(
                    (u[0], u[1], x[0], x[1]),
                    (p.u[step][0], p.u[step][1], p.x[step][0], p.x[step][1]),
                    "{}: particle {i}, step {step}",
                    scheme.name()
                );
            }
        }
    }
    check(&EulerMaruyama);
    check(&ExactFriction);
    check(&Strang);
}

/// Max relative energy error over [0, T] and the final momentum drift of the noiseless,
/// frictionless soft-sphere gas (64 particles, 2D periodic, heavy overlaps).
fn conservative_run<S: Scheme>(scheme: &S, dt: f64) -> (f64, f64) {
    let law = SoftSphere {
        eps: 4.0,
        sigma: 1.0,
    };
    conservative_run_with(scheme, &law, dt)
}

/// [`conservative_run`] with any pair law of cutoff 1.
fn conservative_run_with<S: Scheme, L: PairLaw>(scheme: &S, law: &L, dt: f64) -> (f64, f64) {
    let mut base = config(2, dt, 64, 1.0, 5);
    (base.gamma, base.noise, base.init) = (0.0, 0.0, Init::Fixed([0.0; 3]));
    let cfg = InteractConfig {
        base,
        geom: BoxGeom {
            length: 6.0,
            boundary: Boundary::Periodic,
        },
        placement: Placement::Uniform,
        ..Default::default()
    };
    let mut sys = System::<2>::new(&cfg, law.cutoff()).unwrap();
    let mut r = Xoshiro256pp::stream(99, 0);
    let mut u: Vec<[f64; 2]> = (0..64)
        .map(|_| [r.uniform() - 0.5, r.uniform() - 0.5])
        .collect();
    let mean = [
        u.iter().map(|v| v[0]).sum::<f64>() / 64.0,
        u.iter().map(|v| v[1]).sum::<f64>() / 64.0,
    ];
    u.iter_mut()
        .for_each(|v| *v = [v[0] - mean[0] + 0.3, v[1] - mean[1]]);
    sys.set_velocities(&u);
    let p0 = sys.momentum();
    let e0 = sys.kinetic_energy() + sys.potential_energy(law);
    let mut worst: f64 = 0.0;
    for _ in 0..(4.0 / dt).round() as usize {
        sys.step(scheme, law, &Free);
        let e = sys.kinetic_energy() + sys.potential_energy(law);
        worst = worst.max((e / e0 - 1.0).abs());
    }
    let p = sys.momentum();
    (worst, (p[0] - p0[0]).abs().max((p[1] - p0[1]).abs()))
}

/// EM and the exact-friction step are first order in the energy; Strang, with its closing kick
/// taken with the forces at the new positions, is velocity Verlet here: second order.
#[test]
fn without_friction_and_noise_momentum_is_conserved_and_energy_to_the_order_of_each_scheme() {
    let names = ["em", "exact", "strang"];
    let expected = [1.0, 1.0, 2.0];
    let schemes: [&dyn Fn(f64) -> (f64, f64); 3] = [
        &|dt| conservative_run(&EulerMaruyama, dt),
        &|dt| conservative_run(&ExactFriction, dt),
        &|dt| conservative_run(&Strang, dt),
    ];
    for ((name, run), want) in names.iter().zip(schemes).zip(expected) {
        let (e1, p1) = run(0.004);
        let (e2, p2) = run(0.002);
        assert!(
            p1 < 1e-12 && p2 < 1e-12,
            "{name}: momentum drift {p1:e}, {p2:e} (total 19.2)"
        );
        let order = (e1 / e2).log2();
        eprintln!("{name}: max |dE/E| = {e1:.3e} (dt 0.004), {e2:.3e} (dt 0.002), order {order:.2}; |dP| {p1:.1e}");
        assert!(e2 < 0.05, "{name}: energy error {e2}");
        assert!(
            (want - 0.25..want + 0.3).contains(&order),
            "{name}: energy errors {e1:e}, {e2:e}, order {order:.2}, expected {want}"
        );
    }
}

/// A force-only user closure (Hertz, F = 6 (1 - r)^1.5) has an energy, the integral of its force,
/// and Strang conserves it to second order in dt.
#[test]
fn a_force_only_closure_conserves_its_integrated_energy_to_second_order_with_strang() {
    let hertz = PairFn {
        cutoff: 1.0,
        force: |r: f64| 6.0 * (1.0 - r).powf(1.5),
    };
    assert!((hertz.energy(0.6) - 2.4 * 0.4f64.powf(2.5)).abs() < 1e-13);
    let (e1, p1) = conservative_run_with(&Strang, &hertz, 0.004);
    let (e2, _) = conservative_run_with(&Strang, &hertz, 0.002);
    let order = (e1 / e2).log2();
    eprintln!("hertz closure: max |dE/E| = {e1:.3e} (dt 0.004), {e2:.3e} (dt 0.002), order {order:.2}; |dP| {p1:.1e}");
    assert!(e1.is_finite() && e2 > 0.0, "energies {e1}, {e2}");
    assert!(
        (1.75..2.3).contains(&order),
        "energy errors {e1:e}, {e2:e}, order {order:.2}"
    );
}

/// Soft spheres in a harmonic trap (2D, 48 particles, noiseless, frictionless, one trap period):
/// the total energy with the trap's own is conserved to first order by EM and to second order by
/// Strang.
#[test]
fn soft_spheres_in_a_trap_conserve_the_total_energy_to_each_schemes_order() {
    fn run<S: Scheme>(scheme: &S, dt: f64) -> f64 {
        let mut base = config(2, dt, 48, 1.0, 8);
        (base.gamma, base.noise, base.init) = (0.0, 0.0, Init::Fixed([0.0; 3]));
        let cfg = InteractConfig {
            base,
            geom: BoxGeom {
                length: 40.0,
                boundary: Boundary::Periodic,
            },
            ..Default::default()
        };
        // eps = 20: the full-overlap barrier eps/2 = 10 is above any sphere's energy in the trap. With
        // eps = 4 spheres falling into the trap pass through each other, where the soft-sphere
        // force flips direction (a jump at r = 0), and Strang's error stalls near 8e-5 (order 0.15).
        let (law, trap) = (
            SoftSphere {
                eps: 20.0,
                sigma: 1.0,
            },
            Harmonic { omega2: 1.0 },
        );
        let mut sys = System::<2>::new(&cfg, law.sigma).unwrap();
        let mut r = Xoshiro256pp::stream(5, 1);
        let x: Vec<[f64; 2]> = (0..48)
            .map(|_| [6.0 * r.uniform() - 3.0, 6.0 * r.uniform() - 3.0])
            .collect();
        let u: Vec<[f64; 2]> = (0..48)
            .map(|_| [r.uniform() - 0.5, r.uniform() - 0.5])
            .collect();
        sys.set_positions(&x);
        sys.set_velocities(&u);
        let e0 = sys.total_energy(&law, &trap);
        let mut worst: f64 = 0.0;
        for _ in 0..(2.0 * std::f64::consts::PI / dt).round() as usize {
            sys.step(scheme, &law, &trap);
            worst = worst.max((sys.total_energy(&law, &trap) / e0 - 1.0).abs());
        }
        worst
    }
    let (em1, em2) = (run(&EulerMaruyama, 0.004), run(&EulerMaruyama, 0.002));
    let (st1, st2) = (run(&Strang, 0.004), run(&Strang, 0.002));
    let (p_em, p_st) = ((em1 / em2).log2(), (st1 / st2).log2());
    eprintln!("trap: EM {em1:.2e} / {em2:.2e} (order {p_em:.2}), Strang {st1:.2e} / {st2:.2e} (order {p_st:.2})");
    assert!((0.75..1.3).contains(&p_em), "EM order {p_em:.2}");
    assert!((1.75..2.3).contains(&p_st), "Strang order {p_st:.2}");
    assert!(st2 < 0.01 * em2, "Strang {st2:e} vs EM {em2:e}");
}

fn bits(o: &Outcome) -> Vec<u64> {
    let mut v: Vec<u64> = o
        .chunks
        .iter()
        .flat_map(|c| c.sums.iter().map(|x| x.to_bits()))
        .collect();
    v.extend(o.total.hist_component.iter().chain(&o.total.hist_speed));
    v.extend(o.paths.iter().flat_map(|p| {
        p.u.iter()
            .flatten()
            .chain(p.x.iter().flatten())
            .map(|x| x.to_bits())
    }));
    v
}

#[test]
fn one_and_two_threads_give_bit_identical_interacting_runs() {
    let p1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let p2 = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for (dim, boundary) in [
        (1, Boundary::Reflecting),
        (2, Boundary::Periodic),
        (
            3,
            Boundary::Soft {
                eps: 2.0,
                range: 0.5,
            },
        ),
    ] {
        let mut base = config(dim, 0.05, 1203, 5.0, 41);
        base.burn_in = 20;
        base.observe.corr_lags = 8;
        base.observe.corr_every = 5;
        base.observe.paths = 3;
        let length = [60.0, 30.0, 10.0][dim - 1];
        base.time_blocks = 10;
        let cfg = InteractConfig {
            base,
            geom: BoxGeom { length, boundary },
            ..Default::default()
        };
        let a = p1
            .install(|| run_soft(&cfg, SchemeKind::Strang, 3.0, 1.0, &|_| {}))
            .unwrap();
        let b = p2
            .install(|| run_soft(&cfg, SchemeKind::Strang, 3.0, 1.0, &|_| {}))
            .unwrap();
        assert_eq!(a.chunks.len(), 10);
        assert_eq!(bits(&a), bits(&b), "d = {dim}, {boundary:?}");
    }
}

#[test]
fn independent_particles_between_reflecting_walls_fill_the_box_uniformly() {
    // 1D, L = 5: positions decorrelate over L^2 / D_x = 5 (D_x = 5 D^3/gamma^4), sampled every 10.
    let mut base = config(1, 0.02, 512, 1.0, 61);
    base.steps = 1;
    let cfg = InteractConfig {
        base,
        geom: BoxGeom {
            length: 5.0,
            boundary: Boundary::Reflecting,
        },
        ..Default::default()
    };
    let law = SoftSphere {
        eps: 0.0,
        sigma: 1.0,
    };
    let mut sys = System::<1>::new(&cfg, 1.0).unwrap();
    let mut counts = vec![0u64; 10];
    for sample in 0..21 {
        for _ in 0..500 {
            sys.step(&Strang, &law, &Free);
        }
        if sample > 0 {
            for x in sys.positions() {
                assert!((0.0..=5.0).contains(&x[0]));
                counts[((x[0] / 0.5) as usize).min(9)] += 1;
            }
        }
    }
    let (chi2, dof) = chi_square(&counts, &[0.1; 10], 5.0);
    let p = chi_square_p_value(chi2, dof);
    eprintln!("walls: chi2 = {chi2:.1} for {dof} dof, p = {p:.3}");
    assert!(
        p > 1e-3,
        "counts {counts:?}: chi2 = {chi2} for {dof} dof, p = {p}"
    );
}

#[test]
fn dilute_soft_spheres_have_the_independent_particle_moments_and_diffusion() {
    // 2D, 1024 particles of diameter 0.1 in a periodic box of side 128: area fraction 5e-4, about
    // 0.03 collisions per particle and relaxation time. Strang at dt = 0.05 has a bias < 0.1 %.
    let mut base = config(2, 0.05, 1024, 600.0, 71);
    base.observe.sample_every = 4;
    base.observe.corr_lags = 80;
    base.observe.corr_every = 10; // lags up to 40 relaxation times
    base.time_blocks = 30;
    let cfg = InteractConfig {
        base,
        geom: BoxGeom {
            length: 128.0,
            boundary: Boundary::Periodic,
        },
        ..Default::default()
    };
    let out = run_soft(&cfg, SchemeKind::Strang, 1.0, 0.1, &|_| {}).unwrap();
    let st = exact::Stationary::new(2, 1.0, 1.0).unwrap();
    let (v, f, dx) = (out.var_component(), out.flatness(), out.diffusion_x());
    eprintln!(
        "dilute: <u_x^2> {:.4} +- {:.4}, flatness {:.4} +- {:.4}, D_x {:.3} +- {:.3}",
        v.value, v.se, f.value, f.se, dx.value, dx.se
    );
    assert_within("<u_x^2>", out.var_component(), st.component_variance(), 4.0);
    assert_within("flatness", out.flatness(), st.flatness(), 4.0);
    assert_within("<|u|>", out.speed_moment(1), st.speed_moment(1), 4.0);
    assert_within(
        "D_x (MSD)",
        out.diffusion_x(),
        exact::diffusion_x(2, 1.0, 1.0),
        4.0,
    );
}
