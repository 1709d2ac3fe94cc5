//! Removing bodies between steps, as the rig's constant-depth mode takes away the material rising
//! above the immersed depth (thesis Sec. 5.3, after Osman 1964). The sets are compacted in place
//! with the survivors in their order (so a run stays bitwise reproducible), the neighbour list is
//! remapped with its history, and what the removed bodies carry away - their kinetic energy and
//! the strain energy of their contacts and bonds - is booked as [`EnergyLedger::removed`], so
//! the ledger still closes. Work their contacts still owed from the last step is settled first, as the next
//! step would have settled it.
//!
//! [`EnergyLedger::removed`]: crate::energy::EnergyLedger::removed

use crate::body::set::{for_each_body_array, for_each_pebble_array};
use crate::error::{GranularError, Result};
use crate::forces::leaving_contact_energy;
use crate::math::Real;
use crate::state::State;

/// What one removal took away.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Removal {
    /// Bodies removed.
    pub bodies: usize,
    /// Pebbles removed.
    pub pebbles: usize,
    /// Their mass [kg].
    pub mass: Real,
    /// Kinetic energy and contact strain energy they took away [J] (0 without energy tracking).
    pub energy: Real,
}

/// Keeps the entries whose flag is set, in order.
fn retain_flagged<T>(values: &mut Vec<T>, keep: &[bool]) {
    let mut k = 0;
    values.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

impl State {
    /// Removes the bodies flagged in `remove` (one flag per body) with their pebbles and
    /// contacts. Call between steps (on a state downloaded from a backend, then upload it again).
    pub fn remove_bodies(&mut self, remove: &[bool]) -> Result<Removal> {
        let nb = self.particles.bodies.len();
        if remove.len() != nb {
            return Err(GranularError::invalid(
                "remove",
                format!("{} flags", remove.len()),
                format!("one flag per body ({nb})"),
            ));
        }
        let b = &self.particles.bodies;
        let p = &self.particles.pebbles;
        let np = p.len();
        let leaving: Vec<bool> = (0..np).map(|k| remove[p.body[k] as usize]).collect();
        let mut report = Removal {
            bodies: remove.iter().filter(|&&r| r).count(),
            pebbles: leaving.iter().filter(|&&r| r).count(),
            ..Default::default()
        };
        if report.bodies == 0 {
            return Ok(report);
        }
        let (mut kinetic_translation, mut kinetic_rotation) = (0.0, 0.0);
        for k in (0..nb).filter(|&k| remove[k]) {
            report.mass += b.mass[k];
            kinetic_translation += 0.5 * b.mass[k] * b.vel[k].norm_squared();
            kinetic_rotation += 0.5 * b.inertia[k] * b.omega[k] * b.omega[k];
        }
        if self.params.track_energy && self.energy.started {
            let c = leaving_contact_energy(
                p,
                b,
                &self.materials,
                &self.walls,
                &self.contacts,
                &leaving,
            );
            let e = &mut self.energy;
            e.friction_particle_particle += c.slip_particle;
            e.friction_particle_wall += c.slip_wall;
            e.damping_viscous += c.damping;
            e.strain_normal -= c.strain_normal;
            e.strain_shear -= c.strain_shear;
            let bonds = self.contacts.bonds.strain_of(&leaving);
            e.strain_bond -= bonds;
            e.kinetic_translation -= kinetic_translation;
            e.kinetic_rotation -= kinetic_rotation;
            report.energy =
                kinetic_translation + kinetic_rotation + c.strain_normal + c.strain_shear + bonds;
            e.removed += report.energy;
        }
        self.compact(remove, &leaving);
        Ok(report)
    }

    /// Drops the flagged bodies and pebbles and every contact slot that touches one.
    fn compact(&mut self, remove: &[bool], leaving: &[bool]) {
        let keep_body: Vec<bool> = remove.iter().map(|r| !r).collect();
        let keep_pebble: Vec<bool> = leaving.iter().map(|r| !r).collect();
        let np = leaving.len();
        // New indices of the survivors.
        let renumber = |keep: &[bool]| {
            let mut next = 0u32;
            keep.iter()
                .map(|&k| {
                    let index = next;
                    next += k as u32;
                    index
                })
                .collect::<Vec<u32>>()
        };
        let new_body = renumber(&keep_body);
        let new_pebble = renumber(&keep_pebble);

        let b = &mut self.particles.bodies;
        let counts: Vec<u32> = b.pebble_start.windows(2).map(|w| w[1] - w[0]).collect();
        for_each_body_array!(*b, retain_flagged, &keep_body);
        let mut start = vec![0u32];
        for (n, _) in counts.iter().zip(&keep_body).filter(|(_, &keep)| keep) {
            start.push(start.last().unwrap() + n);
        }
        b.pebble_start = start;

        let p = &mut self.particles.pebbles;
        for_each_pebble_array!(*p, retain_flagged, &keep_pebble);
        for body in &mut p.body {
            *body = new_body[*body as usize];
        }
        let survivors = p.len();

        let c = &mut self.contacts;
        c.bonds.retain_pebbles(&keep_pebble, &new_pebble);
        let built = c.pairs.start.len() == np + 1 && c.walls.start.len() == np + 1;
        if !built {
            c.stale = true;
            c.pos_at_build.clear();
            return;
        }
        let pairs = &mut c.pairs;
        let keep_slot: Vec<bool> = (0..np)
            .flat_map(|i| pairs.row(i).map(move |s| (i, s)))
            .map(|(i, s)| keep_pebble[i] && keep_pebble[pairs.slots[s].other as usize])
            .collect();
        let mut start = vec![0u32];
        for i in (0..np).filter(|&i| keep_pebble[i]) {
            let kept = pairs.row(i).filter(|&s| keep_slot[s]).count() as u32;
            start.push(start.last().unwrap() + kept);
        }
        retain_flagged(&mut pairs.slots, &keep_slot);
        if pairs.deferred.len() == keep_slot.len() {
            retain_flagged(&mut pairs.deferred, &keep_slot);
        } else {
            pairs.deferred.clear();
        }
        for slot in &mut pairs.slots {
            slot.other = new_pebble[slot.other as usize];
            slot.owner = new_pebble[slot.owner as usize];
        }
        pairs.start = start;
        pairs.build_lower(survivors);

        let walls = &mut c.walls;
        let keep_wall_slot: Vec<bool> = (0..np)
            .flat_map(|i| walls.row(i).map(|_| keep_pebble[i]).collect::<Vec<_>>())
            .collect();
        let mut start = vec![0u32];
        for i in (0..np).filter(|&i| keep_pebble[i]) {
            start.push(start.last().unwrap() + walls.row(i).len() as u32);
        }
        retain_flagged(&mut walls.slots, &keep_wall_slot);
        for slot in &mut walls.slots {
            slot.owner = new_pebble[slot.owner as usize];
        }
        walls.start = start;
        if c.pos_at_build.len() == np {
            retain_flagged(&mut c.pos_at_build, &keep_pebble);
        } else {
            c.stale = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::prelude::*;

    fn two_clumps_and_a_disk() -> State {
        let grain = Material::linear("grain", 1000.0, 1e5, 1e5, 0.3);
        let table = MaterialTable::new(vec![grain], vec![]).unwrap();
        let mut s = State::new(SimParams::default(), table).unwrap();
        let t = ClumpTemplate::new(
            "pair",
            &[(Vec2::zeros(), 0.006), (Vec2::new(0.01, 0.0), 0.004)],
        )
        .unwrap();
        let mass = MassModel::default();
        s.particles
            .add_clump(&s.materials, 0, &t, Vec2::new(0.0, 0.0), 0.0, 1.0, mass)
            .unwrap();
        s.particles
            .add_disk(&s.materials, 0, Vec2::new(0.05, 0.0), 0.005, mass)
            .unwrap();
        s.particles
            .add_clump(&s.materials, 0, &t, Vec2::new(0.1, 0.0), 0.5, 1.0, mass)
            .unwrap();
        s
    }

    #[test]
    fn a_removed_clump_takes_all_its_pebbles_and_ids_are_not_reused() {
        let mut s = two_clumps_and_a_disk();
        let kept_offsets = s.particles.pebbles.offset[3..5].to_vec();
        let r = s.remove_bodies(&[true, false, false]).unwrap();
        assert_eq!((r.bodies, r.pebbles), (1, 2));
        let (b, p) = (&s.particles.bodies, &s.particles.pebbles);
        assert_eq!(b.pebble_start, vec![0, 1, 3]);
        assert_eq!(p.body, vec![0, 1, 1]);
        assert_eq!(&p.offset[1..3], &kept_offsets[..]);
        assert_eq!(b.id, vec![1, 2]);
        let mass = MassModel::default();
        let k = s
            .particles
            .add_disk(&s.materials, 0, Vec2::new(0.2, 0.0), 0.005, mass)
            .unwrap();
        assert_eq!(s.particles.bodies.id[k], 3, "a new body gets a fresh id");
        // Removing the newest body and adding again still gives a fresh id.
        s.remove_bodies(&[false, false, true]).unwrap();
        let k = s
            .particles
            .add_disk(&s.materials, 0, Vec2::new(0.2, 0.0), 0.005, mass)
            .unwrap();
        assert_eq!(s.particles.bodies.id[k], 4);
    }

    /// After a removal every pair and wall slot still names the pebble whose row holds it (its
    /// owner), and every pair slot a partner after it, renumbered (the kernels read the owner).
    #[test]
    fn slots_keep_their_owner_and_partner_through_a_removal() {
        let grain = Material::linear("grain", 1000.0, 1e5, 1e5, 0.3);
        let table = MaterialTable::new(vec![grain], vec![]).unwrap();
        let mut s = State::new(SimParams::default(), table).unwrap();
        // A row of 12 touching disks: each pairs with its neighbours.
        for k in 0..12 {
            let pos = Vec2::new(0.0095 * k as Real, 0.0);
            s.particles
                .add_disk(&s.materials, 0, pos, 0.005, MassModel::default())
                .unwrap();
        }
        // A floor touching them from below: every disk has a wall slot.
        let floor = s
            .walls
            .add_body("floor", Vec2::zeros(), WallMotion::fixed())
            .unwrap();
        let (left, right) = (Vec2::new(0.2, -0.0049), Vec2::new(-0.1, -0.0049));
        s.walls
            .add_segment(floor, "top", 0, left, right, false)
            .unwrap();
        crate::pipeline::CpuPipeline::new().step(&mut s, 1).unwrap();
        let mut remove = [false; 12];
        remove[0] = true;
        remove[5] = true;
        s.remove_bodies(&remove).unwrap();
        let pairs = &s.contacts.pairs;
        assert!(pairs.slots.len() >= 8, "{} slots", pairs.slots.len());
        for i in 0..pairs.start.len() - 1 {
            for slot in &pairs.slots[pairs.row(i)] {
                assert_eq!(slot.owner as usize, i);
                assert!(slot.other as usize > i && (slot.other as usize) < 10);
            }
        }
        let walls = &s.contacts.walls;
        assert_eq!(walls.slots.len(), 10, "one floor slot per disk left");
        for i in 0..walls.start.len() - 1 {
            for slot in &walls.slots[walls.row(i)] {
                assert_eq!(slot.owner as usize, i);
            }
        }
    }

    #[test]
    fn removing_nothing_changes_nothing_and_a_wrong_mask_is_an_error() {
        let mut s = two_clumps_and_a_disk();
        let before = s.clone();
        assert_eq!(s.remove_bodies(&[false; 3]).unwrap().bodies, 0);
        assert_eq!(s, before);
        let e = s.remove_bodies(&[true]).unwrap_err().to_string();
        assert!(
            e.contains("remove") && e.contains("one flag per body (3)"),
            "{e}"
        );
    }
}
