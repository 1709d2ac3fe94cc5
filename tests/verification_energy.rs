//! The energy ledger closes: boundary + initial = body + strain + kinetic + friction + damping,
//! on a settling bed (reference: the potential energy released, |body work|, the bed's only
//! energy source; the walls are fixed and do no work) and on a wall pushed through a bed
//! (reference: the boundary work). Tolerance 1e-3 at a time step of 0.2 x PFC's estimate.
//! What remains is the leapfrog's own error where a contact starts or ends within a step; it is
//! O(dt^2), which the first test checks (halving dt quarters it) so that a bookkeeping leak,
//! O(1) or O(dt), cannot hide in it. A frictionless, undamped elastic run keeps its total energy
//! (kinetic + strain + potential) without drift.

use granular_core::prelude::*;
use granular_tests::*;

fn settle(alpha: f64, safety: f64) -> State {
    let mut state = rained_bed(150, 0.1, 0.003, 0.005, 0.3, alpha, 7);
    state.materials.materials[0].normal_damping = 0.2;
    state.materials.resolve().unwrap();
    state.params.time_step = TimeStep::Auto { safety };
    run_cpu(&state, 1, (4_000.0 / safety) as u64)
}

#[test]
fn ledger_closes_on_a_settling_bed() {
    for alpha in [0.7, 0.0] {
        let s = settle(alpha, 0.2);
        let e = &s.energy;
        assert!(e.body < 0.0, "the bed fell: body work {}", e.body);
        assert!(
            e.boundary_total().abs() < 1e-9 * e.body.abs(),
            "fixed walls do no work"
        );
        let closure = e.residual().abs() / e.body.abs();
        assert!(
            closure < 1e-3,
            "alpha {alpha}: residual {} of {} ({closure:e})",
            e.residual(),
            e.body
        );
        assert!(e.friction() > 0.0 && e.damping() > 0.0);
        // Second order in dt: half the step, a quarter of the residual (within a factor 2).
        let finer = settle(alpha, 0.1);
        let ratio = finer.energy.residual().abs() / e.residual().abs();
        assert!(
            ratio > 0.125 && ratio < 0.5,
            "alpha {alpha}: residual ratio {ratio} for dt / 2"
        );
    }
}

#[test]
fn ledger_closes_with_a_wall_pushed_through_a_bed() {
    let mut state = rained_bed(200, 0.12, 0.003, 0.005, 0.3, 0.7, 3);
    state.params.time_step = TimeStep::Auto { safety: 0.2 };
    state = run_cpu(&state, 1, 20_000);
    // A vertical blade starts flush with the left wall and pushes at 0.1 m/s.
    add_pushing_blade(&mut state, 0.1, 0.2);
    state.energy = Default::default();
    // About 40 mm of travel at 0.1 m/s, on every backend (the GPU keeps the upload's time step,
    // the auto step of the settled bed).
    let (t0, steps) = (state.time, (0.4 / state.dt) as u64);
    for backend in backends().iter_mut() {
        backend.upload(&state).unwrap();
        backend.step(steps).unwrap();
        let mut s = state.clone();
        backend.download(&mut s).unwrap();
        let name = format!("{} {:?}", backend.name(), backend.capabilities().precision);
        let travel = s.walls.bodies[1].displacement.x;
        // f32: the displacement accumulates ~20,000 f32 increments of 2e-6 m, each rounded by
        // up to half an ulp of 0.04 m (1.9e-9 m): at most 4e-5 m.
        let travel_tol = tolerance(backend.as_ref(), 1e-12, 4e-5);
        assert!(
            (travel - 0.1 * (s.time - t0)).abs() < travel_tol && travel > 0.03,
            "{name}: travel {travel} vs {}",
            0.1 * (s.time - t0)
        );
        let e = &s.energy;
        let w = e.boundary[1][0] + e.boundary[1][1];
        assert!(w > 0.0, "{name}: the blade did work on the bed: {w}");
        // f32: the energy sums accumulate in the device precision.
        let tol = tolerance(backend.as_ref(), 1e-3, 2e-2);
        let closure = e.residual().abs() / w;
        assert!(
            closure < tol,
            "{name}: residual {} of boundary work {w} ({closure:e})",
            e.residual()
        );
        assert!(
            s.walls.bodies[1].force.x > 0.0,
            "{name}: the blade pushes the material in +x"
        );
    }
}

/// Without friction and damping nothing dissipates: kinetic + strain energy + potential energy
/// (the ledger's body work) stays equal to the initial energy, sampled over the run, with no
/// drift between the first and the second half.
#[test]
fn elastic_frictionless_gas_conserves_energy_without_drift() {
    // Sampled mid-flight, the ledger pairs the strain energy at t with the kinetic energy at
    // t + dt/2: an O(dt), bounded offset while contacts are loaded (no accumulation), plus the
    // random-signed O(dt^2) error of contacts that start or end inside a step.
    let mut state = rained_bed(120, 0.1, 0.003, 0.005, 0.0, 0.0, 11);
    state.params.time_step = TimeStep::Auto { safety: 0.1 };
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.upload(&state).unwrap();
    let mut s = state.clone();
    let mut samples = Vec::new();
    for _ in 0..20 {
        cpu.step(2_000).unwrap();
        cpu.download(&mut s).unwrap();
        let e = &s.energy;
        assert_eq!(e.friction() + e.damping(), 0.0, "nothing dissipates");
        samples.push((e.residual(), e.body.abs()));
    }
    let scale = samples.iter().map(|x| x.1).fold(0.0, f64::max);
    assert!(scale > 1.0, "the gas fell and bounced: {scale} J");
    let worst = samples.iter().map(|x| x.0.abs()).fold(0.0, f64::max);
    assert!(worst < 2e-3 * scale, "energy wanders by {worst} of {scale}");
    let first: f64 = samples[..10].iter().map(|x| x.0).sum::<f64>() / 10.0;
    let second: f64 = samples[10..].iter().map(|x| x.0).sum::<f64>() / 10.0;
    assert!(
        (second - first).abs() < 1e-3 * scale,
        "drift {} of {scale}",
        second - first
    );
}

/// External loads on bodies (e.g. the rig's side-panel friction) accelerate them by F/m and the
/// ledger books their work as `applied`: a disk pushed by 0.2 N for 0.5 s in free space reaches
/// v = F t / m and the applied work equals its kinetic energy.
#[test]
fn applied_body_loads_do_work_the_ledger_books() {
    let mut state = state_with(quiet_params(1e-4), grain(1e5, 1e5, 0.3, 0.0, 0.0), 0.3);
    let g = state.materials.id("grain").unwrap();
    let b = state
        .particles
        .add_disk(
            &state.materials,
            g,
            Vec2::zeros(),
            0.01,
            MassModel::default(),
        )
        .unwrap();
    state.particles.bodies.applied_force[b] = Vec2::new(0.2, 0.0);
    state.particles.bodies.applied_torque[b] = 1e-4;
    let s = run_cpu(&state, 1, 5_000);
    let body = &s.particles.bodies;
    let (m, inertia) = (body.mass[b], body.inertia[b]);
    assert!(rel(body.vel[b].x, 0.2 * 0.5 / m) < 1e-9, "v = F t / m");
    assert!(
        rel(body.omega[b], 1e-4 * 0.5 / inertia) < 1e-9,
        "omega = M t / I"
    );
    let e = &s.energy;
    assert!(
        rel(e.applied, e.kinetic()) < 1e-9,
        "applied work {} = kinetic {}",
        e.applied,
        e.kinetic()
    );
    assert!(e.residual().abs() < 1e-12 * e.applied);
}
