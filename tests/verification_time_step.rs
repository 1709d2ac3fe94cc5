//! The automatic time step (PFC's estimate) is stable, and a run blows up at a few times it.

use granular_core::prelude::*;
use granular_tests::*;

fn bed() -> State {
    let mut state = rained_bed(150, 0.1, 0.003, 0.005, 0.3, 0.0, 5);
    state.materials.materials[0].normal_damping = 0.1;
    state.materials.resolve().unwrap();
    // Let it come to a dense pile first, at half the estimate.
    run_cpu(&state, 1, 20_000)
}

fn potential_scale(s: &State) -> f64 {
    let b = &s.particles.bodies;
    (0..b.len()).map(|k| b.mass[k] * 9.81 * 0.1).sum()
}

/// Whether `state` stepped `steps` times at the fixed step `dt` blows up: an instability error,
/// or more kinetic energy than the whole bed could ever release by falling 0.1 m.
fn blows_up_at(state: &State, dt: f64, steps: u64) -> bool {
    let mut fast = state.clone();
    fast.params.time_step = TimeStep::Fixed(dt);
    fast.params.allow_unstable_time_step = true;
    fast.dt = 0.0;
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.upload(&fast).unwrap();
    match cpu.step(steps) {
        Err(GranularError::Unstable { .. }) => true,
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => {
            cpu.download(&mut fast).unwrap();
            fast.energy.kinetic() > 10.0 * potential_scale(&fast)
        }
    }
}

#[test]
fn automatic_time_step_is_stable_and_four_times_it_is_not() {
    let settled = bed();
    let mut critical_state = settled.clone();
    critical_state.params.time_step = TimeStep::Auto { safety: 1.0 };
    critical_state.dt = 0.0;
    let s = run_cpu(&critical_state, 1, 20_000);
    assert!(
        s.energy.kinetic() < 1e-2 * potential_scale(&s),
        "stable at the estimate: kinetic {} vs {}",
        s.energy.kinetic(),
        potential_scale(&s)
    );
    let estimate = s.dt;

    assert!(
        blows_up_at(&settled, 4.0 * estimate, 20_000),
        "4 x the critical estimate must be unstable"
    );
}

#[test]
fn fixed_time_step_above_the_estimate_is_refused() {
    let mut state = rained_bed(20, 0.05, 0.003, 0.005, 0.3, 0.7, 1);
    state.params.time_step = TimeStep::Fixed(1.0);
    let mut cpu = CpuBackend::new(1).unwrap();
    let err = cpu.upload(&state).unwrap_err().to_string();
    assert!(
        err.contains("time_step = 1") && err.contains("critical"),
        "{err}"
    );
}

/// Stiff dashpots shorten the stable step (issue 18: a normal damping ratio of 50 was stepped
/// at the undamped estimate, blew up to 10^8 J and was reported complete). On the settled bed
/// with beta = 5 and 50 between grains, the automatic step is the undamped one times
/// sqrt 2 (sqrt(1 + beta^2) - beta), it stays at rest, and the undamped step blows up.
#[test]
fn stiff_dashpots_shorten_the_automatic_time_step() {
    let settled = bed();
    let mut undamped = settled.clone();
    undamped.materials.materials[0].normal_damping = 0.0;
    undamped.materials.resolve().unwrap();
    undamped.params.time_step = TimeStep::Auto { safety: 1.0 };
    undamped.dt = 0.0;
    let undamped_dt = run_cpu(&undamped, 1, 1).dt;
    for beta in [5.0, 50.0] {
        let mut damped = undamped.clone();
        damped.materials.materials[0].normal_damping = beta;
        damped.materials.resolve().unwrap();
        let s = run_cpu(&damped, 1, 1);
        let expected = 2f64.sqrt() * ((1.0 + beta * beta).sqrt() - beta);
        assert!(
            (s.dt / undamped_dt - expected).abs() < 1e-9,
            "beta {beta}: dt ratio {} vs {expected}",
            s.dt / undamped_dt
        );
        let s = run_cpu(&damped, 1, 5_000);
        assert!(
            s.energy.kinetic() < 1e-2 * potential_scale(&s),
            "beta {beta}: stable at the damped estimate: kinetic {} vs {}",
            s.energy.kinetic(),
            potential_scale(&s)
        );
        assert!(
            blows_up_at(&damped, undamped_dt, 5_000),
            "beta {beta}: the undamped estimate must be unstable"
        );
    }
}
