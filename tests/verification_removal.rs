//! Removing bodies between steps (the rig's constant-depth mode): the survivors go on exactly as
//! if the removed bodies had never been there, on every backend, and the energy ledger still
//! closes with the energy the removed bodies carried away booked as `removed`.

use granular_core::prelude::*;
use granular_tests::*;

/// A rained bed in a box at x in [0, 0.1] (100 disks), at a fixed time step.
fn bed_a() -> State {
    let mut s = rained_bed(100, 0.1, 0.003, 0.005, 0.3, 0.7, 5);
    s.params.time_step = TimeStep::Fixed(2e-5);
    s
}

/// `bed_a` and a second bed of 60 disks in its own box 1 m to the right: the two never touch.
fn beds_a_and_b() -> State {
    let mut s = bed_a();
    let steel = s.materials.id("steel").unwrap();
    let b = s
        .walls
        .add_body("box2", Vec2::zeros(), WallMotion::fixed())
        .unwrap();
    s.walls
        .add_box(b, steel, Vec2::new(1.0, 0.0), Vec2::new(1.1, 0.4), false)
        .unwrap();
    rain_disks(
        &mut s,
        [Vec2::new(1.0, 0.0), Vec2::new(1.1, 0.2)],
        60,
        [0.003, 0.005],
        9,
    );
    s
}

#[test]
fn survivors_go_on_bitwise_as_if_the_removed_bodies_never_were() {
    let (first, second) = (1_500, 1_500);
    let alone = bed_a();
    let n_a = alone.particles.bodies.len();
    let both = beds_a_and_b();
    let n_b = both.particles.bodies.len() - n_a;
    for backend in backends().iter_mut() {
        let name = format!("{} {:?}", backend.name(), backend.capabilities().precision);
        backend.upload(&alone).unwrap();
        backend.step(first + second).unwrap();
        let mut reference = alone.clone();
        backend.download(&mut reference).unwrap();

        backend.upload(&both).unwrap();
        backend.step(first).unwrap();
        let mut s = both.clone();
        backend.download(&mut s).unwrap();
        // B is falling and colliding: its contacts hold history when it goes.
        let mut remove = vec![false; n_a + n_b];
        remove[n_a..].iter_mut().for_each(|r| *r = true);
        let total_mass: f64 = s.particles.bodies.mass.iter().sum();
        let removal = s.remove_bodies(&remove).unwrap();
        assert_eq!((removal.bodies, removal.pebbles), (n_b, n_b), "{name}");
        let left: f64 = s.particles.bodies.mass.iter().sum();
        assert!(
            (left + removal.mass - total_mass).abs() < 1e-12 * total_mass,
            "{name}: mass"
        );
        assert!(
            removal.energy > 0.0,
            "{name}: B moved, so it took energy away"
        );
        backend.upload(&s).unwrap();
        backend.step(second).unwrap();
        backend.download(&mut s).unwrap();

        let (r, b) = (&reference.particles.bodies, &s.particles.bodies);
        assert_eq!(b.len(), n_a, "{name}");
        assert_eq!(b.id, r.id, "{name}: the survivors keep their ids");
        assert!(r.pos.iter().any(|p| p.y < 0.05), "{name}: A settled");
        for k in 0..n_a {
            assert!(
                b.pos[k] == r.pos[k] && b.vel[k] == r.vel[k] && b.omega[k] == r.omega[k],
                "{name}: body {k} differs: {:?} vs {:?}",
                b.pos[k],
                r.pos[k]
            );
        }
    }
}

#[test]
fn the_ledger_closes_while_material_above_a_level_is_removed() {
    let mut state = rained_bed(200, 0.12, 0.003, 0.005, 0.3, 0.7, 3);
    state.params.time_step = TimeStep::Auto { safety: 0.2 };
    state = run_cpu(&state, 1, 20_000);
    let top = state
        .particles
        .bodies
        .pos
        .iter()
        .map(|p| p.y)
        .fold(0.0, f64::max);
    let level = top - 0.01;
    // A vertical blade pushes from the left wall at 0.1 m/s and heaps the bed up against the
    // right wall; every 100 steps whatever rises above `level` is taken away.
    add_pushing_blade(&mut state, 0.1, 0.2);
    state.energy = Default::default();
    let mass0: f64 = state.particles.bodies.mass.iter().sum();
    let mut cpu = CpuBackend::new(2).unwrap();
    let (mut removed_mass, mut removed_bodies, mut removals) = (0.0, 0, 0);
    let mut s = state.clone();
    cpu.upload(&s).unwrap();
    let steps = (0.4 / state.dt) as u64;
    for _ in 0..steps / 100 {
        cpu.step(100).unwrap();
        cpu.download(&mut s).unwrap();
        let remove: Vec<bool> = s.particles.bodies.pos.iter().map(|p| p.y > level).collect();
        let r = s.remove_bodies(&remove).unwrap();
        if r.bodies > 0 {
            removals += 1;
            removed_bodies += r.bodies;
            removed_mass += r.mass;
            cpu.upload(&s).unwrap();
        }
    }
    let e = &s.energy;
    let w = e.boundary[1][0] + e.boundary[1][1];
    let left: f64 = s.particles.bodies.mass.iter().sum();
    assert!(
        removals >= 5 && removed_bodies >= 10,
        "the heap was cut down repeatedly: {removals} removals, {removed_bodies} bodies"
    );
    assert!((left + removed_mass - mass0).abs() < 1e-12 * mass0);
    assert!(e.removed > 0.0);
    let closure = e.residual().abs() / w;
    assert!(
        closure < 1e-3,
        "residual {} of boundary work {w} ({closure:e}); removed {}",
        e.residual(),
        e.removed
    );
    // The booking matters: without it the ledger would be off by more than its tolerance
    // (measured: removed 3.4e-3 of the blade's work, residual 7.1e-4).
    assert!(e.removed / w > 1e-3, "removed {} of {w}", e.removed);
    eprintln!(
        "removed {} J = {:.2e} of the blade's work; residual {:.2e}",
        e.removed,
        e.removed / w,
        closure
    );
}
