//! The batched pair kernels (the hot loop of long runs and benchmarks). A chunk's pairs are
//! gathered, in slot order, into structure-of-arrays batches - with the energy ledger its
//! touching pairs (and those that still owe last step's work), without it every pair slot in one
//! flat pass (`chunk_forces_flat`); each batch is solved by one loop with no branch between pairs
//! and no dependence from one pair to the next (the compiler vectorises it); the results are
//! written back and summed per pebble in slot order. Every pair goes through the scalar kernel's
//! own [`touching_pair`] (and, with the energy ledger, [`DeferredWork`]'s record and settle), a
//! pair apart gets the zeros the scalar kernel leaves, and every sum runs in the same order, so
//! the result is bitwise that of the scalar kernel (`tests` below checks it).

use super::{
    clear_apart, linear_lanes, touching_pair, wall_contact, ChunkRows, Ctx, Own, PairFrame,
    PebbleAccum, PebbleView,
};
use crate::contact::{ContactHistory, DeferredWork, LawKind, PairParams};
use crate::math::{Real, Vec2};

/// Pairs per batch (a multiple of the lane count, 8). 16 measured best on the settled bed with
/// 4-wide lanes (~9 % faster than 64 at 1 and 2 threads; 8, 24, 32 in between; the ledger's
/// 8-wide lanes indifferent): a batch's ~30 arrays then stay in L1 beside the rows they gather.
pub(super) const BATCH: usize = 16;

/// The inputs of up to [`BATCH`] touching pairs, one array per quantity.
pub(super) struct Batch {
    pub(super) len: usize,
    /// Whether every touching pair of the batch has the pair parameters `first_pair`.
    pub(super) uniform: bool,
    /// Whether the batch holds a touching pair.
    pub(super) any_touching: bool,
    /// The pair parameters of its first touching pair.
    pub(super) first_pair: u32,
    pub(super) slot: [u32; BATCH],
    pub(super) owner: [u32; BATCH],
    pub(super) pair: [u32; BATCH],
    pub(super) dx: [Real; BATCH],
    pub(super) dy: [Real; BATCH],
    pub(super) ri: [Real; BATCH],
    pub(super) rj: [Real; BATCH],
    pub(super) vix: [Real; BATCH],
    pub(super) viy: [Real; BATCH],
    pub(super) wi: [Real; BATCH],
    pub(super) vjx: [Real; BATCH],
    pub(super) vjy: [Real; BATCH],
    pub(super) wj: [Real; BATCH],
    pub(super) mi: [Real; BATCH],
    pub(super) mj: [Real; BATCH],
    pub(super) shear: [Real; BATCH],
    pub(super) rolling: [Real; BATCH],
    /// Energy ledger only: the pair has last step's work to settle ...
    pub(super) pending: [bool; BATCH],
    /// ... and no longer touches (it is in the batch only for that, with the work below).
    pub(super) settle_only: [bool; BATCH],
    /// Last step's normal and shear dashpot forces (pending pairs).
    pub(super) deferred_normal: [Real; BATCH],
    pub(super) deferred_shear: [Real; BATCH],
    /// The settled friction and dashpot work of a `settle_only` pair.
    pub(super) apart_friction: [Real; BATCH],
    pub(super) apart_damping: [Real; BATCH],
}

/// The results of a batch.
pub(super) struct Solved {
    pub(super) fx: [Real; BATCH],
    pub(super) fy: [Real; BATCH],
    pub(super) torque_own: [Real; BATCH],
    pub(super) torque_other: [Real; BATCH],
    pub(super) shear: [Real; BATCH],
    pub(super) rolling: [Real; BATCH],
    /// Energy ledger only: last step's work settled now (pending pairs) ...
    pub(super) settle_friction: [Real; BATCH],
    pub(super) settle_damping: [Real; BATCH],
    /// ... this step's work known now ...
    pub(super) record_friction: [Real; BATCH],
    pub(super) record_damping: [Real; BATCH],
    /// ... the dashpot forces whose work the next step settles ...
    pub(super) damping_normal: [Real; BATCH],
    pub(super) damping_shear: [Real; BATCH],
    /// ... and the strain energy, normal and shear plus rolling.
    pub(super) strain_normal: [Real; BATCH],
    pub(super) strain_shear: [Real; BATCH],
}

/// A thread's batch memory (kept between calls: no 10 kB to clear per chunk).
struct Scratch {
    batch: Batch,
    solved: Solved,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Box<Scratch>> = std::cell::RefCell::new(Box::new(Scratch {
        batch: Batch::new(),
        solved: Solved {
            fx: [0.0; BATCH],
            fy: [0.0; BATCH],
            torque_own: [0.0; BATCH],
            torque_other: [0.0; BATCH],
            shear: [0.0; BATCH],
            rolling: [0.0; BATCH],
            settle_friction: [0.0; BATCH],
            settle_damping: [0.0; BATCH],
            record_friction: [0.0; BATCH],
            record_damping: [0.0; BATCH],
            damping_normal: [0.0; BATCH],
            damping_shear: [0.0; BATCH],
            strain_normal: [0.0; BATCH],
            strain_shear: [0.0; BATCH],
        },
    }));
}

impl Batch {
    fn new() -> Batch {
        let zero = [0.0; BATCH];
        Batch {
            len: 0,
            uniform: true,
            any_touching: false,
            first_pair: 0,
            slot: [0; BATCH],
            owner: [0; BATCH],
            pair: [0; BATCH],
            dx: zero,
            dy: zero,
            ri: zero,
            rj: zero,
            vix: zero,
            viy: zero,
            wi: zero,
            vjx: zero,
            vjy: zero,
            wj: zero,
            mi: zero,
            mj: zero,
            shear: zero,
            rolling: zero,
            pending: [false; BATCH],
            settle_only: [false; BATCH],
            deferred_normal: zero,
            deferred_shear: zero,
            apart_friction: zero,
            apart_damping: zero,
        }
    }

    /// Empties the batch.
    fn clear(&mut self) {
        self.len = 0;
        self.uniform = true;
        self.any_touching = false;
    }
}

/// One chunk of pebbles (as [`super::chunk_forces`]): their touching pairs (and those that
/// still owe last step's work) in batches, then their wall rows; the energy terms with `E` (the
/// energy ledger).
#[inline(always)]
pub(super) fn chunk_forces_batched<const E: bool, const L: u8>(
    ctx: &Ctx,
    first: usize,
    mut out: ChunkRows,
) {
    let n_materials = ctx.materials.materials.len() as u32;
    out.force.fill(Vec2::zeros());
    out.torque.fill(0.0);
    let PebbleView {
        pos,
        vel,
        omega,
        radius,
        material,
        body,
    } = ctx.p.resliced();
    SCRATCH.with_borrow_mut(|scratch| {
        let Scratch { batch, solved } = &mut **scratch;
        batch.clear();
        // One pass over the chunk's slots (a loop per row would end at a data-dependent
        // count: a branch mispredicted about once per pebble).
        for s in 0..out.pair_slots.len() {
            let slot = &mut out.pair_slots[s];
            let i = slot.owner as usize;
            let own = Own::of(ctx, i);
            let j = slot.other as usize;
            let rj = radius[j];
            let d = own.pos - pos[j];
            let dist2 = d.norm_squared();
            let rsum = own.radius + rj;
            let touching = dist2 < rsum * rsum;
            let pending = E && out.deferred[s].active;
            let b = &mut *batch;
            let m = b.len;
            if !touching {
                if pending {
                    // Apart now: settle last step's work (as the scalar kernel does, with
                    // this half step's velocities and the history before it is cleared).
                    let frame = PairFrame::new(
                        d, dist2, rsum, own.radius, rj, own.vel, own.omega, vel[j], omega[j],
                    );
                    let w = &mut out.deferred[s];
                    let (friction, damping) = w.settle(
                        &slot.history,
                        frame.v_rel.dot(&frame.n),
                        frame.v_rel.dot(&frame.t),
                        own.omega - omega[j],
                        ctx.dt_previous,
                    );
                    w.active = false;
                    b.slot[m] = s as u32;
                    b.owner[m] = (i - first) as u32;
                    b.settle_only[m] = true;
                    b.apart_friction[m] = friction;
                    b.apart_damping[m] = damping;
                    b.len = m + 1;
                    clear_apart(slot);
                    if b.len == BATCH {
                        flush::<E, L, false>(ctx, batch, solved, 0, &mut out);
                    }
                    continue;
                }
                clear_apart(slot);
                continue;
            }
            let pair = own.material * n_materials + material[j];
            b.slot[m] = s as u32;
            b.owner[m] = (i - first) as u32;
            b.pair[m] = pair;
            if b.any_touching {
                b.uniform &= pair == b.first_pair;
            } else {
                b.any_touching = true;
                b.first_pair = pair;
            }
            if E {
                let w = &out.deferred[s];
                b.pending[m] = pending;
                b.settle_only[m] = false;
                b.deferred_normal[m] = w.normal_damping_force;
                b.deferred_shear[m] = w.shear_damping_force;
            }
            b.dx[m] = d.x;
            b.dy[m] = d.y;
            b.ri[m] = own.radius;
            b.rj[m] = rj;
            b.vix[m] = own.vel.x;
            b.viy[m] = own.vel.y;
            b.wi[m] = own.omega;
            let vj = vel[j];
            b.vjx[m] = vj.x;
            b.vjy[m] = vj.y;
            b.wj[m] = omega[j];
            b.mi[m] = own.mass;
            b.mj[m] = ctx.mass[body[j] as usize];
            b.shear[m] = slot.history.shear_force;
            b.rolling[m] = slot.history.rolling_moment;
            b.len = m + 1;
            if b.len == BATCH {
                flush::<E, L, false>(ctx, batch, solved, 0, &mut out);
            }
        }
        flush::<E, L, false>(ctx, batch, solved, 0, &mut out);
    });
    wall_rows::<E, L>(ctx, first, &mut out);
}

/// The chunk's wall rows, after its pair rows: each pebble's wall slots, in slot order, added to
/// its own-row sums. One pass over the chunk's wall slots (each slot's owner from the slot), not
/// a look at every pebble's row: most rows are empty.
#[inline(always)]
fn wall_rows<const E: bool, const L: u8>(ctx: &Ctx, first: usize, out: &mut ChunkRows) {
    let mut unused = PebbleAccum::default();
    for slot in out.wall_slots.iter_mut() {
        let i = slot.owner as usize;
        let k = i - first;
        let own = Own::of(ctx, i);
        let (mut f, mut t) = (out.force[k], out.torque[k]);
        let a = if E { &mut out.acc[k] } else { &mut unused };
        wall_contact::<E, L>(ctx, &own, slot, &mut f, &mut t, a);
        out.force[k] = f;
        out.torque[k] = t;
    }
}

/// One chunk of pebbles without the energy ledger: every pair slot of the chunk goes into the
/// batches, apart or touching, in one flat pass over the chunk's slots; the solver gives a pair
/// that does not touch no force, moment or history (+0.0 each, what `clear_apart` leaves), and
/// adding +0.0 to a pebble's sum changes no bit (a sum that starts at +0.0 is never -0.0), so
/// the result is bitwise that of [`chunk_forces_batched`] and of the scalar kernel. Why: the
/// loop per pebble over its row ends at a data-dependent count and the test whether a pair
/// touches goes either way, two branches mispredicted about once per pebble; this pass has
/// neither (the solver does the work of the apart slots too, about a fifth more).
#[inline(always)]
pub(super) fn chunk_forces_flat<const L: u8>(ctx: &Ctx, first: usize, mut out: ChunkRows) {
    let n_slots = out.pair_slots.len();
    let n_materials = ctx.materials.materials.len() as u32;
    out.force.fill(Vec2::zeros());
    out.torque.fill(0.0);
    let PebbleView {
        pos,
        vel,
        omega,
        radius,
        material,
        body,
    } = ctx.p.resliced();
    let mass = ctx.mass;
    SCRATCH.with_borrow_mut(|scratch| {
        let Scratch { batch, solved } = &mut **scratch;
        for group in (0..n_slots).step_by(BATCH) {
            let len = BATCH.min(n_slots - group);
            let b = &mut *batch;
            b.clear();
            // The solver runs on every batch: the apart pairs get their zeros from it.
            b.any_touching = true;
            let (first_i, first_j) = (out.pair_slots[group].owner, out.pair_slots[group].other);
            b.first_pair = material[first_i as usize] * n_materials + material[first_j as usize];
            for m in 0..len {
                let slot = &out.pair_slots[group + m];
                let (i, j) = (slot.owner as usize, slot.other as usize);
                let (ri, rj) = (radius[i], radius[j]);
                let d = pos[i] - pos[j];
                let pair = material[i] * n_materials + material[j];
                b.uniform &= pair == b.first_pair;
                b.owner[m] = (i - first) as u32;
                b.pair[m] = pair;
                b.dx[m] = d.x;
                b.dy[m] = d.y;
                b.ri[m] = ri;
                b.rj[m] = rj;
                let (vi, vj) = (vel[i], vel[j]);
                b.vix[m] = vi.x;
                b.viy[m] = vi.y;
                b.wi[m] = omega[i];
                b.vjx[m] = vj.x;
                b.vjy[m] = vj.y;
                b.wj[m] = omega[j];
                b.mi[m] = mass[body[i] as usize];
                b.mj[m] = mass[body[j] as usize];
                b.shear[m] = slot.history.shear_force;
                b.rolling[m] = slot.history.rolling_moment;
            }
            b.len = len;
            flush::<false, L, true>(ctx, batch, solved, group, &mut out);
        }
    });
    wall_rows::<false, L>(ctx, first, &mut out);
}

/// Solves the batch, writes its slots and adds its forces (and energy terms) to their pebbles
/// (in batch order, which is slot order); empties it. `ALL`: the batch holds apart pairs too
/// (the flat kernel), which get zeros, and is the chunk's slots `group..` in order.
#[inline(always)]
fn flush<const E: bool, const L: u8, const ALL: bool>(
    ctx: &Ctx,
    batch: &mut Batch,
    solved: &mut Solved,
    group: usize,
    out: &mut ChunkRows,
) {
    let len = batch.len.min(BATCH);
    if len == 0 {
        return;
    }
    let table = &ctx.materials.pairs;
    let (dt, dt_previous) = (ctx.dt, ctx.dt_previous);
    if !batch.any_touching {
        // Only pairs that came apart: nothing to solve.
    } else if batch.uniform {
        let pp = &table[batch.first_pair as usize];
        if super::law::<L>(pp) == LawKind::Linear {
            linear_lanes::solve::<E, ALL>(pp, batch, len, dt, dt_previous, solved);
        } else {
            for k in 0..len {
                if !(E && batch.settle_only[k]) {
                    solve_one::<E, L, ALL>(pp, batch, k, dt, dt_previous, solved);
                }
            }
        }
    } else {
        for k in 0..len {
            if !(E && batch.settle_only[k]) {
                let pp = &table[batch.pair[k] as usize];
                solve_one::<E, L, ALL>(pp, batch, k, dt, dt_previous, solved);
            }
        }
    }
    for k in 0..len {
        let s = if ALL {
            group + k
        } else {
            batch.slot[k] as usize
        };
        let o = batch.owner[k] as usize;
        if E && batch.settle_only[k] {
            let a = &mut out.acc[o];
            a.slip_particle += batch.apart_friction[k];
            a.damping += batch.apart_damping[k];
            continue;
        }
        let slot = &mut out.pair_slots[s];
        let f = Vec2::new(solved.fx[k], solved.fy[k]);
        slot.force = f;
        slot.torque_other = solved.torque_other[k];
        slot.history = ContactHistory {
            shear_force: solved.shear[k],
            rolling_moment: solved.rolling[k],
        };
        if E {
            out.deferred[s] = DeferredWork {
                active: true,
                normal_damping_force: solved.damping_normal[k],
                shear_damping_force: solved.damping_shear[k],
            };
            // Per term in the scalar kernel's order: last step's work settled, then this step's.
            let a = &mut out.acc[o];
            if batch.pending[k] {
                a.slip_particle += solved.settle_friction[k];
                a.damping += solved.settle_damping[k];
            }
            a.slip_particle += solved.record_friction[k];
            a.damping += solved.record_damping[k];
            a.strain_normal += solved.strain_normal[k];
            a.strain_shear += solved.strain_shear[k];
        }
        out.force[o] += f;
        out.torque[o] += solved.torque_own[k];
    }
    batch.clear();
}

/// Pair `k` of the batch, through the scalar kernel's definition (`ALL`: zeros if it does not
/// touch).
#[inline(always)]
fn solve_one<const E: bool, const L: u8, const ALL: bool>(
    pp: &PairParams,
    b: &Batch,
    k: usize,
    dt: Real,
    dt_previous: Real,
    out: &mut Solved,
) {
    // As the gather found them (Vec2::norm_squared: 0 + (x x + y y), the same bits).
    let (dist2, rsum) = (b.dx[k] * b.dx[k] + b.dy[k] * b.dy[k], b.ri[k] + b.rj[k]);
    let touching = dist2 < rsum * rsum;
    if ALL && !touching {
        out.fx[k] = 0.0;
        out.fy[k] = 0.0;
        out.torque_own[k] = 0.0;
        out.torque_other[k] = 0.0;
        out.shear[k] = 0.0;
        out.rolling[k] = 0.0;
        return;
    }
    let frame = PairFrame::new(
        Vec2::new(b.dx[k], b.dy[k]),
        dist2,
        rsum,
        b.ri[k],
        b.rj[k],
        Vec2::new(b.vix[k], b.viy[k]),
        b.wi[k],
        Vec2::new(b.vjx[k], b.vjy[k]),
        b.wj[k],
    );
    let old = ContactHistory {
        shear_force: b.shear[k],
        rolling_moment: b.rolling[k],
    };
    let mut history = old;
    let relative_spin = b.wi[k] - b.wj[k];
    let (kin, r, f) = touching_pair::<E, L>(
        pp,
        &frame,
        b.ri[k],
        b.rj[k],
        rsum,
        relative_spin,
        b.mi[k],
        b.mj[k],
        dt,
        &mut history,
    );
    out.fx[k] = f.force.x;
    out.fy[k] = f.force.y;
    out.torque_own[k] = f.torque_own;
    out.torque_other[k] = f.torque_other;
    out.shear[k] = history.shear_force;
    out.rolling[k] = history.rolling_moment;
    if E {
        if b.pending[k] {
            let last = DeferredWork {
                active: true,
                normal_damping_force: b.deferred_normal[k],
                shear_damping_force: b.deferred_shear[k],
            };
            let (friction, damping) = last.settle(
                &old,
                frame.v_rel.dot(&frame.n),
                frame.v_rel.dot(&frame.t),
                relative_spin,
                dt_previous,
            );
            out.settle_friction[k] = friction;
            out.settle_damping[k] = damping;
        }
        let (d, friction, damping) = DeferredWork::record(&kin, &r);
        out.record_friction[k] = friction;
        out.record_damping[k] = damping;
        out.damping_normal[k] = d.normal_damping_force;
        out.damping_shear[k] = d.shear_damping_force;
        out.strain_normal[k] = r.normal_strain_energy;
        out.strain_shear[k] = r.strain_energy - r.normal_strain_energy;
    }
}

#[cfg(test)]
mod tests {
    use crate::pipeline::CpuPipeline;
    use crate::prelude::*;

    /// A packed bed of one grain material or two (`mixed`; every dashpot and rolling resistance
    /// on, or both grains on the Hertz law) in a box, overlapping from the start and stirred, so that
    /// the pair kernels see uniform and mixed batches, sliding and sticking contacts, tension
    /// clipping and contacts that open and close.
    fn stirred_bed(hertz: bool, no_tension: bool, mixed: bool, energy: bool) -> State {
        let mut a = if hertz {
            Material::hertz("a", 900.0, 1e7, 0.25, 0.3)
        } else {
            Material::linear("a", 900.0, 4e5, 1.2e5, 0.3)
        };
        a.normal_damping = 0.2;
        a.shear_damping = 0.1;
        a.rolling_friction = 0.05;
        let b = if hertz {
            Material::hertz("b", 1500.0, 2e7, 0.3, 0.5)
        } else {
            let mut b = Material::linear("b", 1500.0, 6e5, 2e5, 0.5);
            b.normal_damping = 0.4;
            b
        };
        let steel = Material::linear("steel", 0.0, 0.0, 0.0, 0.4).as_rigid();
        let mut table = MaterialTable::new(vec![a, b, steel], vec![]).unwrap();
        table.no_tension = no_tension;
        let params = SimParams {
            time_step: TimeStep::Fixed(2e-6),
            skin: 2e-4,
            track_energy: energy,
            ..SimParams::default()
        };
        let mut state = State::new(params, table).unwrap();
        let wall = state
            .walls
            .add_body("box", Vec2::zeros(), WallMotion::fixed())
            .unwrap();
        let (w, h) = (0.04, 0.06);
        for (p, q) in [
            (Vec2::new(w, 0.0), Vec2::new(0.0, 0.0)),
            (Vec2::new(0.0, 0.0), Vec2::new(0.0, h)),
            (Vec2::new(w, h), Vec2::new(w, 0.0)),
        ] {
            state
                .walls
                .add_segment(wall, "side", 2, p, q, false)
                .unwrap();
        }
        let mut seed: u64 = 12345;
        let mut random = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        // Spacing 1.9 mm against radii 0.9-1.1 mm: most neighbours overlap at the start.
        for k in 0..400 {
            let pos = Vec2::new(
                0.0012 + (k % 20) as f64 * 0.0019,
                0.0012 + (k / 20) as f64 * 0.0019,
            );
            let radius = 0.0009 + 0.0002 * random();
            let material = (mixed && k % 3 == 0) as u32;
            let body = state
                .particles
                .add_disk(
                    &state.materials,
                    material,
                    pos,
                    radius,
                    MassModel::Disk { thickness: 0.2 },
                )
                .unwrap();
            state.particles.bodies.vel[body] = Vec2::new(random() - 0.5, random() - 0.5) * 0.4;
            state.particles.bodies.omega[body] = (random() - 0.5) * 200.0;
        }
        state
    }

    fn run(mut state: State, scalar: bool, steps: u64) -> State {
        let mut pipeline = CpuPipeline::new();
        pipeline.scalar_kernel = scalar;
        pipeline.step(&mut state, steps).unwrap();
        state
    }

    /// The batched kernel gives bitwise the scalar kernel's result, with and without the energy
    /// ledger: same state hash (bodies, contact histories, every energy term) after 400 steps,
    /// and every slot's force and deferred work bitwise equal.
    #[test]
    fn batched_kernel_is_bitwise_the_scalar_kernel() {
        for (hertz, no_tension, mixed, energy) in [
            (false, false, false, false),
            (false, true, false, false),
            (false, false, true, false),
            (true, false, true, false),
            (false, false, false, true),
            (false, true, true, true),
            (true, false, true, true),
        ] {
            let bed = stirred_bed(hertz, no_tension, mixed, energy);
            let scalar = run(bed.clone(), true, 400);
            let batched = run(bed, false, 400);
            let touching = scalar
                .contacts
                .pairs
                .slots
                .iter()
                .filter(|s| s.force != Vec2::zeros())
                .count();
            assert!(
                touching > 500,
                "{touching} touching pairs: the bed is not packed"
            );
            let case =
                format!("hertz {hertz}, no_tension {no_tension}, mixed {mixed}, energy {energy}");
            assert_eq!(scalar.state_hash(), batched.state_hash(), "{case}");
            assert_eq!(
                scalar.contacts.pairs.slots, batched.contacts.pairs.slots,
                "{case}"
            );
            assert_eq!(
                scalar.contacts.pairs.deferred, batched.contacts.pairs.deferred,
                "{case}"
            );
            if energy {
                // The ledger is live: slip and dashpot work have been booked.
                let e = &batched.energy;
                assert!(
                    e.friction_particle_particle > 0.0 && e.damping_viscous > 0.0,
                    "{case}: {e:?}"
                );
            }
            assert_eq!(
                scalar.particles.pebbles.force,
                batched.particles.pebbles.force
            );
        }
    }
}
