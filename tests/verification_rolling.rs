//! Rolling and sliding against rigid-body mechanics: a disk on an incline rolls with
//! a = (2/3) g sin(theta) when mu >= tan(theta) / 3 and slides with a = g (sin(theta) - mu cos(theta))
//! otherwise; a disk launched sliding on a flat wall ends rolling at 2/3 of its initial speed
//! (angular momentum about the contact point is conserved; I = m r^2 / 2).
//! The incline is modelled by tilting gravity over a flat floor (the rig's own tilt trick).
//!
//! Sizes: the full case steps at dt = 2e-6 s (1/1,800 of the contact period); the short one, which
//! the GPU runs in CI, at 2e-5 s (1/180 of it: the normal and shear springs still resolved, and a
//! tenth of the steps) over the same time spans, against the same 1 % tolerances.

use granular_core::prelude::*;
use granular_tests::*;

const R: f64 = 0.01;
const KN: f64 = 1e6;
const G: f64 = 9.81;

/// The time step of a case of this size [s].
fn time_step(size: Size) -> f64 {
    size.pick(2e-6, 2e-5)
}

fn resting_disk(mu: f64, gravity: Vec2, beta_n: f64, size: Size) -> (State, usize) {
    let mut params = quiet_params(time_step(size));
    params.gravity = gravity;
    let mut state = state_with(params, grain(KN, KN, mu, beta_n, 0.0), mu);
    add_floor(&mut state, 100.0);
    let g = state.materials.id("grain").unwrap();
    let mass = 1000.0 * std::f64::consts::PI * R * R;
    // Start at the static overlap so that no normal oscillation is excited.
    let y = R - mass * gravity.y.abs() / KN;
    let b = state
        .particles
        .add_disk(
            &state.materials,
            g,
            Vec2::new(0.0, y),
            R,
            MassModel::default(),
        )
        .unwrap();
    (state, b)
}

/// Mean acceleration between t1 and t2 from the velocity.
fn incline_acceleration(
    backend: &mut dyn Backend,
    size: Size,
    theta_deg: f64,
    mu: f64,
) -> (f64, f64) {
    let theta = theta_deg.to_radians();
    let gravity = Vec2::new(G * theta.sin(), -G * theta.cos());
    let (state, b) = resting_disk(mu, gravity, 0.5, size);
    // From t = 0.05 s to 0.25 s.
    let steps = |t: f64| (t / time_step(size)).round() as u64;
    backend.upload(&state).unwrap();
    let mut s = state.clone();
    backend.step(steps(0.05)).unwrap();
    backend.download(&mut s).unwrap();
    let (t1, v1, w1) = (
        s.time,
        s.particles.bodies.vel[b].x,
        s.particles.bodies.omega[b],
    );
    backend.step(steps(0.2)).unwrap();
    backend.download(&mut s).unwrap();
    let (t2, v2, w2) = (
        s.time,
        s.particles.bodies.vel[b].x,
        s.particles.bodies.omega[b],
    );
    ((v2 - v1) / (t2 - t1), -(w2 - w1) * R / (t2 - t1))
}

#[test]
fn disk_rolls_down_an_incline_at_two_thirds_g_sin_theta() {
    let theta: f64 = 20.0;
    let mu = 0.5; // > tan(20 deg) / 3 = 0.121
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        let (a, a_roll) = incline_acceleration(backend.as_mut(), *size, theta, mu);
        let expected = 2.0 / 3.0 * G * theta.to_radians().sin();
        assert!(rel(a, expected) < 0.01, "{name}: a = {a} vs {expected}");
        assert!(
            rel(a_roll, expected) < 0.01,
            "{name}: omega' r = {a_roll}: rolling without slip"
        );
    }
}

#[test]
fn disk_slides_down_an_incline_when_friction_is_too_low() {
    let theta: f64 = 20.0;
    let mu = 0.05; // < 0.121
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        let (a, a_roll) = incline_acceleration(backend.as_mut(), *size, theta, mu);
        let t = theta.to_radians();
        let expected = G * (t.sin() - mu * t.cos());
        assert!(rel(a, expected) < 0.01, "{name}: a = {a} vs {expected}");
        // Friction spins the disk up at mu g cos(theta) * m r / I = 2 mu g cos(theta) / r.
        let spin = 2.0 * mu * G * t.cos();
        assert!(
            rel(a_roll, spin) < 0.01,
            "{name}: omega' r = {a_roll} vs {spin}"
        );
    }
}

#[test]
fn sliding_disk_ends_rolling_at_two_thirds_of_its_speed() {
    let v0 = 1.0;
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        let (mut state, b) = resting_disk(0.3, Vec2::new(0.0, -G), 0.5, *size);
        state.particles.bodies.vel[b] = Vec2::new(v0, 0.0);
        let steps = |t: f64| (t / time_step(*size)).round() as u64;
        backend.upload(&state).unwrap();
        // Sliding lasts v0 / (3 mu g) = 0.11 s; run 0.3 s, then average over 0.1 s.
        backend.step(steps(0.3)).unwrap();
        let mut s = state.clone();
        let (mut v_sum, mut slip_max, samples) = (0.0, 0.0f64, 100);
        for _ in 0..samples {
            backend.step(steps(0.001)).unwrap();
            backend.download(&mut s).unwrap();
            let body = &s.particles.bodies;
            v_sum += body.vel[b].x;
            slip_max = slip_max.max((body.vel[b].x + body.omega[b] * R).abs());
        }
        let v = v_sum / samples as f64;
        assert!(rel(v, 2.0 / 3.0 * v0) < 0.01, "{name}: v = {v}");
        assert!(
            slip_max < 0.01 * v0,
            "{name}: rolls without slip: slip speed {slip_max}"
        );
    }
}
