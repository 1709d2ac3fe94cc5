//! The flat blade (Sec. 3.3, Fig. 3.5-3.6): height H along the face, rake angle alpha of the face
//! from the horizontal (90 deg vertical; below 90 the blade leans back, its top behind the tip, as
//! in `soil-mech`), immersed depth h of the bottom edge below the free surface, plate thickness.
//!
//! Frame: `s = (-cos alpha, sin alpha)` runs up the face from the bottom edge, `n = (sin alpha,
//! cos alpha)` is the front normal (towards the material ahead). The front face runs from the tip
//! `T` (front bottom corner) to `T + H s`; the back face is `t` behind it. The wall body's reference
//! point is the transducer point O on the tube axis, `O = T + l_o s - L2 n` (`l_o` = H + standoff),
//! so the body's moment is the moment M about O that the transducer measures.

use super::{check_x_only, parts_of, Tool};
use crate::error::{finite, positive, Result, RigError};
use granular_core::math::{cross, polygon_area, Real, Vec2};
use granular_core::wall::{DofMode, VelocityProfile, WallMotion, WallSet};

/// Parameters of a blade.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BladeSpec {
    /// Blade height H along the face [m].
    pub height: Real,
    /// Rake angle alpha of the face from the horizontal [deg] (0 < alpha <= 90 typical; < 180).
    pub rake_deg: Real,
    /// Immersed depth h of the bottom edge below the free surface [m].
    pub depth: Real,
    /// Plate thickness [m].
    pub thickness: Real,
    /// Distance along the tube axis from the top edge of the blade to the transducer point O [m].
    pub transducer_standoff: Real,
    /// Distance L2 from the tube axis to the blade's front face (the axis lies behind the face) [m].
    pub transducer_offset: Real,
}

impl Default for BladeSpec {
    /// H = 400 mm, alpha = 90 deg, h = 200 mm, 10 mm plate, O 100 mm above the top edge on a tube
    /// axis 75 mm behind the face (the thesis gives no transducer dimensions; these are assumed).
    fn default() -> Self {
        BladeSpec {
            height: 0.4,
            rake_deg: 90.0,
            depth: 0.2,
            thickness: 0.01,
            transducer_standoff: 0.1,
            transducer_offset: 0.075,
        }
    }
}

impl BladeSpec {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        positive("blade.height", self.height)?;
        positive("blade.thickness", self.thickness)?;
        finite("blade.depth", self.depth)?;
        finite("blade.transducer_standoff", self.transducer_standoff)?;
        finite("blade.transducer_offset", self.transducer_offset)?;
        if !(self.rake_deg > 0.0 && self.rake_deg < 180.0) {
            return Err(RigError::invalid(
                "blade.rake_deg",
                self.rake_deg,
                "0 < alpha < 180",
            ));
        }
        Ok(())
    }

    /// Rake angle [rad].
    pub fn alpha(&self) -> Real {
        self.rake_deg.to_radians()
    }

    /// The blade's geometry with its tip at x = `tip_x` and depth h below the surface at
    /// y = `surface_y`.
    pub fn geometry(&self, tip_x: Real, surface_y: Real) -> BladeGeometry {
        let a = self.alpha();
        let s = Vec2::new(-a.cos(), a.sin());
        let n = Vec2::new(a.sin(), a.cos());
        let tip = Vec2::new(tip_x, surface_y - self.depth);
        let l_o = self.height + self.transducer_standoff;
        BladeGeometry {
            height: self.height,
            alpha: a,
            depth: self.depth,
            tip,
            s,
            n,
            corners: [
                tip,
                tip + self.height * s,
                tip + self.height * s - self.thickness * n,
                tip - self.thickness * n,
            ],
            l_o,
            l2: self.transducer_offset,
            transducer_point: tip + l_o * s - self.transducer_offset * n,
        }
    }
}

/// The blade's geometry in world (rig) coordinates at its creation pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BladeGeometry {
    /// H [m].
    pub height: Real,
    /// alpha [rad].
    pub alpha: Real,
    /// h [m].
    pub depth: Real,
    /// Front bottom corner (the tip, the bottom edge) [m].
    pub tip: Vec2,
    /// Unit vector up the face.
    pub s: Vec2,
    /// Unit front normal.
    pub n: Vec2,
    /// Outline corners: front bottom, front top, back top, back bottom (counter-clockwise).
    pub corners: [Vec2; 4],
    /// Distance along the face direction from the tip to the transducer section [m].
    pub l_o: Real,
    /// L2: distance of the tube axis behind the front face [m].
    pub l2: Real,
    /// The transducer point O [m].
    pub transducer_point: Vec2,
}

impl BladeGeometry {
    /// The same geometry translated by `d` (the tool's displacement).
    pub fn translated(&self, d: Vec2) -> BladeGeometry {
        let mut g = *self;
        g.tip += d;
        for c in &mut g.corners {
            *c += d;
        }
        g.transducer_point += d;
        g
    }

    /// Normal and shear components (Fn along `n`, Fs along `s`, up the face) of a force.
    /// Fn = (Fx + Fs cos alpha) / sin alpha (the thesis's Eq. 3.17 with Fs measured up the face).
    pub fn normal_shear(&self, f: Vec2) -> (Real, Real) {
        (f.dot(&self.n), f.dot(&self.s))
    }

    /// Distance a along the face from the bottom edge at which the line of action of the force
    /// `f` with moment `m` about O meets the front face's line (Eq. 3.11-3.12:
    /// M = Fn L1 + Fs L2, a = l_o - L1). `None` if the force has no normal component.
    pub fn application_distance(&self, f: Vec2, m: Real) -> Option<Real> {
        let sf = cross(self.s, f);
        if sf.abs() < 1e-300 {
            return None;
        }
        // M = (T + a s - O) x F.
        Some((m - cross(self.tip - self.transducer_point, f)) / sf)
    }

    /// Height of the application point above the bottom edge as a fraction of the immersed depth
    /// h (vertical heights: a sin alpha / h).
    pub fn application_fraction_of_depth(&self, f: Vec2, m: Real) -> Option<Real> {
        self.application_distance(f, m)
            .map(|a| a * self.alpha.sin() / self.depth)
    }

    /// Area of the blade's cross-section (H x t) [m^2].
    pub fn section_area(&self) -> Real {
        polygon_area(&self.corners)
    }
}

/// Adds a blade as the wall body `name` with parts "front", "top", "back", "bottom"; the arm is
/// locked (y and rotation held) and x follows `profile`, which must have vy = omega = 0.
pub fn add_blade(
    walls: &mut WallSet,
    name: &str,
    material: u32,
    spec: &BladeSpec,
    tip_x: Real,
    surface_y: Real,
    profile: VelocityProfile,
) -> Result<(Tool, BladeGeometry)> {
    spec.validate()?;
    check_x_only(&profile, name)?;
    let g = spec.geometry(tip_x, surface_y);
    let motion = WallMotion {
        profile,
        x: DofMode::Prescribed,
        y: DofMode::Prescribed,
        rotation: DofMode::Prescribed,
    };
    let body = walls.add_body(name, g.transducer_point, motion)?;
    let c = g.corners;
    let names = ["front", "top", "back", "bottom"];
    let mut elements = Vec::with_capacity(4);
    for k in 0..4 {
        elements.push(walls.add_segment(body, names[k], material, c[k], c[(k + 1) % 4], false)?);
    }
    for k in 0..4 {
        walls.join(elements[k], elements[(k + 1) % 4]);
    }
    let parts = parts_of(walls, &elements);
    Ok((
        Tool {
            body,
            parts,
            elements,
        },
        g,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use granular_core::narrow_phase::wall_hit;

    fn blade(alpha: Real, h: Real) -> (WallSet, Tool, BladeGeometry) {
        let mut w = WallSet::default();
        let spec = BladeSpec {
            rake_deg: alpha,
            depth: h,
            ..Default::default()
        };
        let (tool, g) = add_blade(
            &mut w,
            "blade",
            0,
            &spec,
            0.5,
            0.6,
            VelocityProfile::Constant {
                vx: 0.01,
                vy: 0.0,
                omega: 0.0,
            },
        )
        .unwrap();
        (w, tool, g)
    }

    #[test]
    fn outline_follows_alpha_and_depth() {
        for alpha in [60.0, 70.0, 80.0, 90.0] {
            for h in [0.1, 0.2, 0.35] {
                let (w, tool, g) = blade(alpha, h);
                let a = Real::to_radians(alpha);
                // Tip h below the surface, at the given x.
                assert!((g.tip - Vec2::new(0.5, 0.6 - h)).norm() < 1e-15);
                // Top of the front face at (-H cos alpha, H sin alpha) from the tip.
                let top = g.corners[1] - g.tip;
                assert!((top - 0.4 * Vec2::new(-a.cos(), a.sin())).norm() < 1e-14);
                // Face at alpha from the horizontal, back face parallel at t.
                assert!((top.y.atan2(-top.x) - a).abs() < 1e-12);
                let back = g.corners[2] - g.corners[3];
                assert!((back - top).norm() < 1e-14);
                assert!(((g.corners[3] - g.tip).norm() - 0.01).abs() < 1e-15);
                assert!((g.section_area() - 0.4 * 0.01).abs() < 1e-15);
                // Four parts, in outline order; element geometry matches the corners.
                let names: Vec<_> = tool.parts.iter().map(|p| p.0.as_str()).collect();
                assert_eq!(names, ["front", "top", "back", "bottom"]);
                for (k, &e) in tool.elements.iter().enumerate() {
                    let (s0, s1) = w.elements[e as usize].world.end_points();
                    assert!((s0 - g.corners[k]).norm() < 1e-15);
                    assert!((s1 - g.corners[(k + 1) % 4]).norm() < 1e-15);
                }
                // The reference point is O.
                assert_eq!(w.bodies[tool.body as usize].pos, g.transducer_point);
            }
        }
    }

    #[test]
    fn faces_active_towards_the_material_only() {
        for alpha in [60.0, 90.0] {
            let (w, tool, g) = blade(alpha, 0.2);
            let r = 0.004;
            let mid = |k: usize| 0.5 * (g.corners[k] + g.corners[(k + 1) % 4]);
            // Outward normals of front, top, back, bottom.
            let normals = [g.n, g.s, -g.n, -g.s];
            for (k, &e) in tool.elements.iter().enumerate() {
                let out = normals[k];
                let p = mid(k) + 0.5 * r * out;
                let hit = wall_hit(&w.elements, e as usize, p, r).expect("active side");
                assert!((hit.normal - out).norm() < 1e-12);
                assert!((hit.distance - 0.5 * r).abs() < 1e-12);
                // Just inside the plate: no contact from this face.
                let q = mid(k) - 0.001 * out;
                assert!(wall_hit(&w.elements, e as usize, q, r).is_none());
                // Total hits of a disk near the middle of each face: exactly one.
                let n_hits = (0..w.elements.len())
                    .filter(|&j| wall_hit(&w.elements, j, p, r).is_some())
                    .count();
                assert_eq!(n_hits, 1);
            }
            // At the convex tip corner, one contact (node owned by one element).
            let p = g.tip + 0.5 * r * (g.n - g.s).normalize();
            let n_hits = (0..w.elements.len())
                .filter(|&j| wall_hit(&w.elements, j, p, r).is_some())
                .count();
            assert_eq!(n_hits, 1);
        }
    }

    #[test]
    fn application_distance_and_components() {
        let (_, _, g) = blade(70.0, 0.2);
        let a = g.alpha;
        for (fnn, fs, dist) in [(100.0, -20.0, 0.07), (50.0, 10.0, 0.12), (80.0, 0.0, 0.0)] {
            let f = fnn * g.n + fs * g.s;
            let p = g.tip + dist * g.s;
            let m = cross(p - g.transducer_point, f);
            let (n2, s2) = g.normal_shear(f);
            assert!((n2 - fnn).abs() < 1e-12 && (s2 - fs).abs() < 1e-12);
            // Eq. 3.17 (Fs up the face): Fn = (Fx + Fs cos alpha) / sin alpha.
            assert!(((f.x + fs * a.cos()) / a.sin() - fnn).abs() < 1e-11);
            // Eq. 3.11: M = Fn L1 + Fs L2 with L1 = l_o - a.
            assert!((m - (fnn * (g.l_o - dist) + fs * g.l2)).abs() < 1e-11);
            let got = g.application_distance(f, m).unwrap();
            assert!((got - dist).abs() < 1e-12);
            let frac = g.application_fraction_of_depth(f, m).unwrap();
            assert!((frac - dist * a.sin() / 0.2).abs() < 1e-12);
        }
        assert!(g.application_distance(5.0 * g.s, 1.0).is_none());
    }

    #[test]
    fn locked_arm_rejects_vertical_motion() {
        let mut w = WallSet::default();
        let err = add_blade(
            &mut w,
            "blade",
            0,
            &BladeSpec::default(),
            0.5,
            0.6,
            VelocityProfile::Constant {
                vx: 0.01,
                vy: 0.001,
                omega: 0.0,
            },
        );
        assert!(err.is_err());
    }
}
