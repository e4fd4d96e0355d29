//! Implicit time stepping: mass conservation, positivity, and the relaxation rate of the 1D
//! Coulomb density against the exact box spectrum gamma^2/(4D) + D (pi/U)^2.

use granvdf_langevin::fp::*;

fn gaussian(grid: Grid, centre: [f64; 2], width: f64) -> Vec<f64> {
    let axis = grid.axis();
    (0..grid.len())
        .map(|k| {
            let u = grid.point(&axis, k);
            (-((u[0] - centre[0]).powi(2) + (u[1] - centre[1]).powi(2)) / (2.0 * width * width))
                .exp()
        })
        .collect()
}

#[test]
fn mass_is_conserved_to_round_off_by_backward_euler_and_crank_nicolson() {
    let model = FpModel::coulomb(1.0, 1.0).unwrap();
    for grid in [
        Grid::Line {
            cells: 200,
            extent: 10.0,
        },
        Grid::Radial {
            dim: 3,
            cells: 200,
            extent: 10.0,
        },
        Grid::Cartesian {
            cells: 32,
            extent: 8.0,
        },
    ] {
        for scheme in [
            TimeScheme::BackwardEuler,
            TimeScheme::CrankNicolson { startup: 2 },
        ] {
            let centre = if let Grid::Radial { .. } = grid {
                [0.0, 0.0]
            } else {
                [1.5, 0.5]
            };
            let mut r =
                Relaxation::new(grid, &model, gaussian(grid, centre, 1.0), scheme, 0.05).unwrap();
            let m0 = r.density().fv_mass();
            let steps = 400;
            let mut worst = 0.0f64;
            for _ in 0..steps {
                r.step().unwrap();
                worst = worst.max((r.density().fv_mass() / m0 - 1.0).abs());
            }
            // a few ulps per step: the rounding of the flux sums, not a scheme error
            assert!(
                worst < 2e-15 * steps as f64,
                "{grid:?} {scheme:?}: drift {worst:e}"
            );
        }
    }
}

#[test]
fn backward_euler_keeps_the_density_non_negative_at_huge_steps_and_peclet_numbers() {
    for &ratio in &[1e-3, 1.0, 1e3, 1e4] {
        let grid = Grid::Line {
            cells: 20,
            extent: 1.0,
        };
        let model = FpModel::coulomb(ratio, 1.0).unwrap();
        let mut p0 = vec![0.0; grid.len()];
        p0[3] = 1.0;
        for dt in [1e-6, 1.0, 1e6] {
            let mut r =
                Relaxation::new(grid, &model, p0.clone(), TimeScheme::BackwardEuler, dt).unwrap();
            for _ in 0..10 {
                r.step().unwrap();
                assert!(
                    r.state().iter().all(|p| p.is_finite() && *p >= 0.0),
                    "a = {ratio}, dt = {dt}: {:?}",
                    r.state()
                );
            }
        }
    }
}

/// Relaxes an even Gaussian on [-U, U] with Crank-Nicolson and fits the decay of the second
/// moment toward its discrete steady value.
fn fitted_rate(extent: f64, until: f64) -> f64 {
    let (gamma, noise) = (1.0, 1.0);
    let grid = Grid::Line { cells: 400, extent };
    let model = FpModel::coulomb(gamma, noise).unwrap();
    let steady = steady_state(grid, &model, &SteadyOptions::default())
        .unwrap()
        .density
        .moments()
        .speed2;
    let mut r = Relaxation::new(
        grid,
        &model,
        gaussian(grid, [0.0, 0.0], 0.5),
        TimeScheme::CrankNicolson { startup: 2 },
        0.01,
    )
    .unwrap();
    let (mut t, mut y) = (Vec::new(), Vec::new());
    r.run_until(until, 10, |s| {
        t.push(s.time);
        y.push((s.density().moments().speed2 - steady).abs());
    })
    .unwrap();
    fit_decay_rate(&t, &y, 1e-9 * steady)
        .expect("enough points above the floor")
        .rate
}

#[test]
fn the_1d_relaxation_rate_is_the_continuum_edge_plus_the_box_term_and_never_below_the_edge() {
    // Spectrum on the infinite line: {0} and [gamma^2/(4D), inf); on [-U, U] the even modes sit
    // at gamma^2/(4D) + D (n pi / U)^2. The fitted rate must match n = 1 and exceed the edge.
    let edge = 0.25;
    let mut last = f64::INFINITY;
    for &(extent, until) in &[(4.0, 25.0), (6.0, 40.0), (9.0, 60.0)] {
        let rate = fitted_rate(extent, until);
        let expected = box_relaxation_rate(1.0, 1.0, extent);
        eprintln!("U = {extent}: fitted {rate:.6}, box {expected:.6}, edge {edge}");
        assert!(
            (rate / expected - 1.0).abs() < 1e-3,
            "U = {extent}: fitted {rate}, expected {expected}"
        );
        assert!(
            rate > edge && rate < last,
            "the rate approaches the edge from above"
        );
        last = rate;
    }
}

#[test]
fn a_non_isotropic_initial_density_on_the_square_relaxes_to_the_isotropic_steady_state() {
    let grid = Grid::Cartesian {
        cells: 64,
        extent: 10.0,
    };
    let model = FpModel::coulomb(1.0, 1.0).unwrap();
    let steady = steady_state(grid, &model, &SteadyOptions::default())
        .unwrap()
        .density;
    let mut p0 = gaussian(grid, [2.0, -1.0], 0.7);
    let m = Density {
        grid,
        values: p0.clone(),
    }
    .fv_mass();
    p0.iter_mut().for_each(|p| *p /= m);
    let mut r = Relaxation::new(grid, &model, p0, TimeScheme::BackwardEuler, 0.2).unwrap();
    let l1_start = r.density().l1_distance(|u| steady.values[index(grid, u)]);
    r.run_until(60.0, 1, |_| {}).unwrap();
    let d = r.density();
    let l1_end = d.l1_distance(|u| steady.values[index(grid, u)]);
    assert!(
        l1_end < 1e-6 * l1_start,
        "L1 to steady {l1_start} -> {l1_end}"
    );
    let mc = d.moments().mean_component;
    assert!(mc[0].abs() < 1e-6 && mc[1].abs() < 1e-6, "{mc:?}");
}

fn index(grid: Grid, u: [f64; 2]) -> usize {
    let (h, e, m) = (grid.spacing(), grid.extent(), grid.axis_nodes());
    let i = ((u[0] + e) / h).round() as usize;
    let j = ((u[1] + e) / h).round() as usize;
    i + m * j
}
