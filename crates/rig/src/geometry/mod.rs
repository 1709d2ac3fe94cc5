//! Rig geometry on [`granular_core::wall::WallSet`]: the glass box, the rig tilt, the blade and
//! the bucket, each a wall body with named parts.
//!
//! Segments are one-sided (active on the right walking from start to end). Tools are closed
//! outlines traversed with the solid on the left, so every face is active towards the material
//! outside the plate; the nodes of consecutive elements are shared (owned by one element), so
//! a disk at a corner makes one contact.

pub mod blade;
pub mod bucket;

pub use blade::{add_blade, BladeGeometry, BladeSpec};
pub use bucket::{add_bucket, BucketArm, BucketFace, BucketGeometry, BucketSpec};

use crate::error::{positive, Result, RigError};
use granular_core::body::MassModel;
use granular_core::math::{Real, Vec2};
use granular_core::state::SimParams;
use granular_core::wall::{VelocityProfile, WallMotion, WallSet};

/// Standard gravity [m/s^2].
pub const G: Real = 9.81;

/// The glass box of the rig (Sec. 3.1): 2200 mm long, 820 mm high, 200 mm between the panels
/// (the out-of-plane thickness of every particle).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigBox {
    /// Inside length along x [m].
    pub length: Real,
    /// Inside height [m].
    pub height: Real,
    /// Distance between the glass panels = particle thickness [m].
    pub thickness: Real,
}

impl Default for RigBox {
    fn default() -> Self {
        RigBox {
            length: 2.2,
            height: 0.82,
            thickness: 0.2,
        }
    }
}

impl RigBox {
    /// Adds the box as the fixed wall body `name` (parts "left", "floor", "right", active on the
    /// inside, the lower left inside corner at the origin). Returns the body id.
    pub fn add_to(&self, walls: &mut WallSet, name: &str, material: u32) -> Result<u32> {
        positive("rig.length", self.length)?;
        positive("rig.height", self.height)?;
        let body = walls.add_body(name, Vec2::zeros(), WallMotion::fixed())?;
        walls.add_box(
            body,
            material,
            Vec2::zeros(),
            Vec2::new(self.length, self.height),
            false,
        )?;
        Ok(body)
    }

    /// Simulation parameters for this rig at tilt `beta` [rad]: the gravity in rig axes and the
    /// disk mass model of thickness [`RigBox::thickness`]; the rest from `base`.
    pub fn params(&self, beta: Real, base: SimParams) -> SimParams {
        SimParams {
            gravity: rig_gravity(beta),
            mass_model: MassModel::Disk {
                thickness: self.thickness,
            },
            ..base
        }
    }
}

/// Gravity in rig axes for a rig tilted by `beta` [rad]:
/// (gx, gy) = (-g sin beta, -g cos beta), g = 9.81 m/s^2.
pub fn rig_gravity(beta: Real) -> Vec2 {
    Vec2::new(-G * beta.sin(), -G * beta.cos())
}

/// A tool built on a wall body: the body id and its parts (name, part id) in outline order.
#[derive(Debug, Clone, PartialEq)]
pub struct Tool {
    /// Wall body id.
    pub body: u32,
    /// (part name, part id in [`WallSet::parts`]).
    pub parts: Vec<(String, u32)>,
    /// Element ids of the outline, in order.
    pub elements: Vec<u32>,
}

impl Tool {
    /// The part id of a part name.
    pub fn part(&self, name: &str) -> Result<u32> {
        self.parts
            .iter()
            .find(|p| p.0 == name)
            .map(|p| p.1)
            .ok_or_else(|| RigError::invalid("part", name, "a part of the tool"))
    }
}

/// Checks that a trolley profile moves in x only (locked arm: vy = omega = 0).
pub(crate) fn check_x_only(profile: &VelocityProfile, what: &str) -> Result<()> {
    let ok = match profile {
        VelocityProfile::Constant { vy, omega, .. } => *vy == 0.0 && *omega == 0.0,
        VelocityProfile::PiecewiseLinear(p) => p.iter().all(|q| q[2] == 0.0 && q[3] == 0.0),
    };
    if ok {
        Ok(())
    } else {
        Err(RigError::invalid(
            format!("{what}.profile"),
            "vy or omega != 0",
            "an x-only trolley profile (locked arm)",
        ))
    }
}

/// Checks that a profile has no rotation.
pub(crate) fn check_no_rotation(profile: &VelocityProfile, what: &str) -> Result<()> {
    let ok = match profile {
        VelocityProfile::Constant { omega, .. } => *omega == 0.0,
        VelocityProfile::PiecewiseLinear(p) => p.iter().all(|q| q[3] == 0.0),
    };
    if ok {
        Ok(())
    } else {
        Err(RigError::invalid(
            format!("{what}.profile"),
            "omega != 0",
            "no rotation (attack angle fixed)",
        ))
    }
}

/// Collects the parts of a body in the order of their first element.
pub(crate) fn parts_of(walls: &WallSet, elements: &[u32]) -> Vec<(String, u32)> {
    let mut out: Vec<(String, u32)> = Vec::new();
    for &e in elements {
        let p = walls.elements[e as usize].part;
        if !out.iter().any(|q| q.1 == p) {
            out.push((walls.parts[p as usize].name.clone(), p));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gravity_in_rig_axes() {
        let g0 = rig_gravity(0.0);
        assert_eq!(g0, Vec2::new(0.0, -G));
        let b = 10f64.to_radians();
        let g = rig_gravity(b);
        assert!((g.norm() - G).abs() < 1e-12);
        assert!((g.x + G * b.sin()).abs() < 1e-12 && (g.y + G * b.cos()).abs() < 1e-12);
        // 30 deg: gx = -g/2 exactly (to round-off).
        assert!((rig_gravity(30f64.to_radians()).x + 0.5 * G).abs() < 1e-12);
    }

    #[test]
    fn box_is_closed_and_active_inside() {
        let mut w = WallSet::default();
        let rig = RigBox::default();
        let body = rig.add_to(&mut w, "rig", 0).unwrap();
        assert_eq!(body, 0);
        let names: Vec<_> = w.parts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["left", "floor", "right"]);
        // A disk inside near each wall touches it; one outside does not.
        let r = 0.005;
        for (p, inside) in [
            (Vec2::new(0.003, 0.4), true),
            (Vec2::new(1.1, 0.003), true),
            (Vec2::new(2.197, 0.4), true),
            (Vec2::new(-0.003, 0.4), false),
            (Vec2::new(1.1, -0.003), false),
            (Vec2::new(2.203, 0.4), false),
        ] {
            let hits = (0..w.elements.len())
                .filter(|&k| granular_core::narrow_phase::wall_hit(&w.elements, k, p, r).is_some())
                .count();
            assert_eq!(hits, usize::from(inside), "{p:?}");
        }
        let params = rig.params(0.2, SimParams::default());
        assert_eq!(params.mass_model.thickness(), 0.2);
        assert_eq!(params.gravity, rig_gravity(0.2));
    }
}
