//! Disk against a segment.

use super::Feature;
use crate::math::{Real, Vec2};

/// Unit normal of the active side: the right of an observer walking from `start` to `end`.
#[inline(always)]
pub fn active_normal(start: Vec2, end: Vec2) -> Vec2 {
    let d = end - start;
    Vec2::new(d.y, -d.x) / d.norm()
}

/// Signed distance of `p` from the segment's line, positive on the active side.
#[inline(always)]
pub fn signed_distance(start: Vec2, end: Vec2, p: Vec2) -> Real {
    (p - start).dot(&active_normal(start, end))
}

/// The closest feature of the segment to `p`.
#[inline(always)]
pub fn closest(start: Vec2, end: Vec2, p: Vec2) -> Feature {
    let d = end - start;
    let t = (p - start).dot(&d) / d.norm_squared();
    if t <= 0.0 {
        Feature::Node {
            point: start,
            is_start: true,
        }
    } else if t >= 1.0 {
        Feature::Node {
            point: end,
            is_start: false,
        }
    } else {
        let normal = active_normal(start, end);
        Feature::Face {
            normal,
            signed: (p - start).dot(&normal),
        }
    }
}
