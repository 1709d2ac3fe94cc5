//! Wall semantics: PFC's one-sided segments (active on the right walking start -> end), end-point
//! contacts with the normal from the node to the centre, one contact at a shared polyline node,
//! arcs on their concave or convex side, per-part loads, and a dynamic wall body (free vertical
//! DOF with an applied load) that finds its equilibrium on a bed.

use granular_core::narrow_phase::wall_hit;
use granular_core::prelude::*;
use granular_tests::*;

fn set_with_steel() -> (State, u32, u32) {
    let mut state = state_with(quiet_params(1e-5), grain(1e5, 1e5, 0.3, 0.0, 0.0), 0.3);
    let steel = state.materials.id("steel").unwrap();
    let body = state
        .walls
        .add_body("tool", Vec2::zeros(), WallMotion::fixed())
        .unwrap();
    (state, steel, body)
}

#[test]
fn segments_are_one_sided_with_end_point_contacts() {
    let (mut state, steel, body) = set_with_steel();
    // Walking from (1, 0) to (-1, 0): the active side is +y.
    let e = state
        .walls
        .add_segment(
            body,
            "floor",
            steel,
            Vec2::new(1.0, 0.0),
            Vec2::new(-1.0, 0.0),
            false,
        )
        .unwrap() as usize;
    let el = &state.walls.elements;
    let above = wall_hit(el, e, Vec2::new(0.3, 0.005), 0.01).unwrap();
    assert_eq!(above.normal, Vec2::new(0.0, 1.0));
    assert!((above.distance - 0.005).abs() < 1e-15);
    assert!(
        wall_hit(el, e, Vec2::new(0.3, -0.005), 0.01).is_none(),
        "inactive side"
    );
    // Beyond the end node (-1, 0): the normal points from the node to the centre.
    let corner = wall_hit(el, e, Vec2::new(-1.003, 0.004), 0.01).unwrap();
    assert!((corner.distance - 0.005).abs() < 1e-12);
    assert!((corner.normal - Vec2::new(-0.6, 0.8)).norm() < 1e-12);
    // Two-sided walls act on both sides.
    let t = state
        .walls
        .add_segment(
            body,
            "plate",
            steel,
            Vec2::new(0.0, 1.0),
            Vec2::new(0.0, 2.0),
            true,
        )
        .unwrap() as usize;
    let el = &state.walls.elements;
    assert!(wall_hit(el, t, Vec2::new(0.005, 1.5), 0.01).is_some());
    assert!(wall_hit(el, t, Vec2::new(-0.005, 1.5), 0.01).is_some());
}

#[test]
fn a_convex_polyline_corner_makes_one_contact() {
    let (mut state, steel, body) = set_with_steel();
    // A blade tip: two segments meeting at (0, 0), outside on the right of each.
    let ids = state
        .walls
        .add_polyline(
            body,
            "tip",
            steel,
            &[
                Vec2::new(0.0, 1.0),
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
            ],
            false,
            false,
        )
        .unwrap();
    // The polyline (0,1)->(0,0)->(1,0) is active on the -x side and the -y side: the corner
    // region is x < 0, y < 0.
    let p = Vec2::new(-0.003, -0.004);
    let hits: Vec<_> = ids
        .iter()
        .filter_map(|&e| wall_hit(&state.walls.elements, e as usize, p, 0.01))
        .collect();
    assert_eq!(hits.len(), 1, "one contact at a shared node");
    assert!((hits[0].distance - 0.005).abs() < 1e-12);
}

#[test]
fn arcs_act_on_the_chosen_side_only() {
    let (mut state, steel, body) = set_with_steel();
    use std::f64::consts::PI;
    // Lower half circle of radius 1 about the origin, active inside (a bucket's inner curve).
    let inner = state
        .walls
        .add_arc(
            body,
            "inner",
            steel,
            Vec2::zeros(),
            1.0,
            PI,
            PI,
            true,
            false,
        )
        .unwrap() as usize;
    let outer = state
        .walls
        .add_arc(
            body,
            "outer",
            steel,
            Vec2::zeros(),
            1.0,
            PI,
            PI,
            false,
            false,
        )
        .unwrap() as usize;
    let el = &state.walls.elements;
    let inside = Vec2::new(0.0, -0.995);
    let outside = Vec2::new(0.0, -1.005);
    let h = wall_hit(el, inner, inside, 0.01).unwrap();
    assert!((h.distance - 0.005).abs() < 1e-12 && (h.normal - Vec2::new(0.0, 1.0)).norm() < 1e-12);
    assert!(wall_hit(el, inner, outside, 0.01).is_none());
    let h = wall_hit(el, outer, outside, 0.01).unwrap();
    assert!((h.normal - Vec2::new(0.0, -1.0)).norm() < 1e-12);
    assert!(wall_hit(el, outer, inside, 0.01).is_none());
    // Outside the swept angle (upper half): only the end nodes can touch.
    assert!(wall_hit(el, inner, Vec2::new(0.0, 0.995), 0.01).is_none());
}

#[test]
fn per_part_loads_and_a_dynamic_body_balance_the_weight_it_carries() {
    // A heavy free plate (weight W) resting on a row of disks on a floor: at rest the plate's
    // force on the material equals its weight plus the applied load, split between its parts.
    let mut params = quiet_params(1e-5);
    params.gravity = Vec2::new(0.0, -9.81);
    params.damping.local = 0.7;
    let mut state = state_with(params, grain(1e5, 1e5, 0.3, 0.0, 0.0), 0.3);
    add_floor(&mut state, 1.0);
    let g = state.materials.id("grain").unwrap();
    let steel = state.materials.id("steel").unwrap();
    for k in 0..10 {
        state
            .particles
            .add_disk(
                &state.materials,
                g,
                Vec2::new(-0.09 + 0.02 * k as f64, 0.01),
                0.01,
                MassModel::default(),
            )
            .unwrap();
    }
    let motion = WallMotion {
        y: DofMode::Free,
        ..WallMotion::fixed()
    };
    let plate = state
        .walls
        .add_body("plate", Vec2::new(0.0, 0.0205), motion)
        .unwrap();
    // Underside active downwards: walking -x... the right of (x0 -> x1) with x0 < x1 is -y.
    state
        .walls
        .add_segment(
            plate,
            "left",
            steel,
            Vec2::new(-0.1, 0.0205),
            Vec2::new(0.0, 0.0205),
            false,
        )
        .unwrap();
    state
        .walls
        .add_segment(
            plate,
            "right",
            steel,
            Vec2::new(0.0, 0.0205),
            Vec2::new(0.1, 0.0205),
            false,
        )
        .unwrap();
    state
        .walls
        .set_dynamics(plate, 2.0, 0.0, Vec2::new(0.0, -10.0), 0.0, true)
        .unwrap();
    let s = run_cpu(&state, 1, 60_000);
    let b = &s.walls.bodies[1];
    let load = 2.0 * 9.81 + 10.0;
    assert!(
        rel(-b.force.y, load) < 0.01,
        "plate pushes down with {} vs {load}",
        -b.force.y
    );
    assert!(b.vel.y.abs() < 1e-4, "at rest");
    let parts: Vec<_> = s.walls.parts.iter().filter(|p| p.body == 1).collect();
    assert_eq!(parts.len(), 2);
    let sum = parts[0].force + parts[1].force;
    assert!((sum - b.force).norm() < 1e-9 * load);
    assert!(rel(parts[0].force.y, parts[1].force.y) < 0.05, "symmetric");
    // The floor carries the plate and the disks.
    let disks: f64 = s.particles.bodies.mass.iter().sum::<f64>() * 9.81;
    assert!(
        rel(s.walls.bodies[0].force.y, disks + load) < 0.01,
        "the floor pushes up"
    );
}
