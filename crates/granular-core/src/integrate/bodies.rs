//! Leapfrog for the bodies (thesis Eq. B.51-B.55): v(t + dt/2) = v(t - dt/2) + (F/m + g) dt,
//! x(t + dt) = x(t) + v(t + dt/2) dt, the same for rotation; with PFC's local non-viscous damping
//! F_d = -alpha |F| sign(v) per degree of freedom (Eq. B.66-B.69).
//!
//! One pass per chunk of bodies ([`BodyStage::chunk`], driven by `crate::sweep`): gather each
//! pebble's contact force (its own row's sum plus the lower-triangle slots, in partner order), sum
//! the pebbles onto the body, damp, advance, move the pebbles with the body, and measure how far
//! they have gone since the neighbour list was built.

use crate::body::{DOF_ROT, DOF_X, DOF_Y};
use crate::contact::store::PairSlot;
use crate::math::{cross, omega_cross, rotate_by, sin_cos, Real, Vec2};
use crate::state::BodyDamping;
use crate::sweep::BODY_CHUNK;

/// Energy increments of the bodies this step, and their kinetic energy after it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodyEnergy {
    /// Work done against gravity [J].
    pub body_work: Real,
    /// Work of the applied (external) body loads [J].
    pub applied_work: Real,
    /// Dissipated by local damping [J].
    pub damping_local: Real,
    /// Dissipated by body viscous damping [J].
    pub damping_viscous: Real,
    /// Translational kinetic energy at t + dt/2 [J].
    pub kinetic_translation: Real,
    /// Rotational kinetic energy at t + dt/2 [J].
    pub kinetic_rotation: Real,
    /// Largest speed at t + dt/2 [m/s] (instability check).
    pub max_speed: Real,
    /// Largest squared displacement of a pebble since the neighbour list was built [m^2] ...
    pub max_displacement_squared: Real,
    /// ... and the second largest (of another pebble; NaN if the largest is): no pair can have
    /// closed by more than the roots' sum.
    pub second_displacement_squared: Real,
}

impl std::ops::Add for BodyEnergy {
    type Output = BodyEnergy;
    fn add(self, o: BodyEnergy) -> BodyEnergy {
        BodyEnergy {
            body_work: self.body_work + o.body_work,
            applied_work: self.applied_work + o.applied_work,
            damping_local: self.damping_local + o.damping_local,
            damping_viscous: self.damping_viscous + o.damping_viscous,
            kinetic_translation: self.kinetic_translation + o.kinetic_translation,
            kinetic_rotation: self.kinetic_rotation + o.kinetic_rotation,
            max_speed: max_keeping_nan(self.max_speed, o.max_speed),
            max_displacement_squared: max_keeping_nan(
                self.max_displacement_squared,
                o.max_displacement_squared,
            ),
            second_displacement_squared: second_of_two_pairs(
                (
                    self.max_displacement_squared,
                    self.second_displacement_squared,
                ),
                (o.max_displacement_squared, o.second_displacement_squared),
            ),
        }
    }
}

/// The larger of two values, NaN if either is (`f64::max` would drop a NaN, and with it the
/// sign of a blow-up).
#[inline(always)]
fn max_keeping_nan(a: Real, b: Real) -> Real {
    if a > b || a.is_nan() {
        a
    } else {
        b
    }
}

/// sign(x) with sign(0) = 0 (PFC's convention: a body at rest gets no damping force).
#[inline(always)]
fn sign(x: Real) -> Real {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The body stage of one step, applied chunk by chunk (after the force stage has finished every
/// row that refers to the chunk's pebbles): gather each pebble's contact force (its own-row sums,
/// which the force stage left in `pebbles.force` / `pebbles.torque`, plus its lower-triangle
/// slots, in partner order), sum the pebbles onto their bodies, damp, advance, and write the
/// pebbles' new kinematics into separate arrays (the force stage of other chunks may still read
/// the old ones). The energy terms are only formed with `track_energy` (else they are zero); the
/// speed and displacement maxima always.
pub(crate) struct BodyStage<'a> {
    /// Body masses [kg].
    pub mass: &'a [Real],
    /// Body moments of inertia [kg m^2].
    pub inertia: &'a [Real],
    /// Fixed degrees of freedom.
    pub fixed: &'a [u8],
    /// Applied loads; both empty when every one is +0.0 (the same sums, with a constant zero
    /// instead of a value read from memory for every body and step).
    pub applied_force: &'a [Vec2],
    /// Applied moments (see `applied_force`).
    pub applied_torque: &'a [Real],
    /// The bonds' force on each body (empty without bonds; added to the contact force).
    pub bond_force: &'a [Vec2],
    /// The bonds' moment on each body about its centre of mass (see `bond_force`).
    pub bond_torque: &'a [Real],
    /// First pebble of each body (len = bodies + 1).
    pub pebble_start: &'a [u32],
    /// Lower incidence of the pair list.
    pub lower_start: &'a [u32],
    /// Slots of the lower incidence.
    pub lower_slot: &'a [u32],
    /// The pair list's [`crate::contact::store::PairList::reach`] (empty if not built for
    /// this list).
    pub reach: &'a [u32],
    /// Pebble offsets in the body frame; empty when every pebble sits at its body's centre.
    pub offsets: &'a [Vec2],
    /// Pebble positions before the step.
    pub pebble_pos: &'a [Vec2],
    /// Pebble positions when the neighbour list was built (empty before the first build).
    pub built: &'a [Vec2],
    /// Gravity [m/s^2].
    pub gravity: Vec2,
    /// Body damping.
    pub damping: BodyDamping,
    /// Time step [s].
    pub dt: Real,
    /// Whether the energy terms are formed.
    pub track_energy: bool,
}

/// One chunk's bodies and their pebbles.
pub(crate) struct BodyChunk<'a> {
    /// Index of the chunk's first body.
    pub first_body: usize,
    /// Body positions.
    pub pos: &'a mut [Vec2],
    /// Body angles.
    pub angle: &'a mut [Real],
    /// Body velocities.
    pub vel: &'a mut [Vec2],
    /// Body angular velocities.
    pub omega: &'a mut [Real],
    /// Body contact forces (output).
    pub force: &'a mut [Vec2],
    /// Body contact moments (output).
    pub torque: &'a mut [Real],
    /// Pebble forces: own-row sums in, totals out.
    pub pebble_force: &'a mut [Vec2],
    /// Pebble moments: own-row sums in, totals out.
    pub pebble_torque: &'a mut [Real],
    /// Pebble positions after the step (output).
    pub next_pos: &'a mut [Vec2],
    /// Pebble velocities after the step (output).
    pub next_vel: &'a mut [Vec2],
    /// Pebble angular velocities after the step (output).
    pub next_omega: &'a mut [Real],
}

impl BodyStage<'_> {
    /// Advances one chunk; `slots[s - slot_base]` must hold every lower-triangle slot `s >=
    /// slot_base` of the chunk's pebbles, final for this step, and `handed` the force and
    /// moment (`force`, `torque_other`) of each one below `slot_base`, in the order of the
    /// lower incidence (what another strip handed over). Returns the energy terms and how many
    /// of `handed` it took.
    pub(crate) fn chunk(
        &self,
        c: BodyChunk,
        slots: &[PairSlot],
        slot_base: usize,
        handed: &[HandedSlot],
    ) -> (BodyEnergy, usize) {
        // Every body of the chunk a single disk (the usual granular bed; as many pebbles as
        // bodies means that, since every body has at least one: a clump without disks is
        // refused): the same arithmetic with the pebble loops known to run once.
        let single = c.next_pos.len() == c.pos.len();
        let s = (slots, slot_base, handed);
        match (single, self.track_energy) {
            (true, false) => integrate_chunk::<true, false>(self, c, s),
            (true, true) => integrate_chunk::<true, true>(self, c, s),
            (false, false) => integrate_chunk::<false, false>(self, c, s),
            (false, true) => integrate_chunk::<false, true>(self, c, s),
        }
    }
}

/// Each body's work terms of a chunk's step (energy ledger), summed after the body loop: the
/// work of gravity, of the applied loads, and dissipated by local and by viscous damping [J].
struct ChunkWork {
    body: [Real; BODY_CHUNK],
    applied: [Real; BODY_CHUNK],
    local: [Real; BODY_CHUNK],
    viscous: [Real; BODY_CHUNK],
}

impl ChunkWork {
    /// Zeros (without the ledger never read: the optimiser drops them).
    #[inline(always)]
    fn zeros() -> ChunkWork {
        ChunkWork {
            body: [0.0; BODY_CHUNK],
            applied: [0.0; BODY_CHUNK],
            local: [0.0; BODY_CHUNK],
            viscous: [0.0; BODY_CHUNK],
        }
    }
}

/// A lower-triangle slot's force and moment on its partner, handed from the strip that owns
/// the slot to the strip that owns the partner.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct HandedSlot {
    /// The slot's `force` (on its owner; the partner gets the opposite) [N].
    pub force: Vec2,
    /// The slot's `torque_other` (on the partner) [N m].
    pub torque_other: Real,
}

impl HandedSlot {
    /// What a slot hands over.
    pub(crate) fn of(slot: &PairSlot) -> HandedSlot {
        HandedSlot {
            force: slot.force,
            torque_other: slot.torque_other,
        }
    }
}

/// Gathers, damps, advances and moves one chunk of bodies. `SINGLE`: every body of the chunk
/// has exactly one pebble (pebble k of the chunk is body k); `E`: form the energy terms.
#[inline(always)]
fn integrate_chunk<const SINGLE: bool, const E: bool>(
    sh: &BodyStage,
    c: BodyChunk,
    (slots, slot_base, handed): (&[PairSlot], usize, &[HandedSlot]),
) -> (BodyEnergy, usize) {
    let BodyChunk {
        first_body,
        pos,
        angle,
        vel,
        omega,
        force,
        torque,
        pebble_force: pf,
        pebble_torque: pt,
        next_pos: pp,
        next_vel: pv,
        next_omega: pw,
    } = c;
    let (gravity, alpha, c, dt) = (sh.gravity, sh.damping.local, sh.damping.viscous_rate, sh.dt);
    let start = sh.pebble_start;
    let mut e = BodyEnergy::default();
    // Every array resliced to the chunk (bodies: n, pebbles: n_local, n with SINGLE), so that
    // one bounds check covers all arrays of a length.
    let n = pos.len();
    let (angle, vel, omega) = (&mut angle[..n], &mut vel[..n], &mut omega[..n]);
    let (force, torque) = (&mut force[..n], &mut torque[..n]);
    let bodies = first_body..first_body + n;
    let mass = &sh.mass[bodies.clone()];
    let inertia = &sh.inertia[bodies.clone()];
    let fixed = &sh.fixed[bodies.clone()];
    let applied_force = sh.applied_force.get(bodies.clone()).unwrap_or(&[]);
    let applied_torque = sh.applied_torque.get(bodies.clone()).unwrap_or(&[]);
    let bond_force = sh.bond_force.get(bodies.clone()).unwrap_or(&[]);
    let bond_torque = sh.bond_torque.get(bodies).unwrap_or(&[]);
    let first_pebble = start[first_body] as usize;
    let n_local = if SINGLE { n } else { pp.len() };
    let pebbles_of_chunk = first_pebble..first_pebble + n_local;
    let (pf, pt) = (&mut pf[..n_local], &mut pt[..n_local]);
    let (pp, pv, pw) = (&mut pp[..n_local], &mut pv[..n_local], &mut pw[..n_local]);
    let pebble_pos = &sh.pebble_pos[pebbles_of_chunk.clone()];
    let lower_start = &sh.lower_start[first_pebble..first_pebble + n_local + 1];
    let offsets = sh.offsets.get(pebbles_of_chunk.clone()).unwrap_or(&[]);
    // The build positions of this chunk's pebbles (none before the first build).
    let built = sh.built.get(pebbles_of_chunk).unwrap_or(&[]);
    let taken = if handed.is_empty() {
        gather_lower_slots(
            lower_start,
            sh.lower_slot,
            slots,
            slot_base,
            first_pebble,
            pf,
            pt,
        );
        0
    } else {
        gather_lower_slots_handed(
            lower_start,
            sh.lower_slot,
            (slots, slot_base, handed),
            pf,
            pt,
        )
    };
    // With the energy ledger each body's work terms go to `work` and are summed after the
    // loop, in body order as before (the same bits): six running sums more in the loop left it
    // short of registers, its values spilled to the stack (~2 % of a step with the ledger).
    let mut work = ChunkWork::zeros();
    // Pebbles off their bodies' centres somewhere (clumps): they move after the body loop.
    let rotating = !offsets.is_empty();
    assert!(
        !(E || rotating) || n <= BODY_CHUNK,
        "a chunk holds at most BODY_CHUNK bodies"
    );
    for k in 0..n {
        let body = first_body + k;
        let (m, inertia, fixed) = (mass[k], inertia[k], fixed[k]);
        let pebbles = if SINGLE {
            k..k + 1
        } else {
            start[body] as usize - first_pebble..start[body + 1] as usize - first_pebble
        };
        // Gather, then the resultant about the centre of mass.
        let mut f_contact = Vec2::zeros();
        let mut t_contact = 0.0;
        for local in pebbles.clone() {
            let (fq, tq) = (pf[local], pt[local]);
            f_contact += fq;
            // A pebble at the centre (no offsets) has no lever arm: its cross product would be
            // a zero, which changes no sum that starts from +0 (a finite force assumed; with an
            // infinite or NaN one the body's velocity is NaN anyway).
            t_contact += if offsets.is_empty() {
                tq
            } else {
                cross(pebble_pos[local] - pos[k], fq) + tq
            };
        }
        // The bonds' loads only where there are bonds (adding +0.0 would turn a -0.0 sum).
        if let (Some(&fb), Some(&tb)) = (bond_force.get(k), bond_torque.get(k)) {
            f_contact += fb;
            t_contact += tb;
        }
        force[k] = f_contact;
        torque[k] = t_contact;
        let f_applied = applied_force.get(k).copied().unwrap_or_else(Vec2::zeros);
        let t_applied = applied_torque.get(k).copied().unwrap_or(0.0);
        let f = f_contact + m * gravity + f_applied;
        let t_total = t_contact + t_applied;
        let v: Vec2 = vel[k];
        let w = omega[k];
        let f_local = Vec2::new(
            -alpha * f.x.abs() * sign(v.x),
            -alpha * f.y.abs() * sign(v.y),
        );
        let t_local = -alpha * t_total.abs() * sign(w);
        let f_viscous = -c * m * v;
        let t_viscous = -c * inertia * w;
        let mut v_new: Vec2 = v + (f + f_local + f_viscous) * (dt / m);
        let mut w_new = w + (t_total + t_local + t_viscous) * (dt / inertia);
        if fixed & DOF_X != 0 {
            v_new.x = 0.0;
        }
        if fixed & DOF_Y != 0 {
            v_new.y = 0.0;
        }
        if fixed & DOF_ROT != 0 {
            w_new = 0.0;
        }
        if E {
            let v_mid: Vec2 = (v + v_new) * 0.5;
            let w_mid = 0.5 * (w + w_new);
            work.body[k] = m * gravity.dot(&v_mid) * dt;
            work.applied[k] = (f_applied.dot(&v_mid) + t_applied * w_mid) * dt;
            work.local[k] = (f_local.dot(&v_mid) + t_local * w_mid) * dt;
            work.viscous[k] = (f_viscous.dot(&v_mid) + t_viscous * w_mid) * dt;
        }
        vel[k] = v_new;
        omega[k] = w_new;
        pos[k] += v_new * dt;
        angle[k] += w_new * dt;
        if !rotating {
            // Every pebble at its body's centre: it moves with the body.
            for local in pebbles {
                pp[local] = pos[k];
                pv[local] = v_new;
                pw[local] = w_new;
            }
        }
    }
    if rotating {
        // The pebbles of clumps move with their bodies after the body loop: the rotations'
        // sines and cosines first, once per body (not per pebble) in a pass of their own, which
        // the branch-free polynomial lets overlap from body to body.
        let mut rotation = [(0.0, 0.0); BODY_CHUNK];
        let rotation = &mut rotation[..n];
        for (r, &a) in rotation.iter_mut().zip(angle.iter()) {
            *r = sin_cos(a);
        }
        for k in 0..n {
            let body = first_body + k;
            let pebbles =
                start[body] as usize - first_pebble..start[body + 1] as usize - first_pebble;
            let (s, co) = rotation[k];
            let (p, v, w) = (pos[k], vel[k], omega[k]);
            for local in pebbles {
                let offset = offsets[local];
                if offset.x == 0.0 && offset.y == 0.0 {
                    pp[local] = p;
                    pv[local] = v;
                } else {
                    let arm = rotate_by(offset, s, co);
                    pp[local] = p + arm;
                    pv[local] = v + omega_cross(w, arm);
                }
                pw[local] = w;
            }
        }
    }
    if E {
        for k in 0..n {
            e.body_work -= work.body[k];
            e.applied_work += work.applied[k];
            e.damping_local -= work.local[k];
            e.damping_viscous -= work.viscous[k];
            e.kinetic_translation += 0.5 * mass[k] * vel[k].norm_squared();
            e.kinetic_rotation += 0.5 * inertia[k] * omega[k] * omega[k];
        }
    }
    // The maxima after the loop, not in it: a running maximum there is a chain from body to
    // body that the compiler keeps in memory (the loop has too many live values).
    // sqrt is monotonic: the largest speed is the root of the largest square.
    e.max_speed = largest_keeping_nan(vel, |v| v.norm_squared()).sqrt();
    (e.max_displacement_squared, e.second_displacement_squared) = if built.is_empty() {
        (0.0, 0.0)
    } else {
        let built = &built[..n_local];
        two_largest_keeping_nan(pp, built, |p, b| (p - b).norm_squared())
    };
    (e, taken)
}

/// Adds each pebble's lower-triangle slots (`lower_start`: the chunk's pebbles' row starts in
/// `lower_slot`, one more than pebbles; `first_pebble`: the chunk's first) to its own-row sums
/// `pf` / `pt`, in row order: the force on the pebble is minus the slot's, the moment the
/// slot's `torque_other`. One flat pass over the chunk's entries, the pebble of each being its
/// slot's partner, not a loop per pebble (its end would depend on the data: a branch
/// mispredicted about once per pebble).
#[inline(always)]
fn gather_lower_slots(
    lower_start: &[u32],
    lower_slot: &[u32],
    slots: &[PairSlot],
    slot_base: usize,
    first_pebble: usize,
    pf: &mut [Vec2],
    pt: &mut [Real],
) {
    let entries = &lower_slot[lower_start[0] as usize..lower_start[pf.len()] as usize];
    for &s in entries {
        let slot = &slots[s as usize - slot_base];
        let q = slot.other as usize - first_pebble;
        pf[q] -= slot.force;
        pt[q] += slot.torque_other;
    }
}

/// [`gather_lower_slots`] where the slots below `slot_base` are another strip's: their force
/// and moment come from `handed`, in order (the same subtractions and additions in the same
/// order: the same bits). Returns how many of `handed` it took. The partner of a handed slot is
/// found from the entry's place in `lower_start` (a loop per pebble: only for the few chunks at
/// a strip's start).
#[inline(always)]
fn gather_lower_slots_handed(
    lower_start: &[u32],
    lower_slot: &[u32],
    (slots, slot_base, handed): (&[PairSlot], usize, &[HandedSlot]),
    pf: &mut [Vec2],
    pt: &mut [Real],
) -> usize {
    let mut taken = 0;
    for q in 0..pf.len() {
        for &s in &lower_slot[lower_start[q] as usize..lower_start[q + 1] as usize] {
            let s = s as usize;
            let (force, torque_other) = if s < slot_base {
                let h = handed[taken];
                taken += 1;
                (h.force, h.torque_other)
            } else {
                let slot = &slots[s - slot_base];
                (slot.force, slot.torque_other)
            };
            pf[q] -= force;
            pt[q] += torque_other;
        }
    }
    taken
}

/// The second largest of the values of two groups, each given as (largest, second largest).
#[inline(always)]
fn second_of_two_pairs(a: (Real, Real), b: (Real, Real)) -> Real {
    // The second largest of all four: the larger of the smaller top and the larger second.
    if a.0.is_nan() || b.0.is_nan() {
        return Real::NAN;
    }
    max_keeping_nan(a.0.min(b.0), max_keeping_nan(a.1, b.1))
}

/// Running values of the maxima: four, so that no step waits on the one before, packed two to
/// a vector register (with `k % 4` as an index they lived on the stack; with a NaN test in
/// every select, and an index loop whose bounds checks stayed in, they took ~30 us of a 450 us
/// step on the settled bed, now ~15).
const MAX_LANES: usize = 4;

/// One value per lane of the maxima.
type Lanes = [Real; MAX_LANES];

/// Lanes from a function of the lane index.
#[inline(always)]
fn lanes(f: impl FnMut(usize) -> Real) -> Lanes {
    std::array::from_fn(f)
}

/// A NaN probe of non-negative values: their sum, NaN if and only if one of them is (no two
/// infinities of opposite signs to cancel). Cheaper than a NaN test in every select: the selects
/// below are plain `maxpd` / `minpd`, which drop a NaN, and the probe brings it back.
#[inline(always)]
fn probe_add(probe: Real, x: Real) -> Real {
    probe + x
}

/// The larger of `x` and `m`, `m` if either is NaN (one `maxpd`; the NaN probe covers it).
#[inline(always)]
fn larger(x: Real, m: Real) -> Real {
    if x > m {
        x
    } else {
        m
    }
}

/// The smaller of `x` and `m`, `m` if either is NaN (one `minpd`).
#[inline(always)]
fn smaller(x: Real, m: Real) -> Real {
    if x < m {
        x
    } else {
        m
    }
}

/// The largest and the second largest of `value(a[k], b[k])` over `a` (non-negative values, 0
/// for none; NaN in both if any is NaN; `b` at least as long): [`MAX_LANES`] running pairs
/// (value k into pair k % [`MAX_LANES`]), merged; a value into its pair: the new second is the larger of the old
/// second and the smaller of the old top and the value (no branch).
#[inline(always)]
pub(crate) fn two_largest_keeping_nan<A, B>(
    a: &[A],
    b: &[B],
    value: impl Fn(&A, &B) -> Real,
) -> (Real, Real) {
    let b = &b[..a.len()];
    let (mut first, mut second, mut probe) = ([0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES]);
    // Lane by lane in whole-array statements, which the compiler packs into vector selects.
    let mut add = |x: Lanes| {
        let below_first = lanes(|l| smaller(x[l], first[l]));
        second = lanes(|l| larger(below_first[l], second[l]));
        first = lanes(|l| larger(x[l], first[l]));
        probe = lanes(|l| probe_add(probe[l], x[l]));
    };
    let (groups_a, groups_b) = (a.chunks_exact(MAX_LANES), b.chunks_exact(MAX_LANES));
    let (rest_a, rest_b) = (groups_a.remainder(), groups_b.remainder());
    for (ga, gb) in groups_a.zip(groups_b) {
        add(lanes(|l| value(&ga[l], &gb[l])));
    }
    // The rest into lanes 0.. with zeros elsewhere (a zero changes no pair of non-negatives).
    add(lanes(|l| {
        if l < rest_a.len() {
            value(&rest_a[l], &rest_b[l])
        } else {
            0.0
        }
    }));
    if probe.iter().any(|p| p.is_nan()) {
        return (Real::NAN, Real::NAN);
    }
    let merge =
        |a: (Real, Real), b: (Real, Real)| (max_keeping_nan(a.0, b.0), second_of_two_pairs(a, b));
    merge(
        merge((first[0], second[0]), (first[1], second[1])),
        merge((first[2], second[2]), (first[3], second[3])),
    )
}

/// The largest of `value(a[k])` over `a`, non-negative values (0 for none), NaN if any is;
/// [`MAX_LANES`] running maxima (value k goes into maximum k % [`MAX_LANES`]), merged.
#[inline(always)]
fn largest_keeping_nan<A>(a: &[A], value: impl Fn(&A) -> Real) -> Real {
    let (mut m, mut probe) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    let mut add = |x: Lanes| {
        m = lanes(|l| larger(x[l], m[l]));
        probe = lanes(|l| probe_add(probe[l], x[l]));
    };
    let groups = a.chunks_exact(MAX_LANES);
    let rest = groups.remainder();
    for g in groups {
        add(lanes(|l| value(&g[l])));
    }
    add(lanes(|l| rest.get(l).map_or(0.0, &value)));
    if probe.iter().any(|p| p.is_nan()) {
        return Real::NAN;
    }
    larger(larger(m[0], m[1]), larger(m[2], m[3]))
}

#[cfg(test)]
mod tests {
    use super::{largest_keeping_nan, max_keeping_nan, two_largest_keeping_nan, BodyEnergy};
    use crate::math::Real;

    /// Regression (session 4): the running maxima went through `f64::max`, which drops a NaN,
    /// so a blown-up body could hide behind a finite maximum and pass the instability check.
    #[test]
    fn maxima_keep_a_nan_from_either_side() {
        assert!(max_keeping_nan(Real::NAN, 1.0).is_nan());
        assert!(max_keeping_nan(1.0, Real::NAN).is_nan());
        assert_eq!(max_keeping_nan(1.0, 2.0), 2.0);
        assert_eq!(max_keeping_nan(3.0, 2.0), 3.0);
        let blown = BodyEnergy {
            max_speed: Real::NAN,
            ..BodyEnergy::default()
        };
        let calm = BodyEnergy {
            max_speed: 5.0,
            max_displacement_squared: 1.0,
            ..BodyEnergy::default()
        };
        // The chunk's maxima (four running ones): a NaN in any place of any of the four.
        for at in 0..9 {
            let value = |k: usize| if k == at { Real::NAN } else { k as Real };
            assert!(
                largest_keeping_nan(&(0..9).collect::<Vec<usize>>(), |&k| value(k)).is_nan(),
                "NaN at {at}"
            );
        }
        let values = [3.0, 7.0, 1.0, 2.0, 5.0, 6.5, 0.0, 1.0, 4.0];
        for n in 0..=values.len() {
            let expected = values[..n].iter().copied().fold(0.0, Real::max);
            assert_eq!(
                largest_keeping_nan(&values[..n], |&v| v),
                expected,
                "first {n}"
            );
        }
        assert!((calm + blown).max_speed.is_nan());
        assert!((blown + calm).max_speed.is_nan());
        assert_eq!((calm + blown).max_displacement_squared, 1.0);
    }

    /// The two largest of every prefix of a list (ties included) against a sort; a NaN
    /// anywhere makes both NaN; the sum of two chunks' pairs is the pair of the union.
    #[test]
    fn two_largest_against_a_sort() {
        let values = [3.0, 7.0, 1.0, 7.0, 5.0, 6.5, 0.0, 1.0, 4.0, 9.0, 2.0];
        for n in 0..=values.len() {
            let mut sorted: Vec<Real> = values[..n].to_vec();
            sorted.sort_by(|a, b| b.partial_cmp(a).unwrap());
            let expected = (
                sorted.first().copied().unwrap_or(0.0),
                sorted.get(1).copied().unwrap_or(0.0),
            );
            assert_eq!(
                two_largest_keeping_nan(&values[..n], &values[..n], |&v, _| v),
                expected,
                "first {n}"
            );
            for cut in 0..=n {
                let pair = |r: std::ops::Range<usize>| {
                    let (a, b) = two_largest_keeping_nan(&values[r.clone()], &values[r], |&v, _| v);
                    BodyEnergy {
                        max_displacement_squared: a,
                        second_displacement_squared: b,
                        ..BodyEnergy::default()
                    }
                };
                let sum = pair(0..cut) + pair(cut..n);
                assert_eq!(
                    (
                        sum.max_displacement_squared,
                        sum.second_displacement_squared
                    ),
                    expected,
                    "first {n} cut at {cut}"
                );
            }
        }
        for at in 0..9 {
            let value = |k: usize| if k == at { Real::NAN } else { k as Real };
            let ks: Vec<usize> = (0..9).collect();
            let (a, b) = two_largest_keeping_nan(&ks, &ks, |&k, _| value(k));
            assert!(a.is_nan() && b.is_nan(), "NaN at {at}");
        }
        // Infinities are values, not NaNs (the NaN probe is a sum of non-negatives).
        let huge = [1.0, Real::INFINITY, 2.0, Real::INFINITY, 3.0];
        assert_eq!(
            two_largest_keeping_nan(&huge, &huge, |&v, _| v),
            (Real::INFINITY, Real::INFINITY)
        );
        assert_eq!(largest_keeping_nan(&huge[2..], |&v| v), Real::INFINITY);
    }
}
