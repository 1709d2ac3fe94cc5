//! Exact areas of a disk intersected with a rectangle or another disk.

use crate::math::{Real, Vec2};
use std::f64::consts::PI;

/// Integral of sqrt(r^2 - x^2).
fn chord_integral(r: Real, x: Real) -> Real {
    let x = x.clamp(-r, r);
    0.5 * (x * (r * r - x * x).max(0.0).sqrt() + r * r * (x / r).asin())
}

/// Area of the disk of radius r at the origin with X <= x and Y <= y.
fn quadrant_area(r: Real, x: Real, y: Real) -> Real {
    let xe = x.clamp(-r, r);
    if y <= -r || xe <= -r {
        return 0.0;
    }
    // integral over [a, b] (within [-r, xe]) of (k1 * s(X) + k0)
    let piece = |a: Real, b: Real, with_chord: Real, constant: Real| -> Real {
        let b = b.min(xe);
        if b <= a {
            return 0.0;
        }
        with_chord * (chord_integral(r, b) - chord_integral(r, a)) + constant * (b - a)
    };
    if y >= r {
        return piece(-r, r, 2.0, 0.0);
    }
    let xs = (r * r - y * y).sqrt();
    let outer = if y > 0.0 { 2.0 } else { 0.0 };
    piece(-r, -xs, outer, 0.0) + piece(-xs, xs, 1.0, y) + piece(xs, r, outer, 0.0)
}

/// Exact area of the disk (centre c, radius r) inside the rectangle [lo, hi].
pub fn disk_rect_overlap(c: Vec2, r: Real, lo: Vec2, hi: Vec2) -> Real {
    let (x0, x1, y0, y1) = (lo.x - c.x, hi.x - c.x, lo.y - c.y, hi.y - c.y);
    (quadrant_area(r, x1, y1) - quadrant_area(r, x0, y1) - quadrant_area(r, x1, y0)
        + quadrant_area(r, x0, y0))
    .max(0.0)
}

/// Exact area of the intersection of two disks (the lens).
pub fn disk_circle_overlap(c1: Vec2, r1: Real, c2: Vec2, r2: Real) -> Real {
    let d = (c1 - c2).norm();
    if d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        let r = r1.min(r2);
        return PI * r * r;
    }
    let a1 = ((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1))
        .clamp(-1.0, 1.0)
        .acos();
    let a2 = ((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2))
        .clamp(-1.0, 1.0)
        .acos();
    let k = ((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))
        .max(0.0)
        .sqrt();
    r1 * r1 * a1 + r2 * r2 * a2 - 0.5 * k
}
