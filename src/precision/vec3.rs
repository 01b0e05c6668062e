//! A small generic 3-vector of a [`Real`] for the lowered tree and the reference marcher (glam is
//! f32/f64-specific).

use std::ops::{Add, Index, IndexMut, Mul, Neg, Sub};

use super::real::Real;

/// A 3-vector of a [`Real`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3<T> {
    /// x.
    pub x: T,
    /// y.
    pub y: T,
    /// z.
    pub z: T,
}

impl<T: Real> V3<T> {
    /// A vector of components.
    pub fn new(x: T, y: T, z: T) -> Self {
        V3 { x, y, z }
    }
    /// All components `v`.
    pub fn splat(v: T) -> Self {
        V3 { x: v, y: v, z: v }
    }
    /// Converted from a glam f64 vector.
    pub fn of(v: glam::DVec3) -> Self {
        V3::new(T::of(v.x), T::of(v.y), T::of(v.z))
    }
    /// Widened to a glam f64 vector.
    pub fn f64(self) -> glam::DVec3 {
        glam::DVec3::new(self.x.f64(), self.y.f64(), self.z.f64())
    }
    /// Dot product, summed x, y, z in order (as GLSL's `dot` is written out in the shaders).
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Euclidean length.
    pub fn length(self) -> T {
        self.dot(self).sqrt()
    }
    /// Unit vector (`v / length(v)`).
    pub fn normalize(self) -> Self {
        self * (T::one() / self.length())
    }
    /// Component-wise absolute value.
    pub fn abs(self) -> Self {
        V3::new(self.x.abs(), self.y.abs(), self.z.abs())
    }
    /// Component-wise maximum with a scalar.
    pub fn max_s(self, s: T) -> Self {
        V3::new(self.x.max(s), self.y.max(s), self.z.max(s))
    }
    /// Largest component.
    pub fn max_element(self) -> T {
        self.x.max(self.y.max(self.z))
    }
    /// Component-wise product.
    pub fn mul_v(self, o: Self) -> Self {
        V3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    /// True when every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

impl<T: Real> Add for V3<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<T: Real> Sub for V3<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<T: Real> Mul<T> for V3<T> {
    type Output = Self;
    fn mul(self, s: T) -> Self {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl<T: Real> Neg for V3<T> {
    type Output = Self;
    fn neg(self) -> Self {
        V3::new(-self.x, -self.y, -self.z)
    }
}
impl<T> Index<usize> for V3<T> {
    type Output = T;
    fn index(&self, i: usize) -> &T {
        match i {
            0 => &self.x,
            1 => &self.y,
            _ => &self.z,
        }
    }
}
impl<T> IndexMut<usize> for V3<T> {
    fn index_mut(&mut self, i: usize) -> &mut T {
        match i {
            0 => &mut self.x,
            1 => &mut self.y,
            _ => &mut self.z,
        }
    }
}
