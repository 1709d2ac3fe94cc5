//! Disk against a circular arc.

use super::Feature;
use crate::math::{Real, Vec2};
use std::f64::consts::PI;

/// Signed distance from the arc's circle, positive on the active side.
#[inline(always)]
pub fn signed_distance(centre: Vec2, radius: Real, inner: bool, p: Vec2) -> Real {
    let rho = (p - centre).norm();
    if inner {
        radius - rho
    } else {
        rho - radius
    }
}

/// The closest feature of the arc to `p`; a face's normal points to the active side (towards the
/// centre for an inner arc).
#[inline(always)]
pub fn closest(
    centre: Vec2,
    radius: Real,
    start_angle: Real,
    sweep: Real,
    inner: bool,
    p: Vec2,
) -> Feature {
    let rel = p - centre;
    let rho = rel.norm();
    let phi = rel.y.atan2(rel.x);
    let offset = (phi - start_angle).rem_euclid(2.0 * PI);
    if offset <= sweep && rho > 0.0 {
        let outward = rel / rho;
        if inner {
            Feature::Face {
                normal: -outward,
                signed: radius - rho,
            }
        } else {
            Feature::Face {
                normal: outward,
                signed: rho - radius,
            }
        }
    } else {
        // Nearer end node.
        let a = centre + radius * Vec2::new(start_angle.cos(), start_angle.sin());
        let b_angle = start_angle + sweep;
        let b = centre + radius * Vec2::new(b_angle.cos(), b_angle.sin());
        if (p - a).norm_squared() <= (p - b).norm_squared() {
            Feature::Node {
                point: a,
                is_start: true,
            }
        } else {
            Feature::Node {
                point: b,
                is_start: false,
            }
        }
    }
}
