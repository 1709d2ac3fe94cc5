//! The wall stage: loads per part and body from the disk-wall slots, the motion of each wall
//! body (prescribed, free, servo) by the same leapfrog as the particles, and the boundary work.

use crate::contact::ContactStore;
use crate::math::{cross, Real, Vec2};
use crate::wall::{DofMode, Servo, WallSet};

/// Boundary work of this step per wall body, [x, y] [J].
pub type WallEnergy = Vec<[Real; 2]>;

/// The servo's new velocity along its axis from the wall's force and velocity `v` along it
/// ([`Servo`]: PFC's gain, plus the memory of `v`).
fn servo_velocity(
    servo: &Servo,
    force_along_axis: Real,
    v: Real,
    stiffness: Real,
    dt: Real,
) -> Real {
    // Stress of the wall on the material, compressive positive.
    let stress = force_along_axis * servo.direction / (servo.length * servo.thickness);
    let speed = if stiffness > 0.0 {
        let gain = servo.relaxation * servo.length * servo.thickness / (stiffness * dt);
        let correction = gain * (servo.target_stress - stress);
        if servo.velocity_memory == 0.0 {
            correction // PFC's servo, bit for bit
        } else {
            correction + servo.velocity_memory * servo.direction * v
        }
    } else {
        servo.max_speed
    };
    servo.direction * speed.clamp(-servo.max_speed, servo.max_speed)
}

/// Accumulates the loads, moves the wall bodies from t to t + dt and returns the boundary work
/// (with `track_energy`; else zeros, and the pass over the slots that would find it is saved).
pub fn wall_stage(
    walls: &mut WallSet,
    store: &ContactStore,
    gravity: Vec2,
    (time, dt): (Real, Real),
    track_energy: bool,
) -> WallEnergy {
    for p in &mut walls.parts {
        p.force = Vec2::zeros();
        p.moment = 0.0;
    }
    for b in &mut walls.bodies {
        b.force = Vec2::zeros();
        b.moment = 0.0;
        b.contact_stiffness = 0.0;
    }
    // Loads, in slot order (fixed).
    for slot in &store.walls.slots {
        if slot.normal_stiffness == 0.0 {
            continue;
        }
        let e = &walls.elements[slot.element as usize];
        let body = &mut walls.bodies[e.body as usize];
        let moment = cross(slot.point - body.pos, slot.force);
        body.force += slot.force;
        body.moment += moment;
        body.contact_stiffness += slot.normal_stiffness;
        let part = &mut walls.parts[e.part as usize];
        part.force += slot.force;
        part.moment += moment;
    }
    // New half-step velocities.
    let mut new_velocity: Vec<(Vec2, Real)> = Vec::with_capacity(walls.bodies.len());
    for b in &walls.bodies {
        let prescribed = b.motion.profile.at(time + 0.5 * dt);
        let reaction = -b.force;
        let weight = if b.gravity {
            b.mass * gravity
        } else {
            Vec2::zeros()
        };
        let axis = |mode: &DofMode, k: usize, v: Real| -> Real {
            match mode {
                DofMode::Prescribed => prescribed[k],
                DofMode::Free => v + (reaction[k] + b.applied_force[k] + weight[k]) / b.mass * dt,
                DofMode::Servo(s) => servo_velocity(s, b.force[k], v, b.contact_stiffness, dt),
            }
        };
        let vx = axis(&b.motion.x, 0, b.vel.x);
        let vy = axis(&b.motion.y, 1, b.vel.y);
        let w = match b.motion.rotation {
            DofMode::Free => b.omega + (-b.moment + b.applied_moment) / b.inertia * dt,
            _ => prescribed[2],
        };
        new_velocity.push((Vec2::new(vx, vy), w));
    }
    // Boundary work with the mid-step wall velocity at each contact point.
    let mut work: WallEnergy = vec![[0.0; 2]; walls.bodies.len()];
    let work_slots = if track_energy {
        &store.walls.slots[..]
    } else {
        &[]
    };
    for slot in work_slots {
        if slot.normal_stiffness == 0.0 {
            continue;
        }
        let k = walls.elements[slot.element as usize].body as usize;
        let b = &walls.bodies[k];
        let (v_new, w_new) = new_velocity[k];
        let v_mid = 0.5 * (b.vel + v_new)
            + crate::math::omega_cross(0.5 * (b.omega + w_new), slot.point - b.pos);
        work[k][0] += slot.force.x * v_mid.x * dt;
        work[k][1] += slot.force.y * v_mid.y * dt;
    }
    for (b, (v_new, w_new)) in walls.bodies.iter_mut().zip(new_velocity) {
        b.vel_previous = b.vel;
        b.omega_previous = b.omega;
        b.vel = v_new;
        b.omega = w_new;
        b.pos += v_new * dt;
        b.displacement += v_new * dt;
        b.angle += w_new * dt;
    }
    walls.update_world();
    work
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A servo wall (pushing down, direction -1) on a spring of stiffness `k` whose far end, the
    /// sample's surface, rises at `v_d` (a dilating sample): returns the stress's last departure
    /// from the target, relative, after `steps`.
    fn lag_on_a_rising_spring(servo: &Servo, k: Real, v_d: Real, dt: Real, steps: usize) -> Real {
        let area = servo.length * servo.thickness;
        // Start on target: the wall compresses the spring by sigma A / k.
        let (mut surface, mut wall, mut v) = (0.0, -servo.target_stress * area / k, 0.0);
        let mut stress = servo.target_stress;
        for _ in 0..steps {
            // The wall's force on itself along y: the spring pushes it up.
            let force = k * (surface - wall);
            stress = force / area;
            v = servo_velocity(servo, -force, v, k, dt);
            wall += v * dt;
            surface += v_d * dt;
        }
        stress / servo.target_stress - 1.0
    }

    /// PFC's servo lags a steadily dilating sample by v_d k dt / (alpha A) in stress; with the
    /// memory m by (1 - m) of that (closed forms of the discrete loop's steady state, to 1e-9),
    /// and it settles there at relaxation 1 and m = 0.9. The loop is stable for alpha < 2 (1 + m):
    /// at relaxation 2.05 PFC's servo rings (bounded only by its speed limit) while with m = 0.9
    /// it settles on its closed form.
    #[test]
    fn servo_memory_cuts_the_lag_behind_a_dilating_sample() {
        let (k, v_d, dt) = (2.0e7, 1.0e-3, 2.0e-5);
        let servo = |relaxation, velocity_memory| Servo {
            target_stress: 1000.0,
            length: 0.375,
            thickness: 0.2,
            direction: -1.0,
            relaxation,
            max_speed: 0.05,
            velocity_memory,
        };
        let area = 0.375 * 0.2;
        for (alpha, m) in [(1.0, 0.0), (0.5, 0.0), (1.0, 0.9), (0.5, 0.75), (2.05, 0.9)] {
            let lag = lag_on_a_rising_spring(&servo(alpha, m), k, v_d, dt, 4000);
            let closed = (1.0 - m) * v_d * k * dt / (alpha * area) / 1000.0;
            assert!(
                (lag - closed).abs() < 1e-9,
                "alpha {alpha} m {m}: lag {lag} against {closed}"
            );
        }
        let ringing = |alpha: Real| {
            let s = servo(alpha, 0.0);
            (3990..4000)
                .map(|n| lag_on_a_rising_spring(&s, k, v_d, dt, n).abs())
                .fold(0.0, Real::max)
        };
        assert!(ringing(2.05) > 0.1, "alpha 2.05 without memory rings");
    }
}
