//! The force stage: every candidate pair's contact response, computed into the pair's own slot
//! (in parallel over fixed chunks of pebbles), then gathered per pebble in partner order. No float
//! is ever accumulated in thread-arrival order, so results are bitwise identical for any number of
//! threads.

use crate::body::{BodySet, PebbleSet};
use crate::contact::store::{PairSlot, WallSlot};
use crate::contact::DeferredWork;
use crate::contact::{
    contact_response, ContactGeometry, ContactHistory, ContactKinematics, ContactStore,
    MaterialTable,
};
use crate::math::{cross, omega_cross, perp, Real, Vec2};
use crate::narrow_phase::wall_hit;
use crate::wall::WallSet;
use rayon::prelude::*;

/// Pebbles per parallel work item.
pub const CHUNK: usize = 256;

/// What one pebble's own contacts produced this step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PebbleAccum {
    /// Sum of the forces of the pebble's own row (pairs with larger partners, and walls) [N].
    pub force: Vec2,
    /// Sum of their moments about the pebble centre [N m].
    pub torque: Real,
    /// Normal strain energy of the row's contacts [J].
    pub strain_normal: Real,
    /// Shear and rolling strain energy [J].
    pub strain_shear: Real,
    /// Slip work at particle-particle contacts this step [J].
    pub slip_particle: Real,
    /// Slip work at particle-wall contacts this step [J].
    pub slip_wall: Real,
    /// Dashpot work this step [J].
    pub damping: Real,
}

fn split_rows<'a, T>(mut slice: &'a mut [T], start: &[u32], n: usize) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(n.div_ceil(CHUNK));
    let mut offset = 0usize;
    for c in 0..n.div_ceil(CHUNK) {
        let end = start[((c + 1) * CHUNK).min(n)] as usize;
        let (head, tail) = slice.split_at_mut(end - offset);
        out.push(head);
        slice = tail;
        offset = end;
    }
    out
}

/// Computes every contact and each pebble's own-row sums into `accum`.
pub fn compute_forces(
    pebbles: &PebbleSet,
    bodies: &BodySet,
    materials: &MaterialTable,
    walls: &WallSet,
    store: &mut ContactStore,
    dt: Real,
    dt_previous: Real,
    track_energy: bool,
    accum: &mut Vec<PebbleAccum>,
) {
    let n = pebbles.len();
    accum.clear();
    accum.resize(n, PebbleAccum::default());
    let pair_start = &store.pairs.start;
    let wall_start = &store.walls.start;
    let pair_chunks = split_rows(&mut store.pairs.slots, pair_start, n);
    let wall_chunks = split_rows(&mut store.walls.slots, wall_start, n);
    accum
        .par_chunks_mut(CHUNK)
        .zip(pair_chunks.into_par_iter())
        .zip(wall_chunks.into_par_iter())
        .enumerate()
        .for_each(|(c, ((acc, pair_slots), wall_slots))| {
            let first = c * CHUNK;
            let pair_base = pair_start[first] as usize;
            let wall_base = wall_start[first] as usize;
            for (k, a) in acc.iter_mut().enumerate() {
                let i = first + k;
                let rows =
                    pair_start[i] as usize - pair_base..pair_start[i + 1] as usize - pair_base;
                for slot in &mut pair_slots[rows] {
                    pair_contact(
                        pebbles,
                        bodies,
                        materials,
                        dt,
                        dt_previous,
                        track_energy,
                        i,
                        slot,
                        a,
                    );
                }
                let rows =
                    wall_start[i] as usize - wall_base..wall_start[i + 1] as usize - wall_base;
                for slot in &mut wall_slots[rows] {
                    wall_contact(
                        pebbles,
                        bodies,
                        materials,
                        walls,
                        dt,
                        dt_previous,
                        track_energy,
                        i,
                        slot,
                        a,
                    );
                }
            }
        });
}

#[inline(always)]
fn pair_contact(
    pebbles: &PebbleSet,
    bodies: &BodySet,
    materials: &MaterialTable,
    dt: Real,
    dt_previous: Real,
    track_energy: bool,
    i: usize,
    slot: &mut PairSlot,
    a: &mut PebbleAccum,
) {
    let j = slot.other as usize;
    let (ri, rj) = (pebbles.radius[i], pebbles.radius[j]);
    let d = pebbles.pos[i] - pebbles.pos[j];
    let dist2 = d.norm_squared();
    let rsum = ri + rj;
    let touching = dist2 < rsum * rsum;
    if !touching && !slot.deferred.active {
        // Write only what changes: most candidate pairs stay apart for many steps.
        if slot.torque_other != 0.0
            || slot.force != Vec2::zeros()
            || slot.history != ContactHistory::default()
        {
            slot.history = ContactHistory::default();
            slot.force = Vec2::zeros();
            slot.torque_other = 0.0;
        }
        return;
    }
    let dist = dist2.sqrt();
    // Normal from j to i (the receiver); coincident centres get an arbitrary, fixed normal.
    let n = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        Vec2::new(1.0, 0.0)
    };
    let overlap = rsum - dist;
    let arm_i = -n * (ri - 0.5 * overlap);
    let arm_j = n * (rj - 0.5 * overlap);
    let (wi, wj) = (pebbles.omega[i], pebbles.omega[j]);
    let v_rel = pebbles.vel[i] + omega_cross(wi, arm_i) - pebbles.vel[j] - omega_cross(wj, arm_j);
    let t = perp(n);
    if slot.deferred.active {
        // Settle the last step's work with this half step's velocities.
        let (friction, damping) = slot.deferred.settle(
            &slot.history,
            v_rel.dot(&n),
            v_rel.dot(&t),
            wi - wj,
            dt_previous,
        );
        a.slip_particle += friction;
        a.damping += damping;
        slot.deferred.active = false;
    }
    if !touching {
        slot.history = ContactHistory::default();
        slot.force = Vec2::zeros();
        slot.torque_other = 0.0;
        return;
    }
    let (mi, mj) = (
        bodies.mass[pebbles.body[i] as usize],
        bodies.mass[pebbles.body[j] as usize],
    );
    // One division for the radius and one for the mass combinations.
    let rolling_radius = ri * rj * (1.0 / rsum);
    let kin = ContactKinematics {
        geometry: ContactGeometry {
            overlap,
            hertz_radius: 2.0 * rolling_radius,
        },
        normal_velocity: v_rel.dot(&n),
        tangential_velocity: v_rel.dot(&t),
        relative_spin: wi - wj,
        rolling_radius,
        effective_mass: mi * mj / (mi + mj),
        dt,
        energy: track_energy,
    };
    let p = materials.pair(pebbles.material[i], pebbles.material[j]);
    let r = contact_response(p, p.law, &kin, &mut slot.history);
    let f = r.normal_force * n + r.shear_force * t;
    slot.force = f;
    slot.torque_other = cross(arm_j, -f) - r.rolling_moment;
    if track_energy {
        let (deferred, friction, damping) = DeferredWork::record(&kin, &r);
        slot.deferred = deferred;
        a.slip_particle += friction;
        a.damping += damping;
    }
    a.force += f;
    a.torque += cross(arm_i, f) + r.rolling_moment;
    if track_energy {
        a.strain_normal += r.normal_strain_energy;
        a.strain_shear += r.strain_energy - r.normal_strain_energy;
    }
}

#[inline(always)]
fn wall_contact(
    pebbles: &PebbleSet,
    bodies: &BodySet,
    materials: &MaterialTable,
    walls: &WallSet,
    dt: Real,
    dt_previous: Real,
    track_energy: bool,
    i: usize,
    slot: &mut WallSlot,
    a: &mut PebbleAccum,
) {
    let ri = pebbles.radius[i];
    let e = &walls.elements[slot.element as usize];
    let wall = &walls.bodies[e.body as usize];
    let wi = pebbles.omega[i];
    let hit = wall_hit(&walls.elements, slot.element as usize, pebbles.pos[i], ri);
    if slot.deferred.active {
        // Settle last step's work with this half step's velocities (the contact geometry of
        // last step, moved by one step, is good to O(dt)).
        let n = hit.map_or(slot.normal, |h| h.normal);
        let arm = -n * ri;
        let point = pebbles.pos[i] + arm;
        let v_rel = pebbles.vel[i] + omega_cross(wi, arm) - wall.velocity_at(point);
        let (friction, damping) = slot.deferred.settle(
            &slot.history,
            v_rel.dot(&n),
            v_rel.dot(&perp(n)),
            wi - wall.omega,
            dt_previous,
        );
        a.slip_wall += friction;
        a.damping += damping;
        slot.deferred.active = false;
    }
    let Some(hit) = hit else {
        slot.history = ContactHistory::default();
        slot.force = Vec2::zeros();
        slot.normal_stiffness = 0.0;
        return;
    };
    let n = hit.normal;
    let overlap = ri - hit.distance;
    let arm = -n * (ri - 0.5 * overlap);
    let point = pebbles.pos[i] + arm;
    let v_rel = pebbles.vel[i] + omega_cross(wi, arm) - wall.velocity_at(point);
    let t = perp(n);
    let kin = ContactKinematics {
        geometry: ContactGeometry {
            overlap,
            hertz_radius: ri,
        },
        normal_velocity: v_rel.dot(&n),
        tangential_velocity: v_rel.dot(&t),
        relative_spin: wi - wall.omega,
        rolling_radius: ri,
        effective_mass: bodies.mass[pebbles.body[i] as usize],
        dt,
        energy: track_energy,
    };
    let p = materials.pair(pebbles.material[i], e.material);
    let r = contact_response(p, p.law, &kin, &mut slot.history);
    let f = r.normal_force * n + r.shear_force * t;
    slot.force = f;
    slot.point = point;
    slot.normal_stiffness = r.normal_stiffness;
    if track_energy {
        let (deferred, friction, damping) = DeferredWork::record(&kin, &r);
        slot.deferred = deferred;
        slot.normal = n;
        a.slip_wall += friction;
        a.damping += damping;
    }
    a.force += f;
    a.torque += cross(arm, f) + r.rolling_moment;
    if track_energy {
        a.strain_normal += r.normal_strain_energy;
        a.strain_shear += r.strain_energy - r.normal_strain_energy;
    }
}
