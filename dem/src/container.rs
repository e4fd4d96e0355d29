//! The container: a box Lx x Ly with flat side walls, a bottom plate and an optional top board,
//! moved rigidly (with the fixed spheres) along z by a prescribed drive z_c(t).

use crate::error::DemError;
use crate::math::{min_fast, Real, V3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Shape of the vertical drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DriveForm {
    /// z_c = A sin(2 pi f t + phase) (the letter's, default).
    Sin,
    /// z_c = A (1 - cos(2 pi f t + phase)), as LAMMPS `wiggle` moves a wall.
    OneMinusCos,
}

/// Vertical drive of the container: position z_c(t) and velocity, stopped after `stop_time`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Drive {
    /// Amplitude A (d).
    pub amplitude: Real,
    /// Frequency f (sqrt(g/d)).
    pub frequency: Real,
    /// Phase (radians) added to 2 pi f t.
    pub phase: Real,
    pub form: DriveForm,
    /// Time after which the box rests where it is (free cooling); infinity: never.
    pub stop_time: Real,
}

impl Drive {
    /// A box at rest.
    pub fn none() -> Drive {
        Drive {
            amplitude: 0.0,
            frequency: 0.0,
            phase: 0.0,
            form: DriveForm::Sin,
            stop_time: Real::INFINITY,
        }
    }

    /// Dimensionless peak acceleration Gamma = A (2 pi f)^2 / g.
    pub fn gamma(&self, g: Real) -> Real {
        self.amplitude * (2.0 * PI * self.frequency).powi(2) / g
    }

    /// Period 1/f (infinite for no drive).
    pub fn period(&self) -> Real {
        1.0 / self.frequency
    }

    /// Position and velocity (z_c, dz_c/dt) of the box at time t.
    #[inline]
    pub fn at(&self, t: Real) -> (Real, Real) {
        if self.amplitude == 0.0 || self.frequency == 0.0 {
            return (0.0, 0.0);
        }
        let moving = t < self.stop_time;
        let te = if moving { t } else { self.stop_time };
        let w = 2.0 * PI * self.frequency;
        let (s, c) = (w * te + self.phase).sin_cos();
        let (z, v) = match self.form {
            DriveForm::Sin => (self.amplitude * s, self.amplitude * w * c),
            DriveForm::OneMinusCos => (self.amplitude * (1.0 - c), self.amplitude * w * s),
        };
        (z, if moving { v } else { 0.0 })
    }

    /// Checks the drive parameters.
    pub fn validate(&self) -> Result<(), DemError> {
        if !(self.amplitude >= 0.0 && self.amplitude.is_finite()) {
            return Err(DemError::range(
                "drive.amplitude",
                self.amplitude,
                "must be >= 0 and finite",
            ));
        }
        if !(self.frequency >= 0.0 && self.frequency.is_finite()) {
            return Err(DemError::range(
                "drive.frequency",
                self.frequency,
                "must be >= 0 and finite",
            ));
        }
        if !self.phase.is_finite() {
            return Err(DemError::range(
                "drive.phase",
                self.phase,
                "must be finite (radians)",
            ));
        }
        if self.stop_time.is_nan() || self.stop_time < 0.0 {
            return Err(DemError::range(
                "drive.stop_time",
                self.stop_time,
                "must be >= 0 (omit it for a drive that never stops)",
            ));
        }
        Ok(())
    }
}

/// The box: side walls at x = 0, Lx and y = 0, Ly; bottom plate at z = z_c; top board at z_c + height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Container {
    pub lx: Real,
    pub ly: Real,
    /// Height of the top board above the bottom plate (None: open top).
    pub height: Option<Real>,
    pub drive: Drive,
}

/// The six walls, in the order of the per-particle wall history slab.
pub const WALLS: usize = 6;

/// Index of each wall in the slab.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wall {
    Bottom = 0,
    Top = 1,
    X0 = 2,
    X1 = 3,
    Y0 = 4,
    Y1 = 5,
}

/// The unit normal of each wall, pointing into the box, in [`Wall`] order.
pub const WALL_NORMALS: [V3; WALLS] = [
    V3::new(0.0, 0.0, 1.0),
    V3::new(0.0, 0.0, -1.0),
    V3::new(1.0, 0.0, 0.0),
    V3::new(-1.0, 0.0, 0.0),
    V3::new(0.0, 1.0, 0.0),
    V3::new(0.0, -1.0, 0.0),
];

/// A name of each wall for messages, in [`Wall`] order.
pub const WALL_NAMES: [&str; WALLS] = [
    "bottom plate",
    "top board",
    "x = 0 side wall",
    "x = lx side wall",
    "y = 0 side wall",
    "y = ly side wall",
];

impl Container {
    /// Overlaps delta = r - gap (d) of a sphere of radius `r` at box-frame position `(x, y, zb)`
    /// (`zb` above the plate) with the six walls, in [`Wall`] order: positive when touching; an
    /// open top gives -infinity. The one wall geometry of the forces, energies and checks.
    #[inline]
    pub fn wall_overlaps(&self, x: Real, y: Real, zb: Real, r: Real) -> [Real; WALLS] {
        let top = self.height.map_or(Real::NEG_INFINITY, |h| r - (h - zb));
        [
            r - zb,
            top,
            r - x,
            r - (self.lx - x),
            r - y,
            r - (self.ly - y),
        ]
    }

    /// The smallest distance (d) from a box-frame point `(x, y, zb)` to a wall: a sphere of radius
    /// r there touches a wall when r exceeds it.
    #[inline(always)]
    pub fn clearance(&self, x: Real, y: Real, zb: Real) -> Real {
        let gap = min_fast(
            min_fast(min_fast(zb, x), self.lx - x),
            min_fast(y, self.ly - y),
        );
        self.height.map_or(gap, |h| min_fast(gap, h - zb))
    }

    /// Whether a sphere of radius `r` at box-frame `(x, y, zb)` touches any wall: the smallest gap
    /// below r, the same test as a positive [`Container::wall_overlaps`] in a third of the work.
    #[inline(always)]
    pub fn touches_a_wall(&self, x: Real, y: Real, zb: Real, r: Real) -> bool {
        r > self.clearance(x, y, zb)
    }

    /// Checks the geometry.
    pub fn validate(&self) -> Result<(), DemError> {
        for (k, v) in [("box.lx", self.lx), ("box.ly", self.ly)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(DemError::range(k, v, "must be > 0 and finite"));
            }
        }
        if let Some(h) = self.height {
            if !(h > 0.0 && h.is_finite()) {
                return Err(DemError::range(
                    "box.height",
                    h,
                    "must be > 0 and finite (omit it for an open top)",
                ));
            }
        }
        self.drive.validate()
    }
}
