//! Wall bodies, their parts and the wall set with its builders.

use super::element::{Shape, WallElement};
use super::motion::{DofMode, WallMotion};
use crate::error::{check_finite, check_non_negative, check_positive, GranularError, Result};
use crate::math::{omega_cross, Real, Vec2};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A named part of a wall body; loads are accumulated per part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// Part name (unique within its body).
    pub name: String,
    /// Owning body.
    pub body: u32,
    /// Force of this part on the material this step [N] (thesis sign convention).
    pub force: Vec2,
    /// Moment of that force about the body's reference point, counter-clockwise positive [N m].
    pub moment: Real,
}

/// A rigid wall body (a tool, a box, a servo plate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallBody {
    /// Name (unique).
    pub name: String,
    /// Reference point (centre of rotation; centre of mass of a dynamic body) [m].
    pub pos: Vec2,
    /// Rotation from the creation pose [rad].
    pub angle: Real,
    /// Velocity at the last half step [m/s].
    pub vel: Vec2,
    /// Angular velocity at the last half step [rad/s].
    pub omega: Real,
    /// Velocity of the half step before (for the mid-step velocity in the boundary work).
    pub vel_previous: Vec2,
    /// Angular velocity of the half step before.
    pub omega_previous: Real,
    /// How it moves.
    pub motion: WallMotion,
    /// Mass for free degrees of freedom [kg].
    pub mass: Real,
    /// Moment of inertia about the reference point for free rotation [kg m^2].
    pub inertia: Real,
    /// Applied force (e.g. the weight Wb hung on the bucket arm) [N].
    pub applied_force: Vec2,
    /// Applied moment [N m].
    pub applied_moment: Real,
    /// Whether gravity acts on the body's own mass.
    pub gravity: bool,
    /// Force of the body on the material this step [N].
    pub force: Vec2,
    /// Moment about `pos` of the body's force on the material this step [N m].
    pub moment: Real,
    /// Sum of the normal stiffnesses of the body's contacts this step (servo gain) [N/m].
    pub contact_stiffness: Real,
    /// Displacement of the reference point since creation [m].
    pub displacement: Vec2,
}

impl WallBody {
    /// Velocity of the material point of the body at `x`.
    #[inline(always)]
    pub fn velocity_at(&self, x: Vec2) -> Vec2 {
        self.vel + omega_cross(self.omega, x - self.pos)
    }

    /// Mid-step velocity of the point at `x` (average of the two half steps around the step).
    #[inline(always)]
    pub fn mid_velocity_at(&self, x: Vec2) -> Vec2 {
        let v = 0.5 * (self.vel + self.vel_previous);
        let w = 0.5 * (self.omega + self.omega_previous);
        v + omega_cross(w, x - self.pos)
    }
}

/// All wall bodies, parts and elements.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WallSet {
    /// Bodies.
    pub bodies: Vec<WallBody>,
    /// Parts of all bodies.
    pub parts: Vec<Part>,
    /// Elements of all bodies.
    pub elements: Vec<WallElement>,
}

impl WallSet {
    /// Adds a wall body with its reference point at `pos`.
    pub fn add_body(&mut self, name: &str, pos: Vec2, motion: WallMotion) -> Result<u32> {
        if name.is_empty() {
            return Err(GranularError::invalid(
                "walls[].name",
                "\"\"",
                "a non-empty name",
            ));
        }
        if self.bodies.iter().any(|b| b.name == name) {
            return Err(GranularError::invalid(
                "walls[].name",
                name,
                "unique wall body names",
            ));
        }
        check_finite(&format!("walls[{name}].x"), pos.x)?;
        check_finite(&format!("walls[{name}].y"), pos.y)?;
        motion.profile.validate(&format!("walls[{name}].motion"))?;
        for mode in [&motion.x, &motion.y] {
            if let DofMode::Servo(s) = mode {
                s.validate(&format!("walls[{name}].servo"))?;
            }
        }
        if let DofMode::Servo(_) = motion.rotation {
            return Err(GranularError::invalid(
                format!("walls[{name}].rotation"),
                "servo",
                "prescribed or free (servos act on translations)",
            ));
        }
        let v0 = motion.profile.at(0.0);
        self.bodies.push(WallBody {
            name: name.to_string(),
            pos,
            angle: 0.0,
            vel: Vec2::new(v0[0], v0[1]),
            omega: v0[2],
            vel_previous: Vec2::new(v0[0], v0[1]),
            omega_previous: v0[2],
            motion,
            mass: 0.0,
            inertia: 0.0,
            applied_force: Vec2::zeros(),
            applied_moment: 0.0,
            gravity: false,
            force: Vec2::zeros(),
            moment: 0.0,
            contact_stiffness: 0.0,
            displacement: Vec2::zeros(),
        });
        Ok(self.bodies.len() as u32 - 1)
    }

    /// Sets the mass properties and loads of a body with free degrees of freedom.
    pub fn set_dynamics(
        &mut self,
        body: u32,
        mass: Real,
        inertia: Real,
        applied_force: Vec2,
        applied_moment: Real,
        gravity: bool,
    ) -> Result<()> {
        let b = &mut self.bodies[body as usize];
        let name = b.name.clone();
        check_positive(&format!("walls[{name}].mass"), mass)?;
        if matches!(b.motion.rotation, DofMode::Free) {
            check_positive(&format!("walls[{name}].inertia"), inertia)?;
        } else {
            check_non_negative(&format!("walls[{name}].inertia"), inertia)?;
        }
        check_finite(&format!("walls[{name}].load.fx"), applied_force.x)?;
        check_finite(&format!("walls[{name}].load.fy"), applied_force.y)?;
        check_finite(&format!("walls[{name}].load.moment"), applied_moment)?;
        b.mass = mass;
        b.inertia = inertia;
        b.applied_force = applied_force;
        b.applied_moment = applied_moment;
        b.gravity = gravity;
        Ok(())
    }

    /// Index of a body by name.
    pub fn body_id(&self, name: &str) -> Result<u32> {
        self.bodies
            .iter()
            .position(|b| b.name == name)
            .map(|i| i as u32)
            .ok_or_else(|| GranularError::Unknown {
                what: "wall body",
                name: name.to_string(),
            })
    }

    /// Index of a part of a body (created if new).
    pub fn part_id(&mut self, body: u32, name: &str) -> u32 {
        if let Some(i) = self
            .parts
            .iter()
            .position(|p| p.body == body && p.name == name)
        {
            return i as u32;
        }
        self.parts.push(Part {
            name: name.to_string(),
            body,
            force: Vec2::zeros(),
            moment: 0.0,
        });
        self.parts.len() as u32 - 1
    }

    /// Index of an existing part by body and part name.
    pub fn find_part(&self, body: &str, part: &str) -> Result<u32> {
        let b = self.body_id(body)?;
        self.parts
            .iter()
            .position(|p| p.body == b && p.name == part)
            .map(|i| i as u32)
            .ok_or_else(|| GranularError::Unknown {
                what: "part",
                name: format!("{body}.{part}"),
            })
    }

    fn push_element(
        &mut self,
        body: u32,
        part: &str,
        material: u32,
        world: Shape,
        two_sided: bool,
    ) -> Result<u32> {
        let b = &self.bodies[body as usize];
        let (lo, hi) = world.bounds();
        for v in [lo.x, lo.y, hi.x, hi.y] {
            check_finite(&format!("walls[{}].{part}: coordinate", b.name), v)?;
        }
        // Stored in the body frame of the current pose.
        let local = world.in_body_frame(b.pos, b.angle);
        let part = self.part_id(body, part);
        self.elements.push(WallElement {
            body,
            part,
            material,
            local,
            world,
            two_sided,
            owns_start: true,
            owns_end: true,
            start_neighbour: None,
            end_neighbour: None,
        });
        Ok(self.elements.len() as u32 - 1)
    }

    /// Adds a segment (active on the right walking from `start` to `end`, unless two-sided).
    pub fn add_segment(
        &mut self,
        body: u32,
        part: &str,
        material: u32,
        start: Vec2,
        end: Vec2,
        two_sided: bool,
    ) -> Result<u32> {
        if (end - start).norm() <= 0.0 {
            return Err(GranularError::invalid(
                format!("walls[{}].{part}.segment", self.bodies[body as usize].name),
                format!("({}, {}) to ({}, {})", start.x, start.y, end.x, end.y),
                "two distinct end points",
            ));
        }
        self.push_element(
            body,
            part,
            material,
            Shape::Segment { start, end },
            two_sided,
        )
    }

    /// Adds an arc: centre, radius, start angle and counter-clockwise sweep [rad].
    pub fn add_arc(
        &mut self,
        body: u32,
        part: &str,
        material: u32,
        centre: Vec2,
        radius: Real,
        start_angle: Real,
        sweep: Real,
        inner: bool,
        two_sided: bool,
    ) -> Result<u32> {
        let name = format!("walls[{}].{part}", self.bodies[body as usize].name);
        check_positive(&format!("{name}.radius"), radius)?;
        check_finite(&format!("{name}.start_angle"), start_angle)?;
        if !(sweep > 0.0 && sweep <= 2.0 * PI) {
            return Err(GranularError::invalid(
                format!("{name}.sweep"),
                sweep,
                "0 < sweep <= 2 pi",
            ));
        }
        self.push_element(
            body,
            part,
            material,
            Shape::Arc {
                centre,
                radius,
                start_angle,
                sweep,
                inner,
            },
            two_sided,
        )
    }

    /// Links element `first`'s end node with element `second`'s start node: the node belongs
    /// to `first` only.
    pub fn join(&mut self, first: u32, second: u32) {
        self.elements[first as usize].end_neighbour = Some(second);
        self.elements[second as usize].start_neighbour = Some(first);
        self.elements[second as usize].owns_start = false;
    }

    /// Adds a polyline through `points` (closed: back to the first point); each segment is active
    /// on its right. Returns the element ids.
    pub fn add_polyline(
        &mut self,
        body: u32,
        part: &str,
        material: u32,
        points: &[Vec2],
        closed: bool,
        two_sided: bool,
    ) -> Result<Vec<u32>> {
        if points.len() < 2 {
            return Err(GranularError::invalid(
                format!("walls[{}].{part}.points", self.bodies[body as usize].name),
                points.len(),
                "at least 2 points",
            ));
        }
        let mut ids = Vec::new();
        let n = if closed {
            points.len()
        } else {
            points.len() - 1
        };
        for k in 0..n {
            let a = points[k];
            let b = points[(k + 1) % points.len()];
            ids.push(self.add_segment(body, part, material, a, b, two_sided)?);
        }
        for k in 1..ids.len() {
            self.join(ids[k - 1], ids[k]);
        }
        if closed && ids.len() > 1 {
            self.join(ids[ids.len() - 1], ids[0]);
        }
        Ok(ids)
    }

    /// An open box (floor and two side walls) active on the inside, from (x0, y0) to (x1, y1):
    /// parts "left", "floor", "right" (and "top" if `lid`).
    pub fn add_box(
        &mut self,
        body: u32,
        material: u32,
        lo: Vec2,
        hi: Vec2,
        lid: bool,
    ) -> Result<Vec<u32>> {
        if !(hi.x > lo.x && hi.y > lo.y) {
            return Err(GranularError::invalid(
                format!("walls[{}].box", self.bodies[body as usize].name),
                format!("({}, {}) to ({}, {})", lo.x, lo.y, hi.x, hi.y),
                "x1 > x0 and y1 > y0",
            ));
        }
        // Walking clockwise around the inside keeps the interior on the right.
        let ul = Vec2::new(lo.x, hi.y);
        let ll = lo;
        let lr = Vec2::new(hi.x, lo.y);
        let ur = hi;
        let left = self.add_segment(body, "left", material, ll, ul, false)?;
        let floor = self.add_segment(body, "floor", material, lr, ll, false)?;
        let right = self.add_segment(body, "right", material, ur, lr, false)?;
        self.join(right, floor);
        self.join(floor, left);
        let mut ids = vec![left, floor, right];
        if lid {
            let top = self.add_segment(body, "top", material, ul, ur, false)?;
            self.join(left, top);
            self.join(top, right);
            ids.push(top);
        }
        Ok(ids)
    }

    /// Recomputes the world geometry of every element from its body's pose.
    pub fn update_world(&mut self) {
        for e in &mut self.elements {
            let b = &self.bodies[e.body as usize];
            e.world = e.local.transformed(b.pos, b.angle);
        }
    }
}
