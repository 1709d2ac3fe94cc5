//! Narrow phase: the closest feature of a wall element to a disk centre, with PFC's one-sided
//! semantics and end-point contacts. Disk-disk contacts are a centre distance and live in the
//! force kernel.

pub mod disk_arc;
pub mod disk_segment;

use crate::math::{Real, Vec2};
use crate::wall::{Shape, WallElement};

/// A wall feature near a disk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    /// Unit normal from the wall to the disk centre.
    pub normal: Vec2,
    /// Distance from the disk centre to the wall feature [m].
    pub distance: Real,
}

/// Signed distance of `p` from the element's active side (> 0 on the active side).
pub fn active_side_distance(e: &WallElement, p: Vec2) -> Real {
    match e.world {
        Shape::Segment { start, end } => disk_segment::signed_distance(start, end, p),
        Shape::Arc {
            centre,
            radius,
            inner,
            ..
        } => disk_arc::signed_distance(centre, radius, inner, p),
    }
}

/// The contact feature of element `index` for a disk centred at `p`, if the disk is on an active
/// side and the feature is closer than `range`.
pub fn wall_hit(elements: &[WallElement], index: usize, p: Vec2, range: Real) -> Option<WallHit> {
    let e = &elements[index];
    let feature = match e.world {
        Shape::Segment { start, end } => disk_segment::closest(start, end, p),
        Shape::Arc {
            centre,
            radius,
            start_angle,
            sweep,
            inner,
        } => disk_arc::closest(centre, radius, start_angle, sweep, inner, p),
    };
    match feature {
        Feature::Face { normal, signed } => {
            if signed > 0.0 && signed < range {
                Some(WallHit {
                    normal,
                    distance: signed,
                })
            } else if e.two_sided && signed < 0.0 && -signed < range {
                Some(WallHit {
                    normal: -normal,
                    distance: -signed,
                })
            } else {
                None
            }
        }
        Feature::Node { point, is_start } => {
            let owned = if is_start { e.owns_start } else { e.owns_end };
            if !owned {
                return None;
            }
            let d = p - point;
            let distance = d.norm();
            // A NaN distance is out of range.
            if distance.is_nan() || distance >= range || distance <= 0.0 {
                return None;
            }
            let neighbour = if is_start {
                e.start_neighbour
            } else {
                e.end_neighbour
            };
            let active = e.two_sided
                || active_side_distance(e, p) > 0.0
                || neighbour.is_some_and(|n| {
                    let ne = &elements[n as usize];
                    ne.two_sided || active_side_distance(ne, p) > 0.0
                });
            if active {
                Some(WallHit {
                    normal: d / distance,
                    distance,
                })
            } else {
                None
            }
        }
    }
}

/// The closest feature of an element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Feature {
    /// The interior of the segment or arc, with the active-side normal and signed distance.
    Face {
        /// Unit normal pointing to the active side.
        normal: Vec2,
        /// Signed distance (> 0 on the active side).
        signed: Real,
    },
    /// An end node.
    Node {
        /// The node.
        point: Vec2,
        /// Whether it is the start node.
        is_start: bool,
    },
}

/// Unsigned distance from `p` to the element (the whole segment or arc, either side); used to
/// select candidates, so that the one-sided rules are applied only when forces are computed.
pub fn element_distance(e: &WallElement, p: Vec2) -> Real {
    match e.world {
        Shape::Segment { start, end } => {
            let d = end - start;
            let t = ((p - start).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            (p - (start + t * d)).norm()
        }
        Shape::Arc {
            centre,
            radius,
            start_angle,
            sweep,
            ..
        } => {
            let rel = p - centre;
            let offset = (rel.y.atan2(rel.x) - start_angle).rem_euclid(2.0 * std::f64::consts::PI);
            if offset <= sweep {
                (rel.norm() - radius).abs()
            } else {
                let (a, b) = e.world.end_points();
                (p - a).norm().min((p - b).norm())
            }
        }
    }
}
