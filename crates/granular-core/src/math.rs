//! Scalar and vector types and the few 2D helpers the pipeline needs.

/// The floating-point type of the CPU backend.
pub type Real = f64;
/// A 2D vector (nalgebra).
pub type Vec2 = nalgebra::Vector2<Real>;

/// The z component of the 3D cross product of two planar vectors.
#[inline(always)]
pub fn cross(a: Vec2, b: Vec2) -> Real {
    a.x * b.y - a.y * b.x
}

/// `omega x r` for an angular velocity about z and a planar lever arm.
#[inline(always)]
pub fn omega_cross(omega: Real, r: Vec2) -> Vec2 {
    Vec2::new(-omega * r.y, omega * r.x)
}

/// The unit tangent obtained by rotating `n` by +90 degrees.
#[inline(always)]
pub fn perp(n: Vec2) -> Vec2 {
    Vec2::new(-n.y, n.x)
}

/// Rotates `v` by `angle` radians counter-clockwise.
#[inline(always)]
pub fn rotate(v: Vec2, angle: Real) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}
