//! Leapfrog for the bodies (thesis Eq. B.51-B.55): v(t + dt/2) = v(t - dt/2) + (F/m + g) dt,
//! x(t + dt) = x(t) + v(t + dt/2) dt, the same for rotation; with PFC's local non-viscous damping
//! F_d = -alpha |F| sign(v) per degree of freedom (Eq. B.66-B.69).
//!
//! One fused pass per chunk of bodies: gather each pebble's contact force (its own row's sum plus
//! the lower-triangle slots, in partner order), sum the pebbles onto the body, damp, advance, move
//! the pebbles with the body, and measure how far they have gone since the neighbour list was
//! built.

use crate::body::{Particles, DOF_ROT, DOF_X, DOF_Y};
use crate::contact::store::PairSlot;
use crate::contact::ContactStore;
use crate::math::{cross, omega_cross, rotate, Real, Vec2};
use crate::state::BodyDamping;
use rayon::prelude::*;

/// Bodies per parallel work item (fixed, so the energy sums do not depend on the thread count).
const CHUNK: usize = 512;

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
    /// Largest squared displacement of a pebble since the neighbour list was built [m^2].
    pub max_displacement_squared: Real,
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

/// Splits `slice` at the pebble boundaries of the body chunks.
fn split_by_bodies<'a, T>(
    mut slice: &'a mut [T],
    pebble_start: &[u32],
    n_bodies: usize,
) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(n_bodies.div_ceil(CHUNK));
    let mut offset = 0usize;
    for c in 0..n_bodies.div_ceil(CHUNK) {
        let end = pebble_start[((c + 1) * CHUNK).min(n_bodies)] as usize;
        let (head, tail) = slice.split_at_mut(end - offset);
        out.push(head);
        slice = tail;
        offset = end;
    }
    out
}

/// Gathers the pebble forces (each pebble's own-row sums, which the force stage left in
/// `pebbles.force` / `pebbles.torque`, plus its lower-triangle slots), sums them onto their
/// bodies, damps, advances the bodies by one step and moves their pebbles. The energy terms are
/// only formed with `track_energy` (else they are zero); the speed and displacement maxima always.
pub fn integrate_bodies(
    particles: &mut Particles,
    store: &ContactStore,
    gravity: Vec2,
    damping: BodyDamping,
    dt: Real,
    track_energy: bool,
) -> BodyEnergy {
    let b = &mut particles.bodies;
    let p = &mut particles.pebbles;
    let n = b.pos.len();
    let alpha = damping.local;
    let c = damping.viscous_rate;
    let start = &b.pebble_start;
    let pairs = &store.pairs;
    let built = &store.pos_at_build;
    let offsets = &p.offset;
    let shared = Shared {
        mass: &b.mass,
        inertia: &b.inertia,
        fixed: &b.fixed,
        applied_force: &b.applied_force,
        applied_torque: &b.applied_torque,
        start,
        lower_start: &pairs.lower_start,
        lower_slot: &pairs.lower_slot,
        slots: &pairs.slots,
        offsets,
        built,
        gravity,
        alpha,
        viscous_rate: c,
        dt,
    };
    let p_pos = split_by_bodies(&mut p.pos, start, n);
    let p_vel = split_by_bodies(&mut p.vel, start, n);
    let p_omega = split_by_bodies(&mut p.omega, start, n);
    let p_force = split_by_bodies(&mut p.force, start, n);
    let p_torque = split_by_bodies(&mut p.torque, start, n);
    let partials: Vec<BodyEnergy> = (
        b.pos.par_chunks_mut(CHUNK),
        b.angle.par_chunks_mut(CHUNK),
        b.vel.par_chunks_mut(CHUNK),
        b.omega.par_chunks_mut(CHUNK),
        b.force.par_chunks_mut(CHUNK),
        b.torque.par_chunks_mut(CHUNK),
        p_pos.into_par_iter(),
        p_vel.into_par_iter(),
        p_omega.into_par_iter(),
        p_force.into_par_iter(),
        p_torque.into_par_iter(),
    )
        .into_par_iter()
        .enumerate()
        .map(
            |(chunk, (pos, angle, vel, omega, force, torque, pp, pv, pw, pf, pt))| {
                let chunk_data = ChunkData {
                    chunk,
                    pos,
                    angle,
                    vel,
                    omega,
                    force,
                    torque,
                    pebble_pos: pp,
                    pebble_vel: pv,
                    pebble_omega: pw,
                    pebble_force: pf,
                    pebble_torque: pt,
                };
                // Every body of the chunk a single disk (the usual granular bed): the same
                // arithmetic with the pebble loops known to run once.
                let single = chunk_data.pebble_pos.len() == chunk_data.pos.len();
                match (single, track_energy) {
                    (true, false) => integrate_chunk::<true, false>(&shared, chunk_data),
                    (true, true) => integrate_chunk::<true, true>(&shared, chunk_data),
                    (false, false) => integrate_chunk::<false, false>(&shared, chunk_data),
                    (false, true) => integrate_chunk::<false, true>(&shared, chunk_data),
                }
            },
        )
        .collect();
    partials
        .into_iter()
        .fold(BodyEnergy::default(), |a, b| a + b)
}

/// What every chunk of the body stage reads.
struct Shared<'a> {
    mass: &'a [Real],
    inertia: &'a [Real],
    fixed: &'a [u8],
    applied_force: &'a [Vec2],
    applied_torque: &'a [Real],
    start: &'a [u32],
    lower_start: &'a [u32],
    lower_slot: &'a [u32],
    slots: &'a [PairSlot],
    offsets: &'a [Vec2],
    built: &'a [Vec2],
    gravity: Vec2,
    alpha: Real,
    viscous_rate: Real,
    dt: Real,
}

/// One chunk's bodies and their pebbles.
struct ChunkData<'a> {
    chunk: usize,
    pos: &'a mut [Vec2],
    angle: &'a mut [Real],
    vel: &'a mut [Vec2],
    omega: &'a mut [Real],
    force: &'a mut [Vec2],
    torque: &'a mut [Real],
    pebble_pos: &'a mut [Vec2],
    pebble_vel: &'a mut [Vec2],
    pebble_omega: &'a mut [Real],
    pebble_force: &'a mut [Vec2],
    pebble_torque: &'a mut [Real],
}

/// Gathers, damps, advances and moves one chunk of bodies. `SINGLE`: every body of the chunk
/// has exactly one pebble (pebble k of the chunk is body k); `E`: form the energy terms.
#[inline(always)]
fn integrate_chunk<const SINGLE: bool, const E: bool>(sh: &Shared, c: ChunkData) -> BodyEnergy {
    let ChunkData {
        chunk,
        pos,
        angle,
        vel,
        omega,
        force,
        torque,
        pebble_pos: pp,
        pebble_vel: pv,
        pebble_omega: pw,
        pebble_force: pf,
        pebble_torque: pt,
    } = c;
    let (gravity, alpha, c, dt) = (sh.gravity, sh.alpha, sh.viscous_rate, sh.dt);
    let start = sh.start;
    let mut e = BodyEnergy::default();
    let mut speed2: Real = 0.0;
    let mut displacement2: Real = 0.0;
    let first_pebble = start[chunk * CHUNK] as usize;
    let n_local = pp.len();
    // The build positions of this chunk's pebbles (none before the first build).
    let built = sh
        .built
        .get(first_pebble..first_pebble + n_local)
        .unwrap_or(&[]);
    for k in 0..pos.len() {
        let body = chunk * CHUNK + k;
        let (m, inertia, fixed) = (sh.mass[body], sh.inertia[body], sh.fixed[body]);
        let pebbles = if SINGLE {
            k..k + 1
        } else {
            start[body] as usize - first_pebble..start[body + 1] as usize - first_pebble
        };
        // Gather, then the resultant about the centre of mass.
        let mut f_contact = Vec2::zeros();
        let mut t_contact = 0.0;
        for local in pebbles.clone() {
            let q = first_pebble + local;
            let mut fq = pf[local];
            let mut tq = pt[local];
            let lower = sh.lower_start[q] as usize..sh.lower_start[q + 1] as usize;
            for &s in &sh.lower_slot[lower] {
                let slot = &sh.slots[s as usize];
                fq -= slot.force;
                tq += slot.torque_other;
            }
            pf[local] = fq;
            pt[local] = tq;
            f_contact += fq;
            t_contact += cross(pp[local] - pos[k], fq) + tq;
        }
        force[k] = f_contact;
        torque[k] = t_contact;
        let (f_applied, t_applied) = (sh.applied_force[body], sh.applied_torque[body]);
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
            e.body_work -= m * gravity.dot(&v_mid) * dt;
            e.applied_work += (f_applied.dot(&v_mid) + t_applied * w_mid) * dt;
            e.damping_local -= (f_local.dot(&v_mid) + t_local * w_mid) * dt;
            e.damping_viscous -= (f_viscous.dot(&v_mid) + t_viscous * w_mid) * dt;
            e.kinetic_translation += 0.5 * m * v_new.norm_squared();
            e.kinetic_rotation += 0.5 * inertia * w_new * w_new;
        }
        // sqrt is monotonic: the largest speed is the root of the largest square.
        speed2 = max_keeping_nan(speed2, v_new.norm_squared());
        vel[k] = v_new;
        omega[k] = w_new;
        pos[k] += v_new * dt;
        angle[k] += w_new * dt;
        // Move the pebbles with the body.
        for local in pebbles {
            let q = first_pebble + local;
            let offset = sh.offsets[q];
            if offset.x == 0.0 && offset.y == 0.0 {
                pp[local] = pos[k];
                pv[local] = v_new;
            } else {
                let arm = rotate(offset, angle[k]);
                pp[local] = pos[k] + arm;
                pv[local] = v_new + omega_cross(w_new, arm);
            }
            pw[local] = w_new;
            if let Some(p0) = built.get(local) {
                displacement2 = max_keeping_nan(displacement2, (pp[local] - p0).norm_squared());
            }
        }
    }
    e.max_speed = speed2.sqrt();
    e.max_displacement_squared = displacement2;
    e
}
