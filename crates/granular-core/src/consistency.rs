//! The invariants of a [`State`] that the pipeline indexes by without checking: array lengths,
//! indices in range, ordered rows, finite kinematics. A state built through the adders always
//! holds them; a decoded one (a checkpoint crafted or damaged past its checksum) is checked
//! before it is stepped, so that it is refused with a message instead of panicking in a kernel
//! or running on out-of-range indices.

use crate::math::{Real, Vec2};
use crate::state::State;
use crate::wall::Shape;

/// The first invariant a state breaks, in words.
pub type Violation = String;

fn same_len(what: &str, len: usize, expected: usize) -> Result<(), Violation> {
    if len == expected {
        Ok(())
    } else {
        Err(format!(
            "{what} has {len} entries where {expected} were expected"
        ))
    }
}

fn index_below(what: &str, k: usize, value: u32, bound: usize) -> Result<(), Violation> {
    if (value as usize) < bound {
        Ok(())
    } else {
        Err(format!(
            "{what}[{k}] = {value} is out of range (there are {bound})"
        ))
    }
}

fn finite(what: &str, values: impl IntoIterator<Item = Real>) -> Result<(), Violation> {
    match values.into_iter().enumerate().find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some((k, v)) => Err(format!("{what}[{k}] = {v} is not finite")),
    }
}

fn finite_vec(what: &str, values: &[Vec2]) -> Result<(), Violation> {
    finite(what, values.iter().flat_map(|v| [v.x, v.y]))
}

fn positive(what: &str, values: &[Real]) -> Result<(), Violation> {
    match values
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v > 0.0))
    {
        None => Ok(()),
        Some((k, v)) => Err(format!("{what}[{k}] = {v} is not a positive number")),
    }
}

/// A compressed row table (`start` of `rows + 1` entries, from 0 up to `slots`), or one never
/// built (empty).
fn rows(what: &str, start: &[u32], rows: usize, slots: usize) -> Result<(), Violation> {
    if start.is_empty() {
        return if slots == 0 {
            Ok(())
        } else {
            Err(format!("{what} has {slots} slots but no rows"))
        };
    }
    same_len(&format!("{what}.start"), start.len(), rows + 1)?;
    if start[0] != 0 || start[rows] as usize != slots {
        return Err(format!(
            "{what}.start runs from {} to {} where 0 to {slots} were expected",
            start[0], start[rows]
        ));
    }
    match start.windows(2).position(|w| w[0] > w[1]) {
        None => Ok(()),
        Some(k) => Err(format!("{what}.start decreases at row {k}")),
    }
}

impl State {
    /// Checks every invariant the pipeline relies on; the first broken one is returned in words.
    pub fn check_consistency(&self) -> Result<(), Violation> {
        let b = &self.particles.bodies;
        let p = &self.particles.pebbles;
        let (n, m) = (b.len(), p.len());
        let materials = self.materials.len();
        same_len(
            "the material pair table",
            self.materials.pairs.len(),
            materials * materials,
        )?;

        // Bodies: one entry per body in every array, pebbles in consecutive ranges.
        for (what, len) in [
            ("bodies.angle", b.angle.len()),
            ("bodies.vel", b.vel.len()),
            ("bodies.omega", b.omega.len()),
            ("bodies.mass", b.mass.len()),
            ("bodies.inertia", b.inertia.len()),
            ("bodies.force", b.force.len()),
            ("bodies.torque", b.torque.len()),
            ("bodies.fixed", b.fixed.len()),
            ("bodies.applied_force", b.applied_force.len()),
            ("bodies.applied_torque", b.applied_torque.len()),
            ("bodies.id", b.id.len()),
        ] {
            same_len(what, len, n)?;
        }
        if n > 0 || !b.pebble_start.is_empty() {
            rows("bodies.pebble", &b.pebble_start, n, m)?;
        } else if m > 0 {
            return Err(format!("{m} pebbles without a body"));
        }
        if let Some(k) = b.id.iter().position(|&id| id >= b.next_id) {
            return Err(format!(
                "bodies.id[{k}] = {} is not below the next id {}",
                b.id[k], b.next_id
            ));
        }
        finite_vec("bodies.pos", &b.pos)?;
        finite_vec("bodies.vel", &b.vel)?;
        finite_vec("bodies.applied_force", &b.applied_force)?;
        finite("bodies.angle", b.angle.iter().copied())?;
        finite("bodies.omega", b.omega.iter().copied())?;
        finite("bodies.applied_torque", b.applied_torque.iter().copied())?;
        positive("bodies.mass", &b.mass)?;
        positive("bodies.inertia", &b.inertia)?;

        // Pebbles: one entry per pebble, each owned by the body whose range holds it.
        for (what, len) in [
            ("pebbles.vel", p.vel.len()),
            ("pebbles.omega", p.omega.len()),
            ("pebbles.radius", p.radius.len()),
            ("pebbles.material", p.material.len()),
            ("pebbles.body", p.body.len()),
            ("pebbles.offset", p.offset.len()),
            ("pebbles.force", p.force.len()),
            ("pebbles.torque", p.torque.len()),
        ] {
            same_len(what, len, m)?;
        }
        for (k, &mat) in p.material.iter().enumerate() {
            index_below("pebbles.material", k, mat, materials)?;
        }
        for (k, &owner) in p.body.iter().enumerate() {
            index_below("pebbles.body", k, owner, n)?;
            if !b.pebbles(owner as usize).contains(&k) {
                return Err(format!(
                    "pebbles.body[{k}] = {owner} but the pebble lies outside that body's range"
                ));
            }
        }
        finite_vec("pebbles.pos", &p.pos)?;
        finite_vec("pebbles.offset", &p.offset)?;
        positive("pebbles.radius", &p.radius)?;

        // Bonds: between two existing pebbles, i < j, finite forces.
        for (k, bond) in self.contacts.bonds.bonds.iter().enumerate() {
            index_below("bonds.j", k, bond.j, m)?;
            if bond.i >= bond.j {
                return Err(format!(
                    "bonds[{k}]: pebble i = {} not below j = {}",
                    bond.i, bond.j
                ));
            }
            let f = &bond.force;
            finite(&format!("bonds[{k}].force"), [f.normal, f.shear, f.moment])?;
        }

        // Walls: elements and parts refer to existing bodies, parts, materials and neighbours.
        let w = &self.walls;
        for (k, part) in w.parts.iter().enumerate() {
            index_below("walls.parts.body", k, part.body, w.bodies.len())?;
        }
        for (k, e) in w.elements.iter().enumerate() {
            index_below("walls.elements.body", k, e.body, w.bodies.len())?;
            index_below("walls.elements.part", k, e.part, w.parts.len())?;
            index_below("walls.elements.material", k, e.material, materials)?;
            for neighbour in [e.start_neighbour, e.end_neighbour].into_iter().flatten() {
                index_below("walls.elements.neighbour", k, neighbour, w.elements.len())?;
            }
            for shape in [e.local, e.world] {
                let values = match shape {
                    Shape::Segment { start, end } => vec![start.x, start.y, end.x, end.y],
                    Shape::Arc {
                        centre,
                        radius,
                        start_angle,
                        sweep,
                        ..
                    } => vec![centre.x, centre.y, radius, start_angle, sweep],
                };
                finite(&format!("walls.elements[{k}].shape"), values)?;
            }
        }
        for (k, body) in w.bodies.iter().enumerate() {
            finite(
                &format!("walls.bodies[{k}].pose"),
                [
                    body.pos.x, body.pos.y, body.angle, body.vel.x, body.vel.y, body.omega,
                ],
            )?;
        }
        if !self.energy.boundary.is_empty() {
            same_len(
                "energy.boundary",
                self.energy.boundary.len(),
                w.bodies.len(),
            )?;
        }

        // Contacts: rows per pebble, partners and elements in range, pair rows ascending above
        // the owner (the broad phase's order, which the lower incidence and reach rely on).
        let c = &self.contacts;
        let pairs = &c.pairs;
        rows("contacts.pairs", &pairs.start, m, pairs.slots.len())?;
        if !pairs.deferred.is_empty() {
            same_len(
                "contacts.pairs.deferred",
                pairs.deferred.len(),
                pairs.slots.len(),
            )?;
        }
        for i in 0..pairs.start.len().saturating_sub(1) {
            let mut last = i as u32;
            for s in pairs.row(i) {
                let slot = &pairs.slots[s];
                index_below("contacts.pairs.other", s, slot.other, m)?;
                if slot.owner as usize != i {
                    return Err(format!(
                        "contacts.pairs slot {s} in row {i} names row {} as its owner",
                        slot.owner
                    ));
                }
                if slot.other <= last {
                    return Err(format!(
                        "contacts.pairs row {i} is not ascending above its pebble at slot {s}"
                    ));
                }
                last = slot.other;
            }
        }
        if !pairs.lower_start.is_empty() || !pairs.lower_slot.is_empty() {
            rows(
                "contacts.pairs.lower",
                &pairs.lower_start,
                m,
                pairs.lower_slot.len(),
            )?;
            same_len(
                "contacts.pairs.lower_slot",
                pairs.lower_slot.len(),
                pairs.slots.len(),
            )?;
            for (k, &s) in pairs.lower_slot.iter().enumerate() {
                index_below("contacts.pairs.lower_slot", k, s, pairs.slots.len())?;
            }
        }
        let walls = &c.walls;
        rows("contacts.walls", &walls.start, m, walls.slots.len())?;
        for i in 0..walls.start.len().saturating_sub(1) {
            for s in walls.row(i) {
                let slot = &walls.slots[s];
                index_below("contacts.walls.element", s, slot.element, w.elements.len())?;
                if slot.owner as usize != i {
                    return Err(format!(
                        "contacts.walls slot {s} in row {i} names row {} as its owner",
                        slot.owner
                    ));
                }
            }
        }
        if !c.pos_at_build.is_empty() {
            same_len("contacts.pos_at_build", c.pos_at_build.len(), m)?;
        }
        if !c.wall_pose_at_build.is_empty() {
            same_len(
                "contacts.wall_pose_at_build",
                c.wall_pose_at_build.len(),
                w.bodies.len(),
            )?;
        }
        finite("time", [self.time, self.dt, c.skin])?;
        Ok(())
    }
}
