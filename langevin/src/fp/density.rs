//! A density on a grid and its integrals: mass, moments, per-component flatness, L1 distances.
//!
//! On the lines the density between two nodes is the geometric (exponential) interpolant
//! P_a (P_b / P_a)^t, which is the Scharfetter-Gummel profile of a zero-flux edge, so the
//! integrals of a steady state are exact: on the 1D and radial grids they reproduce those of
//! P_st over the truncated domain to round-off. On the square the nodal values are summed with
//! the control volumes (the 2D trapezoidal rule).

use super::grid::{sphere_surface, Grid};

/// Nodal values of a density on its grid, in (sqrt(g d))^-d.
#[derive(Clone, Debug, PartialEq)]
pub struct Density {
    pub grid: Grid,
    pub values: Vec<f64>,
}

/// Moments of a density, normalised by its mass; velocities in sqrt(g d).
#[derive(Clone, Debug, PartialEq)]
pub struct Moments {
    /// The integral of P (exact interpolant on the lines, trapezoidal on the square).
    pub mass: f64,
    /// <|u|^2> and <|u|^4>.
    pub speed2: f64,
    pub speed4: f64,
    /// <u_a^2> per component (one on the line, d equal ones on the radial line, two on the square).
    pub var_component: Vec<f64>,
    /// <u_a^4> / <u_a^2>^2 per component.
    pub flatness: Vec<f64>,
    /// <u_a> per component (zero by symmetry on the radial line).
    pub mean_component: Vec<f64>,
}

/// E_j(z) = int_0^1 t^j e^{-z t} dt for j = 0..=M, z >= 0: the series for z < 3 (at most one
/// digit lost to cancellation), the upward recurrence E_j = (j E_{j-1} - e^{-z}) / z beyond.
fn exp_power_integrals<const M: usize>(z: f64, m: usize) -> [f64; M] {
    let mut e = [0.0; M];
    if m == 0 {
        // -expm1(-z)/z has no cancellation at any z > 0
        e[0] = if z > 0.0 { -(-z).exp_m1() / z } else { 1.0 };
        return e;
    }
    if z < 3.0 {
        for (j, ej) in e.iter_mut().enumerate().take(m + 1) {
            let (mut term, mut sum) = (1.0, 0.0);
            for n in 0..60 {
                let add = term / (n + j + 1) as f64;
                sum += add;
                if add.abs() <= 1e-18 * sum.abs() {
                    break;
                }
                term *= -z / (n + 1) as f64;
            }
            *ej = sum;
        }
    } else {
        let ez = (-z).exp();
        e[0] = -(-z).exp_m1() / z;
        for j in 1..=m.min(M - 1) {
            e[j] = (j as f64 * e[j - 1] - ez) / z;
        }
    }
    e
}

/// int over [s_a, s_b] of s^m times the geometric interpolant of (P_a, P_b), m <= 8; exact for an
/// exponential profile. Parametrised from the larger endpoint, so the exponent is never positive.
///
/// ```
/// use granvdf_langevin::fp::edge_integral;
/// // int_0^1 e^{-2 s} ds
/// let v = edge_integral(0.0, 1.0, 1.0, (-2.0f64).exp(), 0);
/// assert!((v - (1.0 - (-2.0f64).exp()) / 2.0).abs() < 1e-15);
/// // int_0^1 s e^{-s} ds = 1 - 2/e
/// let v = edge_integral(0.0, 1.0, 1.0, (-1.0f64).exp(), 1);
/// assert!((v - (1.0 - 2.0 / std::f64::consts::E)).abs() < 1e-15);
/// ```
pub fn edge_integral(s_a: f64, s_b: f64, p_a: f64, p_b: f64, m: usize) -> f64 {
    let (s0, s1, p0, p1) = if p_a >= p_b {
        (s_a, s_b, p_a, p_b)
    } else {
        (s_b, s_a, p_b, p_a)
    };
    if p0 <= 0.0 {
        return 0.0;
    }
    // an underflowed neighbour is taken as the smallest subnormal, so the exponent stays finite
    let z = (p0.ln() - p1.max(f64::from_bits(1)).ln()).max(0.0);
    edge_integral_rate(s0, s1, p0, z, m)
}

/// int over [s0, s1] of s^m P0 e^{-z t}, t = (s - s0)/(s1 - s0), z >= 0: [`edge_integral`] with
/// the log-ratio z = ln(P0/P1) given (the steady state's edge Peclet number), so that an
/// underflowed P1 costs no accuracy.
pub fn edge_integral_rate(s0: f64, s1: f64, p0: f64, z: f64, m: usize) -> f64 {
    let e = exp_power_integrals::<9>(z, m);
    let delta = s1 - s0;
    let (mut sum, mut binom, mut dpow) = (0.0, 1.0, 1.0);
    for (j, ej) in e.iter().enumerate().take(m + 1) {
        sum += binom * s0.powi((m - j) as i32) * dpow * ej;
        binom *= (m - j) as f64 / (j + 1) as f64;
        dpow *= delta;
    }
    p0 * delta.abs() * sum
}

impl Density {
    /// int |u|^n P d^d u for the radial line, int u^n P du on the line, and the trapezoidal
    /// sum of |u|^n P on the square.
    pub fn speed_moment(&self, n: usize) -> f64 {
        let p = &self.values;
        match self.grid {
            Grid::Line { .. } => {
                let s = self.grid.axis();
                (0..s.len() - 1)
                    .map(|i| edge_integral(s[i], s[i + 1], p[i], p[i + 1], n))
                    .sum()
            }
            Grid::Radial { dim, .. } => {
                let s = self.grid.axis();
                let m = dim - 1 + n;
                sphere_surface(dim)
                    * (0..s.len() - 1)
                        .map(|i| edge_integral(s[i], s[i + 1], p[i], p[i + 1], m))
                        .sum::<f64>()
            }
            Grid::Cartesian { .. } => {
                let (v, r) = (self.grid.control_volumes(), self.grid.speeds());
                (0..p.len())
                    .map(|k| v[k] * r[k].powi(n as i32) * p[k])
                    .sum()
            }
        }
    }

    /// The mass the time stepping conserves: sum of V_i P_i.
    pub fn fv_mass(&self) -> f64 {
        self.grid
            .control_volumes()
            .iter()
            .zip(&self.values)
            .map(|(v, p)| v * p)
            .sum()
    }

    /// The moments (normalised by the mass) and per-component flatness.
    ///
    /// ```
    /// use granvdf_langevin::fp::{Density, Grid};
    /// // a Laplace density e^{-|u|}/2 on the line: <u^2> = 2, flatness 6 (up to truncation)
    /// let grid = Grid::Line { cells: 400, extent: 40.0 };
    /// let values = grid.axis().iter().map(|u| 0.5 * (-u.abs()).exp()).collect();
    /// let m = Density { grid, values }.moments();
    /// assert!((m.var_component[0] - 2.0).abs() < 1e-12);
    /// assert!((m.flatness[0] - 6.0).abs() < 1e-10);
    /// ```
    pub fn moments(&self) -> Moments {
        let mass = self.speed_moment(0);
        let speed2 = self.speed_moment(2) / mass;
        let speed4 = self.speed_moment(4) / mass;
        match self.grid {
            Grid::Line { .. } => Moments {
                mass,
                speed2,
                speed4,
                var_component: vec![speed2],
                flatness: vec![speed4 / (speed2 * speed2)],
                mean_component: vec![self.speed_moment_odd() / mass],
            },
            Grid::Radial { dim, .. } => {
                // isotropy: <u_x^2> = <r^2>/d, <u_x^4> = 3 <r^4> / (d (d + 2))
                let d = dim as f64;
                let var = speed2 / d;
                let m4 = 3.0 * speed4 / (d * (d + 2.0));
                Moments {
                    mass,
                    speed2,
                    speed4,
                    var_component: vec![var; dim],
                    flatness: vec![m4 / (var * var); dim],
                    mean_component: vec![0.0; dim],
                }
            }
            Grid::Cartesian { .. } => self.square_moments(mass, speed2, speed4),
        }
    }

    fn speed_moment_odd(&self) -> f64 {
        let s = self.grid.axis();
        let p = &self.values;
        (0..s.len() - 1)
            .map(|i| edge_integral(s[i], s[i + 1], p[i], p[i + 1], 1))
            .sum()
    }

    fn square_moments(&self, mass: f64, speed2: f64, speed4: f64) -> Moments {
        let (v, axis) = (self.grid.control_volumes(), self.grid.axis());
        let mut acc = [[0.0; 3]; 2];
        for (k, p) in self.values.iter().enumerate() {
            let u = self.grid.point(&axis, k);
            for c in 0..2 {
                let w = v[k] * p;
                acc[c][0] += w * u[c];
                acc[c][1] += w * u[c] * u[c];
                acc[c][2] += w * u[c].powi(4);
            }
        }
        let mean: Vec<f64> = acc.iter().map(|a| a[0] / mass).collect();
        // central moments, so that a drifted density still gets its own flatness
        let var: Vec<f64> = (0..2)
            .map(|c| acc[c][1] / mass - mean[c] * mean[c])
            .collect();
        let flatness = (0..2)
            .map(|c| {
                let (m1, m2, m4) = (mean[c], acc[c][1] / mass, acc[c][2] / mass);
                let m3 = self.raw_component_moment(c, 3) / mass;
                let c4 = m4 - 4.0 * m1 * m3 + 6.0 * m1 * m1 * m2 - 3.0 * m1.powi(4);
                c4 / (var[c] * var[c])
            })
            .collect();
        Moments {
            mass,
            speed2,
            speed4,
            var_component: var,
            flatness,
            mean_component: mean,
        }
    }

    fn raw_component_moment(&self, c: usize, n: i32) -> f64 {
        let (v, axis) = (self.grid.control_volumes(), self.grid.axis());
        self.values
            .iter()
            .enumerate()
            .map(|(k, p)| v[k] * p * self.grid.point(&axis, k)[c].powi(n))
            .sum()
    }

    /// sum_i V_i |P_i - f(u_i)|: the L1 distance to a density f given as a function of the node point.
    pub fn l1_distance(&self, f: impl Fn([f64; 2]) -> f64) -> f64 {
        let (v, axis) = (self.grid.control_volumes(), self.grid.axis());
        self.values
            .iter()
            .enumerate()
            .map(|(k, p)| v[k] * (p - f(self.grid.point(&axis, k))).abs())
            .sum()
    }

    /// max_i |P_i / f(u_i) - 1| over the nodes where f(u_i) > `floor` (a relative nodal error).
    pub fn max_rel_error(&self, f: impl Fn([f64; 2]) -> f64, floor: f64) -> f64 {
        let axis = self.grid.axis();
        self.values
            .iter()
            .enumerate()
            .filter_map(|(k, p)| {
                let e = f(self.grid.point(&axis, k));
                (e > floor).then(|| (p / e - 1.0).abs())
            })
            .fold(0.0, f64::max)
    }

    /// The mass of a line or radial steady state from its edge log-ratios x_i = ln(P_{i+1}/P_i)
    /// (exact even where nodal values underflow); the trapezoidal sum on the square.
    pub fn mass_with_log_ratios(&self, log_ratio: &[f64]) -> f64 {
        let (s, p) = (self.grid.axis(), &self.values);
        let (scale, m) = match self.grid {
            Grid::Radial { dim, .. } => (sphere_surface(dim), dim - 1),
            Grid::Line { .. } => (1.0, 0),
            Grid::Cartesian { .. } => return self.speed_moment(0),
        };
        let sum: f64 = (0..s.len() - 1)
            .map(|i| {
                let x = log_ratio[i];
                if x <= 0.0 {
                    edge_integral_rate(s[i], s[i + 1], p[i], -x, m)
                } else {
                    edge_integral_rate(s[i + 1], s[i], p[i + 1], x, m)
                }
            })
            .sum();
        scale * sum
    }

    /// Rescales so that the mass (as in [`Density::moments`]) is 1; returns the old mass.
    pub fn normalise(&mut self) -> f64 {
        let mass = self.speed_moment(0);
        self.values.iter_mut().for_each(|p| *p /= mass);
        mass
    }
}
