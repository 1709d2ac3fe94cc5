//! A frame: the particles and the touching contacts of one step, as the output files and the
//! analyses read them.

use granular_core::state::State;
use serde::{Deserialize, Serialize};

/// One saved frame of the particles and contacts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Frame {
    /// Frame number.
    pub index: usize,
    /// Simulated time [s].
    pub time: f64,
    /// Step.
    pub step: u64,
    /// Stage index.
    pub stage: usize,
    /// Pebble centres [m] (x, y interleaved).
    pub position: Vec<f64>,
    /// Body angle of each pebble's body [rad].
    pub angle: Vec<f64>,
    /// Pebble velocities [m/s] (x, y interleaved).
    pub velocity: Vec<f64>,
    /// Angular velocities [rad/s].
    pub omega: Vec<f64>,
    /// Radii [m].
    pub radius: Vec<f64>,
    /// Body index of each pebble.
    pub body: Vec<u32>,
    /// The stable id of each pebble's body (matches bodies across frames when some were removed).
    pub body_id: Vec<u64>,
    /// Material id of each pebble.
    pub material: Vec<u32>,
    /// Touching pebble pairs (i, j interleaved).
    pub contact_pebbles: Vec<u32>,
    /// Force on pebble i of each pair [N] (x, y interleaved).
    pub contact_force: Vec<f64>,
    /// Contact points [m] (x, y interleaved).
    pub contact_point: Vec<f64>,
    /// Pebble of each wall contact.
    pub wall_contact_pebble: Vec<u32>,
    /// Wall element of each wall contact.
    pub wall_contact_element: Vec<u32>,
    /// Force of the wall on the pebble [N] (x, y interleaved).
    pub wall_contact_force: Vec<f64>,
    /// Contact points [m] (x, y interleaved).
    pub wall_contact_point: Vec<f64>,
    /// Bonded pebble pairs (i, j interleaved).
    pub bond_pebbles: Vec<u32>,
    /// The bonds' normal force on i (compression positive) and shear force on i along
    /// t = perp(n), n from j to i [N] (interleaved).
    pub bond_force: Vec<f64>,
    /// The bonds' moment on i [N m].
    pub bond_moment: Vec<f64>,
}

/// Takes a frame off a state.
pub fn frame_of(state: &State, index: usize, stage: usize) -> Frame {
    let p = &state.particles.pebbles;
    let b = &state.particles.bodies;
    let c = &state.contacts;
    let mut f = Frame {
        index,
        time: state.time,
        step: state.step,
        stage,
        ..Default::default()
    };
    for k in 0..p.len() {
        f.position.extend([p.pos[k].x, p.pos[k].y]);
        f.velocity.extend([p.vel[k].x, p.vel[k].y]);
        f.angle.push(b.angle[p.body[k] as usize]);
        f.omega.push(p.omega[k]);
        f.radius.push(p.radius[k]);
        f.body.push(p.body[k]);
        f.body_id.push(b.id[p.body[k] as usize]);
        f.material.push(p.material[k]);
    }
    for bond in &c.bonds.bonds {
        f.bond_pebbles.extend([bond.i, bond.j]);
        f.bond_force.extend([bond.force.normal, bond.force.shear]);
        f.bond_moment.push(bond.force.moment);
    }
    // Before the first step the neighbour lists are not built yet: no contacts.
    let built = c.pairs.start.len() == p.len() + 1 && c.walls.start.len() == p.len() + 1;
    for i in (0..p.len()).filter(|_| built) {
        for s in c.pairs.row(i) {
            let slot = &c.pairs.slots[s];
            let j = slot.other as usize;
            let d = p.pos[i] - p.pos[j];
            let dist = d.norm();
            if dist >= p.radius[i] + p.radius[j] || dist == 0.0 {
                continue;
            }
            let overlap = p.radius[i] + p.radius[j] - dist;
            let point = p.pos[i] - d / dist * (p.radius[i] - 0.5 * overlap);
            f.contact_pebbles.extend([i as u32, j as u32]);
            f.contact_force.extend([slot.force.x, slot.force.y]);
            f.contact_point.extend([point.x, point.y]);
        }
        for s in c.walls.row(i) {
            let slot = &c.walls.slots[s];
            if slot.normal_stiffness > 0.0 {
                f.wall_contact_pebble.push(i as u32);
                f.wall_contact_element.push(slot.element);
                f.wall_contact_force.extend([slot.force.x, slot.force.y]);
                f.wall_contact_point.extend([slot.point.x, slot.point.y]);
            }
        }
    }
    f
}
