//! A Levenberg-Marquardt solver for weighted nonlinear least squares, as an argmin [`Solver`]:
//! minimises chi^2 = |r(p)|^2 for a residual vector r (already divided by the error bars) with
//! the Jacobian J = dr/dp, by steps (J^T J + lambda diag J^T J) delta = -J^T r. A step that lowers
//! chi^2 is taken and lambda shrinks (toward Gauss-Newton); one that does not is refused and lambda
//! grows (toward scaled gradient descent), so chi^2 never increases.
//!
//! Source: K. Levenberg, Q. Appl. Math. 2, 164 (1944); D. W. Marquardt, J. SIAM 11, 431 (1963);
//! the diagonal scaling and the factors 1/3 and 2 as in Numerical Recipes, section 15.5.

use argmin::core::{
    Error, IterState, Jacobian, Operator, Problem, Solver, State, TerminationReason,
    TerminationStatus, KV,
};
use nalgebra::{DMatrix, DVector};

/// The state of the loop: parameters `Vec<f64>`, Jacobian `DMatrix` (n x p), residuals `Vec<f64>`,
/// cost chi^2.
pub type LmState = IterState<Vec<f64>, (), DMatrix<f64>, (), Vec<f64>, f64>;

/// Settings of the Levenberg-Marquardt solver (and its current damping).
#[derive(Clone, Debug)]
pub struct LevenbergMarquardt {
    /// Initial damping lambda (dimensionless, relative to diag J^T J).
    pub lambda0: f64,
    /// Converged when a taken step lowers chi^2 by less than `tol_cost` (relative) and moves every
    /// parameter by less than `tol_step` relative.
    pub tol_cost: f64,
    /// See `tol_cost`.
    pub tol_step: f64,
    lambda: f64,
    converged: bool,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            lambda0: 1e-3,
            tol_cost: 1e-12,
            tol_step: 1e-10,
            lambda: 1e-3,
            converged: false,
        }
    }
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Solves (A + lambda diag A) x = b by Cholesky; None if not positive definite.
fn damped_solve(a: &DMatrix<f64>, b: &DVector<f64>, lambda: f64) -> Option<DVector<f64>> {
    let mut m = a.clone();
    for i in 0..m.nrows() {
        m[(i, i)] += lambda * a[(i, i)].max(1e-300);
    }
    m.cholesky().map(|c| c.solve(b))
}

impl<O> Solver<O, LmState> for LevenbergMarquardt
where
    O: Operator<Param = Vec<f64>, Output = Vec<f64>>
        + Jacobian<Param = Vec<f64>, Jacobian = DMatrix<f64>>,
{
    fn name(&self) -> &str {
        "Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        self.lambda = self.lambda0;
        self.converged = false;
        let p = state
            .get_param()
            .ok_or_else(|| {
                Error::msg("Levenberg-Marquardt needs a starting point: configure state.param(p0)")
            })?
            .clone();
        let r = problem.apply(&p)?;
        let cost = sum_sq(&r);
        if !cost.is_finite() {
            return Err(Error::msg(
                "chi^2 is not finite at the starting point; choose another start",
            ));
        }
        let j = problem.jacobian(&p)?;
        Ok((state.residuals(r).jacobian(j).cost(cost), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let p = state.get_param().expect("set in init").clone();
        let r = DVector::from_vec(state.take_residuals().expect("set in init"));
        let j = state.take_jacobian().expect("set in init");
        let cost = state.get_cost();
        let jt = j.transpose();
        let a = &jt * &j;
        let g = -(&jt * &r);
        while self.lambda < 1e16 {
            let Some(delta) = damped_solve(&a, &g, self.lambda) else {
                self.lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(delta.iter()).map(|(p, d)| p + d).collect();
            let r_new = problem.apply(&trial)?;
            let c_new = sum_sq(&r_new);
            if c_new.is_finite() && c_new < cost {
                self.lambda = (self.lambda / 3.0).max(1e-12);
                let small_step = delta
                    .iter()
                    .zip(&p)
                    .all(|(d, p)| d.abs() <= self.tol_step * (p.abs() + self.tol_step));
                self.converged = cost - c_new <= self.tol_cost * c_new.max(1e-300) && small_step;
                let j_new = problem.jacobian(&trial)?;
                return Ok((
                    state
                        .param(trial)
                        .residuals(r_new)
                        .jacobian(j_new)
                        .cost(c_new),
                    None,
                ));
            }
            self.lambda *= 2.0;
        }
        // No step lowers chi^2 even at vanishing step length: a minimum to rounding.
        self.converged = true;
        Ok((state.residuals(r.data.into()).jacobian(j).cost(cost), None))
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        if self.converged {
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use argmin::core::Executor;

    /// Rosenbrock as residuals r = (10 (y - x^2), 1 - x): minimum 0 at (1, 1).
    struct Rosen;
    impl Operator for Rosen {
        type Param = Vec<f64>;
        type Output = Vec<f64>;
        fn apply(&self, p: &Vec<f64>) -> Result<Vec<f64>, Error> {
            Ok(vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]])
        }
    }
    impl Jacobian for Rosen {
        type Param = Vec<f64>;
        type Jacobian = DMatrix<f64>;
        fn jacobian(&self, p: &Vec<f64>) -> Result<DMatrix<f64>, Error> {
            Ok(DMatrix::from_row_slice(
                2,
                2,
                &[-20.0 * p[0], 10.0, -1.0, 0.0],
            ))
        }
    }

    #[test]
    fn levenberg_marquardt_finds_the_rosenbrock_minimum_from_a_far_start() {
        let res = Executor::new(Rosen, LevenbergMarquardt::default())
            .configure(|s| s.param(vec![-1.2, 1.0]).max_iters(200))
            .run()
            .unwrap();
        let p = res.state().get_best_param().unwrap();
        assert!(
            (p[0] - 1.0).abs() < 1e-8 && (p[1] - 1.0).abs() < 1e-8,
            "{p:?}"
        );
        assert_eq!(
            res.state().get_termination_reason(),
            Some(&TerminationReason::SolverConverged)
        );
    }
}
