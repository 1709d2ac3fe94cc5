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
    rotate_by(v, s, c)
}

/// Rotates `v` by the angle whose sine and cosine are `s` and `c` (the same bits as [`rotate`]
/// of that angle).
#[inline(always)]
pub fn rotate_by(v: Vec2, s: Real, c: Real) -> Vec2 {
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Whether `p` lies inside the closed polygon `outline` (corners in order, either sense; the
/// even-odd rule, so a point on an edge may count either way).
pub fn polygon_contains(outline: &[Vec2], p: Vec2) -> bool {
    let mut inside = false;
    let n = outline.len();
    for i in 0..n {
        let (a, b) = (outline[i], outline[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// Area of a simple polygon (the shoelace formula; positive either sense).
pub fn polygon_area(outline: &[Vec2]) -> Real {
    let n = outline.len();
    (0..n)
        .map(|i| cross(outline[i], outline[(i + 1) % n]))
        .sum::<Real>()
        .abs()
        * 0.5
}

/// The part of a convex polygon inside the axis-aligned rectangle `[lo, hi]`
/// (Sutherland-Hodgman clipping against the rectangle's four sides).
pub fn clip_to_rect(outline: &[Vec2], lo: Vec2, hi: Vec2) -> Vec<Vec2> {
    // Each side: inside when `side(p) >= 0`.
    let sides: [&dyn Fn(Vec2) -> Real; 4] =
        [&|p| p.x - lo.x, &|p| hi.x - p.x, &|p| p.y - lo.y, &|p| {
            hi.y - p.y
        }];
    let mut poly = outline.to_vec();
    for side in sides {
        let input = std::mem::take(&mut poly);
        let n = input.len();
        for i in 0..n {
            let (a, b) = (input[i], input[(i + 1) % n]);
            let (da, db) = (side(a), side(b));
            if da >= 0.0 {
                poly.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                poly.push(a + (b - a) * (da / (da - db)));
            }
        }
    }
    poly
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: Real, y: Real) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn a_raked_plate_clipped_by_a_rectangle_keeps_the_area_inside_it() {
        // A parallelogram: base 0.01 wide on y = 0, leaning 1 in x per 1 in y, 0.5 high.
        let plate = [v(0.0, 0.0), v(0.01, 0.0), v(0.51, 0.5), v(0.5, 0.5)];
        assert!((polygon_area(&plate) - 0.005).abs() < 1e-15);
        // Below y = 0.2: a parallelogram 0.01 wide and 0.2 high.
        let low = clip_to_rect(&plate, v(-1.0, -1.0), v(1.0, 0.2));
        assert!((polygon_area(&low) - 0.002).abs() < 1e-15, "{low:?}");
        // Right of x = 0.255 (the middle): half the plate, by symmetry about its centre.
        let right = clip_to_rect(&plate, v(0.255, -1.0), v(1.0, 1.0));
        assert!((polygon_area(&right) - 0.0025).abs() < 1e-15);
        // Entirely outside: nothing; entirely inside: the whole plate.
        assert!(clip_to_rect(&plate, v(2.0, 2.0), v(3.0, 3.0)).len() < 3);
        let all = clip_to_rect(&plate, v(-1.0, -1.0), v(1.0, 1.0));
        assert!((polygon_area(&all) - 0.005).abs() < 1e-15);
    }

    #[test]
    fn points_inside_and_outside_a_raked_plate() {
        let plate = [v(0.0, 0.0), v(0.01, 0.0), v(0.51, 0.5), v(0.5, 0.5)];
        assert!(polygon_contains(&plate, v(0.255, 0.25)));
        assert!(polygon_contains(&plate, v(0.005, 0.001)));
        // Under the plate's lower face and above its upper one.
        assert!(!polygon_contains(&plate, v(0.3, 0.25)));
        assert!(!polygon_contains(&plate, v(0.2, 0.25)));
        assert!(!polygon_contains(&plate, v(0.005, -0.001)));
        // The same with the corners in the other sense.
        let reversed: Vec<Vec2> = plate.iter().rev().copied().collect();
        assert!(polygon_contains(&reversed, v(0.255, 0.25)));
        assert!(!polygon_contains(&reversed, v(0.3, 0.25)));
    }
}
