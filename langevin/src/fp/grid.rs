//! Vertex-centred finite-volume grids in velocity space: the 1D line, the radial line of an
//! isotropic d-dimensional density, and the 2D Cartesian square. Nodes, control volumes, face areas.

use crate::LangevinError;

pub use crate::exact::sphere_surface;

/// A grid of `cells` intervals per axis with a node on every interval end (velocities in sqrt(g d)).
///
/// The zero-flux boundary is at the outermost nodes, whose control volumes are half (or, at the
/// corners of the square, quarter) cells, so the domain is exactly the span of the nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Grid {
    /// u_j = -U + j h on [-U, U], h = 2U / cells; `cells` even so that u = 0 is a node and the
    /// cusp of |u| sits on a node.
    Line { cells: usize, extent: f64 },
    /// r_i = i h on [0, R], h = R / cells, for an isotropic density in `dim` = 1, 2, 3
    /// dimensions, measure S_d r^(d-1) dr (dim = 1 is the folded line, S_1 = 2).
    Radial {
        dim: usize,
        cells: usize,
        extent: f64,
    },
    /// (cells + 1)^2 nodes (u_x, u_y) = (-U + i h, -U + j h) on [-U, U]^2, h = 2U / cells;
    /// node index k = i + (cells + 1) j.
    Cartesian { cells: usize, extent: f64 },
}

impl Grid {
    /// Checks the fields: `cells` >= 2 (even on the line), `extent` > 0 and finite, `dim` in 1..=3.
    ///
    /// ```
    /// use granvdf_langevin::fp::Grid;
    /// assert!(Grid::Line { cells: 3, extent: 1.0 }.validate().is_err());
    /// assert!(Grid::Radial { dim: 2, cells: 10, extent: 5.0 }.validate().is_ok());
    /// ```
    pub fn validate(&self) -> Result<(), LangevinError> {
        let (cells, extent) = (self.cells(), self.extent());
        if !(extent > 0.0 && extent.is_finite()) {
            return Err(out_of_range("extent", extent, "finite and > 0"));
        }
        match *self {
            Grid::Line { cells, .. } if cells < 2 || cells % 2 == 1 => Err(out_of_range(
                "cells",
                cells as f64,
                "even and >= 2 on the line (node at u = 0)",
            )),
            Grid::Radial { dim, .. } if !(1..=3).contains(&dim) => {
                Err(out_of_range("dim", dim as f64, "1, 2 or 3"))
            }
            _ if cells < 2 => Err(out_of_range("cells", cells as f64, ">= 2")),
            _ => Ok(()),
        }
    }

    /// Number of intervals per axis.
    pub fn cells(&self) -> usize {
        match *self {
            Grid::Line { cells, .. }
            | Grid::Radial { cells, .. }
            | Grid::Cartesian { cells, .. } => cells,
        }
    }

    /// Half-width U of the line and the square, or the outer radius R.
    pub fn extent(&self) -> f64 {
        match *self {
            Grid::Line { extent, .. }
            | Grid::Radial { extent, .. }
            | Grid::Cartesian { extent, .. } => extent,
        }
    }

    /// Dimension of velocity space that the density lives in (1, the radial `dim`, or 2).
    pub fn dim(&self) -> usize {
        match *self {
            Grid::Line { .. } => 1,
            Grid::Radial { dim, .. } => dim,
            Grid::Cartesian { .. } => 2,
        }
    }

    /// Node spacing h.
    ///
    /// ```
    /// use granvdf_langevin::fp::Grid;
    /// assert_eq!(Grid::Line { cells: 4, extent: 1.0 }.spacing(), 0.5);
    /// assert_eq!(Grid::Radial { dim: 3, cells: 4, extent: 1.0 }.spacing(), 0.25);
    /// ```
    pub fn spacing(&self) -> f64 {
        match *self {
            Grid::Radial { cells, extent, .. } => extent / cells as f64,
            Grid::Line { cells, extent } | Grid::Cartesian { cells, extent } => {
                2.0 * extent / cells as f64
            }
        }
    }

    /// Nodes per axis (cells + 1).
    pub fn axis_nodes(&self) -> usize {
        self.cells() + 1
    }

    /// Total number of nodes (unknowns).
    pub fn len(&self) -> usize {
        match self {
            Grid::Cartesian { .. } => self.axis_nodes() * self.axis_nodes(),
            _ => self.axis_nodes(),
        }
    }

    /// Never true: a valid grid has at least three nodes.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Node coordinates along one axis: u_j on the line and the square's axes, r_i on the radial line.
    pub fn axis(&self) -> Vec<f64> {
        let (h, n) = (self.spacing(), self.cells());
        match self {
            Grid::Radial { extent, .. } => (0..=n)
                .map(|i| if i == n { *extent } else { i as f64 * h })
                .collect(),
            _ => {
                let u = self.extent();
                let half = n / 2;
                // symmetric by construction: u_{n-j} = -u_j exactly; u = 0 is exact when n is even
                (0..=n)
                    .map(|j| {
                        if 2 * j == n {
                            0.0
                        } else if j < half || (n % 2 == 1 && j <= half) {
                            -u + j as f64 * h
                        } else {
                            u - (n - j) as f64 * h
                        }
                    })
                    .collect()
            }
        }
    }

    /// The point of node k in the plane (radial and line nodes lie on the positive / real u_x axis).
    pub fn point(&self, axis: &[f64], k: usize) -> [f64; 2] {
        match self {
            Grid::Cartesian { .. } => {
                let m = self.axis_nodes();
                [axis[k % m], axis[k / m]]
            }
            _ => [axis[k], 0.0],
        }
    }

    /// |u| of every node (speed in sqrt(g d)).
    pub fn speeds(&self) -> Vec<f64> {
        let axis = self.axis();
        (0..self.len())
            .map(|k| {
                let p = self.point(&axis, k);
                p[0].hypot(p[1])
            })
            .collect()
    }

    /// Control volume of every node, in (sqrt(g d))^d: the measure the time stepping conserves.
    ///
    /// ```
    /// use granvdf_langevin::fp::Grid;
    /// let g = Grid::Radial { dim: 3, cells: 8, extent: 2.0 };
    /// let total: f64 = g.control_volumes().iter().sum();
    /// assert!((total - 4.0 / 3.0 * std::f64::consts::PI * 8.0).abs() < 1e-12);
    /// ```
    pub fn control_volumes(&self) -> Vec<f64> {
        let h = self.spacing();
        let n = self.cells();
        match *self {
            Grid::Line { .. } => (0..=n)
                .map(|j| if j == 0 || j == n { 0.5 * h } else { h })
                .collect(),
            Grid::Radial { dim, extent, .. } => {
                let r = self.axis();
                let ball = |x: f64| sphere_surface(dim) * x.powi(dim as i32) / dim as f64;
                (0..=n)
                    .map(|i| {
                        let lo = if i == 0 { 0.0 } else { r[i] - 0.5 * h };
                        let hi = if i == n { extent } else { r[i] + 0.5 * h };
                        ball(hi) - ball(lo)
                    })
                    .collect()
            }
            Grid::Cartesian { .. } => {
                let w = |i: usize| if i == 0 || i == n { 0.5 * h } else { h };
                let m = n + 1;
                (0..m * m).map(|k| w(k % m) * w(k / m)).collect()
            }
        }
    }
}

/// The typed error for a field outside its range.
pub(crate) fn out_of_range(field: &'static str, value: f64, allowed: &str) -> LangevinError {
    LangevinError::OutOfRange {
        field,
        value,
        allowed: allowed.to_string(),
    }
}
