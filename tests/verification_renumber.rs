//! Renumbering bodies between steps (`State::reorder_bodies`, `State::sort_bodies_spatially`):
//! the contacts keep their histories under the new numbers - a pair whose order turns round is
//! seen from its other side - so a renumbered run is the same physics as the run it came from,
//! to the rounding of its float sums (the order of the sums is all that changes).

use granular_core::prelude::*;
use granular_tests::*;

/// A rained bed of disks and two-disk clumps with rolling resistance, normal dashpots and the
/// energy ledger, with a blade pushing through it: after `steps` steps it holds contacts with
/// shear and rolling history, pending dashpot work and wall contacts.
fn moving_bed(steps: u64) -> State {
    let mut state = rained_bed(300, 0.15, 0.002, 0.004, 0.3, 0.7, 11);
    let g = state.materials.id("grain").unwrap();
    let t = two_disk_clump();
    for k in 0..20 {
        let at = Vec2::new(0.02 + 0.006 * k as f64, 0.33);
        state
            .particles
            .add_clump(
                &state.materials,
                g,
                &t,
                at,
                0.3 * k as f64,
                1.0,
                MassModel::default(),
            )
            .unwrap();
    }
    state.materials.materials[0].normal_damping = 0.2;
    state.materials.materials[0].rolling_friction = 0.05;
    state.materials.resolve().unwrap();
    state.params.track_energy = true;
    let settled = run_cpu(&state, 1, steps);
    let mut pushed = settled;
    add_pushing_blade(&mut pushed, 0.2, 0.05);
    run_cpu(&pushed, 1, 200)
}

/// Body index of every id.
fn index_of_id(state: &State) -> std::collections::HashMap<u64, usize> {
    let ids = &state.particles.bodies.id;
    ids.iter().enumerate().map(|(k, &id)| (id, k)).collect()
}

/// The old indices in reverse: every pair's order turns round.
fn reversed(state: &State) -> Vec<usize> {
    (0..state.particles.bodies.len()).rev().collect()
}

#[test]
fn a_renumbered_run_is_the_same_physics() {
    let start = moving_bed(6_000);
    let pairs_with_history = |s: &State| {
        s.contacts
            .pairs
            .slots
            .iter()
            .filter(|slot| slot.history.shear_force != 0.0 && slot.history.rolling_moment != 0.0)
            .count()
    };
    assert!(
        pairs_with_history(&start) > 100,
        "contacts with shear and rolling history"
    );
    let mut renumbered = start.clone();
    renumbered.reorder_bodies(&reversed(&start)).unwrap();
    assert_ne!(renumbered.particles, start.particles);
    let steps = 300;
    let a = run_cpu(&start, 1, steps);
    let b = run_cpu(&renumbered, 2, steps);
    // Per id, to the rounding of the sums: measured 1e-15 m, 6e-13 m/s, 2e-10 rad/s; with the
    // rolling moment or the shear force of the turned pairs taken with the wrong sign,
    // 1e-4 m, 0.08 m/s and 11 rad/s.
    let (worst_pos, worst_vel, worst_spin) = worst_differences(&a, &b);
    assert!(worst_pos < 1e-12, "position {worst_pos:e} m");
    assert!(worst_vel < 1e-9, "velocity {worst_vel:e} m/s");
    assert!(worst_spin < 1e-6, "spin {worst_spin:e} rad/s");
    // The ledger, too (the blade's work, friction, dashpots, strain).
    let (ea, eb) = (&a.energy, &b.energy);
    for (name, x, y) in [
        ("boundary", ea.boundary_total(), eb.boundary_total()),
        (
            "friction pp",
            ea.friction_particle_particle,
            eb.friction_particle_particle,
        ),
        (
            "friction pw",
            ea.friction_particle_wall,
            eb.friction_particle_wall,
        ),
        (
            "damping",
            ea.damping_viscous + ea.damping_local,
            eb.damping_viscous + eb.damping_local,
        ),
        ("strain", ea.strain(), eb.strain()),
    ] {
        assert!(
            (x - y).abs() <= 1e-9 * x.abs().max(1e-12),
            "{name}: {x:e} vs {y:e}"
        );
    }
    assert!(a.energy.boundary_total().abs() > 0.0);
}

/// The worst per-id differences of position [m], velocity [m/s] and spin [rad/s] between two
/// states with the same bodies.
fn worst_differences(a: &State, b: &State) -> (f64, f64, f64) {
    let at = index_of_id(b);
    let (pa, pb) = (&a.particles.bodies, &b.particles.bodies);
    assert_eq!(pa.len(), pb.len());
    (0..pa.len()).fold((0.0, 0.0, 0.0), |(x, v, w), k| {
        let j = at[&pa.id[k]];
        (
            f64::max(x, (pa.pos[k] - pb.pos[j]).norm()),
            f64::max(v, (pa.vel[k] - pb.vel[j]).norm()),
            f64::max(w, (pa.omega[k] - pb.omega[j]).abs()),
        )
    })
}

/// Grains added since the last step have no rows in the lists yet: the rows of the others are
/// remapped, the next step rebuilds the list with their histories, and the run is the same.
#[test]
fn grains_added_since_the_last_step_are_renumbered_too() {
    let mut start = moving_bed(6_000);
    rain_disks(
        &mut start,
        [Vec2::new(0.0, 0.4), Vec2::new(0.15, 0.5)],
        40,
        [0.002, 0.004],
        3,
    );
    let rows = start.contacts.pairs.start.len() - 1;
    assert!(
        rows < start.particles.pebbles.len(),
        "the list predates the new grains"
    );
    let mut renumbered = start.clone();
    renumbered.reorder_bodies(&reversed(&start)).unwrap();
    let (a, b) = (run_cpu(&start, 1, 300), run_cpu(&renumbered, 1, 300));
    let (x, v, w) = worst_differences(&a, &b);
    assert!(
        x < 1e-12 && v < 1e-9 && w < 1e-6,
        "{x:e} m, {v:e} m/s, {w:e} rad/s"
    );
}

#[test]
fn a_renumbering_and_its_inverse_give_the_state_back() {
    let mut start = moving_bed(6_000);
    // Every per-body array distinct per body: fixed degrees of freedom and applied loads too.
    let b = &mut start.particles.bodies;
    let n = b.len();
    b.fixed = (0..n).map(|k| (k % 8) as u8).collect();
    b.applied_force = (0..n).map(|k| Vec2::new(k as f64, -(k as f64))).collect();
    b.applied_torque = (0..n).map(|k| 0.5 * k as f64).collect();
    let order = reversed(&start);
    let mut s = start.clone();
    s.reorder_bodies(&order).unwrap();
    // Each body's own values went with it (looked up by id).
    let (before, after) = (&start.particles.bodies, &s.particles.bodies);
    let at = index_of_id(&s);
    for k in 0..n {
        let j = at[&before.id[k]];
        assert_eq!(
            (
                before.fixed[k],
                before.applied_force[k],
                before.applied_torque[k]
            ),
            (
                after.fixed[j],
                after.applied_force[j],
                after.applied_torque[j]
            )
        );
        assert_eq!(
            (before.mass[k], before.pos[k]),
            (after.mass[j], after.pos[j])
        );
        let pebbles = |b: &granular_core::body::BodySet, k: usize| b.pebbles(k).len();
        assert_eq!(pebbles(before, k), pebbles(after, j));
    }
    let mut inverse = vec![0; order.len()];
    for (k, &old) in order.iter().enumerate() {
        inverse[old] = k;
    }
    s.reorder_bodies(&inverse).unwrap();
    assert_eq!(s.particles, start.particles);
    let (p, q) = (&s.contacts.pairs, &start.contacts.pairs);
    assert_eq!((&p.start, &p.deferred), (&q.start, &q.deferred));
    assert_eq!(
        (&p.lower_start, &p.lower_slot),
        (&q.lower_start, &q.lower_slot)
    );
    // Every slot but the moment on the partner, which a turned slot takes from the present
    // geometry (the step's output: the next step writes it anew).
    let without_moment = |slots: &[granular_core::contact::store::PairSlot]| {
        slots
            .iter()
            .map(|slot| (slot.owner, slot.other, slot.history, slot.force))
            .collect::<Vec<_>>()
    };
    assert_eq!(without_moment(&p.slots), without_moment(&q.slots));
    assert_eq!(s.contacts.walls, start.contacts.walls);
    assert_eq!(s.contacts.pos_at_build, start.contacts.pos_at_build);
    assert_eq!(s.state_hash(), start.state_hash());
}

#[test]
fn a_spatial_sort_numbers_the_bed_in_rows() {
    let start = moving_bed(6_000);
    let mut s = start.clone();
    assert!(s.sort_bodies_spatially().unwrap());
    let b = &s.particles.bodies;
    // Rows of the largest body's diameter: row-major order of the centres.
    let reach = (0..b.len())
        .flat_map(|k| b.pebbles(k).map(move |q| (k, q)))
        .map(|(k, q)| {
            (s.particles.pebbles.pos[q] - b.pos[k]).norm() + s.particles.pebbles.radius[q]
        })
        .fold(0.0, f64::max);
    let lowest = b.pos.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let key = |k: usize| {
        (
            ((b.pos[k].y - lowest) / (2.0 * reach)).floor() as i64,
            b.pos[k].x,
        )
    };
    for k in 1..b.len() {
        let (before, here) = (key(k - 1), key(k));
        assert!(
            before.0 < here.0 || (before.0 == here.0 && before.1 <= here.1),
            "body {k}"
        );
    }
    let mut ids = b.id.clone();
    ids.sort_unstable();
    let mut ids_before = start.particles.bodies.id.clone();
    ids_before.sort_unstable();
    assert_eq!(ids, ids_before, "every body keeps its id");
    assert!(
        !s.sort_bodies_spatially().unwrap(),
        "a sorted bed sorts to itself"
    );
    // And it steps on: the same number of touching pairs after a few steps.
    let touching = |s: &State| {
        s.contacts
            .pairs
            .slots
            .iter()
            .filter(|slot| slot.force != Vec2::zeros())
            .count()
    };
    let (a, c) = (run_cpu(&start, 1, 20), run_cpu(&s, 1, 20));
    assert_eq!(touching(&a), touching(&c));
}

#[test]
fn a_renumbering_that_is_not_a_permutation_is_an_error() {
    let mut s = moving_bed(10);
    let n = s.particles.bodies.len();
    let before = s.clone();
    for order in [
        vec![0; n],
        (0..n - 1).collect(),
        (1..=n).collect::<Vec<_>>(),
    ] {
        let e = s.reorder_bodies(&order).unwrap_err().to_string();
        assert!(e.contains("order") && e.contains("permutation"), "{e}");
    }
    assert_eq!(s.particles, before.particles, "nothing changed");
}
