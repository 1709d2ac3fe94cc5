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

/// `state` set to step at `time_step`, its step to be estimated afresh at the next upload.
fn stepping_at(state: &State, time_step: TimeStep) -> State {
    let mut s = state.clone();
    s.params.time_step = time_step;
    s.dt = 0.0;
    s
}

fn potential_scale(s: &State) -> f64 {
    let b = &s.particles.bodies;
    (0..b.len()).map(|k| b.mass[k] * 9.81 * 0.1).sum()
}

/// Whether `state` stepped `steps` times at the fixed step `dt` blows up: an instability error,
/// or more kinetic energy than the whole bed could ever release by falling 0.1 m.
fn blows_up_at(state: &State, dt: f64, steps: u64) -> bool {
    let mut fast = stepping_at(state, TimeStep::Fixed(dt));
    fast.params.allow_unstable_time_step = true;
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
    let s = run_cpu(
        &stepping_at(&settled, TimeStep::Auto { safety: 1.0 }),
        1,
        20_000,
    );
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
    let mut undamped = stepping_at(&settled, TimeStep::Auto { safety: 1.0 });
    undamped.materials.materials[0].normal_damping = 0.0;
    undamped.materials.resolve().unwrap();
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

/// Two equal disks pressed between two walls (wall - disk - disk - wall, in equilibrium: the
/// wall overlaps 1e-4 m, the pair's as much more as its spring is softer),
/// no gravity, no damping: the coupled bound is exact for this chain (the disks' opposite
/// normal mode has omega^2 = (k_wall + 2 k_pair) / m, the bound's sum for one body), so
/// a small perturbation of that mode stays small stepped at 0.98 of the bound and grows
/// without limit at 1.02 of it.
#[test]
fn the_coupled_bound_is_the_exact_limit_of_a_pressed_chain() {
    let (r, kn, ks, overlap, v) = (0.005, 1e5, 1e4, 1e-4, 1e-5);
    let mut params = quiet_params(1e-6);
    params.time_step = TimeStep::Coupled { safety: 1.0 };
    let mut state = state_with(params, grain(kn, ks, 10.0, 0.0, 0.0), 10.0);
    let steel = state.materials.id("steel").unwrap();
    let g = state.materials.id("grain").unwrap();
    let k_pair = state.materials.pair(g, g).kn;
    let k_wall = state.materials.pair(g, steel).kn;
    let pair_overlap = overlap * k_wall / k_pair;
    let length = 4.0 * r - 2.0 * overlap - pair_overlap;
    let walls = state
        .walls
        .add_body("walls", Vec2::zeros(), WallMotion::fixed())
        .unwrap();
    for (name, from, to) in [
        ("left", Vec2::new(0.0, -0.1), Vec2::new(0.0, 0.1)),
        ("right", Vec2::new(length, 0.1), Vec2::new(length, -0.1)),
    ] {
        state
            .walls
            .add_segment(walls, name, steel, from, to, false)
            .unwrap();
    }
    let mm = MassModel::default();
    let a = state
        .particles
        .add_disk(&state.materials, g, Vec2::new(r - overlap, 0.0), r, mm)
        .unwrap();
    let b = state
        .particles
        .add_disk(
            &state.materials,
            g,
            Vec2::new(length - r + overlap, 0.0),
            r,
            mm,
        )
        .unwrap();
    state.particles.bodies.vel[a] = Vec2::new(v, 0.0);
    state.particles.bodies.vel[b] = Vec2::new(-v, 0.0);
    state.contacts.stale = true;
    let first = run_cpu(&state, 1, 1);
    let m = first.particles.bodies.mass[a];
    let exact = 2.0 / ((k_wall + 2.0 * k_pair) / m).sqrt();
    assert!(
        rel(first.dt, exact) < 1e-9,
        "coupled bound {} vs the chain's exact 2 / omega_max {exact}",
        first.dt
    );
    let kinetic0 = m * v * v;
    let kinetic_after = |factor: f64| {
        let mut s = stepping_at(&state, TimeStep::Fixed(factor * exact));
        s.params.allow_unstable_time_step = true;
        let mut cpu = CpuBackend::new(1).unwrap();
        cpu.upload(&s).unwrap();
        match cpu.step(2_000) {
            Err(GranularError::Unstable { .. }) => f64::INFINITY,
            Err(e) => panic!("unexpected error {e}"),
            Ok(_) => {
                cpu.download(&mut s).unwrap();
                s.energy.kinetic()
            }
        }
    };
    // Near the limit the central difference's velocities swing up to 1 / (1 - (omega dt / 2)^2)
    // of the true ones: 25x at 0.98, so 1e3 is a bound, not a stable run's typical value.
    let below = kinetic_after(0.98);
    assert!(
        below < 1e3 * kinetic0,
        "bounded at 0.98 of the bound: kinetic {below} J vs {kinetic0} J at the start"
    );
    let above = kinetic_after(1.02);
    assert!(
        above > 1e6 * kinetic0,
        "unstable at 1.02 of the bound: kinetic {above} J vs {kinetic0} J at the start"
    );
}

/// A dense bed of two-disk clumps (the corn's kind of grain): the coupled bound is above PFC's
/// estimate (by 1.1-1.5x; about 1.26), the bed stays at rest stepped at it (safety 1), and
/// three times it blows up.
#[test]
fn the_coupled_bound_is_stable_on_a_dense_clumped_bed() {
    let mut state = rained_bed(0, 0.1, 0.003, 0.005, 0.3, 0.0, 5);
    state.materials.materials[0].normal_damping = 0.1;
    state.materials.resolve().unwrap();
    let g = state.materials.id("grain").unwrap();
    let template = two_disk_clump();
    let mut rng = 7u64;
    let mut uniform = || {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    for row in 0..14 {
        for col in 0..9 {
            let pos = Vec2::new(0.008 + 0.0105 * col as f64, 0.006 + 0.0085 * row as f64);
            let angle = std::f64::consts::TAU * uniform();
            state
                .particles
                .add_clump(
                    &state.materials,
                    g,
                    &template,
                    pos,
                    angle,
                    0.9,
                    MassModel::default(),
                )
                .unwrap();
        }
    }
    state.contacts.stale = true;
    let settled = run_cpu(&state, 1, 30_000);
    let estimate = |ts: TimeStep| run_cpu(&stepping_at(&settled, ts), 1, 1).dt;
    let pfc = estimate(TimeStep::Auto { safety: 1.0 });
    let coupled = estimate(TimeStep::Coupled { safety: 1.0 });
    let gain = coupled / pfc;
    assert!(
        (1.1..1.5).contains(&gain),
        "the coupled bound / PFC's estimate = {gain} ({coupled} / {pfc})"
    );
    let at_bound = stepping_at(&settled, TimeStep::Coupled { safety: 1.0 });
    let s = run_cpu(&at_bound, 1, 20_000);
    assert!(
        s.energy.kinetic() < 1e-2 * potential_scale(&s),
        "at rest stepped at the coupled bound: kinetic {} vs {}",
        s.energy.kinetic(),
        potential_scale(&s)
    );
    // The bound keeps a margin in a bed (measured: stable at 2x, unstable at 2.5x): its factor
    // 2 is reached only where neighbours move exactly against each other.
    assert!(
        blows_up_at(&settled, 3.0 * coupled, 20_000),
        "three times the coupled bound must be unstable"
    );
}
