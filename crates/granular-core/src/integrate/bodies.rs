//! Leapfrog for the bodies (thesis Eq. B.51-B.55): v(t + dt/2) = v(t - dt/2) + (F/m + g) dt,
//! x(t + dt) = x(t) + v(t + dt/2) dt, the same for rotation; with PFC's local non-viscous damping
//! F_d = -alpha |F| sign(v) per degree of freedom (Eq. B.66-B.69).

use crate::body::{Particles, DOF_ROT, DOF_X, DOF_Y};
use crate::math::{cross, Real, Vec2};
use crate::state::BodyDamping;
use rayon::prelude::*;

/// Bodies per parallel work item (fixed, so the energy sums do not depend on the thread count).
const CHUNK: usize = 512;

/// Energy increments of the bodies this step, and their kinetic energy after it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodyEnergy {
    /// Work done against gravity [J].
    pub body_work: Real,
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
}

impl std::ops::Add for BodyEnergy {
    type Output = BodyEnergy;
    fn add(self, o: BodyEnergy) -> BodyEnergy {
        BodyEnergy {
            body_work: self.body_work + o.body_work,
            damping_local: self.damping_local + o.damping_local,
            damping_viscous: self.damping_viscous + o.damping_viscous,
            kinetic_translation: self.kinetic_translation + o.kinetic_translation,
            kinetic_rotation: self.kinetic_rotation + o.kinetic_rotation,
            max_speed: self.max_speed.max(o.max_speed),
        }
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

/// Sums pebble forces onto their bodies, damps, and advances the bodies by one step.
pub fn integrate_bodies(
    particles: &mut Particles,
    gravity: Vec2,
    damping: BodyDamping,
    dt: Real,
) -> BodyEnergy {
    let pebbles = &particles.pebbles;
    let b = &mut particles.bodies;
    let alpha = damping.local;
    let c = damping.viscous_rate;
    let start = &b.pebble_start;
    let partials: Vec<BodyEnergy> = (
        b.pos.par_chunks_mut(CHUNK),
        b.angle.par_chunks_mut(CHUNK),
        b.vel.par_chunks_mut(CHUNK),
        b.omega.par_chunks_mut(CHUNK),
        b.force.par_chunks_mut(CHUNK),
        b.torque.par_chunks_mut(CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .map(|(chunk, (pos, angle, vel, omega, force, torque))| {
            let mut e = BodyEnergy::default();
            for k in 0..pos.len() {
                let body = chunk * CHUNK + k;
                let (m, inertia, fixed) = (b.mass[body], b.inertia[body], b.fixed[body]);
                // Resultant of the pebble forces about the centre of mass.
                let mut f_contact = Vec2::zeros();
                let mut t_contact = 0.0;
                for p in start[body] as usize..start[body + 1] as usize {
                    f_contact += pebbles.force[p];
                    t_contact +=
                        cross(pebbles.pos[p] - pos[k], pebbles.force[p]) + pebbles.torque[p];
                }
                force[k] = f_contact;
                torque[k] = t_contact;
                let f = f_contact + m * gravity;
                let v: Vec2 = vel[k];
                let w = omega[k];
                let f_local = Vec2::new(
                    -alpha * f.x.abs() * sign(v.x),
                    -alpha * f.y.abs() * sign(v.y),
                );
                let t_local = -alpha * t_contact.abs() * sign(w);
                let f_viscous = -c * m * v;
                let t_viscous = -c * inertia * w;
                let mut v_new: Vec2 = v + (f + f_local + f_viscous) * (dt / m);
                let mut w_new = w + (t_contact + t_local + t_viscous) * (dt / inertia);
                if fixed & DOF_X != 0 {
                    v_new.x = 0.0;
                }
                if fixed & DOF_Y != 0 {
                    v_new.y = 0.0;
                }
                if fixed & DOF_ROT != 0 {
                    w_new = 0.0;
                }
                let v_mid: Vec2 = (v + v_new) * 0.5;
                let w_mid = 0.5 * (w + w_new);
                e.body_work -= m * gravity.dot(&v_mid) * dt;
                e.damping_local -= (f_local.dot(&v_mid) + t_local * w_mid) * dt;
                e.damping_viscous -= (f_viscous.dot(&v_mid) + t_viscous * w_mid) * dt;
                e.kinetic_translation += 0.5 * m * v_new.norm_squared();
                e.kinetic_rotation += 0.5 * inertia * w_new * w_new;
                e.max_speed = e.max_speed.max(v_new.norm());
                vel[k] = v_new;
                omega[k] = w_new;
                pos[k] += v_new * dt;
                angle[k] += w_new * dt;
            }
            e
        })
        .collect();
    partials
        .into_iter()
        .fold(BodyEnergy::default(), |a, b| a + b)
}
