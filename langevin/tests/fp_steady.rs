//! Steady states on the 1D and radial lines against P_st, positivity over six
//! decades of cell Peclet number, and the convergence order of the smoothed friction.

use granvdf_langevin::fp::*;

fn coulomb(gamma: f64, noise: f64) -> FpModel {
    FpModel::coulomb(gamma, noise).unwrap()
}

/// P_st renormalised over the truncated domain |u| <= R.
fn truncated_pst(dim: usize, a: f64, radius: f64) -> impl Fn([f64; 2]) -> f64 {
    let mass = truncated_mass(dim, a, radius);
    move |u: [f64; 2]| stationary_density(dim, a, u[0].hypot(u[1])) / mass
}

#[test]
fn the_line_steady_state_equals_p_st_renormalised_over_the_truncated_line_at_every_node() {
    for &(gamma, noise, extent) in &[(1.0, 1.0, 40.0), (3.0, 0.5, 2.0), (0.2, 2.0, 100.0)] {
        let a = gamma / noise;
        let grid = Grid::Line { cells: 400, extent };
        for method in [LineMethod::Recursion, LineMethod::Thomas] {
            let opts = SteadyOptions {
                line_method: method,
                ..Default::default()
            };
            let st = steady_state(grid, &coulomb(gamma, noise), &opts).unwrap();
            let err = st.density.max_rel_error(truncated_pst(1, a, extent), 0.0);
            let tol = if method == LineMethod::Recursion {
                1e-14
            } else {
                1e-12
            };
            assert!(
                err < tol,
                "a = {a}, U = {extent}, {method:?}: max relative nodal error {err:e}"
            );
        }
    }
}

#[test]
fn the_radial_steady_state_equals_p_st_at_every_node_in_one_two_and_three_dimensions() {
    for dim in 1..=3 {
        for &(gamma, noise, extent) in &[(1.0, 1.0, 40.0), (2.0, 1.0, 3.0)] {
            let a = gamma / noise;
            let grid = Grid::Radial {
                dim,
                cells: 300,
                extent,
            };
            let st = steady_state(grid, &coulomb(gamma, noise), &SteadyOptions::default()).unwrap();
            let err = st.density.max_rel_error(truncated_pst(dim, a, extent), 0.0);
            assert!(
                err < 1e-14,
                "d = {dim}, a R = {}: max relative nodal error {err:e}",
                a * extent
            );
        }
    }
}

#[test]
fn the_moments_and_flatness_of_the_radial_steady_state_are_those_of_p_st() {
    // a R = 40: the truncated tail is below 1e-14 of the moments
    for dim in 1..=3 {
        let (gamma, noise) = (1.5, 1.0);
        let a = gamma / noise;
        let grid = Grid::Radial {
            dim,
            cells: 400,
            extent: 40.0 / a,
        };
        let m = steady_state(grid, &coulomb(gamma, noise), &SteadyOptions::default())
            .unwrap()
            .density
            .moments();
        assert!((m.mass - 1.0).abs() < 1e-14);
        let var = stationary_var_component(dim, a);
        assert!(
            (m.var_component[0] / var - 1.0).abs() < 1e-11,
            "d = {dim}: {:?}",
            m.var_component
        );
        assert!((m.speed4 / stationary_speed_moment(dim, a, 4) - 1.0).abs() < 1e-10);
        assert!(
            (m.flatness[0] - stationary_flatness(dim)).abs() < 1e-9,
            "d = {dim}: {:?}",
            m.flatness
        );
    }
}

#[test]
fn the_steady_density_stays_positive_from_cell_peclet_1e_minus_3_to_1e3() {
    // cells = 20 on a fixed extent; gamma / D from 1e-3 to 1e4 gives |x| = a h from ~1e-3 to ~1e3
    let extent = 1.0;
    for &ratio in &[1e-3, 1e-1, 1.0, 1e1, 1e2, 1e3, 1e4] {
        for grid in [
            Grid::Line { cells: 20, extent },
            Grid::Radial {
                dim: 2,
                cells: 10,
                extent,
            },
            Grid::Radial {
                dim: 3,
                cells: 10,
                extent,
            },
        ] {
            for method in [LineMethod::Recursion, LineMethod::Thomas] {
                let opts = SteadyOptions {
                    line_method: method,
                    ..Default::default()
                };
                let st = steady_state(grid, &coulomb(ratio, 1.0), &opts).unwrap();
                let v = &st.density.values;
                assert!(
                    v.iter().all(|p| p.is_finite() && *p >= 0.0),
                    "{grid:?}, a = {ratio}: {v:?}"
                );
                if method == LineMethod::Recursion {
                    // normalised exactly even where the tail underflows: the peak is P_st(0) / mass(R)
                    let peak = v.iter().cloned().fold(0.0, f64::max);
                    let exact = truncated_pst(grid.dim(), ratio, extent)([0.0, 0.0]);
                    assert!(
                        (peak / exact - 1.0).abs() < 1e-13,
                        "{grid:?}, a = {ratio}: peak {peak} vs {exact}"
                    );
                }
                let x = st.max_peclet;
                assert!(
                    (x / (ratio * grid.spacing()) - 1.0).abs() < 1e-12,
                    "Peclet {x}"
                );
            }
        }
    }
}

/// exp(-V(r)/D) of the smoothed friction, normalised on [0, R] in `dim` dimensions by composite
/// Gauss-Legendre (5 points on 4000 panels: accurate to round-off for this smooth integrand).
fn smoothed_exact(
    dim: usize,
    gamma: f64,
    eps: f64,
    noise: f64,
    radius: f64,
) -> impl Fn([f64; 2]) -> f64 {
    let fr = Friction::Smoothed { gamma, eps };
    let f = move |r: f64| (-fr.potential(r) / noise).exp();
    let gl = [
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (-0.538_469_310_105_683, 0.478_628_670_499_366_5),
        (0.0, 0.568_888_888_888_888_9),
        (0.538_469_310_105_683, 0.478_628_670_499_366_5),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ];
    let panels = 4000;
    let hp = radius / panels as f64;
    let mut mass = 0.0;
    for p in 0..panels {
        let c = (p as f64 + 0.5) * hp;
        for (x, w) in gl {
            let r = c + 0.5 * hp * x;
            mass += 0.5 * hp * w * sphere_surface(dim) * r.powi(dim as i32 - 1) * f(r);
        }
    }
    move |u: [f64; 2]| f(u[0].hypot(u[1])) / mass
}

#[test]
fn the_smoothed_friction_converges_at_second_order_with_the_midpoint_rule_and_is_exact_with_the_edge_mean(
) {
    let (gamma, eps, noise, radius, dim) = (1.0, 0.5, 1.0, 20.0, 2);
    let exact = smoothed_exact(dim, gamma, eps, noise, radius);
    let mut model = FpModel::with_friction(Friction::Smoothed { gamma, eps }, noise).unwrap();
    let mut errors = Vec::new();
    for cells in [100, 200, 400, 800] {
        let grid = Grid::Radial {
            dim,
            cells,
            extent: radius,
        };
        model.rule = EdgeRule::Midpoint;
        let st = steady_state(grid, &model, &SteadyOptions::default()).unwrap();
        errors.push(st.density.l1_distance(&exact));
        // with the edge mean the nodes are exactly proportional to exp(-V/D); only the
        // normalisation (the exponential interpolant of a curved log-density) is O(h^2)
        model.rule = EdgeRule::EdgeMean;
        let st = steady_state(grid, &model, &SteadyOptions::default()).unwrap();
        let p0 = st.density.values[0] / exact([0.0, 0.0]);
        let e = st.density.max_rel_error(|u| p0 * exact(u), 0.0);
        assert!(e < 1e-13, "edge mean, {cells} cells: shape error {e:e}");
    }
    eprintln!("smoothed friction, midpoint rule, L1 errors at 100..800 cells: {errors:?}");
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (order - 2.0).abs() < 0.05,
            "observed order {order} from L1 errors {errors:?}"
        );
    }
}
