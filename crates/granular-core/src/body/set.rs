//! The body and pebble sets (structure-of-arrays).

use super::clump::ClumpTemplate;
use crate::contact::MaterialTable;
use crate::error::{check_finite, check_positive, GranularError, Result};
use crate::math::{rotate, Real, Vec2};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Degree-of-freedom bit: x translation fixed.
pub const DOF_X: u8 = 1;
/// Degree-of-freedom bit: y translation fixed.
pub const DOF_Y: u8 = 2;
/// Degree-of-freedom bit: rotation fixed.
pub const DOF_ROT: u8 = 4;

/// How a disk's mass and inertia follow from its radius and density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MassModel {
    /// A cylinder of the given thickness [m]: m = rho pi r^2 t, I = m r^2 / 2 (PFC2D).
    Disk {
        /// Out-of-plane thickness [m] (PFC2D's default is 1 m; the thesis uses 0.2 m).
        thickness: Real,
    },
    /// A sphere: m = 4/3 rho pi r^3, I = 2/5 m r^2 (single disks only).
    Sphere,
}

impl Default for MassModel {
    fn default() -> Self {
        MassModel::Disk { thickness: 1.0 }
    }
}

impl MassModel {
    /// The out-of-plane thickness used for stresses and porosity (1 m for spheres: per unit depth).
    pub fn thickness(&self) -> Real {
        match self {
            MassModel::Disk { thickness } => *thickness,
            MassModel::Sphere => 1.0,
        }
    }
}

/// Rigid bodies (balls and clumps): pose, half-step velocities, mass properties.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct BodySet {
    /// Centre of mass [m].
    pub pos: Vec<Vec2>,
    /// Orientation [rad].
    pub angle: Vec<Real>,
    /// Velocity at the last half step [m/s].
    pub vel: Vec<Vec2>,
    /// Angular velocity at the last half step [rad/s].
    pub omega: Vec<Real>,
    /// Mass [kg].
    pub mass: Vec<Real>,
    /// Moment of inertia about the centre of mass [kg m^2].
    pub inertia: Vec<Real>,
    /// Contact force resultant of the last step [N].
    pub force: Vec<Vec2>,
    /// Contact moment resultant about the centre of mass of the last step [N m].
    pub torque: Vec<Real>,
    /// Fixed degrees of freedom (bits [`DOF_X`], [`DOF_Y`], [`DOF_ROT`]).
    pub fixed: Vec<u8>,
    /// External force applied to the body every step, e.g. the side-panel friction of the rig
    /// (the energy ledger books its work as `applied`) [N].
    pub applied_force: Vec<Vec2>,
    /// External moment about the centre of mass [N m].
    pub applied_torque: Vec<Real>,
    /// First pebble of each body; the pebbles of body b are `pebble_start[b]..pebble_start[b+1]`.
    pub pebble_start: Vec<u32>,
    /// A stable identifier (creation order), never reused: the same body keeps it when others
    /// are removed.
    pub id: Vec<u64>,
    /// The id the next body added gets.
    pub next_id: u64,
}

impl BodySet {
    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// The pebble range of a body.
    pub fn pebbles(&self, b: usize) -> std::ops::Range<usize> {
        self.pebble_start[b] as usize..self.pebble_start[b + 1] as usize
    }
}

/// The disks that make contacts. Kinematics are copies of their body's, updated every step.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PebbleSet {
    /// Centre [m].
    pub pos: Vec<Vec2>,
    /// Velocity of the centre at the last half step [m/s].
    pub vel: Vec<Vec2>,
    /// Angular velocity (the body's) [rad/s].
    pub omega: Vec<Real>,
    /// Radius [m].
    pub radius: Vec<Real>,
    /// Material id.
    pub material: Vec<u32>,
    /// Owning body.
    pub body: Vec<u32>,
    /// Offset from the body's centre of mass in the body frame [m].
    pub offset: Vec<Vec2>,
    /// Contact force on the pebble this step [N].
    pub force: Vec<Vec2>,
    /// Contact moment about the pebble centre this step [N m].
    pub torque: Vec<Real>,
}

impl PebbleSet {
    /// Number of pebbles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

/// Calls `$f(&mut array, $arg)` on every per-body array of a [`BodySet`] (`pebble_start` and
/// `next_id` are not one per body). The one list that renumbering and removal go through; the
/// destructuring is exhaustive, so a new field does not compile until it is placed here or
/// named as not per body.
macro_rules! for_each_body_array {
    ($set:expr, $f:ident, $arg:expr) => {{
        let $crate::body::BodySet {
            pos,
            angle,
            vel,
            omega,
            mass,
            inertia,
            force,
            torque,
            fixed,
            applied_force,
            applied_torque,
            id,
            pebble_start: _,
            next_id: _,
        } = &mut $set;
        $f(pos, $arg);
        $f(angle, $arg);
        $f(vel, $arg);
        $f(omega, $arg);
        $f(mass, $arg);
        $f(inertia, $arg);
        $f(force, $arg);
        $f(torque, $arg);
        $f(fixed, $arg);
        $f(applied_force, $arg);
        $f(applied_torque, $arg);
        $f(id, $arg);
    }};
}
pub(crate) use for_each_body_array;

/// Calls `$f(&mut array, $arg)` on every per-pebble array of a [`PebbleSet`] (exhaustive, as
/// [`for_each_body_array`]).
macro_rules! for_each_pebble_array {
    ($set:expr, $f:ident, $arg:expr) => {{
        let $crate::body::PebbleSet {
            pos,
            vel,
            omega,
            radius,
            material,
            body,
            offset,
            force,
            torque,
        } = &mut $set;
        $f(pos, $arg);
        $f(vel, $arg);
        $f(omega, $arg);
        $f(radius, $arg);
        $f(material, $arg);
        $f(body, $arg);
        $f(offset, $arg);
        $f(force, $arg);
        $f(torque, $arg);
    }};
}
pub(crate) use for_each_pebble_array;

/// Both sets, kept consistent by the adders.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Bodies.
    pub bodies: BodySet,
    /// Pebbles.
    pub pebbles: PebbleSet,
}

impl Particles {
    fn push_body(&mut self, pos: Vec2, angle: Real, mass: Real, inertia: Real) -> usize {
        let b = &mut self.bodies;
        if b.pebble_start.is_empty() {
            b.pebble_start.push(0);
        }
        // Ids are never reused, also after bodies were removed.
        let id = b.next_id;
        b.next_id += 1;
        b.pos.push(pos);
        b.angle.push(angle);
        b.vel.push(Vec2::zeros());
        b.omega.push(0.0);
        b.mass.push(mass);
        b.inertia.push(inertia);
        b.force.push(Vec2::zeros());
        b.torque.push(0.0);
        b.fixed.push(0);
        b.applied_force.push(Vec2::zeros());
        b.applied_torque.push(0.0);
        b.id.push(id);
        b.pos.len() - 1
    }

    fn push_pebble(&mut self, body: usize, offset: Vec2, radius: Real, material: u32) {
        let b = &self.bodies;
        let p = &mut self.pebbles;
        p.pos.push(b.pos[body] + rotate(offset, b.angle[body]));
        p.vel.push(Vec2::zeros());
        p.omega.push(0.0);
        p.radius.push(radius);
        p.material.push(material);
        p.body.push(body as u32);
        p.offset.push(offset);
        p.force.push(Vec2::zeros());
        p.torque.push(0.0);
        let n = p.pos.len() as u32;
        *self.bodies.pebble_start.last_mut().unwrap() = n;
    }

    /// Adds a single disk ("ball"); returns the body index.
    pub fn add_disk(
        &mut self,
        table: &MaterialTable,
        material: u32,
        pos: Vec2,
        radius: Real,
        mass_model: MassModel,
    ) -> Result<usize> {
        check_positive("disk.radius", radius)?;
        check_finite("disk.x", pos.x)?;
        check_finite("disk.y", pos.y)?;
        let m = table
            .materials
            .get(material as usize)
            .ok_or_else(|| GranularError::Unknown {
                what: "material",
                name: material.to_string(),
            })?;
        if m.rigid {
            return Err(GranularError::invalid(
                "disk.material",
                &m.name,
                "a particle material (this one is a rigid wall material)",
            ));
        }
        let (mass, inertia) = match mass_model {
            MassModel::Disk { thickness } => {
                check_positive("thickness", thickness)?;
                let mass = m.density * PI * radius * radius * thickness;
                (mass, 0.5 * mass * radius * radius)
            }
            MassModel::Sphere => {
                let mass = m.density * 4.0 / 3.0 * PI * radius.powi(3);
                (mass, 0.4 * mass * radius * radius)
            }
        };
        let b = self.push_body(pos, 0.0, mass, inertia);
        self.bodies.pebble_start.push(self.pebbles.len() as u32);
        self.push_pebble(b, Vec2::zeros(), radius, material);
        Ok(b)
    }

    /// Adds a clump from a template, placed with its centre of mass at `pos` and rotated by
    /// `angle`; `scale` multiplies all template lengths. Returns the body index.
    pub fn add_clump(
        &mut self,
        table: &MaterialTable,
        material: u32,
        template: &ClumpTemplate,
        pos: Vec2,
        angle: Real,
        scale: Real,
        mass_model: MassModel,
    ) -> Result<usize> {
        template.validate()?;
        check_positive("clump.scale", scale)?;
        check_finite("clump.x", pos.x)?;
        check_finite("clump.y", pos.y)?;
        check_finite("clump.angle", angle)?;
        let m = table
            .materials
            .get(material as usize)
            .ok_or_else(|| GranularError::Unknown {
                what: "material",
                name: material.to_string(),
            })?;
        let thickness = match mass_model {
            MassModel::Disk { thickness } => thickness,
            MassModel::Sphere => {
                return Err(GranularError::invalid(
                    format!("clumps[{}].mass", template.name),
                    "sphere",
                    "the disk mass model (sphere masses are for single disks only)",
                ))
            }
        };
        check_positive("thickness", thickness)?;
        let props = template.properties();
        let s2 = scale * scale;
        let mass = m.density * thickness * props.area * s2;
        let inertia = m.density * thickness * props.polar_moment * s2 * s2;
        let b = self.push_body(pos, angle, mass, inertia);
        self.bodies.angle[b] = angle;
        self.bodies.pebble_start.push(self.pebbles.len() as u32);
        for (c, r) in template.centres.iter().zip(&template.radii) {
            self.push_pebble(b, (c - props.centroid) * scale, r * scale, material);
        }
        Ok(b)
    }

    /// Copies each body's pose and velocity onto its pebbles.
    pub fn update_pebble_kinematics(&mut self) {
        use rayon::prelude::*;
        let bodies = &self.bodies;
        let p = &mut self.pebbles;
        (&mut p.pos, &mut p.vel, &mut p.omega, &p.body, &p.offset)
            .into_par_iter()
            .with_min_len(1024)
            .for_each(|(pos, vel, omega, body, offset)| {
                let b = *body as usize;
                if offset.x == 0.0 && offset.y == 0.0 {
                    *pos = bodies.pos[b];
                    *vel = bodies.vel[b];
                } else {
                    let arm = rotate(*offset, bodies.angle[b]);
                    *pos = bodies.pos[b] + arm;
                    *vel = bodies.vel[b] + crate::math::omega_cross(bodies.omega[b], arm);
                }
                *omega = bodies.omega[b];
            });
    }
}
