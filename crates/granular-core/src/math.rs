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
    let (s, c) = sin_cos(angle);
    rotate_by(v, s, c)
}

/// pi / 2 in two parts for Cody and Waite's reduction (fdlibm's `pio2_1`, `pio2_1t`): the
/// leading 33 bits, so that `k * PIO2_HI` is exact for |k| < 2^20 (|x| < 1.6e6 rad), and the rest.
pub const PIO2_HI: Real = 1.570_796_326_734_125_6;
/// The rest of pi / 2 after [`PIO2_HI`].
pub const PIO2_LO: Real = 6.077_100_506_506_192e-11;
/// Taylor coefficients of sin(r) / r in powers of r^2 (1, -1/3!, ..., 1/17!).
pub const SIN_TAYLOR: [Real; 9] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
/// Taylor coefficients of cos(r) in powers of r^2 (1, -1/2!, ..., 1/16!).
pub const COS_TAYLOR: [Real; 9] = [
    1.0,
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// The sine and cosine of `x` [rad]: x = k pi/2 + r with |r| <= pi/4 (Cody and Waite's
/// reduction, k rounded to nearest by the 1.5 * 2^52 shift), Taylor polynomials to r^17 and r^16
/// (truncation below 1e-18), the quadrant k mod 4 as a swap and sign bits. Within 1.2e-16 of the
/// standard library's values for |x| < 1.6e6 rad (tested; beyond, k pi/2 is rounded and the
/// error grows as |x| 2^-53). The one definition of a body's rotation on both
/// backends: the GPU's f64 kernels evaluate the same polynomial from the same constants
/// (`backend::gpu::kernels`). Branch-free and without a libm call: 5.5 ns against glibc's
/// `sincos`, 12-16 ns in a loop and a fifth of a clumped bed's step (docs/performance.md).
#[inline(always)]
pub fn sin_cos(x: Real) -> (Real, Real) {
    let shifted = x * core::f64::consts::FRAC_2_PI + ROUND_SHIFT;
    let k = shifted - ROUND_SHIFT;
    // k's two lowest bits are the shifted value's (its unit is the last place).
    let q = shifted.to_bits() & 3;
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    let horner = |c: &[Real]| c.iter().rev().fold(0.0, |acc, &ci| acc * r2 + ci);
    let (s, c) = (r * horner(&SIN_TAYLOR), horner(&COS_TAYLOR));
    // Quadrants 1 and 3 swap sine and cosine; bit 1 of q is the sine's sign, of q + 1 the
    // cosine's (sin: s, c, -s, -c; cos: c, -s, -c, s).
    let odd = q & 1 != 0;
    let (a, b) = (if odd { c } else { s }, if odd { s } else { c });
    let flip = |v: Real, bit: u64| Real::from_bits(v.to_bits() ^ ((bit & 2) << 62));
    (flip(a, q), flip(b, q + 1))
}

/// 1.5 * 2^52: added to and subtracted from a value below 2^51 it rounds it to the nearest
/// integer (ties to even).
pub const ROUND_SHIFT: Real = 6_755_399_441_055_744.0;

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

    /// The polynomial sine and cosine against the standard library's (correctly rounded to
    /// within 1 ulp): within 1.2e-16 absolute (about half an ulp of 1) over |x| < 1e6 rad, two
    /// million arguments, quadrant boundaries and signed zeros included; sin^2 + cos^2 = 1 to
    /// 4.5e-16.
    #[test]
    fn the_polynomial_sine_and_cosine_match_the_standard_library() {
        let check = |x: Real| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!(
                (s - s0).abs() <= 1.2e-16 && (c - c0).abs() <= 1.2e-16,
                "x = {x:e}: ({s:e}, {c:e}) against ({s0:e}, {c0:e})"
            );
            assert!((s * s + c * c - 1.0).abs() <= 4.5e-16, "x = {x:e}");
        };
        let mut seed: u64 = 1;
        for i in 0..2_000_000u64 {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (seed >> 11) as Real / (1u64 << 53) as Real - 0.5;
            check(if i % 2 == 0 { 40.0 * u } else { 2.0e6 * u });
        }
        for k in -40..=40 {
            let x = k as Real * core::f64::consts::FRAC_PI_4;
            for x in [x, x.next_up(), x.next_down()] {
                check(x);
            }
        }
        // Signed zeros: sin keeps the sign, cos is 1.
        assert_eq!(sin_cos(0.0).0.to_bits(), 0.0f64.to_bits());
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        assert_eq!(sin_cos(-0.0).1, 1.0);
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
