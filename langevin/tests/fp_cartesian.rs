//! The 2D Cartesian grid: agreement with the radial solution, the iterative solve from a flat
//! start on drifts with known answers, positivity.

use granvdf_langevin::fp::*;

/// The radial steady state evaluated at any radius by its exponential interpolant.
fn radial_at(st: &Density) -> impl Fn([f64; 2]) -> f64 + '_ {
    let (r, h) = (st.grid.axis(), st.grid.spacing());
    move |u: [f64; 2]| {
        let s = u[0].hypot(u[1]);
        let i = ((s / h) as usize).min(r.len() - 2);
        let t = (s - r[i]) / (r[i + 1] - r[i]);
        st.values[i].powf(1.0 - t) * st.values[i + 1].powf(t)
    }
}

#[test]
fn the_cartesian_steady_state_agrees_with_the_radial_one_to_the_lattice_sum_error_of_the_cusp() {
    // With the edge mean the square's nodes are exactly proportional to exp(-a|u|) (discrete
    // detailed balance); the only difference from the radial solution is the normalisation, a 2D
    // trapezoidal sum of exp(-a|u|), whose error comes from the cusp at the origin alone and is
    // O((a h)^3) (Lyness); the square [-U, U]^2 beyond the disc holds < e^{-aU} of the mass.
    let (gamma, noise, extent) = (1.0, 1.0, 30.0);
    let model = FpModel::coulomb(gamma, noise).unwrap();
    let radial = steady_state(
        Grid::Radial {
            dim: 2,
            cells: 600,
            extent: 45.0,
        },
        &model,
        &SteadyOptions::default(),
    )
    .unwrap();
    let reference = radial_at(&radial.density);
    let mut errors = Vec::new();
    for cells in [64, 128, 256] {
        let grid = Grid::Cartesian { cells, extent };
        let st = steady_state(
            grid,
            &model,
            &SteadyOptions {
                guess: Guess::Flat,
                ..Default::default()
            },
        )
        .unwrap();
        let e = st.density.max_rel_error(&reference, 1e-8);
        let ah = gamma / noise * grid.spacing();
        assert!(
            e < 0.1 * ah.powi(3),
            "{cells} cells: {e:e} vs 0.1 (a h)^3 = {:e}",
            0.1 * ah.powi(3)
        );
        errors.push(e);
    }
    eprintln!("square vs radial, 64/128/256 cells: {errors:?}");
    for w in errors.windows(2) {
        assert!(
            (w[0] / w[1]).log2() > 2.7,
            "observed order {}",
            (w[0] / w[1]).log2()
        );
    }
}

#[test]
fn the_midpoint_rule_on_the_square_is_within_one_percent_of_the_radial_solution_at_256_cells() {
    // With a . t at the edge midpoints the discrete Coulomb drift is no longer a discrete
    // gradient: edges off the axes near the discontinuity of u/|u| at the origin carry an O(1)
    // relative drift error, and the nodal error converges slowly (measured 1e-2, 7e-3, 4e-3 at
    // 128, 256, 512 cells, a h = 0.47, 0.23, 0.12). The edge mean is the default for this reason.
    let model = FpModel {
        rule: EdgeRule::Midpoint,
        ..FpModel::coulomb(1.0, 1.0).unwrap()
    };
    let radial = steady_state(
        Grid::Radial {
            dim: 2,
            cells: 600,
            extent: 45.0,
        },
        &model,
        &SteadyOptions::default(),
    )
    .unwrap();
    let st = steady_state(
        Grid::Cartesian {
            cells: 256,
            extent: 30.0,
        },
        &model,
        &SteadyOptions::default(),
    )
    .unwrap();
    let e = st.density.max_rel_error(radial_at(&radial.density), 1e-8);
    assert!(e < 1e-2, "{e:e}");
    let m = st.density.moments();
    assert!(
        (m.flatness[0] / stationary_flatness(2) - 1.0).abs() < 2e-3,
        "{:?}",
        m.flatness
    );
}

#[test]
fn a_separable_drift_given_as_a_closure_is_solved_from_a_flat_start_to_the_product_of_line_solutions(
) {
    // a = (-gx sign ux, -gy sign uy): constant on every edge (the axes are grid lines), so the
    // SG nodes are exactly exp(-ax|ux| - ay|uy|); the closure has no potential, so the solver
    // starts from rho = 1 and must do the work.
    let (gx, gy, extent, cells) = (1.0, 2.5, 12.0, 128);
    let field: DriftFn =
        std::sync::Arc::new(move |u: [f64; 2]| [-gx * u[0].signum(), -gy * u[1].signum()]);
    let model = FpModel {
        friction: Friction::None,
        field: Some(field),
        ..FpModel::coulomb(1.0, 1.0).unwrap()
    };
    for multigrid in [true, false] {
        let opts = SteadyOptions {
            multigrid,
            ..Default::default()
        };
        let st = match steady_state(Grid::Cartesian { cells, extent }, &model, &opts) {
            Ok(st) => st,
            Err(e) => panic!("multigrid = {multigrid}: {e}"),
        };
        assert!(st.iterations > 0);
        let centre = st.density.values[st.density.values.len() / 2];
        let e = st.density.max_rel_error(
            |u| centre * (-gx * u[0].abs() - gy * u[1].abs()).exp(),
            1e-5 * centre,
        );
        // a flat start controls the absolute error: relative 1e-7 down to 1e-5 of the peak
        assert!(
            e < 1e-7,
            "multigrid = {multigrid}: {e:e} after {} iterations",
            st.iterations
        );
    }
}

#[test]
fn an_external_drift_weaker_than_the_friction_gives_the_shifted_gibbs_density() {
    // a = -gamma u/|u| + g: V = gamma |u| - g . u, normalisable for |g| < gamma; solved from a
    // flat start with the edge mean, so the nodes must be exp(-V/D) to the solver tolerance.
    let mut model = FpModel::coulomb(1.0, 0.5).unwrap();
    model.external = [0.4, -0.2];
    let st = steady_state(
        Grid::Cartesian {
            cells: 128,
            extent: 20.0,
        },
        &model,
        &SteadyOptions {
            guess: Guess::Flat,
            ..Default::default()
        },
    )
    .unwrap();
    let k = st.pinned;
    let (axis, grid) = (st.density.grid.axis(), st.density.grid);
    let ref_pin = (-model.potential(grid.point(&axis, k)) / 0.5).exp();
    let scale = st.density.values[k] / ref_pin;
    let e = st.density.max_rel_error(
        |u| scale * (-model.potential(u) / 0.5).exp(),
        1e-5 * st.density.values[k],
    );
    assert!(e < 1e-8, "{e:e}");
    let m = st.density.moments();
    assert!(
        m.mean_component[0] > 0.0 && m.mean_component[1] < 0.0,
        "{:?}",
        m.mean_component
    );
}

#[test]
fn the_square_stays_positive_at_cell_peclet_numbers_up_to_1e3() {
    for &ratio in &[1e-2, 1.0, 1e2, 1e4] {
        let mut model = FpModel::coulomb(ratio, 1.0).unwrap();
        model.rule = EdgeRule::Midpoint;
        model.external = [0.3 * ratio, 0.0];
        let st = steady_state(
            Grid::Cartesian {
                cells: 16,
                extent: 1.0,
            },
            &model,
            &SteadyOptions::default(),
        )
        .unwrap();
        let v = &st.density.values;
        assert!(
            v.iter().all(|p| p.is_finite() && *p >= 0.0),
            "a = {ratio}: min {:e}",
            v.iter().cloned().fold(f64::INFINITY, f64::min)
        );
        assert!((st.density.fv_mass() - 1.0).abs() < 1e-12);
    }
}
