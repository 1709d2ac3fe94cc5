//! Renumbering bodies between steps so that bodies near in space are near in memory, as
//! LAMMPS's atom sort does. A rained bed numbers its grains in draw order, which is random in
//! space: a chunk's rows then name partners all over the bed, a partner read uses one value of
//! a cache line, and on two threads half of them fall on lines the other core wrote in the last
//! step (a settled rained bed of 10,000 disks: ~55 against ~47 ns per particle-step at 1
//! thread, ~55 against ~28 at 2; `examples/rained_steps.rs`).
//! After [`State::sort_bodies_spatially`] the bodies run in rows, bottom up, and left to right
//! in a row, as a lattice-poured bed is numbered.
//!
//! A renumbering moves every per-body and per-pebble array and remaps the contact lists with
//! their histories, so that the next step is the same physics: the same contacts with the same
//! shear forces and rolling moments, the same deferred work, the same neighbour-list build
//! positions (the rebuild schedule does not change). Only the order of the float sums changes,
//! so a renumbered run is not bitwise the run it came from; it is reproducible, and the same for
//! any thread count, as every run is. Bodies keep their stable [`BodySet::id`].
//!
//! A pair slot lives in the row of its lower-numbered pebble. Where a renumbering turns a
//! pair's order around, the slot moves to the other pebble's row, and what it holds is seen from
//! the other side: the normal `n` (from the partner to the owner) and the tangent `t = perp(n)`
//! both turn round, and the relative velocity of the contact points too, so the tangential
//! velocity `v_rel . t` - and with it the elastic shear force along `t` - is the same, while
//! the relative spin, and the rolling moment on the owner, change sign; the force on the
//! (new) owner is minus the old one. Dashpot forces are scalars along `n` and `t`: unchanged.
//!
//! [`BodySet::id`]: crate::body::BodySet::id

use crate::body::set::{for_each_body_array, for_each_pebble_array};
use crate::contact::store::{PairSlot, WallSlot};
use crate::contact::{ContactHistory, DeferredWork};
use crate::error::{GranularError, Result};
use crate::forces::PairFrame;
use crate::math::{cross, Real, Vec2};
use crate::state::State;

/// The values of `values` in the order `order` (new index k holds old index `order[k]`);
/// `values` left alone where it is not one per entry of `order` (an optional array left empty).
fn permute<T: Copy>(values: &mut Vec<T>, order: &[usize]) {
    if values.len() == order.len() {
        *values = order.iter().map(|&old| values[old]).collect();
    }
}

impl State {
    /// Renumbers the bodies (and their pebbles) in rows of cells, bottom up, and left to right
    /// in a row: body centres by `floor((y - y_lowest) / h)`, then by x, where the row height
    /// `h` is the largest body's diameter (its pebbles' reach from the centre, twice), ties in
    /// the old order. Returns whether the order changed. Call between steps (on a state
    /// downloaded from a backend, then upload it again); see the module notes for what is kept.
    pub fn sort_bodies_spatially(&mut self) -> Result<bool> {
        let order = self.spatial_order();
        if order.iter().enumerate().all(|(k, &old)| k == old) {
            return Ok(false);
        }
        self.reorder_bodies(&order)?;
        Ok(true)
    }

    /// The order [`State::sort_bodies_spatially`] puts the bodies in (old indices).
    pub fn spatial_order(&self) -> Vec<usize> {
        let b = &self.particles.bodies;
        let p = &self.particles.pebbles;
        let reach = (0..b.len())
            .flat_map(|k| b.pebbles(k).map(move |q| (k, q)))
            .map(|(k, q)| (p.pos[q] - b.pos[k]).norm() + p.radius[q])
            .fold(0.0, Real::max);
        let row_height = 2.0 * reach;
        let lowest = b.pos.iter().map(|x| x.y).fold(Real::INFINITY, Real::min);
        // A row for every body; a NaN position or a zero-size bed all in row 0.
        let row = |k: usize| -> i64 {
            let r = ((b.pos[k].y - lowest) / row_height).floor();
            if r.is_finite() {
                r as i64
            } else {
                0
            }
        };
        let mut order: Vec<usize> = (0..b.len()).collect();
        // Stable: ties keep the old order, so a sorted bed sorts to itself.
        order.sort_by(|&u, &v| row(u).cmp(&row(v)).then(b.pos[u].x.total_cmp(&b.pos[v].x)));
        order
    }

    /// Renumbers the bodies: new body k is old body `order[k]` (a permutation of
    /// `0..bodies`), with its pebbles in their order; the contact lists are remapped with their
    /// histories (module notes). Call between steps.
    pub fn reorder_bodies(&mut self, order: &[usize]) -> Result<()> {
        let nb = self.particles.bodies.len();
        let mut seen = vec![false; nb];
        let is_permutation = order.len() == nb
            && order
                .iter()
                .all(|&old| old < nb && !std::mem::replace(&mut seen[old], true));
        if !is_permutation {
            return Err(GranularError::invalid(
                "order",
                format!("{} indices", order.len()),
                format!("a permutation of the {nb} body indices"),
            ));
        }
        let b = &mut self.particles.bodies;
        // The pebbles in the new body order, each body's in its order.
        let pebble_order: Vec<usize> = order.iter().flat_map(|&old| b.pebbles(old)).collect();
        let np = pebble_order.len();
        let mut new_body = vec![0u32; nb];
        for (k, &old) in order.iter().enumerate() {
            new_body[old] = k as u32;
        }
        let mut new_pebble = vec![0u32; np];
        for (k, &old) in pebble_order.iter().enumerate() {
            new_pebble[old] = k as u32;
        }

        let counts: Vec<u32> = order
            .iter()
            .map(|&old| b.pebble_start[old + 1] - b.pebble_start[old])
            .collect();
        for_each_body_array!(*b, permute, order);
        b.pebble_start = std::iter::once(0)
            .chain(counts.iter().scan(0u32, |total, &n| {
                *total += n;
                Some(*total)
            }))
            .collect();

        let p = &mut self.particles.pebbles;
        for_each_pebble_array!(*p, permute, &pebble_order);
        for body in &mut p.body {
            *body = new_body[*body as usize];
        }
        self.contacts.bonds.renumber(&new_pebble);

        // The lists hold rows for the pebbles that existed at the last step (fewer where grains
        // were added since): their slots are remapped; the pebbles added since have none yet.
        let c = &mut self.contacts;
        let (pair_rows, wall_rows) = (
            c.pairs.start.len().saturating_sub(1),
            c.walls.start.len().saturating_sub(1),
        );
        if pair_rows > np || wall_rows > np {
            // Lists of pebbles that are gone (not made by this crate's operations): nothing
            // can be carried over; the next step builds them from scratch.
            c.pairs = Default::default();
            c.walls = Default::default();
        } else if pair_rows > 0 || wall_rows > 0 {
            self.remap_pairs(&new_pebble);
            self.remap_walls(&pebble_order, &new_pebble, wall_rows);
        }
        let c = &mut self.contacts;
        if c.pos_at_build.len() == np {
            permute(&mut c.pos_at_build, &pebble_order);
        } else {
            // Built before pebbles were added: the next step rebuilds (carrying the histories
            // of the remapped rows).
            c.pos_at_build.clear();
            c.stale = true;
        }
        Ok(())
    }

    /// The pair list under the new pebble numbers: each slot in the row of its lower-numbered
    /// pebble, turned round where the order of its pair turned (module notes), rows with
    /// partners ascending; the lower incidence built anew.
    fn remap_pairs(&mut self, new_pebble: &[u32]) {
        let np = new_pebble.len();
        let p = &self.particles.pebbles;
        let pairs = &mut self.contacts.pairs;
        let with_deferred = pairs.deferred.len() == pairs.slots.len();
        let mut moved: Vec<(PairSlot, DeferredWork)> = Vec::with_capacity(pairs.slots.len());
        for (s, slot) in pairs.slots.iter().enumerate() {
            let (owner, other) = (
                new_pebble[slot.owner as usize],
                new_pebble[slot.other as usize],
            );
            let deferred = if with_deferred {
                pairs.deferred[s]
            } else {
                DeferredWork::default()
            };
            let slot = if owner < other {
                PairSlot {
                    owner,
                    other,
                    ..*slot
                }
            } else {
                PairSlot {
                    owner: other,
                    other: owner,
                    history: ContactHistory {
                        shear_force: slot.history.shear_force,
                        rolling_moment: -slot.history.rolling_moment,
                    },
                    force: -slot.force,
                    torque_other: moment_on_owner(
                        slot,
                        (p.pos[owner as usize], p.pos[other as usize]),
                        (p.radius[owner as usize], p.radius[other as usize]),
                    ),
                }
            };
            moved.push((slot, deferred));
        }
        moved.sort_unstable_by_key(|(slot, _)| (slot.owner, slot.other));
        let mut start = vec![0u32; np + 1];
        for (slot, _) in &moved {
            start[slot.owner as usize + 1] += 1;
        }
        for i in 0..np {
            start[i + 1] += start[i];
        }
        pairs.start = start;
        pairs.slots = moved.iter().map(|m| m.0).collect();
        if with_deferred {
            pairs.deferred = moved.iter().map(|m| m.1).collect();
        }
        pairs.build_lower(np);
    }

    /// The wall candidate list under the new pebble numbers: each pebble's row moved with it
    /// (none for the pebbles from `rows` on, added since the list was built).
    fn remap_walls(&mut self, pebble_order: &[usize], new_pebble: &[u32], rows: usize) {
        let walls = &mut self.contacts.walls;
        let mut slots: Vec<WallSlot> = Vec::with_capacity(walls.slots.len());
        let mut start = Vec::with_capacity(pebble_order.len() + 1);
        start.push(0u32);
        for &old in pebble_order {
            if old < rows {
                let row = walls.start[old] as usize..walls.start[old + 1] as usize;
                slots.extend(walls.slots[row].iter().map(|slot| WallSlot {
                    owner: new_pebble[slot.owner as usize],
                    ..*slot
                }));
            }
            start.push(slots.len() as u32);
        }
        walls.slots = slots;
        walls.start = start;
    }
}

/// The moment of a pair slot's contact on its owner pebble i (at `pos_i`, the partner at
/// `pos_j`) about i's centre, for a slot
/// whose owner becomes its partner (it then goes in `torque_other`): `arm_i x F + M` with the
/// arm of the pair frame from the pebbles' present positions (the force stage had those of the
/// step's start, one step of motion apart; the value is the step's output, which the next step
/// writes anew before anything in the engine reads it).
fn moment_on_owner(
    slot: &PairSlot,
    (pos_i, pos_j): (Vec2, Vec2),
    (radius_i, radius_j): (Real, Real),
) -> Real {
    let d = pos_i - pos_j;
    // The force stage's pair frame (its velocities do not enter the lever arm).
    let frame = PairFrame::new(
        d,
        d.norm_squared(),
        radius_i + radius_j,
        radius_i,
        radius_j,
        Vec2::zeros(),
        0.0,
        Vec2::zeros(),
        0.0,
    );
    cross(frame.arm_i, slot.force) + slot.history.rolling_moment
}
