//! The scenario's blades and buckets as the rig crate's tools: their kind, specification, outline
//! and bounds (for the build, the validation and the analyses).

use super::*;

/// What a tool name refers to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ToolKind {
    /// A `[[blades]]` entry (locked arm: x only).
    Blade,
    /// A `[[buckets]]` entry on a free vertical arm (x only prescribed).
    FreeBucket,
    /// A `[[buckets]]` entry with both translations prescribed.
    PrescribedBucket,
}

/// The kind of the blade or bucket called `name`, if there is one.
pub fn tool_kind(s: &Scenario, name: &str) -> Option<ToolKind> {
    if s.blades.iter().any(|b| b.name == name) {
        return Some(ToolKind::Blade);
    }
    s.buckets.iter().find(|b| b.name == name).map(|b| {
        if b.arm == ArmName::Prescribed {
            ToolKind::PrescribedBucket
        } else {
            ToolKind::FreeBucket
        }
    })
}

/// The rig's blade parameters of a `[[blades]]` entry.
pub fn blade_spec(b: &BladeSection) -> rig::geometry::BladeSpec {
    rig::geometry::BladeSpec {
        height: b.height,
        rake_deg: b.alpha_deg,
        depth: b.depth,
        thickness: b.thickness,
        transducer_standoff: b.transducer_standoff,
        transducer_offset: b.transducer_offset,
    }
}

/// The rig's bucket parameters of a `[[buckets]]` entry (Table G.1 where a key is absent).
pub fn bucket_spec(b: &BucketSection) -> rig::geometry::BucketSpec {
    let d = rig::geometry::BucketSpec::default();
    rig::geometry::BucketSpec {
        length: b.length.unwrap_or(d.length),
        height: b.height.unwrap_or(d.height),
        width: b.width.unwrap_or(d.width),
        tooth_length: b.tooth_length.unwrap_or(d.tooth_length),
        tooth_angle_deg: b.tooth_angle_deg.unwrap_or(d.tooth_angle_deg),
        inner_radius: b.inner_radius.unwrap_or(d.inner_radius),
        thickness: b.thickness.unwrap_or(d.thickness),
        transducer_point: b
            .transducer_point
            .map(|q| granular_core::math::Vec2::new(q[0], q[1]))
            .unwrap_or(d.transducer_point),
    }
}

/// A blade's outline (its four corners in order) at its creation pose.
pub fn blade_outline(b: &BladeSection) -> [granular_core::math::Vec2; 4] {
    blade_spec(b).geometry(b.tip_x, b.surface_y).corners
}

/// Bounding box `[[x0, y0], [x1, y1]]` of a blade's outline at its creation pose.
pub fn blade_bounds(b: &BladeSection) -> [[f64; 2]; 2] {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for c in blade_outline(b) {
        lo = [lo[0].min(c.x), lo[1].min(c.y)];
        hi = [hi[0].max(c.x), hi[1].max(c.y)];
    }
    [lo, hi]
}

/// Bounding box of a bucket's outline at its creation pose.
pub fn bucket_bounds(b: &BucketSection) -> [[f64; 2]; 2] {
    let spec = bucket_spec(b);
    let g = spec.geometry(granular_core::math::Vec2::new(
        b.arc_centre[0],
        b.arc_centre[1],
    ));
    let (ri, t) = (spec.inner_radius, spec.thickness);
    let tip = g.world(g.tooth_tip());
    let lo = g.world(granular_core::math::Vec2::new(-ri - t, -ri - t));
    let top = g.world(granular_core::math::Vec2::new(0.0, spec.height - ri));
    [[lo.x, lo.y.min(tip.y)], [tip.x, top.y]]
}
