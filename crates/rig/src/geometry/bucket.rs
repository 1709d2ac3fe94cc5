//! The bucket of Table G.1 / Fig. 3.10: a generic one-tooth dragline bucket without lip, a 2D
//! slice through its centre, dragged in +x with its opening facing +x, attack angle 0 (no
//! rotation).
//!
//! Local axes x'y' at the centre of the circular arc (Eqs. 3.22-3.25):
//! * part a, the back plate: inner face x' = -Ri, 0 <= y' <= H - Ri;
//! * part b, the arc: x'^2 + y'^2 = Ri^2, x' < 0, y' < 0;
//! * part c, the bottom plate: inner face y' = -Ri, 0 <= x' <= L - Ri;
//! * part d, the tooth: y' = -tan(at) x' + tan(at) (L - Ri) - Ri for
//!   L - Ri <= x' <= L - Ri + Lt cos(at) (Eq. 3.25: the tooth runs forward and down from the
//!   front end of the bottom plate into the material).
//!
//! L and H are inside dimensions (back plate's inner face to the tooth base; bottom plate's inner
//! face to the top of the back plate). Each plate has thickness t. Wall parts (Fig. 4.19): "tooth"
//! (both faces of the tooth), "bottom" (outside of the bottom plate, on the virgin material), "top"
//! (inside floor), "inner curve" and "outer curve" (the arc's two faces), "front" (inside face of
//! the back plate), and two parts the thesis does not list: "rim" (top edge of the back plate) and
//! "back" (outside face of the back plate).

use super::{check_no_rotation, parts_of, Tool};
use crate::error::{finite, positive, Result, RigError};
use granular_core::math::{Real, Vec2};
use granular_core::wall::{DofMode, VelocityProfile, WallMotion, WallSet};
use std::f64::consts::{FRAC_PI_2, PI};

/// Parameters of the bucket.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BucketSpec {
    /// L: inside length, back plate to tooth base [m].
    pub length: Real,
    /// H: inside height, bottom plate to the top of the back plate [m].
    pub height: Real,
    /// B: width (between the panels) [m].
    pub width: Real,
    /// Lt: tooth length [m].
    pub tooth_length: Real,
    /// at: tooth angle below the bottom plate's direction [deg].
    pub tooth_angle_deg: Real,
    /// Ri: inner radius of the arc [m] (not given in the thesis).
    pub inner_radius: Real,
    /// Plate thickness t [m] (not given in the thesis).
    pub thickness: Real,
    /// The transducer point O in the arc-centre frame (Fig. 3.10: O = (-x'm, y'm)) [m].
    pub transducer_point: Vec2,
}

impl Default for BucketSpec {
    /// Table G.1: L = H = 220 mm, B = 200 mm, Lt = 42 mm, at = 40 deg; assumed Ri = 60 mm, t = 6 mm
    /// and O on the arm 100 mm above the back plate's top, above the middle of the floor.
    fn default() -> Self {
        BucketSpec {
            length: 0.22,
            height: 0.22,
            width: 0.2,
            tooth_length: 0.042,
            tooth_angle_deg: 40.0,
            inner_radius: 0.06,
            thickness: 0.006,
            transducer_point: Vec2::new(0.5 * 0.22 - 0.06, 0.22 - 0.06 + 0.1),
        }
    }
}

impl BucketSpec {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        positive("bucket.length", self.length)?;
        positive("bucket.height", self.height)?;
        positive("bucket.width", self.width)?;
        positive("bucket.tooth_length", self.tooth_length)?;
        positive("bucket.inner_radius", self.inner_radius)?;
        positive("bucket.thickness", self.thickness)?;
        finite("bucket.transducer_point.x", self.transducer_point.x)?;
        finite("bucket.transducer_point.y", self.transducer_point.y)?;
        if !(self.tooth_angle_deg > 0.0 && self.tooth_angle_deg < 90.0) {
            return Err(RigError::invalid(
                "bucket.tooth_angle_deg",
                self.tooth_angle_deg,
                "0 < at < 90",
            ));
        }
        if self.inner_radius >= self.length.min(self.height) {
            return Err(RigError::invalid(
                "bucket.inner_radius",
                self.inner_radius,
                "Ri < min(L, H)",
            ));
        }
        if self.tooth_length * self.tooth_angle_deg.to_radians().sin() <= self.thickness {
            return Err(RigError::invalid(
                "bucket.tooth_length",
                self.tooth_length,
                "a tooth reaching below the bottom plate (Lt sin at > t)",
            ));
        }
        Ok(())
    }

    /// The geometry with the arc centre at `arc_centre` (world).
    pub fn geometry(&self, arc_centre: Vec2) -> BucketGeometry {
        BucketGeometry {
            spec: *self,
            arc_centre,
        }
    }
}

/// How the bucket's arm moves.
#[derive(Debug, Clone, PartialEq)]
pub enum BucketArm {
    /// Both translations prescribed by the profile (omega must be 0).
    Prescribed(VelocityProfile),
    /// x prescribed by the trolley profile (vy, omega = 0); y free, carrying the weight Wb hung on
    /// the arm, acting along gravity in rig axes: Wb (-sin beta, -cos beta) (its x part is taken by
    /// the trolley).
    FreeVertical {
        /// Trolley profile (x only).
        profile: VelocityProfile,
        /// Wb [N].
        weight: Real,
        /// Mass of the moving arm and bucket [kg] (e.g. Wb / g).
        mass: Real,
        /// Rig tilt beta [rad].
        beta: Real,
    },
}

/// A face of the bucket's inner outline on which a resultant can act (Eqs. 3.22-3.25).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BucketFace {
    /// Part a: inner face of the back plate.
    BackPlate,
    /// Part b: inner arc.
    Arc,
    /// Part c: inner face of the bottom plate.
    Bottom,
    /// Part d: upper face of the tooth.
    Tooth,
}

/// The bucket's geometry: the spec and the arc centre in world (rig) coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BucketGeometry {
    /// Parameters.
    pub spec: BucketSpec,
    /// Centre of the arc, origin of x'y' [m].
    pub arc_centre: Vec2,
}

impl BucketGeometry {
    fn ri(&self) -> Real {
        self.spec.inner_radius
    }
    /// Tooth angle [rad].
    pub fn tooth_angle(&self) -> Real {
        self.spec.tooth_angle_deg.to_radians()
    }
    /// The geometry when the bucket's wall body has its reference point (O) at `body_pos`.
    pub fn at_body_position(&self, body_pos: Vec2) -> BucketGeometry {
        BucketGeometry {
            spec: self.spec,
            arc_centre: body_pos - self.spec.transducer_point,
        }
    }
    /// World position of a point given in x'y'.
    pub fn world(&self, local: Vec2) -> Vec2 {
        self.arc_centre + local
    }
    /// Local (x'y') position of a world point.
    pub fn local(&self, world: Vec2) -> Vec2 {
        world - self.arc_centre
    }
    /// Tooth base on the floor (the lip), local.
    pub fn lip(&self) -> Vec2 {
        Vec2::new(self.spec.length - self.ri(), -self.ri())
    }
    /// Tooth tip, local.
    pub fn tooth_tip(&self) -> Vec2 {
        let a = self.tooth_angle();
        self.lip() + self.spec.tooth_length * Vec2::new(a.cos(), -a.sin())
    }

    /// Inside area At of the bucket: the L x H rectangle less the corner outside the arc,
    /// L H - Ri^2 (1 - pi / 4) [m^2].
    pub fn inner_area(&self) -> Real {
        let ri = self.ri();
        self.spec.length * self.spec.height - ri * ri * (1.0 - 0.25 * PI)
    }

    /// Inside volume At B [m^3].
    pub fn inner_volume(&self) -> Real {
        self.inner_area() * self.spec.width
    }

    /// The vertical extent (y'_lo, y'_hi) of the inside area At at x' (local), if any.
    pub fn inner_interval(&self, x: Real) -> Option<(Real, Real)> {
        let ri = self.ri();
        if !(x >= -ri && x <= self.spec.length - ri) {
            return None;
        }
        let lo = if x < 0.0 {
            -(ri * ri - x * x).max(0.0).sqrt()
        } else {
            -ri
        };
        Some((lo, self.spec.height - ri))
    }

    /// Slope angle [rad], to the rig x axis, of the repose-limited surface of the material that
    /// stays in the bucket when it is lifted out without rotation at rig tilt `beta`: the surface
    /// at the repose angle `repose` to the true horizontal, through the lip, rising towards the
    /// back: repose + beta (rig x points uphill).
    pub fn repose_line_angle(beta: Real, repose: Real) -> Real {
        repose + beta
    }

    /// The vertical extent of the reduced area Ar (Fig. 6.24(a)) at x': At below the repose line
    /// y' = -Ri + tan(repose + beta) (L - Ri - x') (all of At where repose + beta >= 90 deg).
    pub fn reduced_interval(&self, x: Real, beta: Real, repose: Real) -> Option<(Real, Real)> {
        let (lo, hi) = self.inner_interval(x)?;
        let gamma = Self::repose_line_angle(beta, repose);
        let hi = if gamma >= FRAC_PI_2 {
            hi
        } else {
            let lip = self.lip();
            hi.min(lip.y + gamma.tan() * (lip.x - x))
        };
        (hi > lo).then_some((lo, hi))
    }

    /// Area of a region given by its vertical intervals over x' in [-Ri, L - Ri], integrated
    /// numerically (midpoint rule, `strips` strips; used for Ar and to check At).
    pub fn region_area(
        &self,
        strips: usize,
        interval: impl Fn(Real) -> Option<(Real, Real)>,
    ) -> Real {
        let (x0, x1) = (-self.ri(), self.spec.length - self.ri());
        let h = (x1 - x0) / strips as Real;
        (0..strips)
            .map(|k| {
                interval(x0 + (k as Real + 0.5) * h).map_or(0.0, |(lo, hi)| (hi - lo).max(0.0) * h)
            })
            .sum()
    }

    /// Reduced area Ar [m^2] for tilt `beta` and repose angle `repose` [rad].
    pub fn reduced_area(&self, beta: Real, repose: Real) -> Real {
        self.region_area(20_000, |x| self.reduced_interval(x, beta, repose))
    }

    /// Area of a disk (centre `c`, radius `r`, world) inside a region given by vertical intervals
    /// in local x' (e.g. [`BucketGeometry::inner_interval`]). Integrated over x = cx + r sin(phi)
    /// in `strips` strips of phi, so that a disk wholly inside is integrated to round-off and a
    /// clipped one to O(strips^-2).
    pub fn disk_area_in(
        &self,
        c: Vec2,
        r: Real,
        strips: usize,
        interval: impl Fn(Real) -> Option<(Real, Real)>,
    ) -> Real {
        let c = self.local(c);
        let h = PI / strips as Real;
        let mut area = 0.0;
        for k in 0..strips {
            let phi = -FRAC_PI_2 + (k as Real + 0.5) * h;
            let x = c.x + r * phi.sin();
            let half = r * phi.cos();
            if let Some((lo, hi)) = interval(x) {
                let len = (hi.min(c.y + half) - lo.max(c.y - half)).max(0.0);
                area += len * r * phi.cos() * h;
            }
        }
        area
    }

    /// The points where the line of action of the resultant (Fx, Fy) with moment `m` about O meets
    /// the inner outline (Eqs. 3.18-3.29): tan(theta) = Fy / Fx, Lm = M / F, the foot of the
    /// perpendicular from O at (Lm sin theta - x'm, y'm - Lm cos theta) (Eq. 3.20), intersected with
    /// parts a-d within their ranges. Local coordinates, ordered along the outline from the back
    /// plate to the tooth. Empty for a zero force or a line that misses the outline.
    pub fn application_points(&self, f: Vec2, m: Real) -> Vec<(BucketFace, Vec2)> {
        let fm = f.norm();
        if fm.is_nan() || fm <= 0.0 {
            return Vec::new();
        }
        let u = f / fm;
        let lm = m / fm;
        let o = self.spec.transducer_point;
        let q = o + lm * Vec2::new(u.y, -u.x);
        let (ri, l, hh) = (self.ri(), self.spec.length, self.spec.height);
        let tol = 1e-12 * (l + hh);
        let mut out = Vec::new();
        // a: x' = -Ri.
        if u.x.abs() > 1e-15 {
            let p = q + ((-ri - q.x) / u.x) * u;
            if p.y >= -tol && p.y <= hh - ri + tol {
                out.push((BucketFace::BackPlate, Vec2::new(-ri, p.y)));
            }
        }
        // b: |q + lambda u| = Ri with x', y' <= 0.
        let bq = q.dot(&u);
        let disc = bq * bq - (q.norm_squared() - ri * ri);
        if disc >= 0.0 {
            let mut pts: Vec<Vec2> = [-bq - disc.sqrt(), -bq + disc.sqrt()]
                .iter()
                .map(|&lam| q + lam * u)
                .filter(|p| p.x <= tol && p.y <= tol)
                .collect();
            // Along the arc from the back plate (angle pi) to the floor (3 pi / 2).
            pts.sort_by(|a, b| b.y.partial_cmp(&a.y).unwrap());
            pts.dedup_by(|a, b| (*a - *b).norm() < tol);
            out.extend(pts.into_iter().map(|p| (BucketFace::Arc, p)));
        }
        // c: y' = -Ri.
        if u.y.abs() > 1e-15 {
            let p = q + ((-ri - q.y) / u.y) * u;
            if p.x >= -tol && p.x <= l - ri + tol {
                out.push((BucketFace::Bottom, Vec2::new(p.x, -ri)));
            }
        }
        // d: the tooth's upper face from the lip to the tip.
        let (a0, a1) = (self.lip(), self.tooth_tip());
        let d = a1 - a0;
        let den = granular_core::math::cross(u, d);
        if den.abs() > 1e-15 {
            let mu = granular_core::math::cross(u, q - a0) / den;
            if (-1e-12..=1.0 + 1e-12).contains(&mu) {
                out.push((BucketFace::Tooth, a0 + mu * d));
            }
        }
        out
    }
}

/// Adds the bucket as the wall body `name` (reference point at O) with the arc centre at
/// `arc_centre` (world). Returns the tool and its geometry.
pub fn add_bucket(
    walls: &mut WallSet,
    name: &str,
    material: u32,
    spec: &BucketSpec,
    arc_centre: Vec2,
    arm: BucketArm,
) -> Result<(Tool, BucketGeometry)> {
    spec.validate()?;
    let g = spec.geometry(arc_centre);
    let (motion, dynamics) = match arm {
        BucketArm::Prescribed(profile) => {
            check_no_rotation(&profile, name)?;
            (
                WallMotion {
                    profile,
                    ..Default::default()
                },
                None,
            )
        }
        BucketArm::FreeVertical {
            profile,
            weight,
            mass,
            beta,
        } => {
            super::check_x_only(&profile, name)?;
            crate::error::finite("bucket.weight", weight)?;
            positive("bucket.mass", mass)?;
            (
                WallMotion {
                    profile,
                    x: DofMode::Prescribed,
                    y: DofMode::Free,
                    rotation: DofMode::Prescribed,
                },
                Some((mass, weight * Vec2::new(-beta.sin(), -beta.cos()))),
            )
        }
    };
    let body = walls.add_body(name, g.world(spec.transducer_point), motion)?;
    if let Some((mass, load)) = dynamics {
        walls.set_dynamics(body, mass, 0.0, load, 0.0, false)?;
    }
    let (ri, t) = (spec.inner_radius, spec.thickness);
    let (l, h) = (spec.length, spec.height);
    let w = |x: Real, y: Real| g.world(Vec2::new(x, y));
    let lip = g.world(g.lip());
    let tip = g.world(g.tooth_tip());
    let base_low = w(l - ri, -ri - t);
    let c = g.arc_centre;
    let e = vec![
        walls.add_segment(body, "bottom", material, w(0.0, -ri - t), base_low, false)?,
        walls.add_segment(body, "tooth", material, base_low, tip, false)?,
        walls.add_segment(body, "tooth", material, tip, lip, false)?,
        walls.add_segment(body, "top", material, lip, w(0.0, -ri), false)?,
        walls.add_arc(
            body,
            "inner curve",
            material,
            c,
            ri,
            PI,
            FRAC_PI_2,
            true,
            false,
        )?,
        walls.add_segment(body, "front", material, w(-ri, 0.0), w(-ri, h - ri), false)?,
        walls.add_segment(
            body,
            "rim",
            material,
            w(-ri, h - ri),
            w(-ri - t, h - ri),
            false,
        )?,
        walls.add_segment(
            body,
            "back",
            material,
            w(-ri - t, h - ri),
            w(-ri - t, 0.0),
            false,
        )?,
        walls.add_arc(
            body,
            "outer curve",
            material,
            c,
            ri + t,
            PI,
            FRAC_PI_2,
            false,
            false,
        )?,
    ];
    walls.join(e[0], e[1]);
    walls.join(e[1], e[2]);
    walls.join(e[2], e[3]);
    // The floor ends where the inner arc ends (3 pi / 2); the arc starts where the back plate's
    // inner face starts (pi): link those nodes by hand (owned by the floor and the arc).
    {
        let (top, arc, front) = (e[3] as usize, e[4] as usize, e[5] as usize);
        walls.elements[top].end_neighbour = Some(e[4]);
        walls.elements[arc].end_neighbour = Some(e[3]);
        walls.elements[arc].owns_end = false;
        walls.elements[arc].start_neighbour = Some(e[5]);
        walls.elements[front].start_neighbour = Some(e[4]);
        walls.elements[front].owns_start = false;
    }
    walls.join(e[5], e[6]);
    walls.join(e[6], e[7]);
    walls.join(e[7], e[8]);
    walls.join(e[8], e[0]);
    let parts = parts_of(walls, &e);
    Ok((
        Tool {
            body,
            parts,
            elements: e,
        },
        g,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use granular_core::math::cross;
    use granular_core::narrow_phase::wall_hit;

    fn bucket() -> (WallSet, Tool, BucketGeometry) {
        let mut w = WallSet::default();
        let (tool, g) = add_bucket(
            &mut w,
            "bucket",
            0,
            &BucketSpec::default(),
            Vec2::new(0.4, 0.5),
            BucketArm::FreeVertical {
                profile: VelocityProfile::Constant {
                    vx: 0.01,
                    vy: 0.0,
                    omega: 0.0,
                },
                weight: 138.3,
                mass: 138.3 / 9.81,
                beta: 10f64.to_radians(),
            },
        )
        .unwrap();
        (w, tool, g)
    }

    #[test]
    fn outline_and_parts() {
        let (w, tool, g) = bucket();
        let names: Vec<_> = tool.parts.iter().map(|p| p.0.as_str()).collect();
        assert_eq!(
            names,
            [
                "bottom",
                "tooth",
                "top",
                "inner curve",
                "front",
                "rim",
                "back",
                "outer curve"
            ]
        );
        // The outline is closed: each element ends where the next starts (arcs run the other way
        // round for the inner curve).
        let ends: Vec<_> = tool
            .elements
            .iter()
            .map(|&e| w.elements[e as usize].world.end_points())
            .collect();
        let close = |a: Vec2, b: Vec2| (a - b).norm() < 1e-14;
        for k in 0..9 {
            let next = (k + 1) % 9;
            let (end, start) = match (k, next) {
                (3, 4) => (ends[3].1, ends[4].1),
                (4, 5) => (ends[4].0, ends[5].0),
                _ => (ends[k].1, ends[next].0),
            };
            assert!(close(end, start), "{k} -> {next}");
        }
        // Table G.1 dimensions: L from the back plate's inner face to the tooth base, H from the
        // floor to the top of the back plate; tooth 42 mm at 40 deg down from the floor's front.
        let lip = g.world(g.lip());
        let front = ends[5];
        assert!((lip.x - front.0.x - 0.22).abs() < 1e-14);
        assert!((front.1.y - lip.y - 0.22).abs() < 1e-14);
        let tooth = g.world(g.tooth_tip()) - lip;
        assert!((tooth.norm() - 0.042).abs() < 1e-15);
        assert!((tooth.y.atan2(tooth.x) + 40f64.to_radians()).abs() < 1e-12);
        // Free vertical arm with Wb along gravity in rig axes.
        let b = &w.bodies[tool.body as usize];
        assert!(matches!(b.motion.y, DofMode::Free));
        assert!((b.applied_force.y + 138.3 * 10f64.to_radians().cos()).abs() < 1e-12);
        assert_eq!(b.pos, g.world(BucketSpec::default().transducer_point));
        assert_eq!(g.at_body_position(b.pos), g);
    }

    #[test]
    fn every_face_is_active_on_its_material_side_only() {
        let (w, tool, g) = bucket();
        // Smaller than half the plate thickness, so a disk at the rim's middle touches the rim only.
        let r = 0.0025;
        let ri = 0.06;
        let t = 0.006;
        let at = 40f64.to_radians();
        let lip = g.lip();
        let tip = g.tooth_tip();
        let low = Vec2::new(0.22 - ri, -ri - t);
        let d = (45f64 + 180.0).to_radians();
        let unit = |v: Vec2| v.normalize();
        // (element index, a point on the face (local), the outward normal there)
        let cases = [
            (0, Vec2::new(0.05, -ri - t), Vec2::new(0.0, -1.0)),
            (
                1,
                0.5 * (low + tip),
                unit(Vec2::new(-(tip - low).y, (tip - low).x)) * -1.0,
            ),
            (2, 0.5 * (lip + tip), Vec2::new(at.sin(), at.cos())),
            (3, Vec2::new(0.08, -ri), Vec2::new(0.0, 1.0)),
            (
                4,
                ri * Vec2::new(d.cos(), d.sin()),
                -Vec2::new(d.cos(), d.sin()),
            ),
            (5, Vec2::new(-ri, 0.08), Vec2::new(1.0, 0.0)),
            (6, Vec2::new(-ri - 0.5 * t, 0.16), Vec2::new(0.0, 1.0)),
            (7, Vec2::new(-ri - t, 0.08), Vec2::new(-1.0, 0.0)),
            (
                8,
                (ri + t) * Vec2::new(d.cos(), d.sin()),
                Vec2::new(d.cos(), d.sin()),
            ),
        ];
        for (k, on, out) in cases {
            let e = tool.elements[k] as usize;
            let p = g.world(on + 0.5 * r * out);
            let hit = wall_hit(&w.elements, e, p, r).unwrap_or_else(|| panic!("face {k}"));
            assert!(
                (hit.normal - out).norm() < 1e-9,
                "face {k}: {:?}",
                hit.normal
            );
            assert!((hit.distance - 0.5 * r).abs() < 1e-12, "face {k}");
            let all = (0..w.elements.len())
                .filter(|&j| wall_hit(&w.elements, j, p, r).is_some())
                .count();
            assert_eq!(all, 1, "face {k}");
            // Inside the plate (behind the face): this face makes no contact.
            let q = g.world(on - 0.4 * t.min(0.002) * out);
            assert!(wall_hit(&w.elements, e, q, r).is_none(), "face {k} behind");
        }
        // The material-facing inner faces point into the bucket's inside area.
        for k in [3usize, 4, 5] {
            let (_, on, out) = cases[k];
            let p = on + 0.01 * out;
            let (lo, hi) = g.inner_interval(p.x).unwrap();
            assert!(p.y > lo && p.y < hi, "{k}");
        }
        // One contact at the convex tooth tip (the node is owned by one face).
        let p = g.world(tip + 0.5 * r * Vec2::new(1.0, -0.2).normalize());
        let all = (0..w.elements.len())
            .filter(|&j| wall_hit(&w.elements, j, p, r).is_some())
            .count();
        assert_eq!(all, 1);
    }

    #[test]
    fn inside_area_and_volume() {
        let (_, _, g) = bucket();
        let at = g.inner_area();
        let exact = 0.22 * 0.22 - 0.06 * 0.06 * (1.0 - PI / 4.0);
        assert!((at - exact).abs() < 1e-15);
        // Numerical integration of the interval description agrees.
        let num = g.region_area(200_000, |x| g.inner_interval(x));
        assert!((num - at).abs() < 1e-8 * at, "{num} vs {at}");
        // 9.5e-3 m^3: smaller than L H B = 9.68e-3 m^3 (Table G.1's 13.1e-3 is not this outline).
        assert!((g.inner_volume() - exact * 0.2).abs() < 1e-15);
        assert!(g.inner_volume() < 0.22 * 0.22 * 0.2);
    }

    #[test]
    fn reduced_area_closed_forms() {
        let (_, _, g) = bucket();
        let (l, ri) = (0.22, 0.06);
        // beta = 10, repose = 28: the repose line meets the back plate's inner face above the arc:
        // Ar = L^2 tan(gamma) / 2 - Ri^2 (1 - pi / 4).
        let (beta, rep) = (10f64.to_radians(), 28f64.to_radians());
        let gamma = beta + rep;
        let exact = 0.5 * l * l * gamma.tan() - ri * ri * (1.0 - PI / 4.0);
        let ar = g.reduced_area(beta, rep);
        assert!((ar - exact).abs() < 1e-6 * exact, "{ar} vs {exact}");
        // Steep enough: all of At stays.
        let ar = g.reduced_area(40f64.to_radians(), 50f64.to_radians());
        assert!((ar - g.inner_area()).abs() < 1e-6 * g.inner_area());
        // Ar grows with beta.
        assert!(g.reduced_area(20f64.to_radians(), rep) > g.reduced_area(0.0, rep));
    }

    #[test]
    fn disk_areas_inside() {
        let (_, _, g) = bucket();
        let r = 0.008;
        let inner = |x| g.inner_interval(x);
        // Wholly inside: pi r^2 to round-off.
        let a = g.disk_area_in(g.world(Vec2::new(0.05, 0.05)), r, 64, inner);
        assert!((a - PI * r * r).abs() < 1e-12 * PI * r * r);
        // Centred on the back plate's inner face: half.
        let a = g.disk_area_in(g.world(Vec2::new(-0.06, 0.08)), r, 256, inner);
        assert!((a - 0.5 * PI * r * r).abs() < 1e-4 * PI * r * r, "{a}");
        // Centred on the inner arc (radius 60 mm >> r): half to O(r / Ri) curvature, here the
        // exact lens area of the disk and the circle of radius Ri.
        let c = 0.06 * Vec2::new((1.25 * PI).cos(), (1.25 * PI).sin());
        let a = g.disk_area_in(g.world(c), r, 512, inner);
        let lens = granular_core::measure::disk_circle_overlap(c, r, Vec2::zeros(), 0.06);
        assert!((a - lens).abs() < 1e-4 * PI * r * r, "{a} vs {lens}");
        // Outside: zero.
        assert_eq!(
            g.disk_area_in(g.world(Vec2::new(0.3, 0.05)), r, 64, inner),
            0.0
        );
    }

    #[test]
    fn application_point_on_each_face() {
        let (_, _, g) = bucket();
        let o = g.spec.transducer_point;
        let cases = [
            (
                BucketFace::BackPlate,
                Vec2::new(-0.06, 0.05),
                Vec2::new(1.0, -0.3),
            ),
            (
                BucketFace::Arc,
                0.06 * Vec2::new((1.3 * PI).cos(), (1.3 * PI).sin()),
                Vec2::new(1.0, 0.4),
            ),
            (
                BucketFace::Bottom,
                Vec2::new(0.1, -0.06),
                Vec2::new(0.3, -1.0),
            ),
            (
                BucketFace::Tooth,
                0.5 * (g.lip() + g.tooth_tip()),
                Vec2::new(1.0, -0.2),
            ),
        ];
        for (face, p, dir) in cases {
            let f = 120.0 * dir.normalize();
            let m = cross(p - o, f);
            let pts = g.application_points(f, m);
            assert!(
                pts.iter()
                    .any(|(k, q)| *k == face && (q - p).norm() < 1e-12),
                "{face:?}: {pts:?}"
            );
            // Every point returned lies on the line of action: (q - O) x F = M.
            for (_, q) in &pts {
                assert!((cross(q - o, f) - m).abs() < 1e-9 * m.abs().max(1.0));
            }
        }
        assert!(g.application_points(Vec2::zeros(), 1.0).is_empty());
    }
}
