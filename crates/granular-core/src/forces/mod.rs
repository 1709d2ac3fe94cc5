//! The force stage: every candidate pair's contact response, computed into the pair's own slot
//! (chunk by chunk of pebbles, see [`ForceStage`] and `crate::sweep`), then gathered per pebble in
//! partner order by the body stage. No float is ever accumulated in thread-arrival order, so
//! results are bitwise identical for any number of threads. The pairs go through the batched
//! kernel (`pair_batch`, `linear_lanes`; with or without the energy ledger), bitwise equal to the
//! scalar one, which is kept as its reference.

use crate::body::{BodySet, PebbleSet};
use crate::contact::store::{PairSlot, WallSlot};
use crate::contact::DeferredWork;
use crate::contact::{
    contact_response, ContactGeometry, ContactHistory, ContactKinematics, ContactResponse,
    ContactStore, LawKind, MaterialTable, PairParams,
};
use crate::math::{cross, omega_cross, perp, Real, Vec2};
use crate::narrow_phase::wall_hit;
use crate::wall::WallSet;

mod linear_lanes;
mod pair_batch;

/// The energy terms of one pebble's own contacts this step (energy tracking only), or their sum
/// over pebbles.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PebbleAccum {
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

impl std::ops::Add for PebbleAccum {
    type Output = PebbleAccum;
    fn add(self, o: PebbleAccum) -> PebbleAccum {
        PebbleAccum {
            strain_normal: self.strain_normal + o.strain_normal,
            strain_shear: self.strain_shear + o.strain_shear,
            slip_particle: self.slip_particle + o.slip_particle,
            slip_wall: self.slip_wall + o.slip_wall,
            damping: self.damping + o.damping,
        }
    }
}

/// Sizes the pairs' deferred work for a step: one per slot with `track_energy`, else empty
/// (without energy tracking the work still pending from the last step is not booked, and
/// settling it would change no force: it is dropped).
pub(crate) fn prepare_energy(store: &mut ContactStore, track_energy: bool) {
    let pairs = &mut store.pairs;
    if track_energy {
        if pairs.deferred.len() != pairs.slots.len() {
            pairs.deferred.clear();
            pairs
                .deferred
                .resize(pairs.slots.len(), DeferredWork::default());
        }
    } else {
        pairs.deferred.clear();
    }
}

/// The force stage of one step, applied chunk by chunk: every pair slot of a pebble's own row
/// (partners with larger indices) and its wall slots. A chunk reads the pre-step kinematics of
/// its pebbles and of their partners and writes only its own rows and pebbles, so chunks may run
/// in any order and in parallel; each pebble's own-row sums (the forces of its pair and wall
/// slots, in slot order, and their moments about its centre) go into `force` / `torque`, where
/// the body stage adds the lower-triangle slots; with energy tracking the energy terms go into
/// `acc` and the pairs' deferred work.
pub(crate) struct ForceStage<'a> {
    ctx: Ctx<'a>,
    pair_start: &'a [u32],
    wall_start: &'a [u32],
    /// Kernel variant: the law of every pair of the table, or [`ANY`].
    law: u8,
    track_energy: bool,
    /// The batched pair kernel (bitwise the scalar one's result, faster; the scalar one is
    /// kept as its reference).
    batched: bool,
}

impl<'a> ForceStage<'a> {
    /// The stage over the pebbles `pebbles` before the step, the neighbour list's row starts
    /// and the time steps of this and the last step.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        pebbles: PebbleView<'a>,
        mass: &'a [Real],
        materials: &'a MaterialTable,
        walls: &'a WallSet,
        pair_start: &'a [u32],
        wall_start: &'a [u32],
        dt_previous: Real,
        dt: Real,
        track_energy: bool,
        batched: bool,
    ) -> Self {
        let single_law = |law| materials.pairs.iter().all(|p| p.law == law);
        let law = if single_law(LawKind::Linear) {
            LINEAR
        } else if single_law(LawKind::HertzMindlin) {
            HERTZ
        } else {
            ANY
        };
        ForceStage {
            ctx: Ctx {
                p: pebbles,
                mass,
                materials,
                walls,
                dt,
                dt_previous,
            },
            pair_start,
            wall_start,
            law,
            track_energy,
            batched,
        }
    }

    /// Row starts of the pair list.
    pub(crate) fn pair_start(&self) -> &'a [u32] {
        self.pair_start
    }

    /// Row starts of the wall-contact list.
    pub(crate) fn wall_start(&self) -> &'a [u32] {
        self.wall_start
    }

    /// Pebbles `first..first + rows.force.len()`: their pair and wall rows, sums and energy
    /// terms (see [`ChunkRows`]).
    pub(crate) fn chunk(&self, first: usize, rows: ChunkRows) {
        let (ctx, ps, ws) = (&self.ctx, self.pair_start, self.wall_start);
        // One kernel per law where the whole pair table uses one law (the usual case): the
        // compiler then drops the other laws' code from the loop.
        macro_rules! run {
            ($l:expr) => {
                match (self.batched, self.track_energy) {
                    (true, true) => {
                        pair_batch::chunk_forces_batched::<true, { $l }>(ctx, first, rows)
                    }
                    (true, false) => pair_batch::chunk_forces_flat::<{ $l }>(ctx, first, rows),
                    (false, true) => chunk_forces::<true, { $l }>(ctx, ps, ws, first, rows),
                    (false, false) => chunk_forces::<false, { $l }>(ctx, ps, ws, first, rows),
                }
            };
        }
        match self.law {
            LINEAR => run!(LINEAR),
            HERTZ => run!(HERTZ),
            _ => run!(ANY),
        }
    }
}

/// What the force stage writes for one chunk of pebbles: their own rows of pair slots (and, with
/// energy tracking, the slots' deferred work; else empty) and of wall slots, each pebble's sums
/// of its own rows' forces and moments, and its energy terms (empty without energy tracking).
pub(crate) struct ChunkRows<'s> {
    /// Sum of the own rows' forces on each pebble (output).
    pub force: &'s mut [Vec2],
    /// Sum of their moments about each pebble's centre (output).
    pub torque: &'s mut [Real],
    /// The chunk's pair rows.
    pub pair_slots: &'s mut [PairSlot],
    /// The chunk's wall rows.
    pub wall_slots: &'s mut [WallSlot],
    /// The pair rows' deferred work.
    pub deferred: &'s mut [DeferredWork],
    /// Energy terms per pebble (added to).
    pub acc: &'s mut [PebbleAccum],
}

/// Kernel variants: every pair of the table has the linear law, the Hertz-Mindlin law, or any.
const LINEAR: u8 = 0;
const HERTZ: u8 = 1;
const ANY: u8 = 2;

/// The law of a pair in kernel variant `L` (a constant unless `L` is [`ANY`]).
#[inline(always)]
fn law<const L: u8>(p: &PairParams) -> LawKind {
    match L {
        LINEAR => LawKind::Linear,
        HERTZ => LawKind::HertzMindlin,
        _ => p.law,
    }
}

/// The pebble data the force kernels read (the kinematics before the step).
#[derive(Clone, Copy)]
pub(crate) struct PebbleView<'a> {
    /// Centres.
    pub pos: &'a [Vec2],
    /// Velocities.
    pub vel: &'a [Vec2],
    /// Angular velocities.
    pub omega: &'a [Real],
    /// Radii.
    pub radius: &'a [Real],
    /// Material ids.
    pub material: &'a [u32],
    /// Owning bodies.
    pub body: &'a [u32],
}

impl PebbleView<'_> {
    /// Every array resliced to the length of `pos`: after the first index of a pebble the
    /// compiler knows it is in bounds for the others (one bounds check for all).
    #[inline(always)]
    pub(crate) fn resliced(&self) -> Self {
        let n = self.pos.len();
        PebbleView {
            pos: &self.pos[..n],
            vel: &self.vel[..n],
            omega: &self.omega[..n],
            radius: &self.radius[..n],
            material: &self.material[..n],
            body: &self.body[..n],
        }
    }
}

/// Everything the force kernels share.
struct Ctx<'a> {
    p: PebbleView<'a>,
    mass: &'a [Real],
    materials: &'a MaterialTable,
    walls: &'a WallSet,
    dt: Real,
    dt_previous: Real,
}

/// Pebble i's data, read once for all the slots of its row.
#[derive(Clone, Copy)]
struct Own {
    pos: Vec2,
    vel: Vec2,
    omega: Real,
    radius: Real,
    material: u32,
    mass: Real,
}

impl Own {
    #[inline(always)]
    fn of(ctx: &Ctx, i: usize) -> Own {
        let p = &ctx.p;
        Own {
            pos: p.pos[i],
            vel: p.vel[i],
            omega: p.omega[i],
            radius: p.radius[i],
            material: p.material[i],
            mass: ctx.mass[p.body[i] as usize],
        }
    }
}

/// One chunk of pebbles: their own rows of pair slots, then of wall slots.
#[inline(always)]
fn chunk_forces<const E: bool, const L: u8>(
    ctx: &Ctx,
    pair_start: &[u32],
    wall_start: &[u32],
    first: usize,
    rows: ChunkRows,
) {
    let ChunkRows {
        force,
        torque,
        pair_slots,
        wall_slots,
        deferred,
        acc,
    } = rows;
    let pair_base = pair_start[first] as usize;
    let wall_base = wall_start[first] as usize;
    let mut unused = PebbleAccum::default();
    for k in 0..force.len() {
        let i = first + k;
        let a = if E { &mut acc[k] } else { &mut unused };
        let rows = pair_start[i] as usize - pair_base..pair_start[i + 1] as usize - pair_base;
        let walls = wall_start[i] as usize - wall_base..wall_start[i + 1] as usize - wall_base;
        let ds = if E {
            &mut deferred[rows.clone()]
        } else {
            &mut []
        };
        let (f, t) =
            row_forces::<E, L>(ctx, i, &mut pair_slots[rows], ds, &mut wall_slots[walls], a);
        force[k] = f;
        torque[k] = t;
    }
}

/// Pebble i's own row: its pair slots (partners ascending), then its wall slots. Returns the
/// sums of their forces on i and of their moments about its centre, in slot order; with `E`,
/// adds the energy terms to `a` (`deferred` is the row's deferred work, else empty).
#[inline(always)]
fn row_forces<const E: bool, const L: u8>(
    ctx: &Ctx,
    i: usize,
    pair_slots: &mut [PairSlot],
    deferred: &mut [DeferredWork],
    wall_slots: &mut [WallSlot],
    a: &mut PebbleAccum,
) -> (Vec2, Real) {
    let own = Own::of(ctx, i);
    let mut f = Vec2::zeros();
    let mut t: Real = 0.0;
    if E {
        for (slot, d) in pair_slots.iter_mut().zip(deferred) {
            pair_contact::<true, L>(ctx, &own, slot, d, &mut f, &mut t, a);
        }
    } else {
        let mut none = DeferredWork::default();
        for slot in pair_slots {
            pair_contact::<false, L>(ctx, &own, slot, &mut none, &mut f, &mut t, a);
        }
    }
    for slot in wall_slots {
        wall_contact::<E, L>(ctx, &own, slot, &mut f, &mut t, a);
    }
    (f, t)
}

/// A candidate pair that does not touch (any more): no history, force or moment (+0.0 each).
/// Written only where a bit changes: most candidate pairs stay apart for many steps. (Bits, not
/// values: a -0.0 left behind would differ from the +0.0 that the flat kernel writes.)
#[inline(always)]
pub(crate) fn clear_apart(slot: &mut PairSlot) {
    let h = &slot.history;
    let bits = slot.torque_other.to_bits()
        | slot.force.x.to_bits()
        | slot.force.y.to_bits()
        | h.shear_force.to_bits()
        | h.rolling_moment.to_bits();
    if bits != 0 {
        slot.history = ContactHistory::default();
        slot.force = Vec2::zeros();
        slot.torque_other = 0.0;
    }
}

#[inline(always)]
fn pair_contact<const E: bool, const L: u8>(
    ctx: &Ctx,
    own: &Own,
    slot: &mut PairSlot,
    deferred: &mut DeferredWork,
    f_sum: &mut Vec2,
    t_sum: &mut Real,
    a: &mut PebbleAccum,
) {
    let p = &ctx.p;
    let j = slot.other as usize;
    let (ri, rj) = (own.radius, p.radius[j]);
    let d = own.pos - p.pos[j];
    let dist2 = d.norm_squared();
    let rsum = ri + rj;
    let touching = dist2 < rsum * rsum;
    let pending = E && deferred.active;
    if !touching && !pending {
        clear_apart(slot);
        return;
    }
    let frame = PairFrame::new(
        d, dist2, rsum, ri, rj, own.vel, own.omega, p.vel[j], p.omega[j],
    );
    let PairFrame { n, t, v_rel, .. } = frame;
    let (wi, wj) = (own.omega, p.omega[j]);
    if pending {
        // Settle the last step's work with this half step's velocities.
        let (friction, damping) = deferred.settle(
            &slot.history,
            v_rel.dot(&n),
            v_rel.dot(&t),
            wi - wj,
            ctx.dt_previous,
        );
        a.slip_particle += friction;
        a.damping += damping;
        deferred.active = false;
    }
    if !touching {
        clear_apart(slot);
        return;
    }
    let pp = ctx.materials.pair(own.material, p.material[j]);
    let (mi, mj) = (own.mass, ctx.mass[p.body[j] as usize]);
    let (kin, r, out) = touching_pair::<E, L>(
        pp,
        &frame,
        ri,
        rj,
        rsum,
        wi - wj,
        mi,
        mj,
        ctx.dt,
        &mut slot.history,
    );
    slot.force = out.force;
    slot.torque_other = out.torque_other;
    if E {
        let (d, friction, damping) = DeferredWork::record(&kin, &r);
        *deferred = d;
        a.slip_particle += friction;
        a.damping += damping;
    }
    *f_sum += out.force;
    *t_sum += out.torque_own;
    if E {
        a.strain_normal += r.normal_strain_energy;
        a.strain_shear += r.strain_energy - r.normal_strain_energy;
    }
}

/// The frame of a disk pair whose centres are `d` = xi - xj apart (|d|^2 = `dist2`): the unit
/// normal from j to i (an arbitrary, fixed one for coincident centres), the tangent, the overlap
/// `rsum - |d|`, the lever arms from each centre to the contact point (the middle of the
/// overlap) and i's velocity relative to j there.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairFrame {
    /// Unit normal from j to i.
    pub n: Vec2,
    /// Unit tangent perp(n).
    pub t: Vec2,
    /// Overlap (> 0 when touching) [m].
    pub overlap: Real,
    /// Lever arm of i [m].
    pub arm_i: Vec2,
    /// Lever arm of j [m].
    pub arm_j: Vec2,
    /// Velocity of i relative to j at the contact point [m/s].
    pub v_rel: Vec2,
}

impl PairFrame {
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn new(
        d: Vec2,
        dist2: Real,
        rsum: Real,
        ri: Real,
        rj: Real,
        vi: Vec2,
        wi: Real,
        vj: Vec2,
        wj: Real,
    ) -> PairFrame {
        let dist = dist2.sqrt();
        let n = if dist > 0.0 {
            d * (1.0 / dist)
        } else {
            Vec2::new(1.0, 0.0)
        };
        let overlap = rsum - dist;
        let arm_i = -n * (ri - 0.5 * overlap);
        let arm_j = n * (rj - 0.5 * overlap);
        let v_rel = vi + omega_cross(wi, arm_i) - vj - omega_cross(wj, arm_j);
        PairFrame {
            n,
            t: perp(n),
            overlap,
            arm_i,
            arm_j,
            v_rel,
        }
    }
}

/// What a touching pair puts on its two pebbles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairForces {
    /// Force on i [N] (j gets the opposite).
    pub force: Vec2,
    /// Moment on i about its centre [N m].
    pub torque_own: Real,
    /// Moment on j about its centre [N m].
    pub torque_other: Real,
}

/// The response of a touching pair (overlap > 0) in its frame; advances the history. The one
/// definition the scalar and the batched kernels share.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn touching_pair<const E: bool, const L: u8>(
    pp: &PairParams,
    frame: &PairFrame,
    ri: Real,
    rj: Real,
    rsum: Real,
    relative_spin: Real,
    mi: Real,
    mj: Real,
    dt: Real,
    history: &mut ContactHistory,
) -> (ContactKinematics, ContactResponse, PairForces) {
    let PairFrame {
        n,
        t,
        overlap,
        arm_i,
        arm_j,
        v_rel,
    } = *frame;
    // One division for the radius and one for the mass combinations.
    let rolling_radius = ri * rj * (1.0 / rsum);
    let kin = ContactKinematics {
        geometry: ContactGeometry {
            overlap,
            hertz_radius: 2.0 * rolling_radius,
        },
        normal_velocity: v_rel.dot(&n),
        tangential_velocity: v_rel.dot(&t),
        relative_spin,
        rolling_radius,
        effective_mass: mi * mj / (mi + mj),
        dt,
        energy: E,
    };
    let r = contact_response(pp, law::<L>(pp), &kin, history);
    let f = r.normal_force * n + r.shear_force * t;
    let forces = PairForces {
        force: f,
        torque_own: cross(arm_i, f) + r.rolling_moment,
        torque_other: cross(arm_j, -f) - r.rolling_moment,
    };
    (kin, r, forces)
}

#[inline(always)]
fn wall_contact<const E: bool, const L: u8>(
    ctx: &Ctx,
    own: &Own,
    slot: &mut WallSlot,
    f_sum: &mut Vec2,
    t_sum: &mut Real,
    a: &mut PebbleAccum,
) {
    let walls = ctx.walls;
    let (dt, dt_previous, track_energy) = (ctx.dt, ctx.dt_previous, E);
    let ri = own.radius;
    let e = &walls.elements[slot.element as usize];
    let wall = &walls.bodies[e.body as usize];
    let wi = own.omega;
    let hit = wall_hit(&walls.elements, slot.element as usize, own.pos, ri);
    if slot.deferred.active {
        // Settle last step's work with this half step's velocities (the contact geometry of
        // last step, moved by one step, is good to O(dt)).
        let n = hit.map_or(slot.normal, |h| h.normal);
        let arm = -n * ri;
        let point = own.pos + arm;
        let v_rel = own.vel + omega_cross(wi, arm) - wall.velocity_at(point);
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
    let point = own.pos + arm;
    let v_rel = own.vel + omega_cross(wi, arm) - wall.velocity_at(point);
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
        effective_mass: own.mass,
        dt,
        energy: track_energy,
    };
    let p = ctx.materials.pair(own.material, e.material);
    let r = contact_response(p, law::<L>(p), &kin, &mut slot.history);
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
    *f_sum += f;
    *t_sum += cross(arm, f) + r.rolling_moment;
    if track_energy {
        a.strain_normal += r.normal_strain_energy;
        a.strain_shear += r.strain_energy - r.normal_strain_energy;
    }
}

/// The energy held and owed, between two steps, by the contacts that `leaving` (one flag per
/// pebble) takes away: every pair slot with a leaving pebble on either side and every wall slot
/// of a leaving pebble. Each is evaluated by the force kernel itself on a copy of its slot, with
/// a zero time step (no history advances): the last step's work still pending is settled with the
/// current velocities, as the next step would settle it (`slip_*`, `damping`), and the strain
/// energy is that of the current positions (`strain_*`). Used when bodies are removed.
pub(crate) fn leaving_contact_energy(
    pebbles: &PebbleSet,
    bodies: &BodySet,
    materials: &MaterialTable,
    walls: &WallSet,
    store: &ContactStore,
    leaving: &[bool],
) -> PebbleAccum {
    let n = pebbles.len();
    let mut a = PebbleAccum::default();
    let pairs = &store.pairs;
    let built = pairs.start.len() == n + 1 && store.walls.start.len() == n + 1;
    if !built {
        return a;
    }
    let ctx = Ctx {
        p: PebbleView {
            pos: &pebbles.pos,
            vel: &pebbles.vel,
            omega: &pebbles.omega,
            radius: &pebbles.radius,
            material: &pebbles.material,
            body: &pebbles.body,
        },
        mass: &bodies.mass,
        materials,
        walls,
        dt: 0.0,
        dt_previous: store.dt_previous,
    };
    let (mut f, mut t) = (Vec2::zeros(), 0.0);
    for i in 0..n {
        let own = Own::of(&ctx, i);
        for s in pairs.row(i) {
            if !(leaving[i] || leaving[pairs.slots[s].other as usize]) {
                continue;
            }
            let mut slot = pairs.slots[s];
            let mut deferred = pairs.deferred.get(s).copied().unwrap_or_default();
            pair_contact::<true, ANY>(&ctx, &own, &mut slot, &mut deferred, &mut f, &mut t, &mut a);
        }
        if leaving[i] {
            for s in store.walls.row(i) {
                let mut slot = store.walls.slots[s];
                wall_contact::<true, ANY>(&ctx, &own, &mut slot, &mut f, &mut t, &mut a);
            }
        }
    }
    a
}
