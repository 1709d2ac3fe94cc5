//! Normal and oblique impacts against closed forms (linear springs):
//! contact duration pi sqrt(m*/kn), peak overlap v sqrt(m*/kn), peak force kn * overlap;
//! restitution exp(-pi beta / sqrt(1 - beta^2)) for a dashpot of ratio beta;
//! sqrt((1 - alpha) / (1 + alpha)) for PFC local damping alpha (derived below);
//! tangential restitution and spin from impulse theory for an oblique impact in gross sliding.
//!
//! Sizes: the full cases resolve the contact period with 2,000-4,000 steps; the short ones, which
//! the GPU runs in CI (a download every step; every 50 where only the restitution is asserted),
//! with a quarter of them (500-1,000: the duration is
//! counted in steps, so 1 % needs more than 100; the leapfrog's restitution error is O((w dt)^2)),
//! against the same 1 % tolerances.

use granular_core::prelude::*;
use granular_tests::*;
use std::f64::consts::PI;

const R: f64 = 0.01;
const KN: f64 = 1e5; // contact stiffness

struct Impact {
    duration: f64,
    peak_overlap: f64,
    peak_force: f64,
    restitution: f64,
}

/// Two equal disks approach head-on at relative speed 1 m/s (no gravity).
fn two_disk_impact(backend: &mut dyn Backend, beta: f64, dt: f64, stride: u64) -> Impact {
    // Series stiffness: two entities of 2 KN give KN.
    let mut state = state_with(
        quiet_params(dt),
        grain(2.0 * KN, 2.0 * KN, 0.0, beta, 0.0),
        0.0,
    );
    let g = state.materials.id("grain").unwrap();
    let a = state
        .particles
        .add_disk(
            &state.materials,
            g,
            Vec2::new(-0.011, 0.0),
            R,
            MassModel::default(),
        )
        .unwrap();
    let b = state
        .particles
        .add_disk(
            &state.materials,
            g,
            Vec2::new(0.011, 0.0),
            R,
            MassModel::default(),
        )
        .unwrap();
    state.particles.bodies.vel[a] = Vec2::new(0.5, 0.0);
    state.particles.bodies.vel[b] = Vec2::new(-0.5, 0.0);
    run_impact(
        backend,
        state,
        |s| {
            let p = &s.particles.bodies;
            let overlap = 2.0 * R - (p.pos[b] - p.pos[a]).norm();
            (
                overlap,
                p.vel[b].x - p.vel[a].x,
                s.particles.pebbles.force[a].norm(),
            )
        },
        stride,
    )
}

/// A disk hits a fixed floor at 1 m/s (no gravity), optionally with local damping.
fn disk_wall_impact(
    backend: &mut dyn Backend,
    beta: f64,
    alpha: f64,
    dt: f64,
    stride: u64,
) -> Impact {
    let mut params = quiet_params(dt);
    params.damping.local = alpha;
    // The rigid floor leaves the grain's stiffness: the pair has kn = KN.
    let mut state = state_with(params, grain(KN, KN, 0.0, beta, 0.0), 0.0);
    add_floor(&mut state, 1.0);
    let g = state.materials.id("grain").unwrap();
    let a = state
        .particles
        .add_disk(
            &state.materials,
            g,
            Vec2::new(0.0, 0.0105),
            R,
            MassModel::default(),
        )
        .unwrap();
    state.particles.bodies.vel[a] = Vec2::new(0.0, -1.0);
    run_impact(
        backend,
        state,
        |s| {
            let p = &s.particles.bodies;
            (
                R - p.pos[a].y,
                -p.vel[a].y,
                s.particles.pebbles.force[a].norm(),
            )
        },
        stride,
    )
}

/// Steps `stride` steps at a time (1 for the duration and the peaks; a restitution alone may
/// take longer strides, since nothing acts on the disks once they part); `probe` returns
/// (overlap, separating velocity, contact force).
fn run_impact(
    backend: &mut dyn Backend,
    state: State,
    probe: impl Fn(&State) -> (f64, f64, f64),
    stride: u64,
) -> Impact {
    let dt = match state.params.time_step {
        TimeStep::Fixed(dt) => dt,
        _ => unreachable!(),
    };
    backend.upload(&state).unwrap();
    let mut s = state.clone();
    let approach = -probe(&s).1;
    let (mut steps_in_contact, mut peak_overlap, mut peak_force) = (0u64, 0.0f64, 0.0f64);
    let mut touched = false;
    for _ in 0..200_000 / stride {
        backend.step(stride).unwrap();
        backend.download(&mut s).unwrap();
        let (overlap, _, force) = probe(&s);
        // The force of this step acted over the overlap at the start of the step; count the
        // steps whose force was non-zero.
        if force > 0.0 {
            steps_in_contact += stride;
            touched = true;
        } else if touched {
            break;
        }
        peak_overlap = peak_overlap.max(overlap);
        peak_force = peak_force.max(force);
    }
    let (_, separating, _) = probe(&s);
    Impact {
        duration: steps_in_contact as f64 * dt,
        peak_overlap,
        peak_force,
        restitution: separating / approach,
    }
}

fn disk_mass() -> f64 {
    1000.0 * PI * R * R
}

#[test]
fn two_disk_elastic_impact_matches_the_spring_solution() {
    let m_eff = disk_mass() / 2.0;
    let period = PI * (m_eff / KN).sqrt();
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        let r = two_disk_impact(backend.as_mut(), 0.0, period / size.pick(2000.0, 500.0), 1);
        let overlap = 1.0 * (m_eff / KN).sqrt();
        assert!(
            rel(r.duration, period) < 0.01,
            "{name}: duration {} vs {}",
            r.duration,
            period
        );
        assert!(
            rel(r.peak_overlap, overlap) < 0.01,
            "{name}: overlap {} vs {}",
            r.peak_overlap,
            overlap
        );
        assert!(
            rel(r.peak_force, KN * overlap) < 0.01,
            "{name}: force {} vs {}",
            r.peak_force,
            KN * overlap
        );
        assert!(
            rel(r.restitution, 1.0) < 0.01,
            "{name}: e = {}",
            r.restitution
        );
    }
}

#[test]
fn disk_wall_elastic_impact_matches_the_spring_solution() {
    let m = disk_mass();
    let period = PI * (m / KN).sqrt();
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        let dt = period / size.pick(2000.0, 500.0);
        let r = disk_wall_impact(backend.as_mut(), 0.0, 0.0, dt, 1);
        let overlap = (m / KN).sqrt();
        assert!(
            rel(r.duration, period) < 0.01,
            "{name}: duration {} vs {}",
            r.duration,
            period
        );
        assert!(rel(r.peak_overlap, overlap) < 0.01, "{name}");
        assert!(rel(r.peak_force, KN * overlap) < 0.01, "{name}");
        assert!(rel(r.restitution, 1.0) < 0.01, "{name}");
    }
}

#[test]
fn viscous_dashpot_gives_the_restitution_of_its_damping_ratio() {
    let m_eff = disk_mass() / 2.0;
    let period = PI * (m_eff / KN).sqrt();
    for beta in [0.1, 0.3, 0.6] {
        let expected = (-PI * beta / (1.0f64 - beta * beta).sqrt()).exp();
        for (backend, size) in sized_backends().iter_mut() {
            let name = label(backend.as_ref(), *size);
            let dt = period / size.pick(4000.0, 1000.0);
            // Only the restitution is asserted: 50 steps between downloads (the GPU's cost).
            let r = two_disk_impact(backend.as_mut(), beta, dt, 50);
            assert!(
                rel(r.restitution, expected) < 0.01,
                "{name}: beta {beta}: e = {} vs {expected}",
                r.restitution
            );
            let wall = disk_wall_impact(backend.as_mut(), beta, 0.0, dt, 50);
            assert!(
                rel(wall.restitution, expected) < 0.01,
                "{name}: wall, beta {beta}: e = {}",
                wall.restitution
            );
        }
    }
}

/// PFC local damping F_d = -alpha |F| sign(v): while the disk moves into the wall (v opposite to
/// the spring force) the damping force adds to the spring, an effective stiffness (1 + alpha) kn;
/// on the way out it subtracts, (1 - alpha) kn. Energy: m v0^2 / 2 = (1 + alpha) kn U^2 / 2 and
/// m v1^2 / 2 = (1 - alpha) kn U^2 / 2, so e = sqrt((1 - alpha) / (1 + alpha)), and the contact
/// lasts (pi / 2) sqrt(m / kn) (1 / sqrt(1 + alpha) + 1 / sqrt(1 - alpha)).
#[test]
fn local_damping_gives_the_restitution_derived_from_it() {
    let m = disk_mass();
    for alpha in [0.1f64, 0.3, 0.7] {
        let e = ((1.0 - alpha) / (1.0 + alpha)).sqrt();
        let duration = 0.5
            * PI
            * (m / KN).sqrt()
            * (1.0 / (1.0 + alpha as f64).sqrt() + 1.0 / (1.0 - alpha as f64).sqrt());
        for (backend, size) in sized_backends().iter_mut() {
            let name = label(backend.as_ref(), *size);
            let dt = PI * (m / KN).sqrt() / size.pick(4000.0, 1000.0);
            let r = disk_wall_impact(backend.as_mut(), 0.0, alpha, dt, 1);
            assert!(
                rel(r.restitution, e) < 0.01,
                "{name}: alpha {alpha}: e = {} vs {e}",
                r.restitution
            );
            assert!(
                rel(r.duration, duration) < 0.01,
                "{name}: alpha {alpha}: T = {} vs {duration}",
                r.duration
            );
        }
    }
}

/// A disk (I = m r^2 / 2) hits a wall with normal speed vn and tangential speed vt, in gross
/// sliding throughout (vt / vn > 3 mu (1 + e)). Impulse theory: vt' = vt - mu (1 + e) vn and
/// omega' = -2 mu (1 + e) vn / r (clockwise for motion in +x on a floor), with e = 1.
/// The contact is stiff so that the overlap (which shortens the lever arm, as in PFC, where the
/// contact point is the middle of the overlap) stays below 0.5 % of the radius.
#[test]
fn oblique_impact_in_gross_sliding_matches_impulse_theory() {
    let (vn, vt, mu) = (0.2, 1.0, 0.1);
    let kn = 1e7;
    let m = disk_mass();
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        // Steps per contact duration; the run lasts two contact durations.
        let resolution = size.pick(4000.0, 1000.0);
        let dt = PI * (m / kn).sqrt() / resolution;
        let mut state = state_with(quiet_params(dt), grain(kn, kn, mu, 0.0, 0.0), mu);
        add_floor(&mut state, 10.0);
        let g = state.materials.id("grain").unwrap();
        let a = state
            .particles
            .add_disk(
                &state.materials,
                g,
                Vec2::new(0.0, R + 1e-5),
                R,
                MassModel::default(),
            )
            .unwrap();
        state.particles.bodies.vel[a] = Vec2::new(vt, -vn);
        backend.upload(&state).unwrap();
        backend.step((2.0 * resolution) as u64).unwrap();
        backend.download(&mut state).unwrap();
        let b = &state.particles.bodies;
        assert!(b.pos[a].y > R, "{name}: the disk has left the wall");
        let vt_after = vt - mu * 2.0 * vn;
        let omega_after = -2.0 * mu * 2.0 * vn / R;
        assert!(rel(b.vel[a].y, vn) < 0.01, "{name}: vn' = {}", b.vel[a].y);
        assert!(
            rel(b.vel[a].x, vt_after) < 0.01,
            "{name}: vt' = {} vs {vt_after}",
            b.vel[a].x
        );
        assert!(
            rel(b.omega[a], omega_after) < 0.01,
            "{name}: omega' = {} vs {omega_after}",
            b.omega[a]
        );
    }
}
