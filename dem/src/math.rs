//! Scalar and 3-vector aliases for the DEM: a plain `Copy` vector, laid out as three f64.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// The scalar type of the engine.
pub type Real = f64;

/// The smaller of a and b in one instruction (minsd), for the hot loop: unlike `f64::min` it
/// does not look for NaN (a NaN `b` gives `a`; a NaN sphere is the health check's business).
#[inline(always)]
pub fn min_fast(a: Real, b: Real) -> Real {
    if b < a {
        b
    } else {
        a
    }
}

/// The larger of a and b in one instruction (maxsd); a NaN `b` gives `a`, as `f64::max` does.
#[inline(always)]
pub fn max_fast(a: Real, b: Real) -> Real {
    if b > a {
        b
    } else {
        a
    }
}

/// A 3-vector (x, y, z); z is vertical (gravity along -z).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct V3 {
    pub x: Real,
    pub y: Real,
    pub z: Real,
}

impl V3 {
    pub const ZERO: V3 = V3 {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    pub const EZ: V3 = V3 {
        x: 0.0,
        y: 0.0,
        z: 1.0,
    };

    #[inline(always)]
    pub const fn new(x: Real, y: Real, z: Real) -> V3 {
        V3 { x, y, z }
    }
    #[inline(always)]
    pub fn dot(self, o: V3) -> Real {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn cross(self, o: V3) -> V3 {
        V3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    #[inline(always)]
    pub fn norm2(self) -> Real {
        self.dot(self)
    }
    #[inline(always)]
    pub fn norm(self) -> Real {
        self.norm2().sqrt()
    }
    /// Horizontal speed squared, vx^2 + vy^2.
    #[inline(always)]
    pub fn h2(self) -> Real {
        self.x * self.x + self.y * self.y
    }
    pub fn to_array(self) -> [Real; 3] {
        [self.x, self.y, self.z]
    }
}

impl Add for V3 {
    type Output = V3;
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl Sub for V3 {
    type Output = V3;
    #[inline(always)]
    fn sub(self, o: V3) -> V3 {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Neg for V3 {
    type Output = V3;
    #[inline(always)]
    fn neg(self) -> V3 {
        V3::new(-self.x, -self.y, -self.z)
    }
}
impl Mul<Real> for V3 {
    type Output = V3;
    #[inline(always)]
    fn mul(self, s: Real) -> V3 {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl Mul<V3> for Real {
    type Output = V3;
    #[inline(always)]
    fn mul(self, v: V3) -> V3 {
        v * self
    }
}
impl Div<Real> for V3 {
    type Output = V3;
    #[inline(always)]
    fn div(self, s: Real) -> V3 {
        V3::new(self.x / s, self.y / s, self.z / s)
    }
}
impl AddAssign for V3 {
    #[inline(always)]
    fn add_assign(&mut self, o: V3) {
        self.x += o.x;
        self.y += o.y;
        self.z += o.z;
    }
}
impl SubAssign for V3 {
    #[inline(always)]
    fn sub_assign(&mut self, o: V3) {
        self.x -= o.x;
        self.y -= o.y;
        self.z -= o.z;
    }
}

/// Serde for a float that JSON holds as null when it is not finite (read back as NaN).
pub mod nan_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}
